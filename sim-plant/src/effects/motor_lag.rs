//! `motor-lag`: a motor and propeller have inertia, so the speed (and thrust)
//! follows a PWM step with a first-order lag.

use serde::Deserialize;

/// First-order motor response, d(pwm_eff)/dt = (pwm_cmd - pwm_eff) / tau.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorLag {
    /// Time constant tau, s.
    pub time_constant_s: f64,
}

impl MotorLag {
    /// Rate of change of the effective PWM, counts/s.
    pub fn pwm_rate(&self, commanded: f64, effective: f64) -> f64 {
        (commanded - effective) / self.time_constant_s
    }

    /// The effective PWM after `dt_s` seconds of a constant command, exactly
    /// (for filtering logged commands: the model lab's use).
    pub fn advance(&self, commanded: f64, effective: f64, dt_s: f64) -> f64 {
        commanded + (effective - commanded) * (-dt_s / self.time_constant_s).exp()
    }

    pub(crate) fn checks(&self) -> Vec<(&'static str, f64, bool)> {
        vec![("time_constant_s", self.time_constant_s, self.time_constant_s > 0.0 && self.time_constant_s.is_finite())]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_response() {
        let lag = MotorLag { time_constant_s: 0.05 };
        assert!((lag.pwm_rate(40000.0, 30000.0) - 200000.0).abs() < 1e-9);
        // One time constant after a step from 0 to 40000: 40000 (1 - e^-1) = 25284.82.
        assert!((lag.advance(40000.0, 0.0, 0.05) - 25284.82).abs() < 0.01);
    }
}
