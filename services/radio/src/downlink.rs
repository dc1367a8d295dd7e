//! Is the radio link carrying anything? While the Crazyradio gets no
//! acknowledgement it resends one packet and crazyflie-link queues the rest
//! behind it (without bound), so whatever is handed over during an outage
//! arrives late, all at once, when the link returns. The log blocks the
//! Crazyflie streams are the only sign of life the lib passes on; when they
//! stop, the radio stops handing setpoints and poses to the link, and when
//! they stay away as long as the firmware's watchdog waits before levelling
//! the vehicle, it takes the link for lost and reconnects, dropping whatever
//! crazyflie-link still holds (crazyflie-link itself waits 1 s).

/// Whether the downlink went quiet: *stalled* after no log block for
/// longer than three log periods and at least [`MIN_STALL_NS`]; *lost*
/// after twice that and at least [`MIN_LOST_NS`].
#[derive(Debug, Clone, Copy)]
pub struct DownlinkWatch {
    last_heard_ns: u64,
    stall_after_ns: u64,
}

/// The shortest silence taken for a stalled link, ns (the setpoint age limit).
pub const MIN_STALL_NS: u64 = crate::service::MAX_SETPOINT_AGE_NS;
/// The shortest silence taken for a lost link, ns (the firmware's
/// commander watchdog levels the vehicle after 500 ms without setpoints).
pub const MIN_LOST_NS: u64 = 500_000_000;

impl DownlinkWatch {
    /// A watch over log blocks every `log_period_ms`, counting as heard at `now_ns` (CLOCK_MONOTONIC).
    pub fn new(log_period_ms: u64, now_ns: u64) -> Self {
        Self { last_heard_ns: now_ns, stall_after_ns: (3 * log_period_ms * 1_000_000).max(MIN_STALL_NS) }
    }

    /// A log block arrived at `now_ns`.
    pub fn heard(&mut self, now_ns: u64) {
        self.last_heard_ns = self.last_heard_ns.max(now_ns);
    }

    /// Whether nothing came down for too long at `now_ns`.
    pub fn stalled(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_heard_ns) > self.stall_after_ns
    }

    /// Whether nothing came down for so long that the link counts as lost at `now_ns`.
    pub fn lost(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_heard_ns) > self.lost_after_ns()
    }

    /// How long a silence counts as a lost link, ns.
    pub fn lost_after_ns(&self) -> u64 {
        (2 * self.stall_after_ns).max(MIN_LOST_NS)
    }

    /// How long a silence counts as a stall, ns.
    pub fn stall_after_ns(&self) -> u64 {
        self.stall_after_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn three_missed_log_blocks_or_50_ms_stall_the_link_and_the_next_block_frees_it() {
        let mut watch = DownlinkWatch::new(10, 0);
        assert_eq!(watch.stall_after_ns(), 50 * MS, "100 Hz blocks: the 50 ms floor");
        assert!(!watch.stalled(50 * MS));
        assert!(watch.stalled(51 * MS));
        watch.heard(60 * MS);
        assert!(!watch.stalled(61 * MS));
        assert_eq!(DownlinkWatch::new(100, 0).stall_after_ns(), 300 * MS, "10 Hz blocks: three periods");
    }

    #[test]
    fn half_a_second_of_silence_loses_the_link() {
        let watch = DownlinkWatch::new(10, 0);
        assert!(!watch.lost(500 * MS) && watch.lost(501 * MS));
        assert_eq!(DownlinkWatch::new(400, 0).lost_after_ns(), 2400 * MS, "slow log blocks: twice the stall");
    }

    #[test]
    fn a_late_report_of_an_old_block_does_not_turn_the_clock_back() {
        let mut watch = DownlinkWatch::new(10, 100 * MS);
        watch.heard(40 * MS);
        assert!(!watch.stalled(140 * MS));
    }
}
