//! Flight logs as the lab sees them: one [`Flight`] per log, each a sequence
//! of timestamped samples split into contiguous [`Segment`]s wherever the log
//! has a gap or goes backwards in time (never interpolated across).

use nalgebra::{UnitQuaternion, Vector3};

/// One logged instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    /// Time, s (any origin; increasing within a segment).
    pub t_s: f64,
    /// Position, m, world ENU (floor at the model's floor height).
    pub position: Vector3<f64>,
    /// Attitude, body FLU to world ENU.
    pub attitude: UnitQuaternion<f64>,
    /// Motor PWM commands M1..M4, counts 0..65535 (thesis numbering); per-motor
    /// thrusts, N, while [`Flight::motors_are_thrusts`] says so.
    pub pwm: [f64; 4],
    /// Battery voltage, V, when logged.
    pub vbat: Option<f64>,
}

/// A run of samples with no gap and no step back in time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Segment {
    /// The samples, in time order.
    pub samples: Vec<LogSample>,
}

/// One flight (one log file).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Flight {
    /// Where it came from (file name), for messages.
    pub name: String,
    /// Its contiguous segments.
    pub segments: Vec<Segment>,
    /// What the reader noticed: gaps, out-of-order samples, dropped lines.
    pub notes: Vec<String>,
    /// The log gave per-motor thrusts, N, not PWM commands, until
    /// [`Flight::thrusts_to_pwm`] converts them.
    pub motors_are_thrusts: bool,
    /// The other vehicles of the recording, whose downwash can push this one
    /// (none for CSV logs and recordings of one vehicle).
    pub neighbours: Vec<crate::neighbours::NeighbourTrack>,
}

impl Flight {
    /// Number of samples over all segments.
    pub fn len(&self) -> usize {
        self.segments.iter().map(|s| s.samples.len()).sum()
    }

    /// Whether the flight has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether every sample has a battery voltage.
    pub fn has_vbat(&self) -> bool {
        self.segments.iter().flat_map(|s| &s.samples).all(|s| s.vbat.is_some()) && !self.is_empty()
    }

    /// Turns logged per-motor thrusts (N) into the PWM commands that make them
    /// through `map` (the model's thrust line), so the thrust-map candidates
    /// then say how the real vehicle differs; a note saying so, if it did.
    pub fn thrusts_to_pwm(&mut self, map: &vehicle::ThrustMap) -> Option<String> {
        if !self.motors_are_thrusts {
            return None;
        }
        for sample in self.segments.iter_mut().flat_map(|s| &mut s.samples) {
            sample.pwm =
                sample.pwm.map(|t| if t > 0.0 { map.pwm_for_thrust(t).clamp(0.0, vehicle::PWM_MAX) } else { 0.0 });
        }
        self.motors_are_thrusts = false;
        Some(format!("{}: the motor columns are thrusts: read as the PWM the model's thrust map gives them", self.name))
    }

    /// Duration covered by samples, s (gaps excluded).
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().filter_map(|s| Some(s.samples.last()?.t_s - s.samples.first()?.t_s)).sum()
    }
}

/// Splits time-ordered-or-not samples into segments: a new segment starts
/// where time steps back (the out-of-order sample is dropped and noted) or
/// jumps by more than `max_gap_s` (noted). Returns the segments and notes.
pub fn split_segments(samples: Vec<LogSample>, max_gap_s: f64, name: &str) -> (Vec<Segment>, Vec<String>) {
    let mut segments: Vec<Segment> = Vec::new();
    let mut notes = Vec::new();
    let mut current = Segment::default();
    let mut dropped = 0usize;
    for sample in samples {
        match current.samples.last() {
            Some(last) if sample.t_s <= last.t_s => {
                dropped += 1;
                continue;
            }
            Some(last) if sample.t_s - last.t_s > max_gap_s => {
                notes.push(format!(
                    "{name}: gap of {:.3} s at t = {:.3} s: segments split there, nothing interpolated",
                    sample.t_s - last.t_s,
                    last.t_s
                ));
                segments.push(std::mem::take(&mut current));
            }
            _ => {}
        }
        current.samples.push(sample);
    }
    if !current.samples.is_empty() {
        segments.push(current);
    }
    if dropped > 0 {
        notes.push(format!("{name}: {dropped} sample(s) out of time order (or repeated) were dropped"));
    }
    (segments, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64) -> LogSample {
        LogSample {
            t_s: t,
            position: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            pwm: [0.0; 4],
            vbat: None,
        }
    }

    #[test]
    fn gaps_split_and_backward_samples_drop_with_notes() {
        let samples = [0.0, 0.01, 0.02, 0.015, 0.03, 0.5, 0.51].map(at).to_vec();
        let (segments, notes) = split_segments(samples, 0.1, "f.csv");
        assert_eq!(segments.len(), 2);
        assert_eq!(segments[0].samples.len(), 4);
        assert_eq!(segments[1].samples.len(), 2);
        assert!(notes.iter().any(|n| n.contains("gap of 0.470 s")), "{notes:?}");
        assert!(notes.iter().any(|n| n.contains("1 sample(s) out of time order")), "{notes:?}");
    }
}
