//! The hover thrust estimate a blind descent flies by: what held the vehicle
//! over the last second. By Newton, the mean thrust over a window minus what
//! changed the vertical speed across it is the thrust that balances weight,
//! ground effect, battery sag and payload at the current height, unbiased
//! whether the vehicle hovered, climbed or sank; its noise averages out over
//! the window (a single tick's thrust swings by tenths of a percent).

/// Thrust commands and vertical speeds of the last `window` ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct HoverEstimate {
    thrust_pwm: Vec<f64>,
    speed_m_s: Vec<f64>,
    next: usize,
    filled: usize,
    thrust_sum: f64,
    dt_s: f64,
    pwm_per_acceleration: f64,
}

impl HoverEstimate {
    /// A window of `window_s` s of ticks `dt_s` s apart; `pwm_per_acceleration`
    /// (PWM per motor per m/s^2) converts the speed change into thrust.
    pub fn new(window_s: f64, dt_s: f64, pwm_per_acceleration: f64) -> Self {
        let ticks = ((window_s / dt_s).round() as usize).max(2);
        Self {
            thrust_pwm: vec![0.0; ticks],
            speed_m_s: vec![0.0; ticks],
            next: 0,
            filled: 0,
            thrust_sum: 0.0,
            dt_s,
            pwm_per_acceleration,
        }
    }

    /// Adds one flying tick: its thrust command (PWM per motor) and the vertical speed (m/s, up).
    pub fn observe(&mut self, thrust_pwm: f64, vertical_speed_m_s: f64) {
        self.thrust_sum += thrust_pwm - self.thrust_pwm[self.next];
        self.thrust_pwm[self.next] = thrust_pwm;
        self.speed_m_s[self.next] = vertical_speed_m_s;
        self.next = (self.next + 1) % self.thrust_pwm.len();
        self.filled = (self.filled + 1).min(self.thrust_pwm.len());
    }

    /// Forgets every tick (on the ground).
    pub fn clear(&mut self) {
        self.thrust_pwm.fill(0.0);
        self.next = 0;
        self.filled = 0;
        self.thrust_sum = 0.0;
    }

    /// The thrust that holds the vehicle, PWM per motor; `None` until a whole window was seen.
    pub fn estimate_pwm(&self) -> Option<f64> {
        let len = self.thrust_pwm.len();
        if self.filled < len {
            return None;
        }
        let newest = self.speed_m_s[(self.next + len - 1) % len];
        let oldest = self.speed_m_s[self.next];
        let acceleration = (newest - oldest) / ((len - 1) as f64 * self.dt_s);
        Some(self.thrust_sum / len as f64 - self.pwm_per_acceleration * acceleration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_climb_at_constant_acceleration_still_gives_the_hover_thrust() {
        // 4575 PWM per m/s^2 (the thesis vehicle); hover at 46 780 PWM.
        let mut hover = HoverEstimate::new(1.0, 0.005, 4575.0);
        for k in 0..400 {
            let wobble = if k % 2 == 0 { 300.0 } else { -300.0 };
            // Accelerating up at 0.2 m/s^2 needs 915 PWM above hover.
            hover.observe(46_780.0 + 915.0 + wobble, 0.2 * k as f64 * 0.005);
            if k < 199 {
                assert_eq!(hover.estimate_pwm(), None, "not a whole window at tick {k}");
            }
        }
        let estimate = hover.estimate_pwm().unwrap();
        assert!((estimate - 46_780.0).abs() < 2.0, "{estimate}");
        hover.clear();
        assert_eq!(hover.estimate_pwm(), None);
    }
}
