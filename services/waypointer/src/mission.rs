//! Mission files (`deploy/missions/*.toml`): an optional `name` and a list of
//! `[[segment]]` tables flown in order. Heights are above the ground, in m;
//! positions are world ENU, m; yaw in rad about world z; durations in s.
//!
//! Every segment is read as one flat table (`kind` plus every field any kind
//! may have) rather than as a serde internally tagged enum, because serde
//! buffers a tagged enum's fields and toml could then no longer say which
//! field has the wrong type. The kind then decides which fields it takes.

use std::fmt;
use std::ops::Range;
use std::path::Path;

use serde::Deserialize;

use crate::error::{MissionError, Place, SegmentRef};

/// Highest height above the ground a segment may command, m.
pub const MAX_HEIGHT_M: f64 = 10.0;

/// Deepest a `land` segment may command below the resting pose, m.
pub const MAX_LAND_BELOW_REST_M: f64 = 0.01;

/// Most segments a mission may have (segment ids are `u32` and the highest
/// values are reserved for the runner's events).
pub const MAX_SEGMENTS: usize = 10_000;

/// What a segment does, as written in its `kind` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentKind {
    /// `idle`: on the ground, motors off.
    Idle,
    /// `takeoff`: step the height command up.
    Takeoff,
    /// `hold`: keep the last commanded position.
    Hold,
    /// `goto`: step to a position and, optionally, a yaw.
    Goto,
    /// `land`: step the height command down to the ground, or with
    /// `height_m` (from -0.01 to 0) to just under the resting pose.
    Land,
}

impl SegmentKind {
    /// The name written in mission files, e.g. `"takeoff"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::Takeoff => "takeoff",
            Self::Hold => "hold",
            Self::Goto => "goto",
            Self::Land => "land",
        }
    }

    /// The keys a segment of this kind takes besides `kind`.
    fn fields(self) -> &'static [&'static str] {
        match self {
            Self::Idle | Self::Hold => &["duration_s"],
            Self::Takeoff | Self::Land => &["height_m", "duration_s"],
            Self::Goto => &["x_m", "y_m", "height_m", "yaw_rad", "duration_s"],
        }
    }
}

impl fmt::Display for SegmentKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What a segment commands; every command is a step, held for the segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// On the ground at the current x, y and yaw, motors off.
    Idle,
    /// Up to `height_m` above the ground (m) at the current x, y and yaw.
    Takeoff {
        /// Height above the ground, m.
        height_m: f64,
    },
    /// The last commanded position and yaw.
    Hold,
    /// To a position; `yaw_rad` `None` keeps the current yaw.
    Goto {
        /// World x (east), m.
        x_m: f64,
        /// World y (north), m.
        y_m: f64,
        /// Height above the ground, m.
        height_m: f64,
        /// Yaw about world z, rad; `None` keeps the current yaw.
        yaw_rad: Option<f64>,
    },
    /// Down to the ground at the current x, y and yaw.
    Land {
        /// Landing target above the resting pose, m: 0 (the default) or
        /// down to [`MAX_LAND_BELOW_REST_M`] below it, which presses the
        /// vehicle onto the floor instead of asking it to settle exactly
        /// at its resting height.
        height_m: f64,
    },
}

/// One step of a mission: an action held for a duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// What is commanded.
    pub action: Action,
    /// How long it is commanded, s (finite, above 0).
    pub duration_s: f64,
}

impl Segment {
    /// The segment's kind (its `kind` key).
    pub fn kind(&self) -> SegmentKind {
        match self.action {
            Action::Idle => SegmentKind::Idle,
            Action::Takeoff { .. } => SegmentKind::Takeoff,
            Action::Hold => SegmentKind::Hold,
            Action::Goto { .. } => SegmentKind::Goto,
            Action::Land { .. } => SegmentKind::Land,
        }
    }
}

/// A validated mission: at least one segment, every value in range.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    name: Option<String>,
    segments: Vec<Segment>,
}

impl Mission {
    /// Reads and validates a mission file.
    pub fn load(file: impl AsRef<Path>) -> Result<Self, MissionError> {
        let file = file.as_ref();
        let text =
            std::fs::read_to_string(file).map_err(|source| MissionError::Read { file: file.to_path_buf(), source })?;
        Self::from_toml(&text, file)
    }

    /// Parses and validates mission TOML text; `file` names it in error messages.
    pub fn from_toml(text: &str, file: impl AsRef<Path>) -> Result<Self, MissionError> {
        let file = file.as_ref();
        let parsed: MissionFile = toml::from_str(text).map_err(|e| MissionError::Toml {
            file: file.to_path_buf(),
            place: e.span().map(|span| place_in(text, span)).unwrap_or_default(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |place, reason| MissionError::Invalid { file: file.to_path_buf(), place, reason };
        let count = parsed.segment.len();
        if count == 0 || count > MAX_SEGMENTS {
            let place = Place { segment: None, field: Some("segment".into()) };
            return Err(invalid(
                place,
                format!("a mission needs 1 to {MAX_SEGMENTS} [[segment]] tables, found {count}"),
            ));
        }
        let segments = parsed
            .segment
            .into_iter()
            .enumerate()
            .map(|(index, raw)| raw.into_segment(file, index))
            .collect::<Result<Vec<_>, _>>()?;
        check_idle_on_ground(&segments).map_err(|(place, reason)| invalid(place, reason))?;
        Ok(Self { name: parsed.name, segments })
    }

    /// The mission's `name`, if the file gives one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// The segments in flight order; a segment's index is its id.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Total duration, s: the sum of the segments' durations.
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(|s| s.duration_s).sum()
    }
}

/// An idle segment cuts the motors, so it may only follow the start, a
/// landing or another idle (a hold keeps whatever came before it).
fn check_idle_on_ground(segments: &[Segment]) -> Result<(), (Place, String)> {
    let mut lifted_by: Option<usize> = None;
    for (index, segment) in segments.iter().enumerate() {
        match segment.kind() {
            SegmentKind::Takeoff | SegmentKind::Goto => lifted_by = Some(index),
            SegmentKind::Land => lifted_by = None,
            SegmentKind::Hold => {}
            SegmentKind::Idle => {
                if let Some(up) = lifted_by {
                    let place = Place { segment: Some(segment_ref(index, segment.kind())), field: Some("kind".into()) };
                    let reason = format!(
                        "idle stops the motors, but the vehicle is still in the air ({} took it up); land first",
                        segment_ref(up, segments[up].kind())
                    );
                    return Err((place, reason));
                }
            }
        }
    }
    Ok(())
}

fn segment_ref(index: usize, kind: SegmentKind) -> SegmentRef {
    SegmentRef { index, kind: Some(kind.name().into()) }
}

/// The file as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MissionFile {
    name: Option<String>,
    #[serde(default)]
    segment: Vec<SegmentFile>,
}

/// One `[[segment]]` table as written: every field any kind may take.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    kind: SegmentKind,
    duration_s: Option<f64>,
    height_m: Option<f64>,
    x_m: Option<f64>,
    y_m: Option<f64>,
    yaw_rad: Option<f64>,
}

impl SegmentFile {
    /// The segment at `index` of `file`, checked against what its kind takes.
    fn into_segment(self, file: &Path, index: usize) -> Result<Segment, MissionError> {
        let kind = self.kind;
        let checker = Checker { file, index, kind };
        let given = [
            ("duration_s", self.duration_s),
            ("height_m", self.height_m),
            ("x_m", self.x_m),
            ("y_m", self.y_m),
            ("yaw_rad", self.yaw_rad),
        ];
        let takes = kind.fields();
        if let Some((field, _)) = given.iter().find(|(field, value)| value.is_some() && !takes.contains(field)) {
            return Err(checker.fail(field, format!("not a field of {kind} segments, which take {}", takes.join(", "))));
        }
        let action = match kind {
            SegmentKind::Idle => Action::Idle,
            SegmentKind::Hold => Action::Hold,
            SegmentKind::Land => Action::Land { height_m: checker.landing_height(self.height_m)? },
            SegmentKind::Takeoff => Action::Takeoff { height_m: checker.height(self.height_m)? },
            SegmentKind::Goto => Action::Goto {
                x_m: checker.number("x_m", self.x_m)?,
                y_m: checker.number("y_m", self.y_m)?,
                height_m: checker.height(self.height_m)?,
                yaw_rad: self.yaw_rad.map(|yaw| checker.number("yaw_rad", Some(yaw))).transpose()?,
            },
        };
        Ok(Segment { action, duration_s: checker.duration(self.duration_s)? })
    }
}

/// Checks the values of one segment and builds its errors.
struct Checker<'a> {
    file: &'a Path,
    index: usize,
    kind: SegmentKind,
}

impl Checker<'_> {
    fn fail(&self, field: &str, reason: String) -> MissionError {
        MissionError::Invalid {
            file: self.file.to_path_buf(),
            place: Place { segment: Some(segment_ref(self.index, self.kind)), field: Some(field.into()) },
            reason,
        }
    }

    fn required(&self, field: &str, value: Option<f64>) -> Result<f64, MissionError> {
        value.ok_or_else(|| self.fail(field, format!("missing; {} segments need it", self.kind)))
    }

    /// A required, finite number.
    fn number(&self, field: &str, value: Option<f64>) -> Result<f64, MissionError> {
        let value = self.required(field, value)?;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.fail(field, format!("must be a finite number, got {value}")))
        }
    }

    /// `duration_s`: required, finite, above 0.
    fn duration(&self, value: Option<f64>) -> Result<f64, MissionError> {
        let duration_s = self.required("duration_s", value)?;
        if duration_s.is_finite() && duration_s > 0.0 {
            Ok(duration_s)
        } else {
            Err(self.fail("duration_s", format!("must be a finite number above 0, got {duration_s}")))
        }
    }

    /// `height_m`: required, finite, from 0 to [`MAX_HEIGHT_M`].
    fn height(&self, value: Option<f64>) -> Result<f64, MissionError> {
        let height_m = self.number("height_m", value)?;
        if height_m < 0.0 {
            Err(self.fail("height_m", format!("must be at least 0, got {height_m}")))
        } else if height_m > MAX_HEIGHT_M {
            Err(self.fail("height_m", format!("must be at most {MAX_HEIGHT_M} m, got {height_m}")))
        } else {
            Ok(height_m)
        }
    }

    /// A `land` segment's `height_m`: optional (0), finite, from
    /// -[`MAX_LAND_BELOW_REST_M`] to 0.
    fn landing_height(&self, value: Option<f64>) -> Result<f64, MissionError> {
        let Some(height_m) = value else { return Ok(0.0) };
        let height_m = self.number("height_m", Some(height_m))?;
        if (-MAX_LAND_BELOW_REST_M..=0.0).contains(&height_m) {
            Ok(height_m)
        } else {
            Err(self.fail(
                "height_m",
                format!("must be from -{MAX_LAND_BELOW_REST_M} to 0 m (0 is the resting pose), got {height_m}"),
            ))
        }
    }
}

/// The segment and key of `text` that the byte range `span` (from a toml
/// error) falls in; empty if it is in neither or `text` is not valid TOML.
fn place_in(text: &str, span: Range<usize>) -> Place {
    let Ok(root) = toml::de::DeTable::parse(text) else {
        return Place::default();
    };
    let at = span.start;
    let key_at = |table: &toml::de::DeTable<'_>| {
        table
            .iter()
            .find(|(key, value)| key.span().contains(&at) || value.span().contains(&at))
            .map(|(key, _)| key.get_ref().to_string())
    };
    let top = key_at(root.get_ref());
    if top.as_ref().is_some_and(|key| key != "segment") {
        return Place { segment: None, field: top };
    }
    // A `[[segment]]` table's span covers only its header: the error is in
    // the last segment that starts before it.
    let segments = root.get_ref().get("segment").and_then(|s| s.get_ref().as_array());
    let inside = segments
        .and_then(|segments| segments.iter().enumerate().rev().find(|(_, s)| s.span().start <= at))
        .and_then(|(index, s)| Some((index, s.get_ref().as_table()?)));
    match inside {
        Some((index, table)) => Place {
            segment: Some(SegmentRef {
                index,
                kind: table.get("kind").and_then(|k| k.get_ref().as_str()).map(str::to_string),
            }),
            field: key_at(table),
        },
        None => Place { segment: None, field: top },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/missions");

    fn shipped(name: &str) -> Mission {
        Mission::load(Path::new(DIR).join(name)).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The message of parsing `text` as `missions/bad.toml`, which must fail.
    fn error_of(text: &str) -> String {
        Mission::from_toml(text, "missions/bad.toml").expect_err("the mission is invalid").to_string()
    }

    fn assert_names(message: &str, parts: &[&str]) {
        for part in parts {
            assert!(message.contains(part), "`{part}` missing from:\n{message}");
        }
    }

    const TWO_SEGMENTS: &str = "\
name = \"two\"
[[segment]]
kind = \"idle\"
duration_s = 2
[[segment]]
kind = \"takeoff\"
height_m = 0.05
duration_s = 15.0
";

    #[test]
    fn every_shipped_mission_parses() {
        let mut names: Vec<_> = std::fs::read_dir(DIR)
            .expect("deploy/missions exists")
            .map(|entry| entry.expect("readable entry").file_name().into_string().expect("utf-8 name"))
            .filter(|name| name.ends_with(".toml"))
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "box.toml",
                "crossing-east.toml",
                "crossing-north.toml",
                "crossing-south.toml",
                "crossing-west.toml",
                "downwash-above.toml",
                "downwash-below.toml",
                "downwash-cross-east.toml",
                "downwash-cross-west.toml",
                "ground-effect-cycles.toml",
                "ground-effect-short.toml",
                "hover-half-metre.toml",
                "model-lab-excitation.toml",
                "model-lab-hover.toml"
            ]
        );
        for name in &names {
            let mission = shipped(name);
            assert!(mission.duration_s() > 0.0, "{name}");
            assert!(mission.name().is_some(), "{name} has a name");
        }
    }

    /// The thesis experiment: idle 2 s, then `cycles` x (take-off to 3 cm for
    /// 15 s, land 1 mm into the floor for 15 s).
    fn assert_ground_effect_cycles(mission: &Mission, cycles: usize) {
        let landing_m = -0.001;
        let segments = mission.segments();
        assert_eq!(segments[0], Segment { action: Action::Idle, duration_s: 2.0 });
        assert_eq!(segments.len(), 1 + 2 * cycles);
        for pair in segments[1..].chunks(2) {
            assert_eq!(pair[0], Segment { action: Action::Takeoff { height_m: 0.03 }, duration_s: 15.0 });
            assert_eq!(pair[1], Segment { action: Action::Land { height_m: landing_m }, duration_s: 15.0 });
        }
        assert_eq!(mission.duration_s(), 2.0 + 30.0 * cycles as f64);
    }

    #[test]
    fn ground_effect_missions_are_the_thesis_experiment() {
        let full = shipped("ground-effect-cycles.toml");
        let cycles = (full.segments().len() - 1) / 2;
        assert!(cycles >= 5, "{cycles} cycles");
        assert_ground_effect_cycles(&full, cycles);
        assert_ground_effect_cycles(&shipped("ground-effect-short.toml"), 2);
    }

    #[test]
    fn box_mission_moves_sideways_in_the_air_and_lands() {
        let mission = shipped("box.toml");
        let kinds: Vec<_> = mission.segments().iter().map(Segment::kind).collect();
        assert_eq!(kinds.iter().filter(|k| **k == SegmentKind::Goto).count(), 4);
        assert_eq!(kinds[1], SegmentKind::Takeoff);
        assert_eq!(kinds.last(), Some(&SegmentKind::Land));
        let lateral = mission.segments().iter().any(|s| matches!(s.action, Action::Goto { x_m, .. } if x_m != 0.0));
        assert!(lateral);
    }

    #[test]
    fn parses_every_kind_and_field() {
        let text = "\
[[segment]]
kind = \"idle\"
duration_s = 1
[[segment]]
kind = \"takeoff\"
height_m = 0.5
duration_s = 2
[[segment]]
kind = \"hold\"
duration_s = 3
[[segment]]
kind = \"goto\"
x_m = 1.5
y_m = -0.5
height_m = 1
duration_s = 4
[[segment]]
kind = \"goto\"
x_m = 0
y_m = 0
height_m = 0.5
yaw_rad = 1.25
duration_s = 5
[[segment]]
kind = \"land\"
duration_s = 6
[[segment]]
kind = \"land\"
height_m = -0.002
duration_s = 1
";
        let mission = Mission::from_toml(text, "inline.toml").unwrap();
        assert_eq!(mission.name(), None);
        assert_eq!(mission.duration_s(), 22.0);
        let actions: Vec<_> = mission.segments().iter().map(|s| s.action).collect();
        assert_eq!(
            actions,
            [
                Action::Idle,
                Action::Takeoff { height_m: 0.5 },
                Action::Hold,
                Action::Goto { x_m: 1.5, y_m: -0.5, height_m: 1.0, yaw_rad: None },
                Action::Goto { x_m: 0.0, y_m: 0.0, height_m: 0.5, yaw_rad: Some(1.25) },
                Action::Land { height_m: 0.0 },
                Action::Land { height_m: -0.002 },
            ]
        );
        let two = Mission::from_toml(TWO_SEGMENTS, "two.toml").unwrap();
        assert_eq!(two.name(), Some("two"));
    }

    #[test]
    fn negative_duration_names_file_segment_and_field() {
        let message = error_of(&TWO_SEGMENTS.replace("duration_s = 15.0", "duration_s = -1.5"));
        assert_eq!(
            message,
            "missions/bad.toml: segment[1] (takeoff): duration_s: must be a finite number above 0, got -1.5"
        );
    }

    #[test]
    fn non_finite_values_are_refused() {
        let message = error_of(&TWO_SEGMENTS.replace("duration_s = 15.0", "duration_s = inf"));
        assert_names(&message, &["segment[1] (takeoff): duration_s: ", "got inf"]);
        let message = error_of(&TWO_SEGMENTS.replace("height_m = 0.05", "height_m = nan"));
        assert_names(&message, &["segment[1] (takeoff): height_m: must be a finite number, got NaN"]);
    }

    #[test]
    fn heights_must_be_between_ground_and_ceiling() {
        let message = error_of(&TWO_SEGMENTS.replace("height_m = 0.05", "height_m = -0.1"));
        assert_eq!(message, "missions/bad.toml: segment[1] (takeoff): height_m: must be at least 0, got -0.1");
        let message = error_of(&TWO_SEGMENTS.replace("height_m = 0.05", "height_m = 12.0"));
        assert_eq!(message, "missions/bad.toml: segment[1] (takeoff): height_m: must be at most 10 m, got 12");
        let landing =
            |height: &str| format!("{TWO_SEGMENTS}[[segment]]\nkind = \"land\"\nheight_m = {height}\nduration_s = 1\n");
        for height in ["0.001", "-0.02"] {
            assert_eq!(
                error_of(&landing(height)),
                format!(
                    "missions/bad.toml: segment[2] (land): height_m: must be from -0.01 to 0 m (0 is the resting \
                     pose), got {height}"
                )
            );
        }
        assert_names(&error_of(&landing("nan")), &["segment[2] (land): height_m: must be a finite number, got NaN"]);
    }

    #[test]
    fn unknown_kind_keeps_the_parser_message() {
        let message = error_of(&TWO_SEGMENTS.replace("\"takeoff\"", "\"hover\""));
        assert_names(
            &message,
            &["missions/bad.toml: segment[1] (hover): kind: ", "line 6", "unknown variant `hover`", "`takeoff`"],
        );
    }

    #[test]
    fn unknown_field_keeps_the_parser_message() {
        let message = error_of(&TWO_SEGMENTS.replace("height_m", "heigth_m"));
        assert_names(
            &message,
            &["missions/bad.toml: segment[1] (takeoff): heigth_m: ", "line 7", "unknown field `heigth_m`"],
        );
        let message = error_of(&format!("nmae = \"x\"\n{TWO_SEGMENTS}"));
        assert_names(&message, &["missions/bad.toml: nmae: ", "line 1", "unknown field `nmae`"]);
    }

    #[test]
    fn field_of_another_kind_is_refused() {
        let message = error_of(&TWO_SEGMENTS.replace("duration_s = 2", "duration_s = 2\nheight_m = 1"));
        assert_eq!(
            message,
            "missions/bad.toml: segment[0] (idle): height_m: not a field of idle segments, which take duration_s"
        );
    }

    #[test]
    fn wrong_type_keeps_the_parser_message() {
        let message = error_of(&TWO_SEGMENTS.replace("height_m = 0.05", "height_m = \"high\""));
        assert_names(
            &message,
            &["missions/bad.toml: segment[1] (takeoff): height_m: ", "line 7", "invalid type: string \"high\""],
        );
        let message = error_of(&TWO_SEGMENTS.replace("\"idle\"", "3"));
        assert_names(&message, &["missions/bad.toml: segment[0]: kind: ", "line 3"]);
    }

    #[test]
    fn missing_fields_are_named() {
        let message = error_of(&TWO_SEGMENTS.replace("duration_s = 15.0\n", ""));
        assert_eq!(message, "missions/bad.toml: segment[1] (takeoff): duration_s: missing; takeoff segments need it");
        let message = error_of(&TWO_SEGMENTS.replace("kind = \"takeoff\"\n", ""));
        assert_names(&message, &["missions/bad.toml: segment[1]: ", "missing field `kind`"]);
    }

    #[test]
    fn empty_mission_is_refused() {
        for text in ["", "name = \"nothing\"\n", "segment = []\n"] {
            let message = error_of(text);
            assert_eq!(message, "missions/bad.toml: segment: a mission needs 1 to 10000 [[segment]] tables, found 0");
        }
    }

    #[test]
    fn syntax_errors_keep_the_parser_message_and_file() {
        let message = error_of("[[segment]]\nkind = \"idle\nduration_s = 1\n");
        assert_names(&message, &["missions/bad.toml: TOML parse error at line 2"]);
    }

    #[test]
    fn idle_in_the_air_is_refused() {
        let text = format!("{TWO_SEGMENTS}[[segment]]\nkind = \"hold\"\nduration_s = 1\n[[segment]]\nkind = \"idle\"\nduration_s = 1\n");
        assert_eq!(
            error_of(&text),
            "missions/bad.toml: segment[3] (idle): kind: idle stops the motors, but the vehicle is still in the air \
             (segment[1] (takeoff) took it up); land first"
        );
    }

    #[test]
    fn unreadable_file_names_it() {
        let message = Mission::load("/nonexistent/mission.toml").unwrap_err().to_string();
        assert_names(&message, &["/nonexistent/mission.toml: cannot read: "]);
    }
}
