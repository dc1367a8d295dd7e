//! Is the radio link carrying anything? While the Crazyradio gets no
//! acknowledgement it resends one packet and crazyflie-link queues the rest
//! behind it (without bound), so whatever is handed over during an outage
//! arrives late, all at once, when the link returns. The log blocks the
//! Crazyflie streams (every 10-16 ms, [`MAX_LOG_PERIOD_MS`]) are the only
//! sign of life the lib passes on; when they stop for [`STALL_NS`], the radio
//! stops handing setpoints and poses to the link, and when they stay away
//! for [`LOST_NS`] (when the firmware's watchdog levels the vehicle) it
//! takes the link for lost and reconnects, dropping whatever crazyflie-link
//! still holds (crazyflie-link itself waits 1 s).

/// No log block for this long: the link is stalled, ns (the setpoint age limit).
pub const STALL_NS: u64 = crate::service::MAX_SETPOINT_AGE_NS;
/// No log block for this long: the link is lost, ns (the firmware's commander
/// watchdog levels the vehicle after 500 ms without setpoints).
pub const LOST_NS: u64 = 500_000_000;
/// The slowest log blocks that still tell a stall within [`STALL_NS`] (three
/// blocks missed), ms.
pub const MAX_LOG_PERIOD_MS: u64 = 16;

/// When the last log block came, and what that says about the link.
#[derive(Debug, Clone, Copy)]
pub struct DownlinkWatch {
    last_heard_ns: u64,
}

impl DownlinkWatch {
    /// A watch counting the link as heard at `now_ns` (CLOCK_MONOTONIC).
    pub fn new(now_ns: u64) -> Self {
        Self { last_heard_ns: now_ns }
    }

    /// A log block arrived at `now_ns`.
    pub fn heard(&mut self, now_ns: u64) {
        self.last_heard_ns = self.last_heard_ns.max(now_ns);
    }

    /// Whether nothing came down for longer than [`STALL_NS`] at `now_ns`.
    pub fn stalled(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_heard_ns) > STALL_NS
    }

    /// Whether nothing came down for longer than [`LOST_NS`] at `now_ns`.
    pub fn lost(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_heard_ns) > LOST_NS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn fifty_ms_of_silence_stall_the_link_half_a_second_loses_it_and_a_block_frees_it() {
        let mut watch = DownlinkWatch::new(0);
        assert!(!watch.stalled(50 * MS) && watch.stalled(51 * MS));
        assert!(!watch.lost(500 * MS) && watch.lost(501 * MS));
        watch.heard(600 * MS);
        assert!(!watch.stalled(610 * MS) && !watch.lost(610 * MS));
    }

    #[test]
    fn a_late_report_of_an_old_block_does_not_turn_the_clock_back() {
        let mut watch = DownlinkWatch::new(100 * MS);
        watch.heard(40 * MS);
        assert!(!watch.stalled(140 * MS));
    }
}
