//! The blind descent: what the vehicle flies when no position can be had.
//! Level attitude and an open-loop thrust profile as fractions of the hover
//! thrust estimate, planned once from the last known height and vertical
//! speed:
//!
//! 1. a brisk descent: accelerate down, coast at the descent speed, brake
//!    to the approach speed at the approach height (the shorter the time
//!    blind, the less an error of the hover estimate can build up: 1 % of
//!    the estimate is 0.1 m/s^2, 0.25 m/s after 2.5 s);
//! 2. the approach: a constant deficit below the estimate, kept until a
//!    vehicle whose estimate is `estimate_error_high` too high has reached
//!    the floor too (a deficit that large also keeps the ground-effect
//!    cushion from tossing a landed vehicle far back up);
//! 3. a ramp down to a thrust the cushion cannot lift, then motors off.
//!
//! Every vehicle in the estimate's band reaches the floor at the
//! approach's speed plus what its error adds; no phase climbs for a right
//! estimate. Its duration is the supervisor's motors-off deadline.

use serde::Deserialize;

use crate::limits::InvalidLimit;

/// Standard gravity, m/s^2: a thrust deficit `d` of the hover thrust accelerates the vehicle down at `d g`.
const GRAVITY_M_S2: f64 = 9.81;

/// The profile's shape, the `[failsafe.blind_descent]` table of a controller file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlindDescentParams {
    /// Thrust deficit while accelerating down and surplus while braking,
    /// fraction of the hover estimate.
    pub brisk_fraction: f64,
    /// Fastest sink speed of the brisk descent, m/s.
    pub descent_speed_m_s: f64,
    /// Height above the floor where the approach starts, m.
    pub approach_height_m: f64,
    /// Sink speed at the approach's start, m/s.
    pub approach_speed_m_s: f64,
    /// Thrust deficit of the approach, fraction of the hover estimate (above
    /// `estimate_error_high`, or a vehicle with that error never sinks).
    pub approach_deficit: f64,
    /// How much too high the hover estimate may be, fraction: the approach
    /// lasts until such a vehicle reached the floor too.
    pub estimate_error_high: f64,
    /// The approach goes on this long after that vehicle's arrival, s.
    pub approach_margin_s: f64,
    /// Duration of the ramp after the approach, s.
    pub ramp_s: f64,
    /// Thrust at the ramp's end, fraction of the hover estimate.
    pub ramp_end_fraction: f64,
    /// Motors off this long after the ramp's end, s.
    pub settle_s: f64,
}

impl BlindDescentParams {
    /// Checks ranges: positive speeds, heights and times (the margin and
    /// settling may be 0), fractions inside 0..1, an approach deficit above
    /// the estimate error it allows for and a ramp that goes down.
    pub fn check(&self) -> Result<(), InvalidLimit> {
        let fractions = [
            ("blind_descent.brisk_fraction", self.brisk_fraction, true),
            ("blind_descent.approach_deficit", self.approach_deficit, true),
            ("blind_descent.estimate_error_high", self.estimate_error_high, false),
            ("blind_descent.ramp_end_fraction", self.ramp_end_fraction, false),
        ];
        for (key, value, must_be_positive) in fractions {
            let low_ok = if must_be_positive { value > 0.0 } else { value >= 0.0 };
            if !(value.is_finite() && low_ok && value < 1.0) {
                return Err(InvalidLimit { key, reason: format!("must lie in (0, 1) or [0, 1), got {value}") });
            }
        }
        let positive = [
            ("blind_descent.descent_speed_m_s", self.descent_speed_m_s, false),
            ("blind_descent.approach_height_m", self.approach_height_m, false),
            ("blind_descent.approach_speed_m_s", self.approach_speed_m_s, false),
            ("blind_descent.approach_margin_s", self.approach_margin_s, true),
            ("blind_descent.ramp_s", self.ramp_s, false),
            ("blind_descent.settle_s", self.settle_s, true),
        ];
        for (key, value, zero_ok) in positive {
            if !(value.is_finite() && (value > 0.0 || zero_ok && value == 0.0)) {
                return Err(InvalidLimit { key, reason: format!("must be a finite number above 0, got {value}") });
            }
        }
        if self.approach_speed_m_s > self.descent_speed_m_s {
            return Err(InvalidLimit {
                key: "blind_descent.approach_speed_m_s",
                reason: "must not exceed descent_speed_m_s".into(),
            });
        }
        if self.ramp_end_fraction > 1.0 - self.approach_deficit {
            return Err(InvalidLimit {
                key: "blind_descent.ramp_end_fraction",
                reason: "must not exceed the approach's thrust, 1 - approach_deficit: the ramp goes down".into(),
            });
        }
        if self.approach_deficit <= self.estimate_error_high {
            return Err(InvalidLimit {
                key: "blind_descent.approach_deficit",
                reason: format!(
                    "must exceed estimate_error_high ({}): a vehicle whose estimate is that high would never sink",
                    self.estimate_error_high
                ),
            });
        }
        Ok(())
    }
}

/// How long a change of sink speed from `from_m_s` to `to_m_s` (m/s, down)
/// takes at `acceleration` (m/s^2), and how far the vehicle sinks meanwhile
/// (m; from v^2 - v0^2 = 2 a d, signed: a climbing vehicle first rises).
fn speed_change(from_m_s: f64, to_m_s: f64, acceleration: f64) -> (f64, f64) {
    let signed = if to_m_s >= from_m_s { acceleration } else { -acceleration };
    ((to_m_s - from_m_s) / signed, (to_m_s * to_m_s - from_m_s * from_m_s) / (2.0 * signed))
}

/// One planned blind descent from a known height: the ends of its phases,
/// s after the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlindDescent {
    params: BlindDescentParams,
    /// Thrust fraction of the first phase: below the estimate to speed the
    /// sink up, above it for a vehicle sinking faster than the peak.
    first_fraction: f64,
    /// Thrust fraction from the peak to the approach speed: above the
    /// estimate to brake (below it where the peak is the slower).
    brake_fraction: f64,
    accelerate_end_s: f64,
    coast_end_s: f64,
    brake_end_s: f64,
    approach_end_s: f64,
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
        let sink = -finite_or_zero(vertical_speed_m_s);
        let brisk = params.brisk_fraction * GRAVITY_M_S2;
        let approach_speed = params.approach_speed_m_s;
        let above_approach = height - params.approach_height_m;
        // Above the approach height: first to the brisk descent's peak
        // speed (braking to it if sinking faster), coasting, then braking to
        // the approach speed; the peak from v^2 - v0^2 = 2 a d over the first
        // and last phase. Below it, only braking to the approach speed if
        // sinking faster, or stopping a climb.
        let no_change = (0.0, 0.0);
        let (peak, (accelerate_s, first_m), (brake_s, braked_m), approach_height, approach_sink) =
            if above_approach > 0.0 {
                let reachable = (brisk * above_approach + (sink * sink + approach_speed * approach_speed) / 2.0).sqrt();
                let peak = reachable.min(params.descent_speed_m_s);
                let (first, brake) = (speed_change(sink, peak, brisk), speed_change(peak, approach_speed, brisk));
                (peak, first, brake, params.approach_height_m, approach_speed)
            } else if sink > approach_speed || sink < 0.0 {
                // Braked to the approach speed, or a climb stopped first.
                let target = sink.clamp(0.0, approach_speed);
                let first = speed_change(sink, target, brisk);
                (target, first, no_change, (height - first.1).max(0.0), target)
            } else {
                (sink, no_change, no_change, height, sink)
            };
        let coast_s = if above_approach > 0.0 { ((above_approach - first_m - braked_m) / peak).max(0.0) } else { 0.0 };
        let towards =
            |from: f64, to: f64| if to >= from { 1.0 - params.brisk_fraction } else { 1.0 + params.brisk_fraction };
        let (first_fraction, brake_fraction) = (towards(sink, peak), towards(peak, approach_speed));
        let approach_start_s = accelerate_s + coast_s + brake_s;
        // The vehicle whose estimate is `estimate_error_high` too high: so
        // much higher and slower when the approach starts, then sinking at
        // the approach deficit less its error.
        let error_acceleration = params.estimate_error_high * GRAVITY_M_S2;
        let late_height = approach_height + 0.5 * error_acceleration * approach_start_s.powi(2);
        let late_rise = error_acceleration * approach_start_s - approach_sink;
        let late_sink_acceleration = (params.approach_deficit - params.estimate_error_high) * GRAVITY_M_S2;
        let late_arrival_s = (late_rise + (late_rise * late_rise + 2.0 * late_sink_acceleration * late_height).sqrt())
            / late_sink_acceleration;
        let approach_end_s = approach_start_s + late_arrival_s + params.approach_margin_s;
        Self {
            params,
            first_fraction,
            brake_fraction,
            accelerate_end_s: accelerate_s,
            coast_end_s: accelerate_s + coast_s,
            brake_end_s: approach_start_s,
            approach_end_s,
            duration_s: approach_end_s + params.ramp_s + params.settle_s,
        }
    }

    /// Thrust `elapsed_s` after the start, as a fraction of the hover
    /// thrust estimate; 0 (motors off) from [`Self::duration_s`] on.
    pub fn thrust_fraction(&self, elapsed_s: f64) -> f64 {
        let p = &self.params;
        let approach = 1.0 - p.approach_deficit;
        if elapsed_s >= self.duration_s {
            0.0
        } else if elapsed_s >= self.approach_end_s {
            let progress = ((elapsed_s - self.approach_end_s) / p.ramp_s).min(1.0);
            approach + (p.ramp_end_fraction - approach) * progress
        } else if elapsed_s >= self.brake_end_s {
            approach
        } else if elapsed_s >= self.coast_end_s {
            self.brake_fraction
        } else if elapsed_s >= self.accelerate_end_s {
            1.0
        } else {
            self.first_fraction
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

    /// The parameters the crate's tests plan with (deploy/controllers/thesis.toml's).
    pub(crate) const PARAMS: BlindDescentParams = BlindDescentParams {
        brisk_fraction: 0.2,
        descent_speed_m_s: 1.0,
        approach_height_m: 0.22,
        approach_speed_m_s: 0.2,
        approach_deficit: 0.045,
        estimate_error_high: 0.015,
        approach_margin_s: 0.3,
        ramp_s: 1.0,
        ramp_end_fraction: 0.8,
        settle_s: 0.3,
    };

    /// What a vehicle whose hover estimate is `error` too high (a fraction
    /// of its weight) flies from `height_m` at `speed_m_s` (up) over `t_s`
    /// of the profile, with no ground effect (forward Euler, 1 ms): its
    /// height and speed then, the fastest sink on reaching the floor, and
    /// the highest it rose.
    struct Fall {
        height_m: f64,
        speed_m_s: f64,
        touchdown_m_s: Option<f64>,
        highest_m: f64,
    }

    fn fall(descent: &BlindDescent, height_m: f64, speed_m_s: f64, error: f64, t_s: f64) -> Fall {
        let (mut h, mut v, dt) = (height_m, speed_m_s, 1e-3);
        let (mut touchdown, mut highest) = (None, h);
        for k in 0..(t_s / dt) as usize {
            let a = (descent.thrust_fraction(k as f64 * dt) - 1.0 + error) * GRAVITY_M_S2;
            v += a * dt;
            h += v * dt;
            highest = f64::max(highest, h);
            if h <= 0.0 {
                touchdown.get_or_insert(-v);
                (h, v) = (0.0, v.max(0.0));
            }
        }
        Fall { height_m: h, speed_m_s: v, touchdown_m_s: touchdown, highest_m: highest }
    }

    #[test]
    fn from_the_ceiling_it_sinks_briskly_then_starts_the_approach_where_planned() {
        let d = BlindDescent::plan(PARAMS, 1.5, 0.0);
        let at_approach = fall(&d, 1.5, 0.0, 0.0, d.brake_end_s);
        assert!((at_approach.height_m - PARAMS.approach_height_m).abs() < 0.01, "at {} m", at_approach.height_m);
        assert!((at_approach.speed_m_s + PARAMS.approach_speed_m_s).abs() < 0.01, "at {} m/s", at_approach.speed_m_s);
        // Accelerating at 0.2 g to 1 m/s (0.51 s, 25 cm), coasting 0.78 m, braking to 0.2 m/s (0.41 s, 24 cm).
        assert!((d.brake_end_s - 1.70).abs() < 0.01, "approach from {} s", d.brake_end_s);
        for (t, fraction) in [(0.2, 0.8), (1.0, 1.0), (1.6, 1.2), (2.0, 0.955)] {
            assert!((d.thrust_fraction(t) - fraction).abs() < 1e-12, "{} at {t} s", d.thrust_fraction(t));
        }
        assert_eq!(d.thrust_fraction(d.duration_s()), 0.0);
        let landed = fall(&d, 1.5, 0.0, 0.0, d.duration_s());
        assert!(landed.highest_m <= 1.5, "a right estimate never climbs: {} m", landed.highest_m);
    }

    #[test]
    fn every_vehicle_in_the_estimate_band_reaches_the_floor_before_the_ramp_and_none_climbs() {
        // The touchdown speeds need the ground-effect cushion: the
        // controller's lockstep tests judge them on the plant.
        for height in [0.1, 0.2, 0.5, 1.0, 1.5] {
            let d = BlindDescent::plan(PARAMS, height, 0.0);
            for error in [-0.01, 0.0, PARAMS.estimate_error_high] {
                let flown = fall(&d, height, 0.0, error, d.approach_end_s);
                assert!(flown.touchdown_m_s.is_some(), "from {height} m, estimate {error} high: not down");
                assert!(flown.highest_m <= height + 0.01, "from {height} m, {error}: rose to {}", flown.highest_m);
            }
        }
    }

    #[test]
    fn at_the_approach_height_or_below_it_approaches_at_once() {
        let d = BlindDescent::plan(PARAMS, 0.03, 0.0);
        assert!((d.thrust_fraction(0.0) - 0.955).abs() < 1e-12);
        // sqrt(2 * 0.03 / (0.03 * 9.81)) = 0.45 s for the late vehicle, 0.3 s margin, the ramp and settling.
        assert!((d.duration_s() - (0.452 + 0.3 + 1.0 + 0.3)).abs() < 0.01, "{}", d.duration_s());
        assert_eq!(BlindDescent::plan(PARAMS, -1.0, 0.0).duration_s(), 1.6, "below the floor counts as on it");
        assert_eq!(BlindDescent::plan(PARAMS, f64::NAN, f64::NAN).duration_s(), 1.6);
        // Low and sinking fast: it brakes first.
        let fast = BlindDescent::plan(PARAMS, 0.1, -0.6);
        assert!((fast.thrust_fraction(0.0) - 1.2).abs() < 1e-12);
        let flown = fall(&fast, 0.1, -0.6, 0.0, fast.duration_s());
        assert!(flown.touchdown_m_s.is_some_and(|v| v < 0.4), "{:?}", flown.touchdown_m_s);
    }

    #[test]
    fn a_vehicle_climbing_below_the_approach_height_is_stopped_briskly_first() {
        // Lost during a take-off: 0.1 m up, climbing at 0.4 m/s.
        let d = BlindDescent::plan(PARAMS, 0.1, 0.4);
        assert!((d.thrust_fraction(0.0) - 0.8).abs() < 1e-12, "{}", d.thrust_fraction(0.0));
        for error in [0.0, PARAMS.estimate_error_high] {
            let flown = fall(&d, 0.1, 0.4, error, d.duration_s());
            // 0.4^2 / (2 * 0.2 * 9.81) = 4.1 cm up before it sinks, 4.4 cm
            // with the estimate 1.5 % high; at the approach's deficit it was 18 cm.
            assert!(flown.highest_m < 0.1 + 0.05, "estimate {error} high: rose to {}", flown.highest_m);
            assert!(flown.touchdown_m_s.is_some(), "estimate {error} high: not down");
        }
    }

    #[test]
    fn a_climbing_vehicle_is_stopped_first_and_one_sinking_faster_than_the_peak_brakes() {
        let climbing = BlindDescent::plan(PARAMS, 0.5, 0.5);
        assert!((climbing.thrust_fraction(0.0) - 0.8).abs() < 1e-12);
        let flown = fall(&climbing, 0.5, 0.5, 0.0, climbing.duration_s());
        // 0.5^2 / (2 * 0.2 * 9.81) = 6.4 cm up before it sinks.
        assert!((flown.highest_m - 0.564).abs() < 0.005, "rose to {}", flown.highest_m);
        assert!(flown.touchdown_m_s.is_some_and(|v| v < 0.5), "{:?}", flown.touchdown_m_s);
        let sinking = BlindDescent::plan(PARAMS, 1.5, -1.5);
        assert!((sinking.thrust_fraction(0.0) - 1.2).abs() < 1e-12);
        let flown = fall(&sinking, 1.5, -1.5, 0.0, sinking.duration_s());
        assert!(flown.touchdown_m_s.is_some_and(|v| v < 0.5), "{:?}", flown.touchdown_m_s);
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let bad = BlindDescentParams { brisk_fraction: 1.5, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.brisk_fraction");
        let bad = BlindDescentParams { descent_speed_m_s: 0.0, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.descent_speed_m_s");
        let bad = BlindDescentParams { approach_deficit: 0.01, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.approach_deficit");
        let bad = BlindDescentParams { approach_speed_m_s: 2.0, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.approach_speed_m_s");
        let bad = BlindDescentParams { approach_height_m: 0.0, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.approach_height_m");
        let bad = BlindDescentParams { ramp_end_fraction: 0.97, ..PARAMS };
        assert_eq!(bad.check().unwrap_err().key, "blind_descent.ramp_end_fraction");
        assert!(PARAMS.check().is_ok());
    }
}
