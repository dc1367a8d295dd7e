//! The pose gate: motion-capture poses that imply an impossible jump are
//! rejected and counted. A pose is usable when it is tracked, finite and
//! lies within `max_speed_m_s` times the time since the last usable pose
//! (that time capped at `max_gap_s`, so a jump never becomes believable by
//! waiting) plus `margin_m` of it. Rejected poses do not refresh the pose
//! age, so a run of them is lost tracking to the failsafe supervisor.
//!
//! After an outage (no tracked pose for longer than `max_gap_s`) the vehicle
//! may have moved farther than that bound allows (a blind descent sinks
//! 0.25 m/s): a run of [`REACQUIRE_POSES`] returning poses, each consistent
//! with the one before it and all within reach of the last usable pose over
//! the whole outage, becomes the new reference. A jump while poses keep
//! coming is no outage, and stays rejected however long it lasts.

use ipc_types::Pose;
use serde::Deserialize;

/// Consistent poses after an outage that make a new reference (0.1 s at
/// Motive's 120 Hz): one stray frame is no track.
pub const REACQUIRE_POSES: u32 = 12;

/// How far above the last usable pose a re-acquired one may lie, m: the
/// fault campaign's blind descents rose at most 5 mm (docs/safety.md); an
/// allowance well above that, far below a stray marker's offset.
pub const REACQUIRE_MAX_RISE_M: f64 = 0.1;

/// The gate's limits, the `[pose_gate]` table of a controller file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseGateConfig {
    /// Fastest believable motion between poses, m/s.
    pub max_speed_m_s: f64,
    /// Longest time the speed bound grows over, s.
    pub max_gap_s: f64,
    /// Allowance for noise and jitter, m.
    pub margin_m: f64,
}

/// What the gate made of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseVerdict {
    /// Tracked, finite and where the vehicle can be: use it.
    Usable,
    /// Motion capture does not track the body, or a value is not finite.
    Untracked,
    /// Farther from the last usable pose than the vehicle can have moved.
    Jump,
    /// Not newer than the last usable pose.
    Old,
}

/// Poses returning after an outage, not yet believed: how many in a row,
/// and the newest (time ns, position m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Returning {
    count: u32,
    newest: (u64, [f64; 3]),
}

/// The gate's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseGate {
    config: PoseGateConfig,
    last_usable: Option<(u64, [f64; 3])>,
    /// The newest tracked, finite pose's time, usable or not, ns.
    last_tracked_ns: Option<u64>,
    returning: Option<Returning>,
    /// Whether poses came back after an outage and none was usable since.
    recovering: bool,
    rejected: u64,
}

impl PoseGate {
    /// A gate with `config` that has seen no pose.
    pub fn new(config: PoseGateConfig) -> Self {
        Self { config, last_usable: None, last_tracked_ns: None, returning: None, recovering: false, rejected: 0 }
    }

    /// Judges `pose`; a usable one becomes the reference for the next.
    pub fn judge(&mut self, pose: &Pose) -> PoseVerdict {
        let finite = pose.position_m.iter().chain(&pose.orientation_wxyz).all(|v| v.is_finite());
        if !pose.is_tracking_valid() || !finite {
            return PoseVerdict::Untracked;
        }
        let t = pose.header.timestamp_ns;
        let after_outage = self.last_tracked_ns.is_some_and(|last| self.seconds(last, t) > self.config.max_gap_s);
        self.last_tracked_ns = Some(self.last_tracked_ns.map_or(t, |last| last.max(t)));
        if let Some((last_t, last_p)) = self.last_usable {
            if t <= last_t {
                return PoseVerdict::Old;
            }
            let bound_s = self.seconds(last_t, t).min(self.config.max_gap_s);
            if !self.within_reach(last_p, pose.position_m, bound_s) && !self.reacquired(pose, after_outage) {
                self.rejected += 1;
                return PoseVerdict::Jump;
            }
        }
        (self.returning, self.recovering) = (None, false);
        self.last_usable = Some((t, pose.position_m));
        PoseVerdict::Usable
    }

    /// Poses rejected as jumps so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Whether `pose`, beyond the normal bound, completes a run of returning
    /// poses after an outage (`after_outage`: it is the first after one):
    /// until a pose is usable again, each pose that breaks a run starts a new one.
    fn reacquired(&mut self, pose: &Pose, after_outage: bool) -> bool {
        let (t, p) = (pose.header.timestamp_ns, pose.position_m);
        let Some((last_t, last_p)) = self.last_usable else { return false };
        // Within reach of the last usable pose over the whole outage, uncapped,
        // and not above it: the blind descent flown meanwhile never climbs
        // more than its hover-estimate error allows, so a pose higher up is a
        // stray marker, which the landing would then fly the vehicle down by.
        if !self.within_reach(last_p, p, self.seconds(last_t, t)) || p[2] > last_p[2] + REACQUIRE_MAX_RISE_M {
            return false;
        }
        self.recovering |= after_outage;
        if !self.recovering {
            return false;
        }
        // A pose that breaks the run starts a new one.
        let count = match self.returning {
            Some(run)
                if self.within_reach(run.newest.1, p, self.seconds(run.newest.0, t).min(self.config.max_gap_s)) =>
            {
                run.count + 1
            }
            _ => 1,
        };
        self.returning = Some(Returning { count, newest: (t, p) });
        count >= REACQUIRE_POSES
    }

    /// Whether `to` lies within the gate's speed times `dt_s` (s) plus its margin of `from` (m).
    fn within_reach(&self, from: [f64; 3], to: [f64; 3], dt_s: f64) -> bool {
        let distance = (0..3).map(|i| (to[i] - from[i]).powi(2)).sum::<f64>().sqrt();
        distance <= self.config.max_speed_m_s * dt_s + self.config.margin_m
    }

    /// Seconds from `from_ns` to `to_ns` (0 if `to_ns` is not later).
    fn seconds(&self, from_ns: u64, to_ns: u64) -> f64 {
        to_ns.saturating_sub(from_ns) as f64 * 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::SampleHeader;

    const CONFIG: PoseGateConfig = PoseGateConfig { max_speed_m_s: 3.0, max_gap_s: 0.1, margin_m: 0.02 };

    fn pose(t_ms: u64, z: f64) -> Pose {
        Pose::new(SampleHeader::new(t_ms * 1_000_000, 0), [0.0, 0.0, z], [1.0, 0.0, 0.0, 0.0], 1, true, 0.005)
    }

    #[test]
    fn a_one_metre_jump_is_rejected_however_long_it_lasts_and_the_way_back_is_accepted() {
        let mut gate = PoseGate::new(CONFIG);
        assert_eq!(gate.judge(&pose(0, 0.5)), PoseVerdict::Usable);
        assert_eq!(gate.judge(&pose(8, 0.51)), PoseVerdict::Usable, "1.25 m/s is flying");
        for k in 1..500 {
            assert_eq!(gate.judge(&pose(8 + 8 * k, 1.51)), PoseVerdict::Jump, "{k}");
        }
        assert_eq!(gate.rejected(), 499);
        // Back where it was, 4 s later and 20 cm lower (a blind descent).
        assert_eq!(gate.judge(&pose(4008, 0.31)), PoseVerdict::Usable);
    }

    #[test]
    fn untracked_nan_and_repeated_poses_are_not_used_nor_counted_as_jumps() {
        let mut gate = PoseGate::new(CONFIG);
        gate.judge(&pose(0, 0.5));
        let mut untracked = pose(8, 0.5);
        untracked.tracking_valid = 0;
        assert_eq!(gate.judge(&untracked), PoseVerdict::Untracked);
        assert_eq!(gate.judge(&pose(16, f64::NAN)), PoseVerdict::Untracked);
        assert_eq!(gate.judge(&pose(0, 0.5)), PoseVerdict::Old);
        assert_eq!(gate.rejected(), 0);
    }

    #[test]
    fn after_an_outage_a_run_of_consistent_poses_farther_away_becomes_the_new_reference() {
        let mut gate = PoseGate::new(CONFIG);
        assert_eq!(gate.judge(&pose(0, 1.0)), PoseVerdict::Usable);
        // 1.5 s without a pose; the blind descent took the vehicle 0.4 m down.
        let back: Vec<PoseVerdict> = (0..20).map(|k| gate.judge(&pose(1500 + 8 * k, 0.6 - 0.002 * k as f64))).collect();
        let first_usable = back.iter().position(|&v| v == PoseVerdict::Usable).expect("re-acquired");
        assert_eq!(first_usable as u32, REACQUIRE_POSES - 1, "{back:?}");
        assert!(back[..first_usable].iter().all(|&v| v == PoseVerdict::Jump), "{back:?}");
        assert!(back[first_usable..].iter().all(|&v| v == PoseVerdict::Usable), "then tracked: {back:?}");
    }

    #[test]
    fn after_an_outage_scattered_or_unreachable_poses_are_no_new_reference() {
        let mut gate = PoseGate::new(CONFIG);
        gate.judge(&pose(0, 1.0));
        // Back after 0.5 s, alternating 0.6 and 0.2 m: no run.
        let scattered = (0..40).map(|k| gate.judge(&pose(500 + 8 * k, if k % 2 == 0 { 0.6 } else { 0.2 })));
        assert!(scattered.into_iter().all(|v| v == PoseVerdict::Jump));
        // Back after 1.5 s, 0.5 m higher: no blind descent climbs so.
        let mut gate = PoseGate::new(CONFIG);
        gate.judge(&pose(0, 1.0));
        assert!((0..40).all(|k| gate.judge(&pose(1500 + 8 * k, 1.5)) == PoseVerdict::Jump));
        // Back after 0.2 s, 5 m away: farther than 3 m/s over the outage.
        let mut gate = PoseGate::new(CONFIG);
        gate.judge(&pose(0, 1.0));
        assert!((0..40).all(|k| gate.judge(&pose(200 + 8 * k, -4.0)) == PoseVerdict::Jump));
    }
}
