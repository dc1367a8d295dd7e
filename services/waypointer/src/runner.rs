//! The mission runner: which position command holds at a time since the
//! mission started, plus the two events that override the plan (land now,
//! emergency stop). Time is an argument, never read from a clock, so the
//! runner behaves the same in lockstep and in the 50 Hz process.

use ipc_types::{FlightPhase, PositionCommand, SampleHeader};

use crate::mission::{Action, Mission, Segment, SegmentKind, MAX_SEGMENTS};

/// Segment id of the commands after [`MissionRunner::land_now`].
pub const LAND_NOW_SEGMENT_ID: u32 = u32::MAX - 1;

/// Segment id of the commands after [`MissionRunner::emergency_stop`].
pub const EMERGENCY_STOP_SEGMENT_ID: u32 = u32::MAX;

// Segment indices must stay clear of the reserved ids.
const _: () = assert!(MAX_SEGMENTS < LAND_NOW_SEGMENT_ID as usize);

/// How long a land-now command descends before it reports
/// [`FlightPhase::OnGround`], s.
pub const DEFAULT_LAND_NOW_DURATION_S: f64 = 10.0;

/// Where the vehicle stands when the mission starts (world ENU, finite values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartPose {
    /// World x (east), m.
    pub x_m: f64,
    /// World y (north), m.
    pub y_m: f64,
    /// Yaw about world z, rad.
    pub yaw_rad: f64,
    /// World z of the vehicle's pose when it rests on the floor, m; height 0 of the mission.
    pub ground_z_m: f64,
}

/// One position command without its header.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Commanded position, world ENU, m (z = ground z + height).
    pub position_m: [f64; 3],
    /// Commanded yaw about world z, rad.
    pub yaw_rad: f64,
    /// The segment's index, or [`LAND_NOW_SEGMENT_ID`] / [`EMERGENCY_STOP_SEGMENT_ID`].
    pub segment_id: u32,
    /// The flight phase reported with it.
    pub phase: FlightPhase,
}

impl Setpoint {
    /// The bus command: this setpoint stamped with `header`, zero velocity
    /// feed-forward (every command is a step).
    pub fn to_command(self, header: SampleHeader) -> PositionCommand {
        PositionCommand::new(header, self.position_m, self.yaw_rad, [0.0; 3], self.segment_id, self.phase)
    }

    /// The same place and yaw on the ground, with another id and phase.
    fn grounded(self, ground_z_m: f64, segment_id: u32, phase: FlightPhase) -> Self {
        let [x, y, _] = self.position_m;
        Self { position_m: [x, y, ground_z_m], yaw_rad: self.yaw_rad, segment_id, phase }
    }
}

/// One segment placed in time, with the setpoint it commands throughout:
/// what an experiment needs to slice a flight into take-offs and landings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// The segment's index in the mission (its id).
    pub index: usize,
    /// The segment's kind.
    pub kind: SegmentKind,
    /// Start, s since the mission start (inclusive).
    pub start_s: f64,
    /// End, s since the mission start (exclusive).
    pub end_s: f64,
    /// What is commanded from `start_s` to `end_s`.
    pub setpoint: Setpoint,
}

/// A land-now event: from `since_s` on, the ground under `setpoint`.
#[derive(Debug, Clone, Copy)]
struct LandNow {
    since_s: f64,
    setpoint: Setpoint,
}

/// Turns a [`Mission`] into position commands at given times.
///
/// Segment `i` covers `[start_s, end_s)` of [`Section`] `i`; a time before 0
/// counts as the start. After the last segment the runner keeps its end
/// position: [`FlightPhase::OnGround`] after a landing, the idle phase after
/// an idle (the motors stay off), else [`FlightPhase::Holding`].
#[derive(Debug, Clone)]
pub struct MissionRunner {
    mission: Mission,
    sections: Vec<Section>,
    after_end: Setpoint,
    ground_z_m: f64,
    land_now_duration_s: f64,
    land_now: Option<LandNow>,
    stopped: Option<Setpoint>,
    last: Setpoint,
}

impl MissionRunner {
    /// A runner for `mission` starting from `start`, with the default
    /// land-now duration ([`DEFAULT_LAND_NOW_DURATION_S`]).
    pub fn new(mission: Mission, start: StartPose) -> Self {
        let sections = plan(mission.segments(), start);
        let last = sections.last().expect("a validated mission has a segment");
        let after_end = Setpoint {
            phase: match last.kind {
                SegmentKind::Land => FlightPhase::OnGround,
                SegmentKind::Idle => last.setpoint.phase,
                SegmentKind::Takeoff | SegmentKind::Hold | SegmentKind::Goto => FlightPhase::Holding,
            },
            ..last.setpoint
        };
        Self {
            mission,
            sections,
            after_end,
            ground_z_m: start.ground_z_m,
            land_now_duration_s: DEFAULT_LAND_NOW_DURATION_S,
            land_now: None,
            stopped: None,
            last: Setpoint {
                position_m: [start.x_m, start.y_m, start.ground_z_m],
                yaw_rad: start.yaw_rad,
                segment_id: 0,
                phase: FlightPhase::Idle,
            },
        }
    }

    /// The same runner with a land-now descent of `duration_s` seconds.
    ///
    /// # Panics
    /// If `duration_s` is not a finite number above 0.
    pub fn with_land_now_duration_s(mut self, duration_s: f64) -> Self {
        assert!(duration_s.is_finite() && duration_s > 0.0, "land-now duration must be finite and above 0 s");
        self.land_now_duration_s = duration_s;
        self
    }

    /// The command at `t_s` seconds since the mission start, stamped with
    /// `header`. Remembers its position for [`Self::emergency_stop`].
    pub fn command_at(&mut self, t_s: f64, header: SampleHeader) -> PositionCommand {
        self.last = self.setpoint_at(t_s);
        self.last.to_command(header)
    }

    /// What is commanded at `t_s` seconds since the mission start: a pure
    /// function of `t_s` and the events so far.
    pub fn setpoint_at(&self, t_s: f64) -> Setpoint {
        if let Some(stopped) = self.stopped {
            return stopped;
        }
        match self.land_now {
            Some(land) if t_s >= land.since_s => {
                let landed = t_s - land.since_s >= self.land_now_duration_s;
                Setpoint { phase: if landed { FlightPhase::OnGround } else { FlightPhase::Landing }, ..land.setpoint }
            }
            _ => self.section_at(t_s).map_or(self.after_end, |section| section.setpoint),
        }
    }

    /// True once nothing is left to fly at `t_s` (s since the mission start):
    /// after the last segment, after a land-now descent, or after an emergency stop.
    pub fn is_finished(&self, t_s: f64) -> bool {
        match (self.stopped, self.land_now) {
            (Some(_), _) => true,
            (None, Some(land)) => t_s - land.since_s >= self.land_now_duration_s,
            (None, None) => self.section_at(t_s).is_none(),
        }
    }

    /// The mission segment planned at `t_s` (s since the mission start) and
    /// its index; `None` after the last one. Events do not change the plan.
    pub fn segment_at(&self, t_s: f64) -> Option<(usize, &Segment)> {
        self.section_at(t_s).map(|section| (section.index, &self.mission.segments()[section.index]))
    }

    /// Every segment placed in time, in order: slice a flight with these.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// From `t_s` (s since the mission start) on, command the ground under
    /// the vehicle's measured horizontal position `vehicle_xy_m` (world x, y,
    /// m; the position planned at `t_s` when no pose is known):
    /// [`FlightPhase::Landing`] for the land-now duration, then
    /// [`FlightPhase::OnGround`]; segment id [`LAND_NOW_SEGMENT_ID`]. A second
    /// call, or one after an emergency stop, changes nothing.
    pub fn land_now(&mut self, t_s: f64, vehicle_xy_m: Option<[f64; 2]>) {
        if self.land_now.is_none() && self.stopped.is_none() {
            let mut setpoint =
                self.setpoint_at(t_s).grounded(self.ground_z_m, LAND_NOW_SEGMENT_ID, FlightPhase::Landing);
            if let Some([x, y]) = vehicle_xy_m {
                setpoint.position_m[..2].copy_from_slice(&[x, y]);
            }
            self.land_now = Some(LandNow { since_s: t_s, setpoint });
        }
    }

    /// From now on and for ever, [`FlightPhase::Idle`] (the controller cuts
    /// the motors) on the ground under the last command's position
    /// (the start position if nothing was commanded yet); segment id
    /// [`EMERGENCY_STOP_SEGMENT_ID`].
    pub fn emergency_stop(&mut self) {
        if self.stopped.is_none() {
            self.stopped = Some(self.last.grounded(self.ground_z_m, EMERGENCY_STOP_SEGMENT_ID, FlightPhase::Idle));
        }
    }

    fn section_at(&self, t_s: f64) -> Option<&Section> {
        self.sections.get(self.sections.partition_point(|section| section.end_s <= t_s))
    }
}

/// Places the segments in time and works out each one's setpoint: every
/// segment starts from where the one before it left the command.
fn plan(segments: &[Segment], start: StartPose) -> Vec<Section> {
    let ground = |height_m: f64| start.ground_z_m + height_m;
    let mut position_m = [start.x_m, start.y_m, ground(0.0)];
    let mut yaw_rad = start.yaw_rad;
    let mut landed_before = false;
    let mut start_s = 0.0;
    let mut sections = Vec::with_capacity(segments.len());
    for (index, segment) in segments.iter().enumerate() {
        let phase = match segment.action {
            Action::Idle => {
                position_m[2] = ground(0.0);
                if landed_before {
                    FlightPhase::OnGround
                } else {
                    FlightPhase::Idle
                }
            }
            Action::Takeoff { height_m } => {
                position_m[2] = ground(height_m);
                FlightPhase::TakingOff
            }
            Action::Hold => FlightPhase::Holding,
            Action::Goto { x_m, y_m, height_m, yaw_rad: yaw } => {
                position_m = [x_m, y_m, ground(height_m)];
                yaw_rad = yaw.unwrap_or(yaw_rad);
                FlightPhase::Moving
            }
            Action::Land { height_m } => {
                position_m[2] = ground(height_m);
                landed_before = true;
                FlightPhase::Landing
            }
        };
        let end_s = start_s + segment.duration_s;
        let segment_id = index as u32; // below the reserved ids: see `MAX_SEGMENTS`
        sections.push(Section {
            index,
            kind: segment.kind(),
            start_s,
            end_s,
            setpoint: Setpoint { position_m, yaw_rad, segment_id, phase },
        });
        start_s = end_s;
    }
    sections
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;

    /// Ground z of the thesis vehicle at rest: its centre of mass 15 mm above the floor.
    const G: f64 = 0.015;
    const START: StartPose = StartPose { x_m: 0.3, y_m: -0.2, yaw_rad: 0.5, ground_z_m: G };

    fn runner(mission: &str, start: StartPose) -> MissionRunner {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/missions/").to_string() + mission;
        MissionRunner::new(Mission::load(file).unwrap_or_else(|e| panic!("{e}")), start)
    }

    fn inline(text: &str) -> MissionRunner {
        MissionRunner::new(Mission::from_toml(text, "inline.toml").unwrap_or_else(|e| panic!("{e}")), START)
    }

    fn at(position_m: [f64; 3], yaw_rad: f64, segment_id: u32, phase: FlightPhase) -> Setpoint {
        Setpoint { position_m, yaw_rad, segment_id, phase }
    }

    #[test]
    fn ground_effect_cycles_step_between_ground_and_three_centimetres() {
        let runner = runner("ground-effect-short.toml", START);
        let ground = at([0.3, -0.2, G], 0.5, 0, FlightPhase::Idle);
        let up = |id| at([0.3, -0.2, G + 0.03], 0.5, id, FlightPhase::TakingOff);
        // Each landing aims 1 mm into the floor (see the mission file), and
        // the command stays there once the mission is over.
        let floor = G - 0.001;
        let down = |id| at([0.3, -0.2, floor], 0.5, id, FlightPhase::Landing);
        for (t_s, expected) in [
            (-1.0, ground),
            (0.0, ground),
            (1.999, ground),
            (2.0, up(1)),
            (16.999, up(1)),
            (17.0, down(2)),
            (32.0, up(3)),
            (46.9, up(3)),
            (47.0, down(4)),
            (61.999, down(4)),
            (62.0, at([0.3, -0.2, floor], 0.5, 4, FlightPhase::OnGround)),
            (1e6, at([0.3, -0.2, floor], 0.5, 4, FlightPhase::OnGround)),
        ] {
            assert_eq!(runner.setpoint_at(t_s), expected, "t = {t_s} s");
        }
        assert!(!runner.is_finished(61.999));
        assert!(runner.is_finished(62.0));
    }

    #[test]
    fn command_is_the_setpoint_with_header_and_no_feed_forward() {
        let mut runner = runner("ground-effect-short.toml", START);
        let header = SampleHeader::new(2_500_000_000, 7);
        let command = runner.command_at(2.5, header);
        assert_eq!(command.header, header);
        assert_eq!(command.position_m, [0.3, -0.2, G + 0.03]);
        assert_eq!(command.yaw_rad, 0.5);
        assert_eq!(command.velocity_ff_mps, [0.0; 3]);
        assert_eq!(command.segment_id, 1);
        assert_eq!(command.phase(), Ok(FlightPhase::TakingOff));
    }

    #[test]
    fn sections_slice_the_thesis_experiment() {
        let runner = runner("ground-effect-short.toml", START);
        let slices: Vec<_> = runner.sections().iter().map(|s| (s.start_s, s.end_s, s.index, s.kind)).collect();
        assert_eq!(
            slices,
            [
                (0.0, 2.0, 0, SegmentKind::Idle),
                (2.0, 17.0, 1, SegmentKind::Takeoff),
                (17.0, 32.0, 2, SegmentKind::Land),
                (32.0, 47.0, 3, SegmentKind::Takeoff),
                (47.0, 62.0, 4, SegmentKind::Land),
            ]
        );
        assert_eq!(runner.sections()[3].setpoint, at([0.3, -0.2, G + 0.03], 0.5, 3, FlightPhase::TakingOff));
    }

    #[test]
    fn box_flies_world_points_above_the_ground() {
        for ground_z_m in [G, -0.3] {
            let runner = runner("box.toml", StartPose { ground_z_m, ..START });
            let up = ground_z_m + 0.5;
            for (t_s, expected) in [
                (1.0, at([0.3, -0.2, ground_z_m], 0.5, 0, FlightPhase::Idle)),
                (2.0, at([0.3, -0.2, up], 0.5, 1, FlightPhase::TakingOff)),
                (10.0, at([0.5, 0.0, up], 0.5, 2, FlightPhase::Moving)),
                (15.0, at([0.5, 0.5, up], FRAC_PI_2, 3, FlightPhase::Moving)),
                (20.0, at([0.0, 0.5, up], FRAC_PI_2, 4, FlightPhase::Moving)),
                (25.0, at([0.0, 0.0, up], 0.0, 5, FlightPhase::Moving)),
                (30.0, at([0.0, 0.0, up], 0.0, 6, FlightPhase::Holding)),
                (33.0, at([0.0, 0.0, ground_z_m], 0.0, 7, FlightPhase::Landing)),
                (43.0, at([0.0, 0.0, ground_z_m], 0.0, 7, FlightPhase::OnGround)),
            ] {
                assert_eq!(runner.setpoint_at(t_s), expected, "t = {t_s} s, ground z {ground_z_m} m");
            }
        }
    }

    #[test]
    fn idle_after_a_landing_is_on_ground_and_stays_so_after_the_end() {
        let runner = inline(
            "[[segment]]\nkind = \"idle\"\nduration_s = 1\n[[segment]]\nkind = \"takeoff\"\nheight_m = 1\nduration_s = 1\n\
             [[segment]]\nkind = \"land\"\nduration_s = 1\n[[segment]]\nkind = \"idle\"\nduration_s = 1\n",
        );
        let phases: Vec<_> = [0.5, 1.5, 2.5, 3.5, 4.5].map(|t| runner.setpoint_at(t).phase).to_vec();
        use FlightPhase::*;
        assert_eq!(phases, [Idle, TakingOff, Landing, OnGround, OnGround]);
        assert_eq!(inline("[[segment]]\nkind = \"idle\"\nduration_s = 1\n").setpoint_at(2.0).phase, Idle);
    }

    #[test]
    fn after_a_flying_segment_the_runner_holds_its_end_state() {
        let runner = inline("[[segment]]\nkind = \"takeoff\"\nheight_m = 0.4\nduration_s = 3\n");
        assert_eq!(runner.setpoint_at(3.0), at([0.3, -0.2, G + 0.4], 0.5, 0, FlightPhase::Holding));
        assert!(runner.is_finished(3.0));
    }

    #[test]
    fn land_now_descends_where_the_vehicle_is_then_reports_on_ground() {
        let mut vehicle_elsewhere = runner("box.toml", START);
        vehicle_elsewhere.land_now(17.0, Some([0.42, 0.61]));
        assert_eq!(vehicle_elsewhere.setpoint_at(17.0).position_m, [0.42, 0.61, G], "under the vehicle, not the plan");
        let mut runner = runner("box.toml", START);
        runner.land_now(17.0, None);
        let landing = at([0.5, 0.5, G], FRAC_PI_2, LAND_NOW_SEGMENT_ID, FlightPhase::Landing);
        assert_eq!(runner.setpoint_at(16.9).segment_id, 3, "before the event the plan holds");
        assert_eq!(runner.setpoint_at(17.0), landing);
        assert_eq!(runner.setpoint_at(26.999), landing);
        assert_eq!(runner.setpoint_at(27.0), Setpoint { phase: FlightPhase::OnGround, ..landing });
        assert!(!runner.is_finished(26.999));
        assert!(runner.is_finished(27.0));
        runner.land_now(30.0, None);
        assert_eq!(
            runner.setpoint_at(30.0),
            Setpoint { phase: FlightPhase::OnGround, ..landing },
            "second call ignored"
        );
        assert_eq!(runner.segment_at(20.0).map(|(index, _)| index), Some(4), "the plan is unchanged");
    }

    #[test]
    fn land_now_duration_can_be_set() {
        let mut runner = runner("ground-effect-short.toml", START).with_land_now_duration_s(3.0);
        runner.land_now(5.0, None);
        assert_eq!(runner.setpoint_at(7.9).phase, FlightPhase::Landing);
        assert_eq!(runner.setpoint_at(8.0), at([0.3, -0.2, G], 0.5, LAND_NOW_SEGMENT_ID, FlightPhase::OnGround));
    }

    #[test]
    fn emergency_stop_idles_on_the_ground_under_the_last_command_for_ever() {
        let mut runner = runner("box.toml", START);
        runner.command_at(17.0, SampleHeader::new(0, 0));
        runner.emergency_stop();
        let stopped = at([0.5, 0.5, G], FRAC_PI_2, EMERGENCY_STOP_SEGMENT_ID, FlightPhase::Idle);
        for t_s in [0.0, 17.0, 30.0, 1e6] {
            assert_eq!(runner.setpoint_at(t_s), stopped, "t = {t_s} s");
            assert!(runner.is_finished(t_s));
        }
        runner.land_now(40.0, None);
        assert_eq!(runner.command_at(40.0, SampleHeader::new(0, 1)).phase(), Ok(FlightPhase::Idle));
        assert_eq!(runner.setpoint_at(40.0), stopped, "land-now after a stop is ignored");
    }

    #[test]
    fn emergency_stop_before_any_command_stops_at_the_start() {
        let mut runner = runner("box.toml", START);
        runner.emergency_stop();
        assert_eq!(runner.setpoint_at(12.0), at([0.3, -0.2, G], 0.5, EMERGENCY_STOP_SEGMENT_ID, FlightPhase::Idle));
    }

    #[test]
    fn emergency_stop_overrides_land_now() {
        let mut runner = runner("ground-effect-short.toml", START);
        runner.land_now(5.0, None);
        runner.command_at(6.0, SampleHeader::new(0, 0));
        runner.emergency_stop();
        assert_eq!(runner.setpoint_at(6.0), at([0.3, -0.2, G], 0.5, EMERGENCY_STOP_SEGMENT_ID, FlightPhase::Idle));
    }

    #[test]
    fn segment_at_follows_the_plan() {
        let runner = runner("ground-effect-short.toml", START);
        let found = |t_s| runner.segment_at(t_s).map(|(index, segment)| (index, segment.kind()));
        assert_eq!(found(-1.0), Some((0, SegmentKind::Idle)));
        assert_eq!(found(2.0), Some((1, SegmentKind::Takeoff)));
        assert_eq!(found(61.9), Some((4, SegmentKind::Land)));
        assert_eq!(found(62.0), None);
        let (_, takeoff) = runner.segment_at(40.0).expect("inside the mission");
        assert_eq!(takeoff.action, Action::Takeoff { height_m: 0.03 });
    }

    #[test]
    #[should_panic(expected = "land-now duration")]
    fn land_now_duration_must_be_positive() {
        let _ = runner("box.toml", START).with_land_now_duration_s(0.0);
    }
}
