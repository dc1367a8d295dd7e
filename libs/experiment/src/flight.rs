//! One mission flown in lockstep: waypointer (50 Hz), position controller
//! (200 Hz deadlines, and with `compute_on = "pose-and-deadline"` a step at
//! each frame's delivery between them), firmware attitude loop (500 Hz) and
//! plant (1 kHz) in simulated time, wired exactly as the real-time processes
//! are over the bus (mocap frames in, attitude setpoints out), faster than
//! real time.

use std::collections::VecDeque;

use attitude_lqr::{AttitudeCommand, MotorPwm};
use controller::config::ComputeOn;
use controller::pose_gate::PoseVerdict;
use controller::{ControllerChoice, ControllerConfig, ExternalInputs, SupervisedController, SupervisedOutput};
use ipc_types::{FailsafeAction, FlightPhase, Pose, PositionCommand, SampleHeader};
use sim_plant::lockstep::{Simulation, Start};
use sim_plant::plant_file::PlantConfig;
use sim_plant::sensors::{MocapSample, OnboardReading};
use waypointer::{Mission, MissionRunner, StartPose};

/// Waypointer rate, Hz.
pub const WAYPOINTER_RATE_HZ: u32 = 50;

/// One controller deadline of a flight (steps a pose triggered between
/// deadlines are flown, not sampled, so samples stay a period apart).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceSample {
    /// Simulated time, s.
    pub t_s: f64,
    /// Height above ground from the newest motion-capture frame, m.
    pub height_m: f64,
    /// True position, m, world ENU.
    pub true_position_m: [f64; 3],
    /// Commanded height above ground, m.
    pub height_cmd_m: f64,
    /// The controller's reference-model height, m (MRAC only).
    pub reference_height_m: Option<f64>,
    /// The adaptive weights, m/s^2 (empty for PID).
    pub weights: Vec<f64>,
    /// Thrust command, PWM per motor.
    pub thrust_pwm: f64,
    /// The waypointer's phase.
    pub phase: FlightPhase,
    /// The failsafe supervisor's action.
    pub failsafe: FailsafeAction,
}

/// A flown mission.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightTrace {
    /// Samples at the controller's deadlines.
    pub samples: Vec<TraceSample>,
    /// Controller period, s.
    pub dt_s: f64,
}

/// What to fly.
#[derive(Debug, Clone)]
pub struct FlightSetup<'a> {
    /// The plant.
    pub plant: &'a PlantConfig,
    /// The controller file.
    pub controller: ControllerConfig,
    /// Which altitude law.
    pub choice: ControllerChoice,
    /// The mission.
    pub mission: &'a Mission,
    /// Seed of all sensor noise.
    pub seed: u64,
}

impl FlightSetup<'_> {
    /// World z at which the vehicle's pose rests on the floor, m.
    pub fn ground_z_m(&self) -> f64 {
        self.plant.floor_z_m + self.plant.vehicle.geometry.contact_offset_m
    }
}

/// One controller step, sequence number `sequence`, at the simulation's
/// time; its setpoint goes to the firmware at once.
fn step_controller(
    controller: &mut SupervisedController,
    sim: &mut Simulation,
    command: &PositionCommand,
    sequence: u64,
) -> SupervisedOutput {
    let header = SampleHeader::new(sim.time_ns(), sequence);
    let external = ExternalInputs { battery_v: Some(sim.plant().battery_voltage_v()), ..Default::default() };
    let out = controller.update(Some(command), header, &external);
    let sp = out.control.setpoint;
    sim.set_command(AttitudeCommand { euler: [sp.roll_rad, sp.pitch_rad, sp.yaw_rad], thrust_pwm: sp.thrust_pwm });
    out
}

/// The bus pose of motion-capture `frame`, stamped with its capture time;
/// an occluded frame is untracked.
pub fn pose_from(frame: &MocapSample, sequence: u64) -> Pose {
    let q = frame.attitude.quaternion();
    Pose::new(
        SampleHeader::new((frame.capture_time_s * 1e9).round() as u64, sequence),
        frame.position.into(),
        [q.w, q.i, q.j, q.k],
        1,
        frame.tracked,
        (frame.delivery_time_s - frame.capture_time_s) as f32,
    )
}

/// What the vehicle was doing at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleAt {
    /// The firmware's motor PWM commands, counts.
    pub motor_pwm: MotorPwm,
    /// The plant's battery terminal voltage, V.
    pub battery_voltage_v: f64,
    /// The last onboard reading (gyro, attitude estimate) the firmware used.
    pub onboard: Option<OnboardReading>,
}

/// One motion-capture frame with what the vehicle was doing when it was
/// captured: what a flight log records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRecord {
    /// The frame as delivered (noise and latency applied; times in simulated s).
    pub frame: MocapSample,
    /// The vehicle at the capture time.
    pub vehicle: VehicleAt,
}

/// Flies `setup`'s mission from the floor at the origin; `progress` is called
/// with the simulated seconds flown, about once per simulated second.
pub fn fly(setup: &FlightSetup, progress: impl FnMut(f64)) -> FlightTrace {
    fly_observed(setup, progress, |_| {})
}

/// [`fly`], calling `observe` with every motion-capture frame as it is
/// delivered, paired with the motor commands and battery voltage of the
/// instant it was captured.
pub fn fly_observed(
    setup: &FlightSetup,
    mut progress: impl FnMut(f64),
    mut observe: impl FnMut(&FrameRecord),
) -> FlightTrace {
    let start = [0.0, 0.0];
    let mut sim = Simulation::new(setup.plant, Pilot::start(start), setup.seed);
    let mut pilot = Pilot::new(setup, start);
    let physics_hz = u64::from(setup.plant.physics_rate_hz);
    for step in 0..mission_steps(setup) {
        let t = sim.time_s();
        pilot.before_physics(step, &mut sim);
        let delivered = sim.step();
        pilot.after_physics(step, &mut sim, delivered, &mut observe);
        if step.is_multiple_of(physics_hz) {
            progress(t);
        }
    }
    pilot.into_trace()
}

/// Physics steps `setup`'s mission lasts.
pub(crate) fn mission_steps(setup: &FlightSetup) -> u64 {
    (setup.mission.duration_s() * f64::from(setup.plant.physics_rate_hz)).round() as u64
}

/// One vehicle's outer loops in lockstep around its [`Simulation`]: the
/// waypointer at 50 Hz and the supervised controller on its deadlines (and on
/// fresh poses between them), fed by the frames the simulation delivers.
/// Each physics step is [`Pilot::before_physics`], the simulation's step,
/// then [`Pilot::after_physics`] with the frame it delivered.
pub(crate) struct Pilot {
    controller: SupervisedController,
    runner: MissionRunner,
    ground_z: f64,
    controller_every: u64,
    waypointer_every: u64,
    pose_steps: bool,
    command: PositionCommand,
    measured_z: f64,
    poses: u64,
    ticks: u64,
    /// The last latency's worth of steps (time s, vehicle), to pair a delivered frame with its capture instant.
    held: VecDeque<(f64, VehicleAt)>,
    samples: Vec<TraceSample>,
    dt_s: f64,
}

impl Pilot {
    /// Where a vehicle starting on the floor at `start_xy_m` (m, world ENU), heading east, starts.
    pub(crate) fn start(start_xy_m: [f64; 2]) -> Start {
        Start::OnFloor { x: start_xy_m[0], y: start_xy_m[1], yaw: 0.0 }
    }

    /// The loops of `setup` for a vehicle resting on the floor at
    /// `start_xy_m` (m, world ENU): its mission starts there.
    pub(crate) fn new(setup: &FlightSetup, start_xy_m: [f64; 2]) -> Self {
        let ground_z = setup.ground_z_m();
        let [x_m, y_m] = start_xy_m;
        let physics_hz = setup.plant.physics_rate_hz;
        let controller_every = (f64::from(physics_hz) / setup.controller.rate_hz).round().max(1.0) as u64;
        Self {
            controller: SupervisedController::new(
                setup.controller.clone(),
                setup.choice,
                &setup.plant.vehicle,
                ground_z,
                None,
            ),
            runner: MissionRunner::new(
                setup.mission.clone(),
                StartPose { x_m, y_m, yaw_rad: 0.0, ground_z_m: ground_z },
            ),
            ground_z,
            controller_every,
            waypointer_every: u64::from(physics_hz / WAYPOINTER_RATE_HZ).max(1),
            pose_steps: setup.controller.compute_on == ComputeOn::PoseAndDeadline,
            command: PositionCommand::default(),
            measured_z: ground_z,
            poses: 0,
            ticks: 0,
            held: VecDeque::new(),
            samples: Vec::with_capacity((mission_steps(setup) / controller_every) as usize + 1),
            dt_s: setup.controller.period_s(),
        }
    }

    /// These loops with the failsafe watching the fleet's other vehicles, as
    /// the controller process does ([`SupervisedController::with_separation`]):
    /// `min_m` (m between centres) and whether each neighbour gives way at
    /// one height, fed by [`Pilot::observe_neighbour`].
    pub(crate) fn with_separation(mut self, min_m: f64, gives_way: Vec<bool>) -> Self {
        self.controller = self.controller.with_separation(min_m, gives_way);
        self
    }

    /// Neighbour `index`'s motion-capture `frame`, as its pose stream delivers it.
    pub(crate) fn observe_neighbour(&mut self, index: usize, frame: &MocapSample) {
        self.controller.observe_neighbour(index, &pose_from(frame, 0));
    }

    /// Before physics step `step` of `sim`: the waypointer's command and the
    /// controller's deadline, when due.
    pub(crate) fn before_physics(&mut self, step: u64, sim: &mut Simulation) {
        let t = sim.time_s();
        if step.is_multiple_of(self.waypointer_every) {
            self.command = self.runner.command_at(t, SampleHeader::new(sim.time_ns(), self.ticks));
        }
        if step.is_multiple_of(self.controller_every) {
            let out = step_controller(&mut self.controller, sim, &self.command, self.ticks);
            let weights = self.controller.law().adaptive_weights().to_vec();
            self.samples.push(TraceSample {
                t_s: t,
                height_m: self.measured_z - self.ground_z,
                true_position_m: sim.plant().state().flight.position.into(),
                height_cmd_m: self.command.position_m[2] - self.ground_z,
                reference_height_m: (!weights.is_empty())
                    .then_some(f64::from(out.control.telemetry.reference_model[0])),
                weights,
                thrust_pwm: f64::from(out.control.setpoint.thrust_pwm),
                phase: self.command.phase().unwrap_or(FlightPhase::Idle),
                failsafe: self.controller.decision().action,
            });
            self.ticks += 1;
        }
    }

    /// After physics step `step` of `sim`, which `delivered` a frame or not:
    /// `observe` the frame with the vehicle at its capture instant, hand it to
    /// the controller (a step of its own between deadlines, when so configured).
    pub(crate) fn after_physics(
        &mut self,
        step: u64,
        sim: &mut Simulation,
        delivered: Option<MocapSample>,
        observe: &mut impl FnMut(&FrameRecord),
    ) {
        let vehicle = VehicleAt {
            motor_pwm: sim.motor_command(),
            battery_voltage_v: sim.plant().battery_voltage_v(),
            onboard: sim.last_reading().copied(),
        };
        self.held.push_back((sim.time_s(), vehicle));
        let Some(frame) = delivered else { return };
        while self.held.len() > 1 && self.held[0].0 < frame.capture_time_s - 1e-9 {
            self.held.pop_front();
        }
        observe(&FrameRecord { frame, vehicle: self.held[0].1 });
        self.measured_z = frame.position.z;
        let usable = self.controller.observe_pose(&pose_from(&frame, self.poses)) == PoseVerdict::Usable;
        self.poses += 1;
        // A usable pose delivered between deadlines is a step of its own;
        // one delivered on a deadline is that deadline's.
        if self.pose_steps && usable && !(step + 1).is_multiple_of(self.controller_every) {
            step_controller(&mut self.controller, sim, &self.command, self.ticks);
            self.ticks += 1;
        }
    }

    /// The trace flown.
    pub(crate) fn into_trace(self) -> FlightTrace {
        FlightTrace { samples: self.samples, dt_s: self.dt_s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hovers at 0.5 m with heading `yaw` (rad), then steps to (x, y); returns
    /// the true position at the end.
    fn fly_goto(x: f64, y: f64, yaw: f64) -> [f64; 3] {
        let text = format!(
            "[[segment]]\nkind = \"takeoff\"\nheight_m = 0.5\nduration_s = 4.0\n\
             [[segment]]\nkind = \"goto\"\nx_m = 0.0\ny_m = 0.0\nheight_m = 0.5\nyaw_rad = {yaw}\nduration_s = 4.0\n\
             [[segment]]\nkind = \"goto\"\nx_m = {x}\ny_m = {y}\nheight_m = 0.5\nyaw_rad = {yaw}\nduration_s = 12.0\n"
        );
        let mission = Mission::from_toml(&text, "axis-test.toml").unwrap();
        let plant = PlantConfig::thesis_default();
        let controller = ControllerConfig::thesis();
        let setup =
            FlightSetup { plant: &plant, controller, choice: ControllerChoice::Pid, mission: &mission, seed: 5 };
        fly(&setup, |_| {}).samples.last().expect("samples").true_position_m
    }

    #[test]
    fn observing_frames_changes_nothing_and_pairs_each_with_its_capture_instant() {
        let text = "[[segment]]\nkind = \"idle\"\nduration_s = 0.5\n[[segment]]\nkind = \"takeoff\"\nheight_m = 0.2\nduration_s = 1.5\n";
        let mission = Mission::from_toml(text, "hop.toml").unwrap();
        let plant = PlantConfig::thesis_default();
        let setup = FlightSetup {
            plant: &plant,
            controller: ControllerConfig::thesis(),
            choice: ControllerChoice::Pid,
            mission: &mission,
            seed: 2,
        };
        let mut frames = Vec::new();
        let observed = fly_observed(&setup, |_| {}, |r| frames.push(*r));
        assert_eq!(observed, fly(&setup, |_| {}));
        assert!((frames.len() as f64 - 2.0 * plant.mocap.rate_hz).abs() <= 2.0, "{} frames", frames.len());
        for r in &frames {
            let latency = r.frame.delivery_time_s - r.frame.capture_time_s;
            assert!((latency - plant.mocap.latency_s).abs() < 1e-9, "latency {latency}");
            // The take-off's first command reaches the motors on the firmware tick at 0.5 s.
            let t = r.frame.capture_time_s;
            if t <= 0.5 + 1e-9 || t > 0.51 {
                assert_eq!(t <= 0.5 + 1e-9, r.vehicle.motor_pwm == [0; 4], "motors at {t} s: {r:?}");
            }
        }
    }

    #[test]
    fn each_axis_moves_toward_a_positive_error_whatever_the_heading() {
        let ground = PlantConfig::thesis_default().vehicle.geometry.contact_offset_m;
        for yaw in [0.0, std::f64::consts::FRAC_PI_2] {
            let east = fly_goto(0.3, 0.0, yaw);
            assert!((east[0] - 0.3).abs() < 0.05 && east[1].abs() < 0.05, "x step at yaw {yaw}: {east:?}");
            let north = fly_goto(0.0, 0.3, yaw);
            assert!((north[1] - 0.3).abs() < 0.05 && north[0].abs() < 0.05, "y step at yaw {yaw}: {north:?}");
            assert!((north[2] - ground - 0.5).abs() < 0.02, "height at yaw {yaw}: {north:?}");
        }
    }
}
