//! CSV flight logs: one file per flight.
//!
//! # The schema
//!
//! - A header line naming the columns; lines starting with `#` are comments
//!   and may stand anywhere (before the header too); blank lines are skipped;
//!   a UTF-8 byte-order mark is allowed. Fields may be padded with spaces.
//! - Required columns, in any order:
//!   - `t`: time, s (any origin);
//!   - `x`, `y`, `z`: position, m, world frame with z up and the floor at z = 0;
//!   - `qw`, `qx`, `qy`, `qz`: attitude quaternion, body to world (normalized
//!     on reading; a zero or non-finite one is an error);
//!   - `m1`, `m2`, `m3`, `m4`: motor PWM commands, counts 0..65535, motors
//!     numbered as in the thesis.
//! - Optional column `vbat`: battery voltage, V (an empty field means not
//!   logged at that instant).
//! - Other columns are ignored.
//!
//! Logs that name or scale their columns otherwise are read through a
//! [`ColumnMap`] (`--columns MAP.toml`): other names, time in ms or us, PWM
//! normalized to 0..1, a position offset.
//!
//! A value that is not a number, not finite, or a PWM outside 0..65535 (after
//! scaling) is an error naming the file, line and column; a missing required
//! column is an error naming the file and the column (and the log's name for
//! it, with a map). Samples are never interpolated: a time step longer than
//! [`GAP_MEDIAN_INTERVALS`] (5) times the median sample interval, and at
//! least [`MIN_GAP_S`] (20 ms), starts a new segment (at 120 Hz: steps over
//! 42 ms), and a sample that steps back in time (or repeats one) is dropped;
//! both are reported in the flight's notes (see
//! [`crate::dataset::split_segments`]).

use crate::file_io::FileIoError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use csv::{ReaderBuilder, StringRecord, Trim};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use vehicle::PWM_MAX;

use crate::column_map::{ColumnMap, TimeUnit};
use crate::dataset::{split_segments, Flight, LogSample};
use crate::header_names;

/// The columns every log must have, in the order written.
pub const REQUIRED_COLUMNS: [&str; 12] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "m1", "m2", "m3", "m4"];

/// The columns a log may have.
pub const OPTIONAL_COLUMNS: [&str; 1] = ["vbat"];

/// A time step above this many median sample intervals starts a new segment.
pub const GAP_MEDIAN_INTERVALS: f64 = 5.0;

/// The smallest time step that counts as a gap, s.
pub const MIN_GAP_S: f64 = 0.02;

/// A quaternion with a norm below this is refused as zero.
const MIN_QUATERNION_NORM: f64 = 1e-6;

/// A log that could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] crate::file_io::FileIoError),
    /// The text is not CSV (e.g. a row with another number of fields).
    #[error("{file}: line {line}: {reason}")]
    Syntax {
        /// The file.
        file: PathBuf,
        /// Line number, from 1.
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A required column is not in the header.
    #[error("{file}: the header has no column {column}")]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The column, as ours and (with a map) the log's name.
        column: String,
    },
    /// A field holds a value that cannot be used.
    #[error("{file}: line {line}, column {column}: {reason}")]
    Value {
        /// The file.
        file: PathBuf,
        /// Line number, from 1.
        line: u64,
        /// The column, as ours and (with a map) the log's name.
        column: String,
        /// What is wrong.
        reason: String,
    },
    /// A recording's message cannot be used.
    #[error("{file}: message {index} on `{topic}`: {reason}")]
    Message {
        /// The file.
        file: PathBuf,
        /// The message's index in the file, from 0.
        index: usize,
        /// Its topic.
        topic: String,
        /// What is wrong (naming the field).
        reason: String,
    },
    /// The file is not a recording the lab can read.
    #[error("{file}: {reason}")]
    Recording {
        /// The file.
        file: PathBuf,
        /// Why.
        reason: String,
    },
    /// The log has no samples.
    #[error("{file}: no samples")]
    Empty {
        /// The file.
        file: PathBuf,
    },
}

/// Where each of our columns stands in the log's rows.
struct Layout {
    required: [usize; 12],
    vbat: Option<usize>,
}

/// Reads one flight from a CSV log, through `map` when the log names or
/// scales its columns otherwise; without one, a header whose names say what
/// each column is (`time[ms]`, `x[m]`, `pwm1`, ...; [`crate::header_names`])
/// maps itself, and a commented header line above the first data row counts.
pub fn read_csv_log(path: &Path, map: Option<&ColumnMap>) -> Result<Flight, LogError> {
    let commented_header = commented_header(path)?;
    let file = File::open(path).map_err(FileIoError::read(path))?;
    let mut reader = ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(Trim::All)
        .has_headers(commented_header.is_none())
        .from_reader(file);
    // Not `set_headers`: without `has_headers` the reader would then yield the header as a row.
    let headers = match commented_header {
        Some(fields) => StringRecord::from(fields),
        None => reader.headers().map_err(|e| csv_error(path, e))?.clone(),
    };
    let mut notes = Vec::new();
    // Whether the time unit may be corrected from the sampling interval: only
    // when no column map and no schema says it.
    let (map, pwm_unit_given, time_unit_correctable, thrust_unit_n) = match map {
        Some(map) => (map.clone(), true, false, None),
        None => match header_names::read_header(headers.iter()).map_err(|reason| LogError::Syntax {
            file: path.to_path_buf(),
            line: header_line(&reader),
            reason,
        })? {
            Some(reading) => {
                notes.push(format!(
                    "{}: columns recognised from the header: {}",
                    path.display(),
                    reading.map.describe()
                ));
                if !reading.ignored.is_empty() {
                    notes.push(format!("{}: not read: {}", path.display(), reading.ignored.join(", ")));
                }
                (reading.map, reading.pwm_unit_given, true, reading.thrust_unit_n)
            }
            None => (ColumnMap::default(), true, false, None),
        },
    };
    let layout = locate(&headers, &map, path)?;
    let mut record = StringRecord::new();
    let mut samples = Vec::new();
    while reader.read_record(&mut record).map_err(|e| csv_error(path, e))? {
        let line = record.position().map_or(0, |p| p.line());
        let thrusts = thrust_unit_n.is_some();
        samples.push(Row { path, line, map: &map, record: &record, thrusts }.sample(&layout)?);
    }
    if !pwm_unit_given {
        notes.extend(normalized_pwm_to_counts(&mut samples, path));
    }
    notes.extend(check_time_unit(&mut samples, &map, time_unit_correctable, path));
    if let Some(newtons) = thrust_unit_n {
        // A commanded thrust below zero is no thrust: motors do not push down.
        let mut negative = 0usize;
        for sample in &mut samples {
            negative += sample.pwm.iter().filter(|t| **t < 0.0).count();
            sample.pwm = sample.pwm.map(|t| t.max(0.0) * newtons);
        }
        if negative > 0 {
            notes.push(format!("{}: {negative} negative motor thrust(s) read as 0", path.display()));
        }
    }
    let mut flight = into_flight(path, samples, notes)?;
    flight.motors_are_thrusts = thrust_unit_n.is_some();
    Ok(flight)
}

/// The line the header was read from, for an error about it.
fn header_line(reader: &csv::Reader<File>) -> u64 {
    reader.position().line().max(1)
}

/// The fields of a header written as a comment (`# time[ms],x[m],...`): the
/// last comment line above the first non-comment line, when that line is
/// data (all numbers) and the comment reads as its header.
fn commented_header(path: &Path) -> Result<Option<Vec<String>>, LogError> {
    use std::io::BufRead;
    let file = File::open(path).map_err(FileIoError::read(path))?;
    let mut last_comment = None;
    for line in std::io::BufReader::new(file).lines() {
        let line = line.map_err(FileIoError::read(path))?;
        let line = line.trim_start_matches('\u{feff}').trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            last_comment = Some(comment.trim().to_owned());
            continue;
        }
        let row: Vec<&str> = line.split(',').map(str::trim).collect();
        return Ok(last_comment
            .filter(|comment| header_names::is_commented_header(comment, &row))
            .map(|comment| comment.split(',').map(|f| f.trim().to_owned()).collect()));
    }
    Ok(None)
}

/// PWM columns without a unit whose every value lies in 0..1 (and some
/// above 0) are normalized duty (a PWM count that low cannot lift a
/// vehicle): scaled to counts, with a note saying so.
fn normalized_pwm_to_counts(samples: &mut [LogSample], path: &Path) -> Option<String> {
    let largest = samples.iter().flat_map(|s| s.pwm).fold(0.0, f64::max);
    if largest <= 0.0 || largest > 1.0 {
        return None;
    }
    for sample in samples.iter_mut() {
        sample.pwm = sample.pwm.map(|p| p * PWM_MAX);
    }
    Some(format!(
        "{}: the PWM columns give no unit and never exceed {largest}: read as normalized 0..1 (times 65535); \
         name them m1[counts] ... if they are counts",
        path.display()
    ))
}

/// Median sample intervals a flight log plausibly has, s (10 kHz to 1 Hz).
const PLAUSIBLE_INTERVAL_S: std::ops::RangeInclusive<f64> = 1e-4..=1.0;

/// A warning when the median sample interval is implausible for a flight
/// log in the time unit read (over 1 s, or under 0.1 ms). When `correctable`
/// (the unit came from a column's name, or was assumed) and exactly one
/// other unit makes it plausible, the times are rescaled to it, and the
/// warning says so; otherwise it names the fix.
fn check_time_unit(samples: &mut [LogSample], map: &ColumnMap, correctable: bool, path: &Path) -> Option<String> {
    let median = median_step_s(samples.iter().map(|s| s.t_s))?;
    if PLAUSIBLE_INTERVAL_S.contains(&median) {
        return None;
    }
    let read_in = map.time_unit;
    let plausible: Vec<TimeUnit> = [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us]
        .into_iter()
        .filter(|u| PLAUSIBLE_INTERVAL_S.contains(&(median * u.seconds() / read_in.seconds())))
        .collect();
    let interval = format!("the median sample interval is {median:.3e} s with time read in {read_in:?}");
    match plausible[..] {
        [unit] if correctable => {
            let scale = unit.seconds() / read_in.seconds();
            for sample in samples.iter_mut() {
                sample.t_s *= scale;
            }
            Some(format!(
                "warning: {}: {interval}, which no flight log has; read in {unit:?} instead ({:.1} Hz). If that is \
                 wrong, say the unit in a column map ([units] time = ...)",
                path.display(),
                1.0 / (median * scale)
            ))
        }
        _ => Some(format!(
            "warning: {}: {interval}: is the time column in {}? Say so in its name (time[ms]) or in a column map \
             ([units] time = \"ms\")",
            path.display(),
            plausible.iter().map(|u| format!("{u:?}").to_lowercase()).collect::<Vec<_>>().join(" or ")
        )),
    }
}

/// The flight of `samples` read from `path`, split into segments at gaps
/// (see [`gap_threshold_s`]), with the reader's `notes` first.
pub(crate) fn into_flight(path: &Path, samples: Vec<LogSample>, mut notes: Vec<String>) -> Result<Flight, LogError> {
    if samples.is_empty() {
        return Err(LogError::Empty { file: path.to_path_buf() });
    }
    let name = path.display().to_string();
    let max_gap_s = gap_threshold_s(samples.iter().map(|s| s.t_s));
    let (segments, split_notes) = split_segments(samples, max_gap_s, &name);
    notes.extend(split_notes);
    Ok(Flight { name, segments, notes, ..Flight::default() })
}

/// `q` normalized, or why it cannot be (zero norm).
pub(crate) fn unit_quaternion(q: Quaternion<f64>) -> Result<UnitQuaternion<f64>, String> {
    if q.norm() < MIN_QUATERNION_NORM {
        return Err(format!("the quaternion (w, x, y, z) = {:?} has zero norm", q.coords));
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

/// The largest time step within a segment of samples at `times` (s, in log
/// order), s: [`GAP_MEDIAN_INTERVALS`] times the median forward step, and at
/// least [`MIN_GAP_S`].
pub fn gap_threshold_s(times: impl Iterator<Item = f64>) -> f64 {
    median_step_s(times).map_or(MIN_GAP_S, |median| (GAP_MEDIAN_INTERVALS * median).max(MIN_GAP_S))
}

/// The median forward time step between consecutive `times`, s; `None`
/// without one.
fn median_step_s(times: impl Iterator<Item = f64>) -> Option<f64> {
    let times: Vec<f64> = times.collect();
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).filter(|dt| *dt > 0.0).collect();
    if steps.is_empty() {
        return None;
    }
    let middle = steps.len() / 2;
    Some(*steps.select_nth_unstable_by(middle, f64::total_cmp).1)
}

fn csv_error(path: &Path, error: csv::Error) -> LogError {
    let line = error.position().map_or(0, |p| p.line());
    match error.into_kind() {
        csv::ErrorKind::Io(source) => FileIoError::read(path)(source).into(),
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => LogError::Syntax {
            file: path.to_path_buf(),
            line,
            reason: format!("{len} fields where the header has {expected_len}"),
        },
        csv::ErrorKind::Utf8 { err, .. } => {
            LogError::Syntax { file: path.to_path_buf(), line, reason: format!("not UTF-8 text: {err}") }
        }
        other => LogError::Syntax { file: path.to_path_buf(), line, reason: format!("{other:?}") },
    }
}

/// Our column `ours` as messages name it: with the log's name when mapped.
fn column_label(ours: &str, map: &ColumnMap) -> String {
    match map.mapped(ours) {
        Some(theirs) => format!("`{ours}` (`{theirs}` in the log, {})", map.origin()),
        None => format!("`{ours}`"),
    }
}

fn locate(headers: &StringRecord, map: &ColumnMap, path: &Path) -> Result<Layout, LogError> {
    let find = |ours: &str| headers.iter().position(|h| h == map.log_name(ours));
    let mut required = [0; 12];
    for (slot, ours) in required.iter_mut().zip(REQUIRED_COLUMNS) {
        *slot = find(ours)
            .ok_or_else(|| LogError::MissingColumn { file: path.to_path_buf(), column: column_label(ours, map) })?;
    }
    Ok(Layout { required, vbat: find(OPTIONAL_COLUMNS[0]) })
}

/// One data row being read.
struct Row<'a> {
    path: &'a Path,
    line: u64,
    map: &'a ColumnMap,
    record: &'a StringRecord,
    /// The motor columns are thrusts (any finite value), not PWM.
    thrusts: bool,
}

impl Row<'_> {
    fn error(&self, ours: &str, reason: String) -> LogError {
        LogError::Value { file: self.path.to_path_buf(), line: self.line, column: column_label(ours, self.map), reason }
    }

    /// The finite number in our column `ours` at `index`.
    fn number(&self, ours: &str, index: usize) -> Result<f64, LogError> {
        let text = self.record.get(index).unwrap_or("");
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            Ok(value) => Err(self.error(ours, format!("{value} is not a finite number"))),
            Err(_) => Err(self.error(ours, format!("`{text}` is not a number"))),
        }
    }

    fn sample(&self, layout: &Layout) -> Result<LogSample, LogError> {
        let mut values = [0.0; 12];
        for ((value, ours), &index) in values.iter_mut().zip(REQUIRED_COLUMNS).zip(&layout.required) {
            *value = self.number(ours, index)?;
        }
        let offset = Vector3::from(self.map.position_offset_m);
        let attitude = unit_quaternion(Quaternion::new(values[4], values[5], values[6], values[7]))
            .map_err(|reason| self.error("qw", reason))?;
        let mut pwm = [0.0; 4];
        for (i, p) in pwm.iter_mut().enumerate() {
            let raw = values[8 + i];
            *p = raw * self.map.pwm_unit.counts();
            if !self.thrusts && !(0.0..=PWM_MAX).contains(p) {
                let scaled = if raw == *p { String::new() } else { format!(" ({p} counts)") };
                return Err(self.error(REQUIRED_COLUMNS[8 + i], format!("PWM {raw}{scaled} is outside 0..65535")));
            }
        }
        let vbat = match layout.vbat {
            Some(index) if !self.record.get(index).unwrap_or("").is_empty() => {
                Some(self.number(OPTIONAL_COLUMNS[0], index)?)
            }
            _ => None,
        };
        Ok(LogSample {
            t_s: values[0] * self.map.time_unit.seconds(),
            position: Vector3::new(values[1], values[2], values[3]) + offset,
            attitude,
            pwm,
            vbat,
        })
    }
}

/// Writes samples as a CSV log in the schema (every column, `vbat` empty
/// where a sample has none).
#[derive(Debug)]
pub struct CsvLogWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl CsvLogWriter {
    /// Creates `path` with `comments` (one `# ` line each) and the header.
    pub fn create(path: &Path, comments: &[String]) -> Result<Self, LogError> {
        let file = File::create(path).map_err(FileIoError::write(path))?;
        let mut writer = Self { path: path.to_path_buf(), out: BufWriter::new(file) };
        for comment in comments {
            writer.put(format_args!("# {comment}\n"))?;
        }
        let header = [&REQUIRED_COLUMNS[..], &OPTIONAL_COLUMNS[..]].concat().join(",");
        writer.put(format_args!("{header}\n"))?;
        Ok(writer)
    }

    /// Appends one row: time to 1 us, position to 1 um, quaternion to 1e-7,
    /// PWM in whole counts, voltage to 0.1 mV.
    pub fn write(&mut self, s: &LogSample) -> Result<(), LogError> {
        let (p, q) = (s.position, s.attitude.quaternion());
        let vbat = s.vbat.map(|v| format!("{v:.4}")).unwrap_or_default();
        self.put(format_args!(
            "{:.6},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7},{:.0},{:.0},{:.0},{:.0},{vbat}\n",
            s.t_s, p.x, p.y, p.z, q.w, q.i, q.j, q.k, s.pwm[0], s.pwm[1], s.pwm[2], s.pwm[3]
        ))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| FileIoError::write(&self.path)(e).into())
    }

    fn put(&mut self, text: std::fmt::Arguments) -> Result<(), LogError> {
        self.out.write_fmt(text).map_err(|e| FileIoError::write(&self.path)(e).into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_files::TestDir;

    const HEADER: &str = "t,x,y,z,qw,qx,qy,qz,m1,m2,m3,m4,vbat";

    fn read(dir: &TestDir, name: &str, text: &str) -> Result<Flight, LogError> {
        read_csv_log(&dir.write(name, text), None)
    }

    fn error(text: &str) -> String {
        let dir = TestDir::new("csv-errors");
        read(&dir, "bad.csv", text).unwrap_err().to_string()
    }

    #[test]
    fn reads_the_schema_with_a_byte_order_mark_comments_extra_columns_and_padding() {
        let dir = TestDir::new("csv-happy");
        let text = format!(
            "\u{feff}# recorded in the lab\n{HEADER},note\n0.00, 0, 0, 0.015, 2, 0, 0, 0, 0, 0, 0, 0, 4.2, idle\n\
             # a comment in the middle\n\n0.01,0.1,0.2,0.3,1,0,0,0,40000,40001,40002,40003,,x\n"
        );
        let flight = read(&dir, "ok.csv", &text).unwrap();
        assert_eq!(flight.segments.len(), 1);
        let [a, b] = &flight.segments[0].samples[..] else { panic!("two samples: {flight:?}") };
        assert_eq!(a.attitude, UnitQuaternion::identity(), "normalized");
        assert_eq!(a.vbat, Some(4.2));
        assert_eq!(b.position, Vector3::new(0.1, 0.2, 0.3));
        assert_eq!(b.pwm, [40000.0, 40001.0, 40002.0, 40003.0]);
        assert_eq!(b.vbat, None);
        assert!(!flight.has_vbat());
    }

    #[test]
    fn a_column_map_renames_scales_and_offsets() {
        let dir = TestDir::new("csv-map");
        let map = dir.write(
            "map.toml",
            "[columns]\nt = \"time\"\nx = \"pos_x\"\nm1 = \"motor_1\"\nvbat = \"battery\"\n\
             [units]\ntime = \"ms\"\npwm = \"normalized\"\nposition_offset_m = [0.0, 0.0, -0.02]\n",
        );
        let map = ColumnMap::load(&map).unwrap();
        let log = dir.write(
            "log.csv",
            "time,pos_x,y,z,qw,qx,qy,qz,motor_1,m2,m3,m4,battery\n\
             1000,0.5,0,0.1,1,0,0,0,0.5,1,0,0.25,3.9\n1010,0.5,0,0.1,1,0,0,0,0.5,1,0,0.25,3.9\n",
        );
        let flight = read_csv_log(&log, Some(&map)).unwrap();
        let s = flight.segments[0].samples[1];
        assert!((s.t_s - 1.01).abs() < 1e-12);
        assert!((s.position - Vector3::new(0.5, 0.0, 0.08)).norm() < 1e-12);
        assert_eq!(s.pwm, [32767.5, 65535.0, 0.0, 16383.75]);
        assert!(flight.has_vbat());
        let err = read_csv_log(&dir.write("plain.csv", &format!("{HEADER}\n")), Some(&map)).unwrap_err().to_string();
        assert!(err.contains("plain.csv") && err.contains("`t` (`time` in the log, mapped by"), "{err}");
        assert!(err.contains("map.toml"), "{err}");
    }

    #[test]
    fn a_commented_header_with_units_reads_without_a_map() {
        // As numpy's savetxt writes it: the header a comment, time in ms, PWM 0..1 without a unit.
        let dir = TestDir::new("csv-savetxt");
        let header = "# time[ms],x[m],y[m],z[m],qw,qx,qy,qz,pwm1,pwm2,pwm3,pwm4,Vbat[V]";
        let rows: String = (0..5).map(|i| format!("{},0.1,0.2,0.03,1,0,0,0,0.5,0.5,0.5,0.25,3.9\n", i * 10)).collect();
        let flight = read(&dir, "savetxt.csv", &format!("# another lab's log\n{header}\n{rows}")).unwrap();
        let samples = &flight.segments[0].samples;
        assert_eq!(samples.len(), 5);
        assert!((samples[1].t_s - 0.01).abs() < 1e-12, "ms read from the name: {}", samples[1].t_s);
        assert_eq!(samples[0].pwm, [32767.5, 32767.5, 32767.5, 16383.75]);
        assert_eq!(samples[0].vbat, Some(3.9));
        let notes = flight.notes.join("\n");
        assert!(notes.contains("recognised from the header") && notes.contains("t = time[ms]"), "{notes}");
        assert!(notes.contains("read as normalized 0..1"), "{notes}");
        assert!(!notes.contains("warning"), "{notes}");

        let bad_unit = read(&dir, "bad-unit.csv", &format!("{}\n{rows}", header.replace("x[m]", "x[ft]")));
        let err = bad_unit.unwrap_err().to_string();
        assert!(err.contains("bad-unit.csv") && err.contains("column `x[ft]`"), "{err}");
    }

    #[test]
    fn a_header_whose_time_unit_is_off_by_a_thousand_is_read_at_the_plausible_one_with_a_warning() {
        // `time[ms]` over rows 10,000 apart at 100 Hz: the logger wrote microseconds.
        let dir = TestDir::new("csv-time-us");
        let rows: String =
            (0..5).map(|i| format!("{},0,0,0.1,0,0,0,1,0.6,0.6,0.6,0.6,3.8\n", 9617 + i * 10_000)).collect();
        let header = "# time[ms],x[m],y[m],z[m],qx,qy,qz,qw,u1[PWM],u2[PWM],u3[PWM],u4[PWM],Vbat[V]";
        let flight = read(&dir, "us.csv", &format!("{header}\n{rows}")).unwrap();
        let samples = &flight.segments[0].samples;
        assert!((samples[1].t_s - samples[0].t_s - 0.01).abs() < 1e-9, "{}", samples[1].t_s - samples[0].t_s);
        let notes = flight.notes.join("\n");
        assert!(notes.contains("read in Us instead (100.0 Hz)"), "{notes}");
    }

    #[test]
    fn per_motor_thrusts_in_grams_stand_in_for_pwm_through_the_models_thrust_map() {
        let dir = TestDir::new("csv-thrusts");
        let rows: String = (0..5).map(|i| format!("{},0,0,0.1,1,0,0,0,9.5,9.5,9.5,0,\n", i * 10)).collect();
        let text = format!("time[ms],x,y,z,qw,qx,qy,qz,u1[g],u2[g],u3[g],u4[g],vbat\n{rows}");
        let mut flight = read(&dir, "thrusts.csv", &text).unwrap();
        assert!(flight.motors_are_thrusts);
        assert!((flight.segments[0].samples[0].pwm[0] - 9.5 * 9.80665e-3).abs() < 1e-12, "grams to newtons");
        let map = vehicle::VehicleParams::thesis().thrust_map;
        let note = flight.thrusts_to_pwm(&map).unwrap();
        assert!(note.contains("thrusts") && !flight.motors_are_thrusts, "{note}");
        let pwm = flight.segments[0].samples[0].pwm;
        assert!((map.thrust_n(pwm[0]) - 9.5 * 9.80665e-3).abs() < 1e-12 && pwm[3] == 0.0, "{pwm:?}");
    }

    #[test]
    fn a_time_column_in_the_wrong_unit_is_a_warning() {
        let dir = TestDir::new("csv-time-unit");
        let rows: String = (0..5).map(|i| format!("{},0,0,0,1,0,0,0,0,0,0,0,\n", i * 10)).collect();
        let flight = read(&dir, "ms.csv", &format!("{HEADER}\n{rows}")).unwrap();
        let notes = flight.notes.join("\n");
        assert!(notes.contains("warning") && notes.contains("median sample interval is 1.000e1 s"), "{notes}");
        assert!(notes.contains("in ms?") && notes.contains("time[ms]"), "{notes}");
        assert_eq!(flight.segments[0].samples[1].t_s, 10.0, "our own schema's seconds are kept");
    }

    #[test]
    fn gaps_split_segments_with_a_note() {
        let dir = TestDir::new("csv-gap");
        let rows: String =
            [0.0, 0.01, 0.02, 0.03, 0.5, 0.51].iter().map(|t| format!("{t},0,0,0,1,0,0,0,0,0,0,0,\n")).collect();
        let flight = read(&dir, "gap.csv", &format!("{HEADER}\n{rows}")).unwrap();
        assert_eq!(flight.segments.len(), 2);
        assert!(flight.notes.iter().any(|n| n.contains("gap of 0.470 s")), "{:?}", flight.notes);
        assert!((gap_threshold_s(flight.segments[0].samples.iter().map(|s| s.t_s)) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn a_missing_column_names_file_and_column() {
        let err = error("t,x,y,z,qw,qx,qy,qz,m1,m2,m4\n");
        assert!(err.contains("bad.csv") && err.contains("no column `m3`"), "{err}");
        let err = read_csv_log(Path::new("/nonexistent/log.csv"), None).unwrap_err().to_string();
        assert!(err.contains("/nonexistent/log.csv: cannot read"), "{err}");
    }

    #[test]
    fn bad_values_name_file_line_and_column() {
        let row = |fields: &str| error(&format!("# comment\n{HEADER}\n0,0,0,0,1,0,0,0,0,0,0,0,4\n{fields}\n"));
        let err = row("0.01,0,0,abc,1,0,0,0,0,0,0,0,4");
        assert!(err.contains("bad.csv: line 4, column `z`: `abc` is not a number"), "{err}");
        let err = row("0.01,0,0,0,1,0,0,0,0,0,NaN,0,4");
        assert!(err.contains("line 4, column `m3`: NaN is not a finite number"), "{err}");
        let err = row("0.01,0,0,0,1,0,0,0,0,70000,0,0,4");
        assert!(err.contains("line 4, column `m2`: PWM 70000 is outside 0..65535"), "{err}");
        let err = row("0.01,0,0,0,0,0,0,0,0,0,0,0,4");
        assert!(err.contains("line 4, column `qw`") && err.contains("zero norm"), "{err}");
        let err = row("0.01,0,0,0,inf,0,0,0,0,0,0,0,4");
        assert!(err.contains("line 4, column `qw`: inf is not a finite number"), "{err}");
        let err = row("0.01,0,0,0,1,0,0,0,0,0,0,0,inf");
        assert!(err.contains("line 4, column `vbat`"), "{err}");
        let err = row("0.01,0,0,0,1,0,0,0,0,0,0");
        assert!(err.contains("bad.csv: line 4: 11 fields where the header has 13"), "{err}");
        assert!(error(&format!("{HEADER}\n")).contains("no samples"));
    }

    #[test]
    fn written_logs_read_back() {
        let dir = TestDir::new("csv-write");
        let path = dir.path("written.csv");
        let sample = LogSample {
            t_s: 1.5,
            position: Vector3::new(0.1, -0.2, 0.3),
            attitude: UnitQuaternion::from_euler_angles(0.1, 0.0, 0.5),
            pwm: [1.0, 2.0, 3.0, 65535.0],
            vbat: Some(3.95),
        };
        let mut writer = CsvLogWriter::create(&path, &["a test".to_string()]).unwrap();
        writer.write(&sample).unwrap();
        writer.write(&LogSample { t_s: 1.51, vbat: None, ..sample }).unwrap();
        writer.finish().unwrap();
        let flight = read_csv_log(&path, None).unwrap();
        let back = flight.segments[0].samples[0];
        assert!(back.attitude.angle_to(&sample.attitude) < 1e-6);
        assert_eq!((back.t_s, back.position, back.pwm, back.vbat), (1.5, sample.position, sample.pwm, Some(3.95)));
        assert_eq!(flight.segments[0].samples[1].vbat, None);
    }
}
