//! A flight's neighbours: the other vehicles of a fleet recording, whose
//! downwash can push the flight's vehicle. Each neighbour is a track of its
//! own logged instants, read at the flight's sample times: its pose
//! interpolated between the two instants around each time (never across a
//! gap), its motor commands and battery voltage as held at the instant
//! before; outside the track's span it is absent, and an absent neighbour
//! gives no force.

use nalgebra::{UnitQuaternion, Vector3};

use crate::csv_log::gap_threshold_s;

/// One logged instant of a neighbour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourSample {
    /// Time, s (the flight's clock).
    pub t_s: f64,
    /// Position, m, world ENU.
    pub position: Vector3<f64>,
    /// Attitude, body FLU to world ENU.
    pub attitude: UnitQuaternion<f64>,
    /// Motor PWM commands M1..M4, counts, when the recording holds the
    /// neighbour's telemetry (without them its thrust is taken as its weight).
    pub pwm: Option<[f64; 4]>,
    /// Battery voltage, V, when logged.
    pub vbat: Option<f64>,
}

/// A neighbour's log: its name and its instants in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourTrack {
    /// The neighbour's vehicle name (its streams' `<vehicle>/` part).
    pub name: String,
    samples: Vec<NeighbourSample>,
    max_gap_s: f64,
}

/// A neighbour of a data set: its index in
/// [`crate::derivatives::Differentiated::neighbour_names`] and its name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Neighbour {
    /// Index among the data set's neighbours.
    pub index: usize,
    /// The vehicle name.
    pub name: String,
}

impl NeighbourTrack {
    /// The track of `name` from `samples` in any order: sorted by time, a
    /// repeated instant kept once; a step longer than the CSV logs' gap
    /// threshold ([`gap_threshold_s`]) is a gap, never bridged.
    pub fn new(name: impl Into<String>, mut samples: Vec<NeighbourSample>) -> Self {
        samples.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        samples.dedup_by(|a, b| a.t_s == b.t_s);
        let max_gap_s = gap_threshold_s(samples.iter().map(|s| s.t_s));
        Self { name: name.into(), samples, max_gap_s }
    }

    /// The instants, in time order.
    pub fn samples(&self) -> &[NeighbourSample] {
        &self.samples
    }

    /// The neighbour at `t_s` (s): position linearly interpolated and attitude
    /// slerped between the instants around it, PWM and voltage of the one
    /// before; `None` before the first instant, after the last, or inside a gap.
    pub fn at(&self, t_s: f64) -> Option<NeighbourSample> {
        let after = self.samples.partition_point(|s| s.t_s <= t_s);
        let before = self.samples.get(after.checked_sub(1)?)?;
        if before.t_s == t_s {
            return Some(*before);
        }
        let next = self.samples.get(after)?;
        if next.t_s - before.t_s > self.max_gap_s {
            return None;
        }
        let f = (t_s - before.t_s) / (next.t_s - before.t_s);
        Some(NeighbourSample {
            t_s,
            position: before.position.lerp(&next.position, f),
            attitude: before.attitude.slerp(&next.attitude, f),
            ..*before
        })
    }
}

/// `window` (a neighbour at each sample of a differentiating window) averaged
/// with the acceleration estimate's `kernel` (weights summing to 1), as the
/// vehicle's own inputs are; `None` unless the neighbour is present at every
/// sample of the window. PWM and voltage are averaged where every sample has
/// them, else left out.
pub fn kernel_average(window: &[Option<NeighbourSample>], kernel: &[f64]) -> Option<NeighbourSample> {
    let present: Vec<NeighbourSample> = window.iter().copied().collect::<Option<_>>()?;
    let mean = |value: &dyn Fn(&NeighbourSample) -> f64| present.iter().zip(kernel).map(|(s, w)| w * value(s)).sum();
    let every = |value: fn(&NeighbourSample) -> Option<f64>| present.iter().all(|s| value(s).is_some());
    let pwm_at = |m: usize| mean(&|s| s.pwm.map_or(0.0, |p| p[m]));
    Some(NeighbourSample {
        t_s: mean(&|s| s.t_s),
        position: Vector3::from_fn(|axis, _| mean(&|s| s.position[axis])),
        attitude: crate::derivatives::average_attitude(|k| present[k].attitude, kernel),
        pwm: every(|s| s.pwm.map(|p| p[0])).then(|| core::array::from_fn(pwm_at)),
        vbat: every(|s| s.vbat).then(|| mean(&|s| s.vbat.unwrap_or_default())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t_s: f64, x: f64, pwm: Option<f64>) -> NeighbourSample {
        NeighbourSample {
            t_s,
            position: Vector3::new(x, 0.0, 1.0),
            attitude: UnitQuaternion::identity(),
            pwm: pwm.map(|p| [p; 4]),
            vbat: None,
        }
    }

    #[test]
    fn a_track_interpolates_the_pose_holds_the_commands_and_is_absent_outside_and_in_gaps() {
        // 100 Hz with a 0.5 s hole; given out of order, one instant twice.
        let mut samples: Vec<NeighbourSample> =
            (0..10).chain(60..70).map(|k| at(f64::from(k) * 0.01, f64::from(k), Some(f64::from(k)))).collect();
        samples.reverse();
        samples.push(at(0.05, 5.0, Some(5.0)));
        let track = NeighbourTrack::new("cf1", samples);
        assert_eq!(track.samples().len(), 20);
        let mid = track.at(0.0525).unwrap();
        assert!((mid.position.x - 5.25).abs() < 1e-9 && mid.pwm == Some([5.0; 4]), "{mid:?}");
        assert_eq!(track.at(0.09).unwrap().position.x, 9.0, "an instant of the track itself");
        assert_eq!(track.at(-0.01), None, "before the track");
        assert_eq!(track.at(0.3), None, "inside the gap");
        assert_eq!(track.at(0.7), None, "after the track");
    }

    #[test]
    fn a_window_averages_with_the_kernel_only_where_the_neighbour_is_present() {
        let kernel = [0.25, 0.5, 0.25];
        let window = [Some(at(0.0, 0.0, Some(100.0))), Some(at(0.01, 1.0, Some(200.0))), Some(at(0.02, 4.0, None))];
        let mean = kernel_average(&window, &kernel).unwrap();
        assert!((mean.position.x - 1.5).abs() < 1e-12 && (mean.t_s - 0.01).abs() < 1e-12, "{mean:?}");
        assert_eq!(mean.pwm, None, "one instant without commands: its thrust is its weight");
        let commanded = [window[0], window[1], Some(at(0.02, 4.0, Some(300.0)))];
        assert_eq!(kernel_average(&commanded, &kernel).unwrap().pwm, Some([200.0; 4]));
        assert_eq!(kernel_average(&[window[0], None, window[2]], &kernel), None);
    }
}
