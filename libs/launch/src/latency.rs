//! The controller's timing as the bus shows it: for every pose, how long
//! after mocap received its NatNet datagram the first setpoint computed from
//! it was published; the period of the deadline steps; each step's compute
//! time. Read from the samples' own fields (a setpoint's pose timestamp and
//! compute time, a pose's Motive latency), so a recording shows the same.

use std::collections::BTreeMap;

use ipc_types::{AttitudeSetpoint, ComputeTrigger, ControllerTelemetry, Pose};
use serde::Serialize;

/// A pose no setpoint was computed from within this long is let go, ns.
const UNUSED_AFTER_NS: u64 = 1_000_000_000;

/// Median, tail and count of a set of durations, ms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// How many values.
    pub count: usize,
    /// Smallest, ms.
    pub min_ms: f64,
    /// 0.1th percentile, ms.
    pub p001_ms: f64,
    /// Median, ms.
    pub median_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// 99.9th percentile, ms.
    pub p999_ms: f64,
    /// Largest, ms.
    pub max_ms: f64,
}

impl Percentiles {
    /// The percentiles of `values_ns` (ns; nearest rank); all zero for none.
    pub fn of_ns(values_ns: &[u64]) -> Self {
        let mut sorted = values_ns.to_vec();
        sorted.sort_unstable();
        let (Some(&min), Some(&max)) = (sorted.first(), sorted.last()) else { return Self::default() };
        let rank = |q: f64| sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1];
        let ms = |ns: u64| ns as f64 * 1e-6;
        Self {
            count: sorted.len(),
            min_ms: ms(min),
            p001_ms: ms(rank(0.001)),
            median_ms: ms(rank(0.5)),
            p99_ms: ms(rank(0.99)),
            p999_ms: ms(rank(0.999)),
            max_ms: ms(max),
        }
    }
}

/// The figures of one flight.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ControlTiming {
    /// NatNet datagram received (by mocap) to the first setpoint computed
    /// from its pose published, one value per pose used.
    pub pose_to_setpoint: Percentiles,
    /// Poses no setpoint was computed from: on the ground (the controller
    /// holds the motors off without a pose), refused by the pose gate, or
    /// overtaken by a newer one before a step.
    pub poses_unused: u64,
    /// Time between consecutive deadline steps.
    pub deadline_period: Percentiles,
    /// Wake-up to setpoint computed, every step.
    pub compute: Percentiles,
    /// Steps a fresh pose triggered, between deadlines.
    pub pose_steps: u64,
    /// Steps a deadline triggered.
    pub deadline_steps: u64,
}

/// Collects [`ControlTiming`] from a vehicle's poses, setpoints and
/// controller telemetry, fed in bus-time order.
#[derive(Debug, Default)]
pub struct TimingWatch {
    /// Poses waiting for their first setpoint: pose timestamp to datagram receipt, ns.
    waiting: BTreeMap<u64, u64>,
    /// Setpoints seen before their pose (the streams are drained one after
    /// another): pose timestamp to the first one's publication, ns.
    early: BTreeMap<u64, u64>,
    pose_to_setpoint_ns: Vec<u64>,
    poses_unused: u64,
    last_deadline_ns: Option<u64>,
    deadline_periods_ns: Vec<u64>,
    compute_ns: Vec<u64>,
    pose_steps: u64,
}

impl TimingWatch {
    /// A pose mocap published.
    pub fn pose(&mut self, pose: &Pose) {
        let stamp = pose.header.timestamp_ns;
        let receipt_ns = stamp + (f64::from(pose.latency_s).max(0.0) * 1e9).round() as u64;
        match self.early.remove(&stamp) {
            Some(published_ns) => self.pose_to_setpoint_ns.push(published_ns.saturating_sub(receipt_ns)),
            None => {
                self.waiting.insert(stamp, receipt_ns);
            }
        }
        let oldest_kept = stamp.saturating_sub(UNUSED_AFTER_NS);
        let kept = self.waiting.split_off(&oldest_kept);
        self.poses_unused += std::mem::replace(&mut self.waiting, kept).len() as u64;
        self.early = self.early.split_off(&oldest_kept);
    }

    /// A setpoint the controller published.
    pub fn setpoint(&mut self, setpoint: &AttitudeSetpoint) {
        let published_ns = setpoint.header.timestamp_ns + setpoint.compute_ns;
        match self.waiting.remove(&setpoint.pose_timestamp_ns) {
            Some(receipt_ns) => self.pose_to_setpoint_ns.push(published_ns.saturating_sub(receipt_ns)),
            // A setpoint computed from no pose, from a pose already counted, or from one not seen yet.
            None if setpoint.pose_timestamp_ns != 0 => {
                self.early.entry(setpoint.pose_timestamp_ns).or_insert(published_ns);
            }
            None => {}
        }
    }

    /// The controller's telemetry of a step.
    pub fn telemetry(&mut self, telemetry: &ControllerTelemetry) {
        self.compute_ns.push(telemetry.compute_ns);
        match telemetry.trigger() {
            Ok(ComputeTrigger::Deadline) => {
                let now = telemetry.header.timestamp_ns;
                if let Some(last) = self.last_deadline_ns.replace(now) {
                    self.deadline_periods_ns.push(now.saturating_sub(last));
                }
            }
            Ok(ComputeTrigger::Pose) => self.pose_steps += 1,
            Err(_) => {}
        }
    }

    /// The figures so far (poses still waiting count as neither used nor unused).
    pub fn timing(&self) -> ControlTiming {
        ControlTiming {
            pose_to_setpoint: Percentiles::of_ns(&self.pose_to_setpoint_ns),
            poses_unused: self.poses_unused,
            deadline_period: Percentiles::of_ns(&self.deadline_periods_ns),
            compute: Percentiles::of_ns(&self.compute_ns),
            pose_steps: self.pose_steps,
            deadline_steps: self.deadline_periods_ns.len() as u64 + u64::from(self.last_deadline_ns.is_some()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{ControllerKind, SampleHeader};

    const MS: u64 = 1_000_000;

    fn pose_at(captured_ns: u64, latency_s: f32) -> Pose {
        Pose::new(SampleHeader::new(captured_ns, 0), [0.0; 3], [1.0, 0.0, 0.0, 0.0], 1, true, latency_s)
    }

    fn setpoint(at_ns: u64, compute_ns: u64, pose_ns: u64) -> AttitudeSetpoint {
        AttitudeSetpoint {
            header: SampleHeader::new(at_ns, 0),
            pose_timestamp_ns: pose_ns,
            compute_ns,
            ..AttitudeSetpoint::default()
        }
    }

    fn step(at_ns: u64, trigger: ComputeTrigger) -> ControllerTelemetry {
        let mut t = ControllerTelemetry::new(SampleHeader::new(at_ns, 0), ControllerKind::MracRbf);
        t.trigger = trigger.as_u8();
        t.compute_ns = 20_000;
        t
    }

    #[test]
    fn each_pose_counts_once_from_its_datagram_to_its_first_setpoint() {
        let mut watch = TimingWatch::default();
        // Captured at 100 ms, received 5 ms later; stepped on at once (30 us
        // after receipt, 20 us compute), then again at the next deadline.
        watch.pose(&pose_at(100 * MS, 0.005));
        watch.setpoint(&setpoint(105 * MS + 30_000, 20_000, 100 * MS));
        watch.setpoint(&setpoint(107 * MS, 20_000, 100 * MS));
        // A pose overtaken by the next before any step, and never used.
        watch.pose(&pose_at(108 * MS, 0.005));
        watch.pose(&pose_at(116 * MS, 0.005));
        watch.setpoint(&setpoint(121 * MS + 4 * MS, 10_000, 116 * MS));
        // A setpoint drained before its pose still pairs with it.
        watch.setpoint(&setpoint(130 * MS + 40_000, 10_000, 125 * MS));
        watch.pose(&pose_at(125 * MS, 0.005));
        watch.pose(&pose_at(2_000 * MS, 0.005));
        let timing = watch.timing();
        assert_eq!(timing.pose_to_setpoint.count, 3);
        assert!((timing.pose_to_setpoint.median_ms - 0.05).abs() < 1e-9, "{timing:?}");
        assert!((timing.pose_to_setpoint.p99_ms - 4.01).abs() < 1e-9, "{timing:?}");
        assert!((timing.pose_to_setpoint.max_ms - 4.01).abs() < 1e-9, "{timing:?}");
        assert_eq!(timing.poses_unused, 1, "the overtaken pose, let go after 1 s");
    }

    #[test]
    fn the_period_is_measured_between_deadline_steps_only() {
        let mut watch = TimingWatch::default();
        for (at, trigger) in [
            (0, ComputeTrigger::Deadline),
            (3 * MS, ComputeTrigger::Pose),
            (5 * MS + 100_000, ComputeTrigger::Deadline),
            (10 * MS, ComputeTrigger::Deadline),
        ] {
            watch.telemetry(&step(at, trigger));
        }
        let timing = watch.timing();
        assert_eq!((timing.deadline_steps, timing.pose_steps, timing.compute.count), (3, 1, 4));
        assert_eq!(timing.deadline_period.count, 2);
        assert!(
            (timing.deadline_period.max_ms - 5.1).abs() < 1e-9 && (timing.deadline_period.median_ms - 4.9).abs() < 1e-9
        );
        assert!((timing.compute.median_ms - 0.02).abs() < 1e-12);
    }

    #[test]
    fn percentiles_take_the_nearest_rank() {
        let values: Vec<u64> = (1..=1000).map(|k| k * MS).collect();
        let p = Percentiles::of_ns(&values);
        assert_eq!((p.count, p.median_ms, p.p99_ms, p.p999_ms, p.max_ms), (1000, 500.0, 990.0, 999.0, 1000.0));
        assert_eq!((p.min_ms, p.p001_ms), (1.0, 1.0));
        assert_eq!(Percentiles::of_ns(&[]), Percentiles::default());
    }
}
