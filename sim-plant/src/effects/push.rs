//! `push`: an outside force (a hand, a gust, a tether) pushes the vehicle
//! for a while. A test disturbance on a schedule of simulated time, not a
//! property of the vehicle: the only effect that depends on time.

use nalgebra::Vector3;
use serde::Deserialize;

/// A constant world-frame force on the centre of mass during
/// `[start_s, start_s + duration_s)` of simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// The force, N, world ENU.
    pub force_n: [f64; 3],
    /// When it starts, s of simulated time since the simulation started.
    pub start_s: f64,
    /// How long it lasts, s.
    pub duration_s: f64,
}

impl Push {
    /// The force at simulated time `time_s` (s since the start), N, world ENU:
    /// `force_n` inside the window, zero outside.
    pub fn force_world(&self, time_s: f64) -> Vector3<f64> {
        if time_s >= self.start_s && time_s < self.start_s + self.duration_s {
            Vector3::from(self.force_n)
        } else {
            Vector3::zeros()
        }
    }

    pub(crate) fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        let mut checks: Vec<_> = self.force_n.iter().map(|&f| ("force_n", f, true)).collect();
        checks.push(("start_s", self.start_s, self.start_s >= 0.0));
        checks.push(("duration_s", self.duration_s, self.duration_s > 0.0));
        checks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_force_acts_only_inside_its_window() {
        let push = Push { force_n: [0.05, 0.0, 0.0], start_s: 2.0, duration_s: 0.5 };
        assert_eq!(push.force_world(1.999), Vector3::zeros());
        assert_eq!(push.force_world(2.0), Vector3::new(0.05, 0.0, 0.0));
        assert_eq!(push.force_world(2.499), Vector3::new(0.05, 0.0, 0.0));
        assert_eq!(push.force_world(2.5), Vector3::zeros());
    }
}
