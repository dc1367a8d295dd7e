//! Whether an imported sample is fresh. Every exported sample carries its
//! sender's time (Zenoh's timestamp, the sample's own time on the sender's
//! wall clock; [`crate::export`]). An importer passes a sample on only if it
//! is younger than `--max-age-ms` on this machine's wall clock (so the two
//! clocks must agree to well within that: NTP or chrony on the lab network)
//! and, on a stream with one publisher, numbered after the last one passed
//! or sent after it (a restarted publisher numbers from 0 again, later); it
//! is stamped with its true age, so the controller's own age rules judge it. A backlog after a stall, a sample replayed later or a lost one
//! retransmitted can then never resume a mission. Events that only stop or
//! land are passed however old: a late stop is still the operator's.

use ipc_types::{FlightEventKind, Stream};
use recorder::AnySample;

/// Why an imported sample was not passed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Stale {
    /// The sender stamped no time (a Zenoh peer without timestamping).
    #[error("the sender stamped no time (put it with a timestamp, or enable timestamping in its Zenoh config)")]
    NoSenderTime,
    /// Older than the limit when it arrived.
    #[error("{age_ms} ms old on arrival, the limit is {limit_ms} ms")]
    TooOld {
        /// Its age, ms.
        age_ms: u64,
        /// `--max-age-ms`.
        limit_ms: u64,
    },
    /// Numbered at or before the last sample passed on, and sent no later.
    #[error("sequence {sequence} after {last}: out of order or repeated")]
    OutOfOrder {
        /// Its sequence number.
        sequence: u64,
        /// The last one passed on.
        last: u64,
    },
}

/// The freshness state of every imported route.
#[derive(Debug)]
pub struct Freshness {
    max_age_ns: u64,
    /// Per route, the sequence number and sender's time (ns) of the last sample passed on.
    last: Vec<Option<(u64, u64)>>,
}

impl Freshness {
    /// `routes` routes, none seen yet; samples older than `max_age_ns` (ns) are stale.
    pub fn new(routes: usize, max_age_ns: u64) -> Self {
        Self { max_age_ns, last: vec![None; routes] }
    }

    /// Judges `sample` of route `index`, sent at `sender_wall_ns` (ns since
    /// the Unix epoch, if stamped), arriving at `now_wall_ns`: its age (ns;
    /// 0 for a time ahead of this clock) if it is to be passed on.
    pub fn judge(
        &mut self,
        index: usize,
        sample: &AnySample,
        sender_wall_ns: Option<u64>,
        now_wall_ns: u64,
    ) -> Result<u64, Stale> {
        let sent_ns = sender_wall_ns.ok_or(Stale::NoSenderTime)?;
        let age_ns = now_wall_ns.saturating_sub(sent_ns);
        if age_ns > self.max_age_ns && !only_stops_or_lands(sample) {
            return Err(Stale::TooOld { age_ms: age_ns / 1_000_000, limit_ms: self.max_age_ns / 1_000_000 });
        }
        // Events and heartbeats have many publishers, each numbering its own.
        if !matches!(sample.stream(), Stream::Events | Stream::Heartbeat) {
            let sequence = sample.header().sequence;
            if let Some((last, _)) =
                self.last[index].filter(|&(last, last_sent)| sequence <= last && sent_ns <= last_sent)
            {
                return Err(Stale::OutOfOrder { sequence, last });
            }
            self.last[index] = Some((sequence, sent_ns));
        }
        Ok(age_ns)
    }
}

/// Whether `sample` is an event that only lands or stops the vehicle.
fn only_stops_or_lands(sample: &AnySample) -> bool {
    let AnySample::FlightEvent(event) = sample else { return false };
    matches!(event.kind(), Ok(FlightEventKind::LandNow | FlightEventKind::EmergencyStop | FlightEventKind::Disarm))
}

#[cfg(test)]
mod tests {
    use ipc_types::{FlightEvent, FlightPhase, PositionCommand, SampleHeader};

    use super::*;

    const MS: u64 = 1_000_000;

    fn command(sequence: u64) -> AnySample {
        let header = SampleHeader::new(0, sequence);
        AnySample::PositionCommand(PositionCommand::new(header, [0.0; 3], 0.0, [0.0; 3], 1, FlightPhase::Holding))
    }

    fn event(kind: FlightEventKind) -> AnySample {
        AnySample::FlightEvent(FlightEvent::new(SampleHeader::new(0, 0), kind, 1))
    }

    #[test]
    fn a_young_sample_in_order_passes_with_its_age() {
        let mut fresh = Freshness::new(1, 150 * MS);
        let now = 1_000_000 * MS;
        assert_eq!(fresh.judge(0, &command(1), Some(now - 3 * MS), now), Ok(3 * MS));
        assert_eq!(fresh.judge(0, &command(2), Some(now + 2 * MS), now), Ok(0), "a clock a little ahead");
    }

    #[test]
    fn old_unstamped_and_out_of_order_samples_are_stale() {
        let mut fresh = Freshness::new(2, 150 * MS);
        let now = 1_000_000 * MS;
        assert_eq!(fresh.judge(0, &command(5), None, now), Err(Stale::NoSenderTime));
        // A backlog after a 0.5 s stall: the first 0.35 s of it are too old.
        let backlog: Vec<_> =
            (0..25u64).map(|k| fresh.judge(0, &command(10 + k), Some(now - 500 * MS + k * 20 * MS), now)).collect();
        assert_eq!(backlog.iter().filter(|r| r.is_err()).count(), 18, "{backlog:?}");
        assert_eq!(backlog[0], Err(Stale::TooOld { age_ms: 500, limit_ms: 150 }));
        assert!(backlog[18..].iter().all(Result::is_ok));
        // The same sample again, or an older one: out of order. Route 1 keeps its own count.
        let last_sent = now - 500 * MS + 24 * 20 * MS;
        assert_eq!(
            fresh.judge(0, &command(34), Some(last_sent), now),
            Err(Stale::OutOfOrder { sequence: 34, last: 34 })
        );
        assert_eq!(
            fresh.judge(0, &command(30), Some(last_sent - MS), now),
            Err(Stale::OutOfOrder { sequence: 30, last: 34 })
        );
        assert_eq!(fresh.judge(1, &command(3), Some(now), now), Ok(0));
        // A restarted publisher numbers from 0 again, sent later: passed, and counted from there.
        assert_eq!(fresh.judge(0, &command(0), Some(now), now), Ok(0));
        assert_eq!(fresh.judge(0, &command(1), Some(now), now), Ok(0));
    }

    #[test]
    fn an_old_stop_or_land_still_passes_an_old_arm_does_not() {
        let mut fresh = Freshness::new(1, 150 * MS);
        let (now, old) = (1_000_000 * MS, 1_000_000 * MS - 2_000 * MS);
        for kind in [FlightEventKind::LandNow, FlightEventKind::EmergencyStop, FlightEventKind::Disarm] {
            assert_eq!(fresh.judge(0, &event(kind), Some(old), now), Ok(2_000 * MS), "{kind:?}");
        }
        assert!(matches!(fresh.judge(0, &event(FlightEventKind::Arm), Some(old), now), Err(Stale::TooOld { .. })));
    }
}
