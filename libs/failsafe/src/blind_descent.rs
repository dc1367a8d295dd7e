//! The blind descent: what the vehicle flies when no position can be had.
//! Level attitude and an open-loop thrust profile as fractions of the hover
//! thrust estimate: a small deficit to start sinking, coasting a little
//! below hover at the descent speed, a ramp down where the floor is
//! expected, then motors off. Its duration follows from the last known
//! height, and is the supervisor's motors-off deadline.

use serde::Deserialize;

use crate::limits::InvalidLimit;

/// Standard gravity, m/s^2: a thrust deficit `d` of the hover thrust accelerates the vehicle down at `d g`.
const GRAVITY_M_S2: f64 = 9.81;

/// The profile's shape, the `[failsafe.blind_descent]` table of a controller file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlindDescentParams {
    /// Sink speed to reach, m/s.
    pub speed_m_s: f64,
    /// Thrust deficit while accelerating down, fraction of the hover estimate.
    pub accelerate_deficit: f64,
    /// Thrust deficit while coasting down, fraction of the hover estimate
    /// (above 0: an estimate high by less than it still sinks; one high by
    /// more climbs while coasting, the profile being open loop).
    pub coast_deficit: f64,
    /// The ramp starts this long before the floor is expected, s.
    pub ramp_lead_s: f64,
    /// Duration of the ramp, s.
    pub ramp_s: f64,
    /// Thrust at the ramp's end, fraction of the hover estimate.
    pub ramp_end_fraction: f64,
    /// Motors off this long after the ramp's end, s.
    pub settle_s: f64,
}

impl BlindDescentParams {
    /// Checks ranges: positive speed and times, deficits and fractions inside 0..1.
    pub fn check(&self) -> Result<(), InvalidLimit> {
        let fractions = [
            ("blind_descent.accelerate_deficit", self.accelerate_deficit, true),
            ("blind_descent.coast_deficit", self.coast_deficit, false),
            ("blind_descent.ramp_end_fraction", self.ramp_end_fraction, false),
        ];
        for (key, value, must_be_positive) in fractions {
            let low_ok = if must_be_positive { value > 0.0 } else { value >= 0.0 };
            if !(value.is_finite() && low_ok && value < 1.0) {
                return Err(InvalidLimit { key, reason: format!("must lie in (0, 1) or [0, 1), got {value}") });
            }
        }
        let times = [
            ("blind_descent.speed_m_s", self.speed_m_s, false),
            ("blind_descent.ramp_lead_s", self.ramp_lead_s, true),
            ("blind_descent.ramp_s", self.ramp_s, false),
            ("blind_descent.settle_s", self.settle_s, true),
        ];
        for (key, value, zero_ok) in times {
            if !(value.is_finite() && (value > 0.0 || zero_ok && value == 0.0)) {
                return Err(InvalidLimit { key, reason: format!("must be a finite number above 0, got {value}") });
            }
        }
        Ok(())
    }
}

/// One planned blind descent from a known height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlindDescent {
    params: BlindDescentParams,
    accelerate_s: f64,
    ramp_start_s: f64,
    duration_s: f64,
}

impl BlindDescent {
    /// The descent from `height_m` above the floor with vertical speed
    /// `vertical_speed_m_s` (m/s, up; the last known state: a vehicle still
    /// climbing first has to stop). A negative height counts as 0, a
    /// non-finite value as 0.
    pub fn plan(params: BlindDescentParams, height_m: f64, vertical_speed_m_s: f64) -> Self {
        let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
        let height = finite_or_zero(height_m).max(0.0);
        let v0 = finite_or_zero(vertical_speed_m_s);
        let acceleration = params.accelerate_deficit * GRAVITY_M_S2;
        // Accelerate from v0 to -speed; already sinking faster, coast at once.
        let full_accelerate_s = ((v0 + params.speed_m_s) / acceleration).max(0.0);
        let height_after = height + v0 * full_accelerate_s - 0.5 * acceleration * full_accelerate_s.powi(2);
        let (accelerate_s, floor_s) = if height_after <= 0.0 {
            let t = (v0 + (v0 * v0 + 2.0 * acceleration * height).sqrt()) / acceleration;
            (t, t)
        } else {
            let sink = (-(v0 - acceleration * full_accelerate_s)).max(params.speed_m_s);
            (full_accelerate_s, full_accelerate_s + height_after / sink)
        };
        let ramp_start_s = (floor_s - params.ramp_lead_s).max(0.0);
        let duration_s = ramp_start_s + params.ramp_s + params.settle_s;
        Self { params, accelerate_s, ramp_start_s, duration_s }
    }

    /// Thrust `elapsed_s` after the start, as a fraction of the hover
    /// thrust estimate; 0 (motors off) from [`Self::duration_s`] on.
    pub fn thrust_fraction(&self, elapsed_s: f64) -> f64 {
        let p = &self.params;
        let coast = 1.0 - p.coast_deficit;
        if elapsed_s >= self.duration_s {
            0.0
        } else if elapsed_s >= self.ramp_start_s {
            let progress = ((elapsed_s - self.ramp_start_s) / p.ramp_s).min(1.0);
            let start = if self.ramp_start_s < self.accelerate_s { 1.0 - p.accelerate_deficit } else { coast };
            start + (p.ramp_end_fraction - start) * progress
        } else if elapsed_s < self.accelerate_s {
            1.0 - p.accelerate_deficit
        } else {
            coast
        }
    }

    /// From the start to motors off, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The parameters the crate's tests plan with.
    pub(crate) const PARAMS: BlindDescentParams = BlindDescentParams {
        speed_m_s: 0.25,
        accelerate_deficit: 0.05,
        coast_deficit: 0.005,
        ramp_lead_s: 0.3,
        ramp_s: 1.0,
        ramp_end_fraction: 0.5,
        settle_s: 0.5,
    };

    /// Height after `t` s of the profile for a vehicle whose hover estimate
    /// is right, with no ground effect (forward Euler, 1 ms).
    fn fall(descent: &BlindDescent, height_m: f64, t_s: f64) -> (f64, f64) {
        let (mut h, mut v, dt) = (height_m, 0.0, 1e-3);
        for k in 0..(t_s / dt) as usize {
            let a = (descent.thrust_fraction(k as f64 * dt) - 1.0) * GRAVITY_M_S2;
            v += a * dt;
            h = (h + v * dt).max(0.0);
        }
        (h, v)
    }

    #[test]
    fn from_half_a_metre_it_sinks_at_the_descent_speed_and_never_above_hover() {
        let d = BlindDescent::plan(PARAMS, 0.5, 0.0);
        // 0.51 s to reach 0.25 m/s over 6.4 cm, then 1.74 s at 0.25 m/s.
        assert!((d.duration_s() - (2.255 - 0.3 + 1.0 + 0.5)).abs() < 0.01, "{}", d.duration_s());
        let (h, v) = fall(&d, 0.5, 1.5);
        // 0.25 m/s plus what the 0.5 % coast deficit adds in a second.
        assert!((v + 0.25).abs() < 0.06, "sinking at {v} m/s");
        assert!(h > 0.1 && h < 0.3, "at {h} m");
        for k in 0..=400 {
            let f = d.thrust_fraction(k as f64 * 0.01);
            assert!((0.0..1.0).contains(&f), "never at or above the hover estimate: {f}");
        }
        assert_eq!(d.thrust_fraction(d.duration_s()), 0.0);
        let (h, _) = fall(&d, 0.5, d.duration_s());
        assert!(h < 1e-9, "on the floor by motors off, {h} m left");
    }

    #[test]
    fn from_a_low_hover_the_ramp_starts_at_once_and_motors_stop_early() {
        let d = BlindDescent::plan(PARAMS, 0.03, 0.0);
        // sqrt(2 * 0.03 / 0.49) = 0.35 s to the floor: the ramp starts 0.05 s in.
        assert!((d.duration_s() - 1.55).abs() < 1e-3, "{}", d.duration_s());
        assert!((d.thrust_fraction(0.0) - 0.95).abs() < 1e-12);
        assert!((d.thrust_fraction(1.1) - 0.5).abs() < 1e-12);
        assert_eq!(BlindDescent::plan(PARAMS, -1.0, 0.0).duration_s(), 1.5, "below the floor counts as on it");
        assert_eq!(BlindDescent::plan(PARAMS, f64::NAN, f64::NAN).duration_s(), 1.5);
    }

    #[test]
    fn a_climbing_vehicle_is_stopped_first_and_a_sinking_one_coasts_at_its_speed() {
        let level = BlindDescent::plan(PARAMS, 0.5, 0.0).duration_s();
        // Climbing at 0.5 m/s: 1 s more of the deficit to stop it, 25 cm higher.
        let climbing = BlindDescent::plan(PARAMS, 0.5, 0.5);
        assert!(climbing.duration_s() > level + 1.0, "{} vs {level}", climbing.duration_s());
        let (h, v) = fall(&climbing, 0.5, climbing.duration_s());
        assert!(h < 1e-9 && v <= 0.0, "on the floor by motors off: {h} m, {v} m/s");
        // Sinking at 0.4 m/s (faster than the descent speed): no acceleration phase.
        let sinking = BlindDescent::plan(PARAMS, 0.5, -0.4);
        assert!((sinking.thrust_fraction(0.0) - (1.0 - PARAMS.coast_deficit)).abs() < 1e-12);
        assert!((sinking.duration_s() - (0.5 / 0.4 - 0.3 + 1.5)).abs() < 1e-9, "{}", sinking.duration_s());
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let bad = BlindDescentParams { accelerate_deficit: 1.5, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.accelerate_deficit");
        let bad = BlindDescentParams { speed_m_s: 0.0, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.speed_m_s");
        assert!(PARAMS.check().is_ok());
    }
}
