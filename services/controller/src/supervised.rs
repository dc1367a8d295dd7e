//! The position controller under the failsafe supervisor: what both the
//! controller process and the lockstep harness run. Every pose passes the
//! pose gate; every tick the supervisor decides from the pose and command
//! ages (measured on the samples' own timestamps), the operator's requests,
//! the fence and the process inputs, and the action decides what is flown:
//! the mission, a hold or a landing where the vehicle is, the blind descent,
//! or motors off.

use failsafe::{
    descent_floor_m, landing_spot_clear, level_path_clear, sidestep, Action, Decision, FenceState, Geofence, Inputs,
    OperatorRequest, SeparationState, Supervisor,
};
use ipc_types::{FailsafeState, FlightPhase, Payload, Pose, PositionCommand, SampleHeader};
use vehicle::VehicleParams;

use crate::config::ControllerConfig;
use crate::pose_gate::{PoseGate, PoseVerdict};
use crate::position::{ControlOutput, ControllerChoice, PositionController};

/// A failsafe landing steps the command this far into the floor, m. The
/// altitude loop follows the reference model (eq 4.33), which nears its
/// target exponentially with a 1.3 s time constant: aimed 1 mm into the
/// floor, as the missions' 3 cm landings are, a landing from 0.5 m takes
/// about 6 s to touch; aimed 5 cm in, the vehicle crosses the floor at 91 %
/// of the step, about 2.6 s after it, still slower than 0.1 m/s.
pub const LAND_BELOW_FLOOR_M: f64 = 0.05;

/// What the supervisor hears from outside the controller in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalInputs {
    /// Age of the oldest newest heartbeat of the flight-critical processes, ns; `None` if none is watched.
    pub heartbeat_age_ns: Option<u64>,
    /// Whether the radio reports its link lost.
    pub link_lost: bool,
    /// Newest battery voltage, V.
    pub battery_v: Option<f64>,
    /// An operator request that arrived since the last tick.
    pub operator: Option<OperatorRequest>,
}

/// One supervised tick's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisedOutput {
    /// The setpoint and controller telemetry.
    pub control: ControlOutput,
    /// The supervisor's state, for the `failsafe` stream.
    pub failsafe: FailsafeState,
}

/// Where a hold or a landing goes: captured when its action began.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Target {
    since_ns: u64,
    /// World ENU, m. A landing whose column is barred moves x and y to a
    /// sidestep beside its neighbours.
    position_m: [f64; 3],
    yaw_rad: f64,
    /// The height a barred landing holds, m, world z: at most where the
    /// vehicle was when the bar stopped it, lower only if the bar falls (one
    /// rising under the vehicle holds it there instead of lifting it);
    /// cleared when the landing may go down again.
    wait_z_m: Option<f64>,
    /// A sidestep under way: the spot (world x and y, m) and the height it is
    /// flown at (m, world z, where it began: the path is level).
    sidestep: Option<([f64; 2], f64)>,
    /// Whether `position_m`'s x and y were checked as a place to land: where
    /// the action began (every landing goes down where it is, by the bar's
    /// rule) or a sidestep's spot on arrival; not where a sidestep was given
    /// up, which must pass [`landing_spot_clear`] first.
    spot_checked: bool,
}

/// A sidestep has arrived within this of its spot, m (half the margin it
/// keeps): the landing goes down from there.
const SIDESTEP_ARRIVED_M: f64 = failsafe::SIDESTEP_MARGIN_M / 2.0;

/// The supervised position controller.
#[derive(Debug, Clone)]
pub struct SupervisedController {
    law: PositionController,
    supervisor: Supervisor,
    gate: PoseGate,
    geofence: Option<Geofence>,
    newest_usable_pose_ns: Option<u64>,
    newest_pose_unusable: bool,
    target: Option<Target>,
    separation: Option<NeighbourWatch>,
    /// The newest position command with a known phase: one with an unknown
    /// phase byte is refused, and this one ages instead.
    mission: Option<PositionCommand>,
    /// The header of the newest refused command, so each is counted once.
    refused: Option<SampleHeader>,
    /// Commands refused for an unknown phase since the start.
    refused_commands: u64,
    /// Whether the law has put out a value that is not finite: it is not flown again.
    law_failed: bool,
}

/// How long a neighbour gone untracked still counts where it was last seen,
/// s: one that lost its pose is in its blind descent (down, level) or on the
/// floor, so the column over its last position stays barred.
const NEIGHBOUR_MEMORY_S: f64 = 10.0;

/// A neighbour as the failsafe judges it: its position (m, world ENU) and
/// whether it gives way to this vehicle at one height.
type Neighbour = ([f64; 3], bool);

/// The fleet's neighbours as the controller last saw them.
#[derive(Debug, Clone)]
struct NeighbourWatch {
    min_m: f64,
    /// Each neighbour's newest tracked, finite pose: capture time (ns) and position (m, world ENU).
    newest: Vec<Option<(u64, [f64; 3])>>,
    /// Whether each neighbour gives way to this vehicle at one height.
    gives_way: Vec<bool>,
}

impl SupervisedController {
    /// The controller of `choice` with `config` for `vehicle` resting at world
    /// height `ground_z_m` (m), inside `geofence` if one is given.
    pub fn new(
        config: ControllerConfig,
        choice: ControllerChoice,
        vehicle: &VehicleParams,
        ground_z_m: f64,
        geofence: Option<Geofence>,
    ) -> Self {
        Self {
            supervisor: Supervisor::new(config.failsafe),
            gate: PoseGate::new(config.pose_gate),
            law: PositionController::new(config, choice, vehicle, ground_z_m),
            geofence,
            newest_usable_pose_ns: None,
            newest_pose_unusable: false,
            target: None,
            separation: None,
            mission: None,
            refused: None,
            refused_commands: 0,
            law_failed: false,
        }
    }

    /// Position commands refused since the start for a phase byte that is no
    /// [`FlightPhase`].
    pub fn refused_commands(&self) -> u64 {
        self.refused_commands
    }

    /// Takes `command` as the mission's newest unless its phase is unknown
    /// (then it is counted, warned about once, and the last good one ages on);
    /// returns the newest good one.
    fn accept(&mut self, command: Option<&PositionCommand>) -> Option<PositionCommand> {
        match command {
            Some(c) if c.phase().is_ok() => self.mission = Some(*c),
            Some(c) if self.refused != Some(c.header) => {
                self.refused = Some(c.header);
                self.refused_commands += 1;
                if self.refused_commands == 1 {
                    tracing::warn!(phase = c.phase, "position command refused: its phase byte is no flight phase");
                }
            }
            _ => {}
        }
        self.mission
    }

    /// Watches other vehicles of the fleet (fed by
    /// [`Self::observe_neighbour`]), each given as whether it gives way to
    /// this one at one height: one of them closer than `min_m` (m, between
    /// centres) raises the supervisor's separation breach.
    pub fn with_separation(mut self, min_m: f64, gives_way: Vec<bool>) -> Self {
        let newest = vec![None; gives_way.len()];
        self.separation = Some(NeighbourWatch { min_m, newest, gives_way });
        self
    }

    /// Notes neighbour `index`'s pose (of those given to
    /// [`Self::with_separation`]); untracked or non-finite poses are ignored,
    /// and a neighbour stays where it was last seen for
    /// [`NEIGHBOUR_MEMORY_S`] after its last usable pose.
    pub fn observe_neighbour(&mut self, index: usize, pose: &Pose) {
        let usable = pose.is_tracking_valid() && pose.position_m.iter().all(|c| c.is_finite());
        if let Some(slot) = self.separation.as_mut().and_then(|w| w.newest.get_mut(index)).filter(|_| usable) {
            *slot = Some((pose.header.timestamp_ns, pose.position_m));
        }
    }

    /// The neighbours that count at `now_ns` and the separation, m.
    fn neighbours(&self, now_ns: u64) -> Option<(Vec<Neighbour>, f64)> {
        let watch = self.separation.as_ref()?;
        let memory_ns = (NEIGHBOUR_MEMORY_S * 1e9) as u64;
        let remembered = watch.newest.iter().zip(&watch.gives_way).filter_map(|(newest, gives_way)| {
            newest.filter(|(t, _)| now_ns.saturating_sub(*t) <= memory_ns).map(|(_, p)| (p, *gives_way))
        });
        Some((remembered.collect(), watch.min_m))
    }

    /// Where the vehicle at `position` stands with its neighbours at `now_ns`.
    fn separation_state(&self, position: Option<[f64; 3]>, now_ns: u64) -> SeparationState {
        let (Some((neighbours, min_m)), Some(own)) = (self.neighbours(now_ns), position) else {
            return SeparationState::Clear;
        };
        SeparationState::of(own, neighbours, min_m)
    }

    /// The landing command stamped `header` from `position` toward `floor_z_m`
    /// (m, world z) for the landing `target`, which it updates. Never down
    /// onto a neighbour: while one is in the column below (within `min_m`
    /// horizontally), the vehicle looks for the nearest clear spot
    /// ([`sidestep`], inside the fence), flies level to it from where it is
    /// (spot and path checked again every tick) and goes down there; with no
    /// spot it waits, at most `min_m` over the neighbour. Never up: nothing
    /// it commands is above where it was when the bar stopped it.
    fn landing_command(
        &mut self,
        target: &mut Target,
        position: Option<[f64; 3]>,
        floor_z_m: f64,
        header: SampleHeader,
    ) -> PositionCommand {
        let [x, y, _] = target.position_m;
        let mut goal = [x, y, floor_z_m];
        if let (Some((neighbours, min_m)), Some(own)) = (self.neighbours(header.timestamp_ns), position) {
            let positions: Vec<[f64; 3]> = neighbours.into_iter().map(|(p, _)| p).collect();
            goal = self.barred_landing_goal(target, own, &positions, min_m, floor_z_m);
        }
        self.target = Some(*target);
        PositionCommand::new(header, goal, target.yaw_rad, [0.0; 3], 0, FlightPhase::Landing)
    }

    /// Where a landing from `own` toward `floor_z_m` goes with the
    /// `neighbours` (m, world ENU) and separation `min_m` (m): see
    /// [`Self::landing_command`].
    fn barred_landing_goal(
        &self,
        target: &mut Target,
        own: [f64; 3],
        neighbours: &[[f64; 3]],
        min_m: f64,
        floor_z_m: f64,
    ) -> [f64; 3] {
        let fence = self.geofence.as_ref();
        if let Some((spot, z)) = target.sidestep {
            let safe =
                landing_spot_clear(spot, neighbours, min_m, fence) && level_path_clear(own, spot, neighbours, min_m);
            let arrived = (own[0] - spot[0]).hypot(own[1] - spot[1]) <= SIDESTEP_ARRIVED_M;
            if safe && !arrived {
                return [spot[0], spot[1], z];
            }
            target.sidestep = None;
            if safe {
                target.position_m = [spot[0], spot[1], target.position_m[2]];
                target.spot_checked = true;
                target.wait_z_m = None;
            } else {
                // Given up where it is: hold there, level, until a spot is found or this one is clear.
                target.position_m = [own[0], own[1], target.position_m[2]];
                target.spot_checked = false;
                target.wait_z_m = Some(own[2].min(target.position_m[2]));
            }
        }
        let [x, y, began_z] = target.position_m;
        let bar = descent_floor_m(own, neighbours.iter().copied(), min_m);
        if bar.is_none() && (target.spot_checked || landing_spot_clear([x, y], neighbours, min_m, fence)) {
            target.spot_checked = true;
            target.wait_z_m = None;
            return [x, y, floor_z_m];
        }
        let latched = target.wait_z_m.unwrap_or(own[2].min(began_z));
        let wait = bar.map_or(latched, |b| latched.min(b)).max(floor_z_m);
        target.wait_z_m = Some(wait);
        match sidestep(own, neighbours, min_m, fence) {
            Some(spot) => {
                let level = own[2].min(began_z);
                target.sidestep = Some((spot, level));
                [spot[0], spot[1], level]
            }
            None => [x, y, wait],
        }
    }

    /// Feeds a motion-capture pose through the pose gate; only usable poses reach the law.
    pub fn observe_pose(&mut self, pose: &Pose) -> PoseVerdict {
        let verdict = self.gate.judge(pose);
        match verdict {
            PoseVerdict::Usable => {
                self.law.observe_pose(pose);
                self.newest_usable_pose_ns = Some(pose.header.timestamp_ns);
                self.newest_pose_unusable = false;
            }
            PoseVerdict::Untracked | PoseVerdict::Jump => self.newest_pose_unusable = true,
            PoseVerdict::Old => {}
        }
        verdict
    }

    /// The law itself (weights, ground state).
    pub fn law(&self) -> &PositionController {
        &self.law
    }

    /// The supervisor's current decision.
    pub fn decision(&self) -> Decision {
        self.supervisor.decision()
    }

    /// One control tick at `header.timestamp_ns` with the newest mission
    /// `command` (`None` before the first) and the outside inputs.
    pub fn update(
        &mut self,
        command: Option<&PositionCommand>,
        header: SampleHeader,
        external: &ExternalInputs,
    ) -> SupervisedOutput {
        let now = header.timestamp_ns;
        let limits = *self.supervisor.limits();
        let command = self.accept(command);
        let pose_age = self.newest_usable_pose_ns.map(|t| now.saturating_sub(t));
        let command_age = command.map(|c| now.saturating_sub(c.header.timestamp_ns));
        let position = self.law.pose().map(|p| p.position_m);
        let ground_z = self.law.ground_z_m();
        let fence = match (self.geofence, position) {
            (Some(fence), Some(p)) => fence.state(p, self.law.velocity()),
            _ => FenceState::Inside,
        };
        let grounding = command.is_some_and(|c| matches!(c.phase(), Ok(FlightPhase::Idle | FlightPhase::OnGround)));
        let mut inputs = Inputs {
            now_ns: now,
            airborne: !self.law.is_on_ground(),
            height_m: position.map_or(0.0, |p| p[2] - ground_z),
            vertical_speed_m_s: self.law.velocity()[2],
            pose_age_ns: pose_age,
            command_age_ns: command_age,
            heartbeat_age_ns: external.heartbeat_age_ns,
            link_lost: external.link_lost,
            battery_v: external.battery_v,
            fence,
            operator: external.operator,
            separation: self.separation_state(position, now),
            ground_command_in_flight: grounding && !self.law.measured_on_floor(),
            law_output_not_finite: self.law_failed,
            command_outside_fence: match (self.geofence, command) {
                (Some(fence), Some(c)) => !fence.contains(c.position_m),
                _ => false,
            },
        };
        let frozen = self.newest_pose_unusable || pose_age.is_none_or(|a| a as f64 * 1e-9 > limits.pose_freeze_after_s);
        self.law.set_adaptation_frozen(frozen);
        let mission = command.unwrap_or_default();
        let mut decision = self.supervisor.update(&inputs);
        let mut control = self.fly(&decision, &mission, position, header);
        if !control.setpoint.is_finite() {
            // The law failed: the blind descent from this tick on, inside the controller.
            tracing::error!(setpoint = ?control.setpoint, "the altitude law put out a value that is not finite");
            self.law_failed = true;
            inputs.law_output_not_finite = true;
            decision = self.supervisor.update(&Inputs { operator: None, ..inputs });
            control = self.fly(&decision, &mission, position, header);
        }
        let age_s = |age: Option<u64>| age.map_or(-1.0, |a| (a as f64 * 1e-9) as f32);
        let failsafe = FailsafeState {
            header,
            since_ns: decision.since_ns,
            rejected_poses: self.gate.rejected(),
            pose_age_s: age_s(pose_age),
            command_age_s: age_s(command_age),
            action: decision.action.as_u8(),
            reason: decision.reason.as_u8(),
            adaptation_frozen: u8::from(frozen),
        };
        SupervisedOutput { control, failsafe }
    }

    /// What `decision` flies this tick, with the `mission`'s newest good
    /// command and the vehicle at `position` (m, world ENU).
    fn fly(
        &mut self,
        decision: &Decision,
        mission: &PositionCommand,
        position: Option<[f64; 3]>,
        header: SampleHeader,
    ) -> ControlOutput {
        let now = header.timestamp_ns;
        let limits = *self.supervisor.limits();
        let pose_age = self.newest_usable_pose_ns.map(|t| now.saturating_sub(t));
        let mut target = self.target_for(decision, mission);
        match decision.action {
            Action::None => {
                // Never take off without a usable pose.
                let pose_usable = pose_age.is_some_and(|a| a as f64 * 1e-9 <= limits.pose_timeout_s);
                let grounded = self.law.is_on_ground() && !pose_usable;
                let flown = if grounded { with_phase(*mission, FlightPhase::Idle) } else { *mission };
                self.law.update(&flown, header)
            }
            Action::Hold => self.law.update(&hold_command(&target, header), header),
            Action::Land => {
                self.law.set_failsafe_landing(true);
                let floor_z_m = self.law.ground_z_m() - LAND_BELOW_FLOOR_M;
                let landing = self.landing_command(&mut target, position, floor_z_m, header);
                self.law.update(&landing, header)
            }
            Action::BlindDescent => {
                let fraction = decision.blind_thrust_fraction(now).expect("a blind descent has its plan");
                self.law.blind_descent(fraction, target.yaw_rad, header)
            }
            Action::MotorsOff | Action::EmergencyStop => self.law.cut_motors(target.yaw_rad, header),
        }
    }

    /// The hold or landing target of `decision`: where the vehicle was when
    /// its action began, with the mission's heading then.
    fn target_for(&mut self, decision: &Decision, mission: &PositionCommand) -> Target {
        match self.target {
            Some(target) if target.since_ns == decision.since_ns => target,
            _ => {
                let position_m = self.law.pose().map_or(mission.position_m, |p| p.position_m);
                let target = Target {
                    since_ns: decision.since_ns,
                    position_m,
                    yaw_rad: mission.yaw_rad,
                    wait_z_m: None,
                    sidestep: None,
                    spot_checked: true,
                };
                self.target = Some(target);
                target
            }
        }
    }
}

/// Hold `target`'s position and heading.
fn hold_command(target: &Target, header: SampleHeader) -> PositionCommand {
    PositionCommand::new(header, target.position_m, target.yaw_rad, [0.0; 3], 0, FlightPhase::Holding)
}

/// `command` with another phase.
fn with_phase(command: PositionCommand, phase: FlightPhase) -> PositionCommand {
    PositionCommand { phase: phase.as_u8(), ..command }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_plant::contact::ContactState;
    use sim_plant::lockstep::{Simulation, Start};
    use sim_plant::plant_file::PlantConfig;
    use sim_plant::sensors::MocapSample;

    /// What becomes of a motion-capture frame during the fault.
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Fate {
        /// Delivered as measured.
        Deliver,
        /// Never delivered (motion capture frozen or dead).
        Drop,
        /// Delivered 1 m higher than measured.
        JumpUp,
        /// Delivered, but the waypointer dies at the fault: no command after it.
        CommandsStop,
        /// Delivered, but the commands ask for the ground (idle at the floor)
        /// during the fault, as a second waypointer's first ones do.
        GroundCommand,
        /// Delivered, but the commands carry a phase byte that is no phase during the fault.
        UnknownPhase,
        /// Delivered, but the law's output turns to NaN at the fault.
        LawNaN,
    }

    /// What the plant really did from the fault on.
    #[derive(Debug)]
    struct Flown {
        /// Highest true height above the floor, m.
        highest_m: f64,
        /// From the fault to resting on the floor with motors off, s.
        safe_after_s: Option<f64>,
        /// Fastest downward speed just before a touchdown (the first or a later one), m/s.
        touchdown_speed_m_s: f64,
        /// The supervisor's actions, in order.
        actions: Vec<Action>,
        /// Whether a weight moved while the adaptation was frozen.
        weights_changed_while_frozen: bool,
    }

    fn pose_of(frame: &MocapSample, sequence: u64) -> Pose {
        let q = frame.attitude.quaternion();
        let header = SampleHeader::new((frame.capture_time_s * 1e9).round() as u64, sequence);
        Pose::new(header, frame.position.into(), [q.w, q.i, q.j, q.k], 1, true, 0.005)
    }

    /// Hovers at `height_m` (take-off at 1 s) with MRAC-RBF in lockstep; from
    /// `fault_s` to `fault_s + fault_for_s` every frame meets `fate`.
    fn hover_with_fault(height_m: f64, fault_s: f64, fault_for_s: f64, fate: Fate) -> Flown {
        hover(&PlantConfig::thesis_default(), None, height_m, fault_s, fault_for_s, fate)
    }

    /// [`hover_with_fault`] on `plant`, inside `geofence` if given.
    fn hover(
        plant: &PlantConfig,
        geofence: Option<Geofence>,
        height_m: f64,
        fault_s: f64,
        fault_for_s: f64,
        fate: Fate,
    ) -> Flown {
        let ground = plant.floor_z_m + plant.vehicle.geometry.contact_offset_m;
        let config = ControllerConfig::thesis();
        let mut controller =
            SupervisedController::new(config, ControllerChoice::MracRbf, &plant.vehicle, ground, geofence);
        let mut sim = Simulation::new(plant, Start::OnFloor { x: 0.0, y: 0.0, yaw: 0.0 }, 7);
        let mut flown = Flown {
            highest_m: f64::MIN,
            safe_after_s: None,
            touchdown_speed_m_s: 0.0,
            actions: Vec::new(),
            weights_changed_while_frozen: false,
        };
        let (mut frozen_weights, mut was_resting, mut vz_before, mut sequence) = (None::<Vec<f64>>, false, 0.0, 0);
        let mut command = PositionCommand::default();
        let mut poisoned = false;
        for step in 0..((fault_s + 12.0) * 1000.0) as u64 {
            let t = sim.time_s();
            if step % 5 == 0 {
                let header = SampleHeader::new(sim.time_ns(), step);
                let (phase, z) =
                    if t < 1.0 { (FlightPhase::Idle, ground) } else { (FlightPhase::TakingOff, ground + height_m) };
                if fate != Fate::CommandsStop || t < fault_s {
                    command = PositionCommand::new(header, [0.0, 0.0, z], 0.0, [0.0; 3], 1, phase);
                }
                if (fault_s..fault_s + fault_for_s).contains(&t) {
                    match fate {
                        Fate::GroundCommand => {
                            command.phase = FlightPhase::Idle.as_u8();
                            command.position_m[2] = ground;
                        }
                        Fate::UnknownPhase => command.phase = 99,
                        _ => {}
                    }
                }
                if fate == Fate::LawNaN && t >= fault_s && !poisoned {
                    controller.law.poison_for_test();
                    poisoned = true;
                }
                let out = controller.update(Some(&command), header, &ExternalInputs::default());
                let sp = out.control.setpoint;
                sim.set_command(attitude_lqr::AttitudeCommand {
                    euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad],
                    thrust_pwm: sp.thrust_pwm,
                });
                let action = controller.decision().action;
                if t >= fault_s && flown.actions.last() != Some(&action) {
                    flown.actions.push(action);
                }
                let weights = controller.law().adaptive_weights().to_vec();
                if out.failsafe.adaptation_frozen == 1 && t >= fault_s {
                    let reference = frozen_weights.get_or_insert_with(|| weights.clone());
                    flown.weights_changed_while_frozen |= *reference != weights;
                } else {
                    frozen_weights = None;
                }
            }
            if let Some(frame) = sim.step() {
                let faulty = (fault_s..fault_s + fault_for_s).contains(&frame.capture_time_s);
                let mut pose = pose_of(&frame, sequence);
                sequence += 1;
                match if faulty { fate } else { Fate::Deliver } {
                    Fate::Deliver | Fate::CommandsStop | Fate::GroundCommand | Fate::UnknownPhase | Fate::LawNaN => {}
                    Fate::Drop => continue,
                    Fate::JumpUp => pose.position_m[2] += 1.0,
                }
                controller.observe_pose(&pose);
            }
            let state = sim.plant().state();
            if t >= fault_s {
                flown.highest_m = flown.highest_m.max(state.flight.position.z - ground);
                let resting = state.contact == ContactState::Resting;
                if resting && !was_resting {
                    flown.touchdown_speed_m_s = flown.touchdown_speed_m_s.max(-vz_before);
                }
                was_resting = resting;
                if resting && flown.safe_after_s.is_none() && sim.motor_command() == [0; 4] {
                    flown.safe_after_s = Some(t - fault_s);
                }
                vz_before = state.flight.velocity.z;
            }
        }
        flown
    }

    fn assert_safe(name: &str, height_m: f64, flown: &Flown) {
        assert_safe_within(name, height_m, flown, 5.0);
    }

    /// [`assert_safe`] with motors off on the floor within `within_s` of the fault.
    fn assert_safe_within(name: &str, height_m: f64, flown: &Flown, within_s: f64) {
        println!("{name}: {flown:?}");
        assert!(flown.highest_m <= height_m + 0.05, "{name}: rose to {:.3} m", flown.highest_m);
        let safe = flown.safe_after_s.unwrap_or_else(|| panic!("{name}: never safe on the floor: {flown:?}"));
        assert!(safe <= within_s, "{name}: safe only after {safe:.2} s");
        assert!(flown.touchdown_speed_m_s < 0.5, "{name}: touched down at {:.2} m/s", flown.touchdown_speed_m_s);
        assert!(!flown.weights_changed_while_frozen, "{name}: weights moved while frozen");
    }

    #[test]
    fn frozen_motion_capture_lands_blind_from_half_a_metre_and_from_3_cm() {
        for height in [0.5, 0.03] {
            let flown = hover_with_fault(height, 9.0, 3.0, Fate::Drop);
            assert_safe(&format!("frozen 3 s at {height} m"), height, &flown);
            assert_eq!(flown.actions[..2], [Action::None, Action::BlindDescent], "{flown:?}");
        }
    }

    #[test]
    fn a_one_metre_jump_is_rejected_and_lands_blind_never_climbs() {
        for height in [0.5, 0.03] {
            let flown = hover_with_fault(height, 9.0, 2.0, Fate::JumpUp);
            assert_safe(&format!("jump at {height} m"), height, &flown);
            assert!(flown.actions.contains(&Action::BlindDescent), "{flown:?}");
        }
    }

    /// The thesis plant pushed along +x with `force_n` (N) from 9 s for `for_s`.
    fn pushed(force_n: f64, for_s: f64) -> PlantConfig {
        let mut plant = PlantConfig::thesis_default();
        let push = sim_plant::effects::Push { force_n: [force_n, 0.0, 0.0], start_s: 9.0, duration_s: for_s };
        plant.effects.push(sim_plant::effects::Effect::Push(push));
        plant
    }

    const FENCE: Geofence =
        Geofence { min_m: [-0.3, -0.3, -0.1], max_m: [0.3, 0.3, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };

    #[test]
    fn a_push_across_the_soft_fence_lands_and_across_the_hard_fence_stops_the_motors() {
        // 0.08 N for 1 s carries the vehicle across the soft fence (0.3 m) but
        // not the hard one (0.6 m): it lands where it is.
        let soft = hover(&pushed(0.08, 1.0), Some(FENCE), 0.5, 9.0, 0.0, Fate::Deliver);
        println!("soft: {soft:?}");
        assert_eq!(soft.actions, [Action::None, Action::Land], "{soft:?}");
        assert!(soft.safe_after_s.is_some_and(|t| t < 5.0), "{soft:?}");
        assert!(soft.touchdown_speed_m_s < 0.5, "{soft:?}");
        // 0.4 N for 1.5 s, three times what 20 degrees of tilt can hold, carries
        // it across the hard fence: motors off, wherever it is.
        let hard = hover(&pushed(0.4, 1.5), Some(FENCE), 0.5, 9.0, 0.0, Fate::Deliver);
        println!("hard: {hard:?}");
        assert_eq!(hard.actions.last(), Some(&Action::MotorsOff), "{hard:?}");
    }

    #[test]
    fn a_dead_waypointer_means_hold_then_land_where_the_vehicle_is() {
        for height in [0.5, 0.03] {
            let flown = hover_with_fault(height, 9.0, 0.0, Fate::CommandsStop);
            assert_safe(&format!("waypointer dead at {height} m"), height, &flown);
            assert_eq!(flown.actions, [Action::None, Action::Hold, Action::Land], "{flown:?}");
        }
    }

    #[test]
    fn a_command_for_the_ground_in_flight_lands_and_never_stops_the_motors_in_the_air() {
        // A second waypointer's idle commands for 2 s, then the mission's again.
        for height in [0.5, 0.03] {
            let flown = hover_with_fault(height, 9.0, 2.0, Fate::GroundCommand);
            assert_safe(&format!("idle commanded at {height} m"), height, &flown);
            assert_eq!(flown.actions, [Action::Land], "a landing from the first such command: {flown:?}");
        }
    }

    #[test]
    fn commands_with_an_unknown_phase_are_refused_hold_then_land() {
        let flown = hover_with_fault(0.5, 9.0, 30.0, Fate::UnknownPhase);
        assert_safe("unknown phase at 0.5 m", 0.5, &flown);
        assert_eq!(flown.actions, [Action::None, Action::Hold, Action::Land], "{flown:?}");
    }

    #[test]
    fn a_law_output_not_finite_descends_blind_and_gently() {
        for height in [0.5, 0.03] {
            let flown = hover_with_fault(height, 9.0, 0.0, Fate::LawNaN);
            assert_safe(&format!("NaN law at {height} m"), height, &flown);
            assert_eq!(flown.actions, [Action::BlindDescent, Action::MotorsOff], "{flown:?}");
        }
    }

    #[test]
    fn a_pose_outage_of_one_and_a_half_seconds_at_one_metre_reacquires_and_lands_where_the_vehicle_is() {
        let flown = hover_with_fault(1.0, 9.0, 1.5, Fate::Drop);
        // Tracking back near the floor, the landing is the reference
        // model's (about 4 s from any height), not the blind descent's 5 s.
        let landing_s = ControllerConfig::thesis().reference_landing_s(0.3, 0.0).expect("a landing");
        assert_safe_within("1.5 s outage at 1.0 m", 1.0, &flown, 1.5 + 0.3 + landing_s);
        assert_eq!(flown.actions, [Action::None, Action::BlindDescent, Action::Land], "tracking back: {flown:?}");
    }

    #[test]
    fn a_short_dropout_ends_in_a_landing_where_the_vehicle_is() {
        let flown = hover_with_fault(0.5, 9.0, 0.3, Fate::Drop);
        assert_safe("0.3 s dropout at 0.5 m", 0.5, &flown);
        assert_eq!(flown.actions, [Action::None, Action::BlindDescent, Action::Land], "{flown:?}");
    }

    /// The thesis plant lifted by `error` of the vehicle's weight from 9 s on:
    /// to a blind descent begun then, a hover estimate `error` too high.
    fn hover_estimate_off_by(error: f64) -> PlantConfig {
        let mut plant = PlantConfig::thesis_default();
        let lift = plant.vehicle.mass_kg * 9.81 * error;
        let push = sim_plant::effects::Push { force_n: [0.0, 0.0, lift], start_s: 9.0, duration_s: 20.0 };
        plant.effects.push(sim_plant::effects::Effect::Push(push));
        plant
    }

    /// A true track: time (s) and position (m, world ENU).
    type Track = Vec<(f64, [f64; 3])>;

    /// Hovers at 0.5 m at the origin (take-off at 1 s), the battery going
    /// flat at 8 s, inside `geofence` if given, with the neighbours that
    /// `neighbours_at` places at each time from 5 s on (x and y m, world ENU;
    /// z m above the resting height: 0 is on the floor; always as many).
    /// Returns the true track from the battery's fault on, and the
    /// neighbours' world positions at each of its instants.
    fn battery_landing_among(
        neighbours_at: impl Fn(f64) -> Vec<[f64; 3]>,
        geofence: Option<Geofence>,
    ) -> (Track, Vec<Vec<[f64; 3]>>) {
        let plant = PlantConfig::thesis_default();
        let ground = plant.floor_z_m + plant.vehicle.geometry.contact_offset_m;
        let world =
            |t: f64| -> Vec<[f64; 3]> { neighbours_at(t).iter().map(|n| [n[0], n[1], ground + n[2]]).collect() };
        let mut controller = SupervisedController::new(
            ControllerConfig::thesis(),
            ControllerChoice::MracRbf,
            &plant.vehicle,
            ground,
            geofence,
        )
        .with_separation(0.3, vec![false; neighbours_at(5.0).len()]);
        let mut sim = Simulation::new(&plant, Start::OnFloor { x: 0.0, y: 0.0, yaw: 0.0 }, 7);
        let (mut track, mut seen) = (Vec::new(), Vec::new());
        for step in 0..40_000u64 {
            let t = sim.time_s();
            if step % 5 == 0 {
                let header = SampleHeader::new(sim.time_ns(), step);
                // They came there while this vehicle hovered 0.5 m up.
                if t >= 5.0 {
                    for (i, n) in world(t).iter().enumerate() {
                        controller.observe_neighbour(i, &Pose::new(header, *n, [1.0, 0.0, 0.0, 0.0], 2, true, 0.005));
                    }
                }
                let (phase, z) =
                    if t < 1.0 { (FlightPhase::Idle, ground) } else { (FlightPhase::TakingOff, ground + 0.5) };
                let command = PositionCommand::new(header, [0.0, 0.0, z], 0.0, [0.0; 3], 1, phase);
                let battery_v = Some(if t < 8.0 { 3.9 } else { 3.0 });
                let out =
                    controller.update(Some(&command), header, &ExternalInputs { battery_v, ..Default::default() });
                let sp = out.control.setpoint;
                sim.set_command(attitude_lqr::AttitudeCommand {
                    euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad],
                    thrust_pwm: sp.thrust_pwm,
                });
            }
            if let Some(frame) = sim.step() {
                controller.observe_pose(&pose_of(&frame, step));
            }
            if t >= 8.0 {
                let p = sim.plant().state().flight.position;
                track.push((t, [p.x, p.y, p.z]));
                seen.push(world(t));
            }
        }
        (track, seen)
    }

    /// The lowest (m) `track` came over neighbour `index` while within 0.3 m
    /// of its column, and the closest (m) it came to any other neighbour.
    fn clearances(track: &Track, seen: &[Vec<[f64; 3]>], index: usize) -> (f64, f64) {
        let (mut lowest_over, mut closest_other) = (f64::INFINITY, f64::INFINITY);
        for ((_, p), neighbours) in track.iter().zip(seen) {
            for (i, n) in neighbours.iter().enumerate() {
                if i == index {
                    if (p[0] - n[0]).hypot(p[1] - n[1]) < 0.3 {
                        lowest_over = lowest_over.min(p[2] - n[2]);
                    }
                } else {
                    closest_other = closest_other.min((0..3).map(|k| (p[k] - n[k]).powi(2)).sum::<f64>().sqrt());
                }
            }
        }
        (lowest_over, closest_other)
    }

    /// Whether `track` ever rose more than 1 cm above the lowest it had been before.
    fn climbed(track: &Track) -> Option<(f64, f64, f64)> {
        let mut lowest = f64::INFINITY;
        track.iter().find_map(|&(t, p)| {
            lowest = lowest.min(p[2]);
            (p[2] > lowest + 0.01).then_some((t, p[2], lowest))
        })
    }

    const FLOOR: [f64; 3] = [0.0, 0.0, 0.0];

    #[test]
    fn a_landing_over_a_landed_neighbour_steps_aside_level_inside_the_fence_and_lands_never_onto_it_nor_climbing() {
        let fence =
            Geofence { min_m: [-0.5, -0.5, -0.1], max_m: [0.5, 0.5, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        // Right under it, and 0.1 m west of it with the fence's wall 0.5 m east.
        for (neighbour, fence) in [(FLOOR, None), ([-0.1, 0.0, 0.0], Some(fence))] {
            let (track, seen) = battery_landing_among(|_| vec![neighbour], fence);
            let (_, last) = track[track.len() - 1];
            let n = seen[0][0];
            let beside = (last[0] - n[0]).hypot(last[1] - n[1]);
            let (lowest, _) = clearances(&track, &seen, 0);
            println!("neighbour at {neighbour:?}: landed at {last:?}, {beside:.3} m beside it; never lower than {lowest:.3} m over it in its column");
            assert!(last[2] < 0.03, "on the floor at the end: {last:?}");
            assert!(beside >= 0.33, "landed {beside:.3} m beside the neighbour");
            // Level from 0.5 m: it goes down only beside the column.
            assert!(lowest > 0.45, "came down to {lowest:.3} m over the neighbour");
            assert_eq!(climbed(&track), None, "climbed");
            if let Some(fence) = fence {
                assert!(track.iter().all(|(_, p)| fence.contains(*p)), "left the fence");
            }
        }
    }

    #[test]
    fn boxed_in_over_a_landed_neighbour_a_landing_waits_over_it_without_creeping_down() {
        // The fence leaves no spot 0.35 m from it; in the second flight only
        // east is open, past a neighbour hovering 0.26 m up 0.5 m away.
        let small =
            Geofence { min_m: [-0.2, -0.2, -0.1], max_m: [0.2, 0.2, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        let lane = Geofence { min_m: [-0.1, -0.1, -0.1], max_m: [2.0, 0.1, 1.5], ..small };
        for (neighbours, fence) in [(vec![FLOOR], small), (vec![FLOOR, [0.5, 0.0, 0.26]], lane)] {
            let (track, seen) = battery_landing_among(|_| neighbours.clone(), Some(fence));
            let mean_z = |from_s: f64, to_s: f64| {
                let z: Vec<f64> = track.iter().filter(|(t, _)| (from_s..to_s).contains(t)).map(|(_, p)| p[2]).collect();
                z.iter().sum::<f64>() / z.len() as f64
            };
            let (settled, end) = (mean_z(16.0, 20.0), mean_z(36.0, 40.0));
            let (lowest, closest_other) = clearances(&track, &seen, 0);
            println!(
                "boxed in with {} neighbours: waits {settled:.4} m (16-20 s), {end:.4} m (36-40 s); \
                 never lower than {lowest:.3} m over the one under it; others no closer than {closest_other:.3} m",
                neighbours.len()
            );
            assert!(lowest > 0.29, "came down to {lowest:.3} m over the neighbour");
            assert!((settled - end).abs() < 0.001, "crept from {settled:.4} to {end:.4} m");
            assert!(closest_other >= 0.34, "passed {closest_other:.3} m from another neighbour");
            assert_eq!(climbed(&track), None, "climbed");
            assert!(track.iter().all(|(_, p)| fence.contains(*p)), "left the fence");
        }
    }

    #[test]
    fn a_sidestep_whose_spot_is_taken_finds_another_and_lands_clear_of_both() {
        let fence =
            Geofence { min_m: [-0.6, -0.6, -0.1], max_m: [0.6, 0.6, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        // A second vehicle lands at 9 s where the sidestep (east, from 8 s) was going.
        let onto_the_spot = |t: f64| vec![FLOOR, if t < 9.0 { [-3.0, 3.0, 0.0] } else { [0.35, 0.0, 0.0] }];
        let (track, seen) = battery_landing_among(onto_the_spot, Some(fence));
        let (_, last) = track[track.len() - 1];
        let (over_first, _) = clearances(&track, &seen, 0);
        let (over_second, closest_to_first) = clearances(&track, &seen, 1);
        let end = &seen[seen.len() - 1];
        let beside = |n: [f64; 3]| (last[0] - n[0]).hypot(last[1] - n[1]);
        println!(
            "spot taken: landed at {last:?}, {:.3} and {:.3} m beside them; never lower than {over_first:.3} and \
             {over_second:.3} m over them in their columns; no closer than {closest_to_first:.3} m to the first",
            beside(end[0]),
            beside(end[1])
        );
        assert!(last[2] < 0.03, "on the floor at the end: {last:?}");
        assert!(beside(end[0]) >= 0.33 && beside(end[1]) >= 0.33, "landed too close: {last:?}");
        assert!(over_first > 0.29 && over_second > 0.29, "came down over one: {over_first:.3}, {over_second:.3}");
        assert_eq!(climbed(&track), None, "climbed");
        assert!(track.iter().all(|(_, p)| fence.contains(*p)), "left the fence");
    }

    #[test]
    fn a_neighbour_coming_back_under_a_descending_landing_holds_it_and_never_lifts_it() {
        // Boxed in by a small fence over one on the floor; it leaves at 20 s,
        // so the landing goes down, and is back under it at 20.5 s.
        let small =
            Geofence { min_m: [-0.2, -0.2, -0.1], max_m: [0.2, 0.2, 1.5], hard_margin_m: 0.3, max_speed_m_s: 1.0 };
        let leaves_and_returns = |t: f64| vec![if (20.0..20.5).contains(&t) { [-3.0, 3.0, 0.0] } else { FLOOR }];
        let (track, _) = battery_landing_among(leaves_and_returns, Some(small));
        let at = |t_s: f64| track.iter().find(|(t, _)| *t >= t_s).unwrap().1[2];
        let after: Vec<f64> = track.iter().filter(|(t, _)| *t >= 20.5).map(|(_, p)| p[2]).collect();
        let (lowest_after, highest_after) =
            after.iter().fold((f64::INFINITY, f64::MIN), |(l, h), z| (l.min(*z), h.max(*z)));
        let waits = after[after.len() - 1];
        println!(
            "neighbour back under it: {:.3} m at 20 s, {:.3} m at 20.5 s, then {lowest_after:.3} to \
             {highest_after:.3} m, waiting at {waits:.3} m",
            at(20.0),
            at(20.5)
        );
        assert!(at(20.5) < at(20.0) - 0.01, "the landing went on down while the column was free");
        // It stops where the neighbour found it: braking from the descent, then back there, never higher.
        assert!(lowest_after > at(20.5) - 0.025, "went on down over it: {lowest_after:.3} m");
        assert!(highest_after < at(20.5) + 0.005, "rose to {highest_after:.3} m");
        assert!((waits - at(20.5)).abs() < 0.005, "waits at {waits:.3} m");
        assert!(track.iter().all(|(_, p)| small.contains(*p)), "left the fence");
    }

    #[test]
    fn blind_descents_from_0_1_to_1_5_m_touch_down_below_half_a_metre_a_second_with_the_estimate_1_percent_low_to_1_5_high(
    ) {
        // Every height the fence allows (0.1 m to its 1.5 m ceiling) across the claimed band.
        let mut failures = Vec::new();
        for height in [0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.25, 1.5] {
            for error in [-0.01, -0.005, 0.0, 0.005, 0.01, 0.015] {
                let flown = hover(&hover_estimate_off_by(error), None, height, 9.0, 15.0, Fate::Drop);
                println!(
                    "from {height:.1} m, estimate {:+.1} %: touchdown {:.3} m/s, highest {:.3} m, safe after {:?} s",
                    error * 100.0,
                    flown.touchdown_speed_m_s,
                    flown.highest_m,
                    flown.safe_after_s
                );
                let climbed = flown.highest_m > height + 0.05;
                if flown.touchdown_speed_m_s >= 0.5 || flown.safe_after_s.is_none() || climbed {
                    failures.push((height, error));
                }
            }
        }
        assert!(failures.is_empty(), "{failures:?}");
    }
}
