//! The fleet's minimum separation, checked at load: every pair of vehicles
//! sharing an airspace (one NatNet stream) must keep `min_m` apart over
//! their whole missions, or the profile is refused.
//!
//! Missions command steps, and the controller's reference model and the
//! lateral PID shape them into a smooth move that takes seconds, so a
//! vehicle is not where its command is. The check is conservative instead:
//! during a segment and for `settle_s` after it, a vehicle may be anywhere
//! on the straight line from the position commanded before to the one
//! commanded now (a leg). Two vehicles conflict when legs of theirs that
//! overlap in time come closer than `min_m`. A crossing is allowed only when
//! the crossing moves do not overlap in time.

use nalgebra::Vector3;
use serde::Deserialize;
use waypointer::{MissionRunner, StartPose};

use crate::profile::VehicleProfile;

/// The `[separation]` table of a fleet or profile file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Separation {
    /// Smallest distance two vehicles' centres may come to, m: checked over
    /// the missions at load, and in flight the failsafe holds or lands a
    /// vehicle whose neighbour comes closer.
    pub min_m: f64,
    /// How long a vehicle may still be moving toward a commanded step after
    /// its segment ended, s (the reference model and lateral PID settle in
    /// about 3 s).
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
}

fn default_settle_s() -> f64 {
    3.0
}

impl Separation {
    /// The key and reason of a value out of range.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.min_m.is_finite() && self.min_m > 0.0) {
            return Err(("min_m", format!("must be a distance above 0 m, got {}", self.min_m)));
        }
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0) {
            return Err(("settle_s", format!("must be a duration of at least 0 s, got {}", self.settle_s)));
        }
        Ok(())
    }
}

/// Where a vehicle may be over a span of mission time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Leg {
    /// The mission segment it belongs to (`None`: resting before the start).
    segment: Option<usize>,
    from_s: f64,
    to_s: f64,
    from_m: Vector3<f64>,
    to_m: Vector3<f64>,
}

/// Every leg of `v`'s mission from its initial position, the last one
/// lasting for ever (the vehicle rests where its mission ends).
fn legs(v: &VehicleProfile, settle_s: f64) -> Vec<Leg> {
    let [x_m, y_m, _] = v.initial_position_m;
    let ground_z_m = v.plant.floor_z_m + v.plant.vehicle.geometry.contact_offset_m;
    let runner = MissionRunner::new(v.mission.clone(), StartPose { x_m, y_m, yaw_rad: 0.0, ground_z_m });
    let mut at = Vector3::new(x_m, y_m, ground_z_m);
    let mut legs = vec![Leg { segment: None, from_s: f64::NEG_INFINITY, to_s: 0.0, from_m: at, to_m: at }];
    let sections = runner.sections();
    for (i, section) in sections.iter().enumerate() {
        let target = Vector3::from(section.setpoint.position_m);
        let to_s = if i + 1 == sections.len() { f64::INFINITY } else { section.end_s + settle_s };
        legs.push(Leg { segment: Some(section.index), from_s: section.start_s, to_s, from_m: at, to_m: target });
        at = target;
    }
    legs
}

/// The closest two points of segments `p0 p1` and `q0 q1` come, m.
///
/// Written here: the closest points of two 3-D segments (Ericson,
/// *Real-Time Collision Detection*, 5.1.9) is a dozen lines, and the
/// geometry crates that have it (parry3d) would bring a whole collision
/// library for one function.
fn segment_distance(p0: Vector3<f64>, p1: Vector3<f64>, q0: Vector3<f64>, q1: Vector3<f64>) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    const POINT: f64 = 1e-12;
    let (s, t) = if a <= POINT && e <= POINT {
        (0.0, 0.0)
    } else if a <= POINT {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= POINT {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s = if denom > POINT { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// Describes a leg for an error: the segment and its span.
fn describe(v: &VehicleProfile, leg: &Leg) -> String {
    match leg.segment {
        None => format!("{} resting at its initial position", v.name),
        Some(i) => format!("{} in segment {i} of {} ({:.1} s on)", v.name, v.mission_file.display(), leg.from_s),
    }
}

/// Refuses the first pair of `vehicles` (all in one airspace) whose missions
/// may bring them closer than `rule.min_m`, naming both, their segments and
/// the distance.
pub fn check_missions(vehicles: &[&VehicleProfile], rule: &Separation) -> Result<(), String> {
    let all: Vec<Vec<Leg>> = vehicles.iter().map(|v| legs(v, rule.settle_s)).collect();
    for a in 0..vehicles.len() {
        for b in a + 1..vehicles.len() {
            for la in &all[a] {
                for lb in all[b].iter().filter(|lb| lb.from_s < la.to_s && la.from_s < lb.to_s) {
                    let d = segment_distance(la.from_m, la.to_m, lb.from_m, lb.to_m);
                    if d < rule.min_m {
                        return Err(format!(
                            "key `separation.min_m`: {} and {} may come {d:.3} m apart, closer than {} m \
                             (while their moves overlap in time, each may be anywhere between its last two \
                             commands, for settle_s {} s after a segment)",
                            describe(vehicles[a], la),
                            describe(vehicles[b], lb),
                            rule.min_m,
                            rule.settle_s
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn segment_distances_of_crossing_parallel_and_degenerate_segments() {
        let crossing = segment_distance(v(-1.0, 0.0, 0.5), v(1.0, 0.0, 0.5), v(0.0, -1.0, 0.8), v(0.0, 1.0, 0.8));
        assert!((crossing - 0.3).abs() < 1e-12, "{crossing}");
        let parallel = segment_distance(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 0.4, 0.0), v(1.0, 0.4, 0.0));
        assert!((parallel - 0.4).abs() < 1e-12);
        let past_the_end = segment_distance(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(3.0, 0.0, 0.0));
        assert!((past_the_end - 1.0).abs() < 1e-12);
        let points = segment_distance(v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0), v(0.0, 3.0, 4.0));
        assert!((points - 5.0).abs() < 1e-12);
        let point_to_line = segment_distance(v(0.5, 1.0, 0.0), v(0.5, 1.0, 0.0), v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0));
        assert!((point_to_line - 1.0).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        assert_eq!(Separation { min_m: 0.0, settle_s: 3.0 }.check().unwrap_err().0, "min_m");
        assert_eq!(Separation { min_m: 0.3, settle_s: -1.0 }.check().unwrap_err().0, "settle_s");
    }
}
