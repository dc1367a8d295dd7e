//! The pose gate: motion-capture poses that imply an impossible jump are
//! rejected and counted. A pose is usable when it is tracked, finite and
//! lies within `max_speed_m_s` times the time since the last usable pose
//! (that time capped at `max_gap_s`, so a jump never becomes believable by
//! waiting) plus `margin_m` of it. Rejected poses do not refresh the pose
//! age, so a run of them is lost tracking to the failsafe supervisor.

use ipc_types::Pose;
use serde::Deserialize;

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

/// The gate's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseGate {
    config: PoseGateConfig,
    last_usable: Option<(u64, [f64; 3])>,
    rejected: u64,
}

impl PoseGate {
    /// A gate with `config` that has seen no pose.
    pub fn new(config: PoseGateConfig) -> Self {
        Self { config, last_usable: None, rejected: 0 }
    }

    /// Judges `pose`; a usable one becomes the reference for the next.
    pub fn judge(&mut self, pose: &Pose) -> PoseVerdict {
        let finite = pose.position_m.iter().chain(&pose.orientation_wxyz).all(|v| v.is_finite());
        if !pose.is_tracking_valid() || !finite {
            return PoseVerdict::Untracked;
        }
        let t = pose.header.timestamp_ns;
        if let Some((last_t, last_p)) = self.last_usable {
            if t <= last_t {
                return PoseVerdict::Old;
            }
            let dt = ((t - last_t) as f64 * 1e-9).min(self.config.max_gap_s);
            let distance = (0..3).map(|i| (pose.position_m[i] - last_p[i]).powi(2)).sum::<f64>().sqrt();
            if distance > self.config.max_speed_m_s * dt + self.config.margin_m {
                self.rejected += 1;
                return PoseVerdict::Jump;
            }
        }
        self.last_usable = Some((t, pose.position_m));
        PoseVerdict::Usable
    }

    /// Poses rejected as jumps so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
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
}
