//! One PID axis with a bounded, conditionally integrated integral
//! (anti-windup) and the derivative taken on the measured rate, so a step
//! command gives no derivative kick.

/// The three terms of one update, in the axis' output unit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidTerms {
    /// Proportional term.
    pub proportional: f64,
    /// Integral term.
    pub integral: f64,
    /// Derivative term.
    pub derivative: f64,
}

impl PidTerms {
    /// The sum of the terms.
    pub fn total(&self) -> f64 {
        self.proportional + self.integral + self.derivative
    }
}

/// A PID axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    integral_limit: f64,
    integral: f64,
}

impl Pid {
    /// An axis with gains `kp`, `ki`, `kd` and the integral term bounded to ±`integral_limit`.
    pub fn new(kp: f64, ki: f64, kd: f64, integral_limit: f64) -> Self {
        Self { kp, ki, kd, integral_limit, integral: 0.0 }
    }

    /// One update with `error` (command - measurement) and `error_rate`
    /// (commanded rate - measured rate) over `dt_s`. When `saturated` has the
    /// sign of the error (the last output hit its limit in the error's
    /// direction), the integral does not grow.
    pub fn update(&mut self, error: f64, error_rate: f64, dt_s: f64, saturated: f64) -> PidTerms {
        if saturated * error <= 0.0 {
            self.integral = (self.integral + self.ki * error * dt_s).clamp(-self.integral_limit, self.integral_limit);
        }
        PidTerms { proportional: self.kp * error, integral: self.integral, derivative: self.kd * error_rate }
    }

    /// The terms for `error` and `error_rate` with the integral held as it
    /// is (a stale measurement must not wind it).
    pub fn hold(&self, error: f64, error_rate: f64) -> PidTerms {
        PidTerms { proportional: self.kp * error, integral: self.integral, derivative: self.kd * error_rate }
    }

    /// The integral term, in the axis' output unit.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Clears the integral.
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_and_anti_windup() {
        let mut pid = Pid::new(2.0, 10.0, 0.5, 1.0);
        let t = pid.update(0.1, -0.2, 0.1, 0.0);
        // P = 0.2, I = 10 * 0.1 * 0.1 = 0.1, D = 0.5 * -0.2 = -0.1.
        assert!((t.proportional - 0.2).abs() < 1e-12 && (t.integral - 0.1).abs() < 1e-12);
        assert!((t.derivative + 0.1).abs() < 1e-12 && (t.total() - 0.2).abs() < 1e-12);
        // Saturated upward with a positive error: the integral holds.
        assert_eq!(pid.update(0.1, 0.0, 0.1, 1.0).integral, t.integral);
        // It never exceeds its bound.
        for _ in 0..1000 {
            pid.update(1.0, 0.0, 0.1, 0.0);
        }
        assert_eq!(pid.update(1.0, 0.0, 0.1, 0.0).integral, 1.0);
        assert_eq!(pid.hold(0.5, 0.0).integral, 1.0);
        assert_eq!(pid.hold(0.5, 0.0).proportional, 1.0);
        pid.reset();
        assert_eq!(pid.update(0.0, 0.0, 0.1, 0.0).integral, 0.0);
    }
}
