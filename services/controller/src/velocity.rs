//! Velocity from motion-capture positions: the difference of consecutive
//! poses over their timestamps, low-pass filtered (first order).

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityEstimator {
    cutoff_hz: f64,
    last: Option<(u64, [f64; 3])>,
    velocity: [f64; 3],
}

/// Gaps longer than this restart the estimate instead of differencing across them, s.
const MAX_GAP_S: f64 = 0.1;

impl VelocityEstimator {
    /// An estimator with low-pass cut-off `cutoff_hz` (Hz).
    pub fn new(cutoff_hz: f64) -> Self {
        Self { cutoff_hz, last: None, velocity: [0.0; 3] }
    }

    /// Feeds a pose at `timestamp_ns` with position `position_m` (m); repeated
    /// or older timestamps are ignored.
    pub fn update(&mut self, timestamp_ns: u64, position_m: [f64; 3]) {
        match self.last {
            Some((t, p)) if timestamp_ns > t => {
                let dt = (timestamp_ns - t) as f64 * 1e-9;
                if dt <= MAX_GAP_S {
                    let alpha = 1.0 - (-2.0 * std::f64::consts::PI * self.cutoff_hz * dt).exp();
                    for i in 0..3 {
                        let raw = (position_m[i] - p[i]) / dt;
                        self.velocity[i] += alpha * (raw - self.velocity[i]);
                    }
                } else {
                    self.velocity = [0.0; 3];
                }
                self.last = Some((timestamp_ns, position_m));
            }
            Some(_) => {}
            None => self.last = Some((timestamp_ns, position_m)),
        }
    }

    /// The current estimate, m/s, world.
    pub fn velocity(&self) -> [f64; 3] {
        self.velocity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_to_a_constant_velocity_and_ignores_repeats() {
        let mut est = VelocityEstimator::new(8.0);
        for k in 0..120u64 {
            let t = k * 8_333_333;
            est.update(t, [0.5 * t as f64 * 1e-9, 0.0, -0.2 * t as f64 * 1e-9]);
            est.update(t, [100.0, 100.0, 100.0]);
        }
        let v = est.velocity();
        assert!((v[0] - 0.5).abs() < 1e-6 && (v[2] + 0.2).abs() < 1e-6, "{v:?}");
    }
}
