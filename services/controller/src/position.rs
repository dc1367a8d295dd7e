//! The position controller (thesis ch. 4.2): PID on x, y and altitude in the
//! vehicle-1 frame plus MRAC on altitude, u_z = u_pid + u_adaptive (eq 4.22).
//! One call per tick turns the newest pose and position command into an
//! attitude setpoint and the controller telemetry. Ticks come every 200 Hz
//! period and, between them, whenever a fresh pose arrives: each integrates
//! the time since the one before (at most a period).

use ipc_types::{
    AttitudeSetpoint, ControllerKind, ControllerTelemetry, FlightPhase, Pose, PositionCommand, SampleHeader,
};
use vehicle::VehicleParams;

use crate::config::ControllerConfig;
use crate::hover_estimate::HoverEstimate;
use crate::mrac::Mrac;
use crate::pid::{Pid, PidTerms};
use crate::regressors::Regressors;
use crate::velocity::VelocityEstimator;

/// Which altitude law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerChoice {
    /// PID only.
    Pid,
    /// PID plus MRAC with Phi = [h, 1].
    MracLinear,
    /// PID plus MRAC with Gaussian regressors and a bias.
    MracRbf,
}

impl ControllerChoice {
    /// The name used on the command line and in profiles.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pid => "pid",
            Self::MracLinear => "mrac-linear",
            Self::MracRbf => "mrac-rbf",
        }
    }

    /// Parses `pid`, `mrac-linear` or `mrac-rbf`.
    pub fn parse(name: &str) -> Option<Self> {
        [Self::Pid, Self::MracLinear, Self::MracRbf].into_iter().find(|c| c.name() == name)
    }

    fn telemetry_kind(&self) -> ControllerKind {
        match self {
            Self::Pid => ControllerKind::Pid,
            Self::MracLinear => ControllerKind::MracLinear,
            Self::MracRbf => ControllerKind::MracRbf,
        }
    }
}

/// The position controller's state.
#[derive(Debug, Clone)]
pub struct PositionController {
    config: ControllerConfig,
    choice: ControllerChoice,
    hover_pwm: f64,
    pwm_per_acceleration: f64,
    ground_z_m: f64,
    axes: [Pid; 3],
    mrac: Option<Mrac>,
    velocity: VelocityEstimator,
    pose: Option<Pose>,
    on_ground: bool,
    saturation: [f64; 3],
    adaptation_frozen: bool,
    failsafe_landing: bool,
    adaptive_pwm: f64,
    hover_window: HoverEstimate,
    /// Time of the last tick, ns (the bus clock); `None` before the first.
    last_tick_ns: Option<u64>,
    /// The hover window takes the first flying tick at or after this time, ns:
    /// one per period, whatever triggered the ticks.
    hover_due_ns: u64,
}

/// The hover estimate averages this much flight, s: long enough to average
/// the thrust's tick-to-tick noise (tenths of a percent) away, short enough
/// to follow the ground effect and the battery.
const HOVER_WINDOW_S: f64 = 1.0;

/// The hover thrust estimate stays within these fractions of the model's
/// hover thrust: ground effect lowers the need by up to 16 % (eq 3.4 at the
/// floor), battery sag and payloads raise it; beyond that it is not believed.
const HOVER_ESTIMATE_RANGE: (f64, f64) = (0.75, 1.15);

/// One tick's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// The attitude setpoint for the vehicle.
    pub setpoint: AttitudeSetpoint,
    /// What the controller computed on the way.
    pub telemetry: ControllerTelemetry,
}

impl PositionController {
    /// A controller for `vehicle` resting at world height `ground_z_m` (m, its
    /// pose on the floor), running `choice` with `config`.
    pub fn new(config: ControllerConfig, choice: ControllerChoice, vehicle: &VehicleParams, ground_z_m: f64) -> Self {
        let lateral = |g: &crate::config::LateralGains| Pid::new(g.kp, g.ki, g.kd, g.integral_limit_rad);
        let alt = config.altitude;
        let axes = [
            lateral(&config.lateral),
            lateral(&config.lateral),
            Pid::new(alt.kp, alt.ki, alt.kd, alt.integral_limit_pwm),
        ];
        let mrac = match choice {
            ControllerChoice::Pid => None,
            ControllerChoice::MracLinear => Some(Mrac::new(&config.mrac, Regressors::Linear, config.period_s())),
            ControllerChoice::MracRbf => {
                Some(Mrac::new(&config.mrac, Regressors::rbf(&config.mrac.rbf), config.period_s()))
            }
        };
        let pwm_per_acceleration = vehicle.mass_kg / (4.0 * vehicle.thrust_map.k_f_n_per_pwm);
        Self {
            hover_window: HoverEstimate::new(HOVER_WINDOW_S, config.period_s(), pwm_per_acceleration),
            velocity: VelocityEstimator::new(config.velocity.cutoff_hz),
            hover_pwm: vehicle.hover_pwm(),
            pwm_per_acceleration,
            config,
            choice,
            ground_z_m,
            axes,
            mrac,
            pose: None,
            on_ground: true,
            saturation: [0.0; 3],
            adaptation_frozen: false,
            failsafe_landing: false,
            adaptive_pwm: 0.0,
            last_tick_ns: None,
            hover_due_ns: 0,
        }
    }

    /// Feeds a motion-capture pose (any rate); poses with tracking off or a
    /// non-finite value are ignored (the failsafe's pose gate judges the rest).
    pub fn observe_pose(&mut self, pose: &Pose) {
        if pose.is_tracking_valid() && pose.position_m.iter().chain(&pose.orientation_wxyz).all(|v| v.is_finite()) {
            self.velocity.update(pose.header.timestamp_ns, pose.position_m);
            self.pose = Some(*pose);
        }
    }

    /// The newest pose used, if any.
    pub fn pose(&self) -> Option<&Pose> {
        self.pose.as_ref()
    }

    /// The velocity estimate, m/s, world ENU.
    pub fn velocity(&self) -> [f64; 3] {
        self.velocity.velocity()
    }

    /// World z of the vehicle resting on the floor, m.
    pub fn ground_z_m(&self) -> f64 {
        self.ground_z_m
    }

    /// Freezes (true) or releases the PID integrators and the MRAC weights:
    /// while the pose is stale or untracked its error must not be learned.
    pub fn set_adaptation_frozen(&mut self, frozen: bool) {
        self.adaptation_frozen = frozen;
    }

    /// Detects touchdown on a landing even without the MRAC reset (true
    /// during a failsafe landing: the thesis's controller would fly on the floor).
    pub fn set_failsafe_landing(&mut self, landing: bool) {
        self.failsafe_landing = landing;
    }

    /// The thrust that holds the vehicle now, PWM per motor: what held it
    /// over the last second of flight with a usable pose ([`HoverEstimate`]);
    /// before a whole second was flown, the model's hover thrust plus what the
    /// altitude integrator and the MRAC have learned. Within
    /// [`HOVER_ESTIMATE_RANGE`] of the model's.
    pub fn hover_estimate_pwm(&self) -> f64 {
        let learned =
            self.hover_window.estimate_pwm().unwrap_or(self.hover_pwm + self.axes[2].integral() + self.adaptive_pwm);
        learned.clamp(HOVER_ESTIMATE_RANGE.0 * self.hover_pwm, HOVER_ESTIMATE_RANGE.1 * self.hover_pwm)
    }

    /// The blind descent's output: level, heading `yaw_rad`, `fraction` of the
    /// hover estimate as thrust; computed from no pose (`pose_timestamp_ns` 0).
    pub fn blind_descent(&mut self, fraction: f64, yaw_rad: f64, header: SampleHeader) -> ControlOutput {
        self.step_s(header.timestamp_ns);
        // A law that put out NaN may have learned it: then the model's hover thrust.
        let hover = Some(self.hover_estimate_pwm()).filter(|h| h.is_finite()).unwrap_or(self.hover_pwm);
        let thrust = (fraction * hover).clamp(0.0, self.config.limits.thrust_max_pwm);
        let telemetry = self.telemetry(header);
        let setpoint = AttitudeSetpoint { thrust_pwm: thrust as f32, ..motors_off(header, yaw_rad) };
        ControlOutput { setpoint, telemetry }
    }

    /// Whether the controller holds the vehicle on the ground (motors off).
    pub fn is_on_ground(&self) -> bool {
        self.on_ground
    }

    /// Whether the newest pose puts the vehicle on the floor: lower than the
    /// touchdown height above the ground and slower than the touchdown
    /// speed. Without a pose, `false`. The only judge of a touchdown: a
    /// command never stops the motors by itself.
    pub fn measured_on_floor(&self) -> bool {
        self.pose.is_some_and(|pose| self.on_floor(pose.position_m[2] - self.ground_z_m, self.velocity.velocity()[2]))
    }

    /// Whether a vehicle `height` (m) above the ground moving at
    /// `vertical_speed` (m/s) is on the floor by the touchdown limits.
    fn on_floor(&self, height: f64, vertical_speed: f64) -> bool {
        height < self.config.touchdown.height_m && vertical_speed.abs() < self.config.touchdown.speed_m_s
    }

    /// Motors off now, wherever the vehicle is (the supervisor's motors-off
    /// and emergency stop): the controller holds it on the ground from here,
    /// heading `yaw_rad`.
    pub fn cut_motors(&mut self, yaw_rad: f64, header: SampleHeader) -> ControlOutput {
        self.step_s(header.timestamp_ns);
        self.set_on_ground();
        self.hover_window.clear();
        ControlOutput { setpoint: motors_off(header, yaw_rad), telemetry: self.telemetry(header) }
    }

    /// The MRAC weights, empty for PID.
    pub fn adaptive_weights(&self) -> &[f64] {
        self.mrac.as_ref().map(|m| m.weights()).unwrap_or(&[])
    }

    /// One control tick at `header.timestamp_ns` with the newest `command`;
    /// `header` stamps the outputs.
    pub fn update(&mut self, command: &PositionCommand, header: SampleHeader) -> ControlOutput {
        let dt = self.step_s(header.timestamp_ns);
        let Some(pose) = self.pose else {
            return ControlOutput { setpoint: motors_off(header, command.yaw_rad), telemetry: self.telemetry(header) };
        };
        let position = pose.position_m;
        let velocity = self.velocity.velocity();
        let height = position[2] - self.ground_z_m;
        let height_cmd = command.position_m[2] - self.ground_z_m;
        // An unknown phase is no command to fly: the supervisor refuses it
        // first; here it is flown as a hold where it points, never as idle.
        let phase = command.phase().unwrap_or(FlightPhase::Holding);
        self.update_ground_state(phase, height, height_cmd, velocity[2]);
        if self.on_ground {
            self.hover_window.clear();
            return ControlOutput { setpoint: motors_off(header, command.yaw_rad), telemetry: self.telemetry(header) };
        }

        // Errors in world ENU, rotated into the heading-aligned vehicle-1 frame (eq 4.25).
        let yaw = pose.yaw_rad();
        let (s, c) = yaw.sin_cos();
        let world_err = [command.position_m[0] - position[0], command.position_m[1] - position[1]];
        let world_rate = [command.velocity_ff_mps[0] - velocity[0], command.velocity_ff_mps[1] - velocity[1]];
        let forward = [c * world_err[0] + s * world_err[1], c * world_rate[0] + s * world_rate[1]];
        let left = [-s * world_err[0] + c * world_err[1], -s * world_rate[0] + c * world_rate[1]];
        let errors = [forward, left, [height_cmd - height, command.velocity_ff_mps[2] - velocity[2]]];
        let [forward_terms, left_terms, altitude_terms] = std::array::from_fn(|axis| {
            let [error, rate] = errors[axis];
            if self.adaptation_frozen {
                self.axes[axis].hold(error, rate)
            } else {
                self.axes[axis].update(error, rate, dt, self.saturation[axis])
            }
        });

        // Bus pitch (about y, left) > 0 tips the nose down and accelerates
        // forward; bus roll > 0 tips the right side down and accelerates to
        // the right, i.e. away from +y (left).
        let (pitch, roll) = self.limit_tilt(forward_terms.total(), -left_terms.total());
        let (adaptive_pwm, reference_model) = match &mut self.mrac {
            Some(mrac) => {
                let out = mrac.update(height, velocity[2], height_cmd, dt, !self.adaptation_frozen);
                (out.acceleration * self.pwm_per_acceleration, [out.reference[0] as f32, out.reference[1] as f32])
            }
            None => (0.0, [0.0; 2]),
        };
        self.adaptive_pwm = adaptive_pwm;
        let limits = self.config.limits;
        let thrust_raw = self.hover_pwm + altitude_terms.total() + adaptive_pwm;
        let thrust = thrust_raw.clamp(limits.thrust_min_pwm, limits.thrust_max_pwm);
        self.saturation[2] = (thrust_raw - thrust).signum() * f64::from(u8::from(thrust_raw != thrust));
        if !self.adaptation_frozen && thrust.is_finite() && header.timestamp_ns >= self.hover_due_ns {
            self.hover_window.observe(thrust, velocity[2]);
            let period_ns = self.period_ns();
            self.hover_due_ns = (header.timestamp_ns / period_ns + 1) * period_ns;
        }

        let mut telemetry = self.telemetry(header);
        fill_telemetry(&mut telemetry, [forward_terms, left_terms, altitude_terms]);
        telemetry.reference_model = reference_model;
        telemetry.pose_timestamp_ns = pose.header.timestamp_ns;
        telemetry.tracking_error_m = [world_err[0] as f32, world_err[1] as f32, (height_cmd - height) as f32];
        let setpoint = AttitudeSetpoint {
            header,
            pose_timestamp_ns: pose.header.timestamp_ns,
            compute_ns: 0,
            roll_rad: roll as f32,
            pitch_rad: pitch as f32,
            yaw_rad: command.yaw_rad as f32,
            thrust_pwm: thrust as f32,
        };
        ControlOutput { setpoint, telemetry }
    }

    /// Books a tick at `now_ns` and returns the step it integrates, s: the
    /// time since the last tick, but a whole period for the first tick and
    /// for one a period or more after the last (a late or missed deadline
    /// integrates one period, as a fixed-rate loop does).
    fn step_s(&mut self, now_ns: u64) -> f64 {
        let since_ns = self.last_tick_ns.replace(now_ns).map(|last| now_ns.saturating_sub(last));
        match since_ns {
            Some(since) if since < self.period_ns() => since as f64 * 1e-9,
            _ => self.config.period_s(),
        }
    }

    /// The period, ns (at least 1).
    fn period_ns(&self) -> u64 {
        ((self.config.period_s() * 1e9).round() as u64).max(1)
    }

    /// Telemetry stamped `header` with the weights and adaptive output as they
    /// stand (every tick reports them, on the ground and in a blind descent too).
    fn telemetry(&self, header: SampleHeader) -> ControllerTelemetry {
        let mut telemetry = ControllerTelemetry::new(header, self.choice.telemetry_kind());
        let weights: Vec<f32> = self.adaptive_weights().iter().map(|&w| w as f32).collect();
        telemetry.set_adaptive_weights(&weights).expect("regressor sets fit the telemetry (validated)");
        telemetry.adaptive_output_pwm = self.adaptive_pwm as f32;
        telemetry
    }

    /// Limits the tilt (pitch, roll) to the configured angle, scaling both
    /// alike, and records which axes saturated for the anti-windup.
    fn limit_tilt(&mut self, pitch: f64, roll: f64) -> (f64, f64) {
        let limit = self.config.limits.tilt_deg.to_radians();
        let tilt = pitch.hypot(roll);
        if tilt > limit {
            let k = limit / tilt;
            self.saturation[0] = pitch.signum();
            self.saturation[1] = -roll.signum();
            (pitch * k, roll * k)
        } else {
            self.saturation[0] = 0.0;
            self.saturation[1] = 0.0;
            (pitch, roll)
        }
    }

    /// Makes the MRAC's output NaN from now on, as weights gone to infinity
    /// would: the fault the supervised controller's tests inject.
    #[cfg(test)]
    pub(crate) fn poison_for_test(&mut self) {
        self.pwm_per_acceleration = f64::NAN;
    }

    /// Holds the vehicle on the ground from now: motors off, the PID integrators cleared.
    fn set_on_ground(&mut self) {
        self.on_ground = true;
        for axis in &mut self.axes {
            axis.reset();
        }
    }

    /// Touchdown and take-off: down only where the measurement says the
    /// vehicle is on the floor (close to the ground and slow), when landing
    /// or told to idle; up again when a command asks for height. A command
    /// for the ground higher up is flown toward where it points (the
    /// supervisor lands the vehicle first): never motors off in the air.
    fn update_ground_state(&mut self, phase: FlightPhase, height: f64, height_cmd: f64, vertical_speed: f64) {
        let touchdown = self.config.touchdown;
        let grounded_phase = matches!(phase, FlightPhase::Idle | FlightPhase::OnGround);
        let on_floor = self.on_floor(height, vertical_speed);
        // Without the reset this is the thesis's controller, which had no
        // touchdown logic: it flies, and adapts, straight through each landing.
        let landed = (self.config.mrac.reset_on_touchdown || self.failsafe_landing) && phase == FlightPhase::Landing;
        if !self.on_ground && on_floor && (grounded_phase || landed) {
            self.set_on_ground();
        } else if self.on_ground && !grounded_phase && height_cmd > touchdown.height_m {
            self.on_ground = false;
            self.saturation = [0.0; 3];
            if let Some(mrac) = &mut self.mrac {
                if self.config.mrac.reset_on_touchdown {
                    mrac.reset(height, vertical_speed);
                } else {
                    mrac.restart_reference(height, vertical_speed);
                }
            }
        }
    }
}

/// A setpoint that stops the motors, holding heading `yaw` (rad).
fn motors_off(header: SampleHeader, yaw: f64) -> AttitudeSetpoint {
    AttitudeSetpoint {
        header,
        pose_timestamp_ns: 0,
        compute_ns: 0,
        roll_rad: 0.0,
        pitch_rad: 0.0,
        yaw_rad: yaw as f32,
        thrust_pwm: 0.0,
    }
}

fn fill_telemetry(telemetry: &mut ControllerTelemetry, terms: [PidTerms; 3]) {
    for (axis, t) in terms.iter().enumerate() {
        telemetry.pid_proportional[axis] = t.proportional as f32;
        telemetry.pid_integral[axis] = t.integral as f32;
        telemetry.pid_derivative[axis] = t.derivative as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    /// A controller 2 cm below a 0.5 m take-off command, at rest.
    fn flying(choice: ControllerChoice) -> (PositionController, PositionCommand) {
        let mut law = PositionController::new(ControllerConfig::thesis(), choice, &VehicleParams::thesis(), 0.0);
        let pose = Pose::new(SampleHeader::new(1, 0), [0.0, 0.0, 0.48], [1.0, 0.0, 0.0, 0.0], 1, true, 0.0);
        law.observe_pose(&pose);
        let command =
            PositionCommand::new(SampleHeader::new(1, 0), [0.0, 0.0, 0.5], 0.0, [0.0; 3], 1, FlightPhase::TakingOff);
        (law, command)
    }

    #[test]
    fn steps_between_deadlines_integrate_only_the_time_since_the_last_step() {
        let (mut deadlines_only, command) = flying(ControllerChoice::MracRbf);
        let (mut with_poses, _) = flying(ControllerChoice::MracRbf);
        deadlines_only.update(&command, SampleHeader::new(0, 0));
        with_poses.update(&command, SampleHeader::new(0, 0));
        for n in 1..=200u64 {
            let deadline = SampleHeader::new(n * 5 * MS, n);
            let a = deadlines_only.update(&command, deadline);
            // A pose 1.7 ms after each deadline triggers a step of its own.
            with_poses.update(&command, SampleHeader::new(n * 5 * MS - 3_300_000, n));
            let b = with_poses.update(&command, deadline);
            let (ia, ib) = (a.telemetry.pid_integral[2], b.telemetry.pid_integral[2]);
            assert!((ia - ib).abs() <= 1e-3 * ia.abs().max(1.0), "altitude integral {ia} vs {ib} at deadline {n}");
            let (ra, rb) = (a.telemetry.reference_model, b.telemetry.reference_model);
            assert!((ra[0] - rb[0]).abs() < 1e-6 && (ra[1] - rb[1]).abs() < 1e-6, "reference {ra:?} vs {rb:?}");
            // The hover window takes one tick per period, whatever triggered
            // the ticks: its 200 (1 s) fill after the 200th deadline, not before.
            let filled = (deadlines_only.hover_window.estimate_pwm(), with_poses.hover_window.estimate_pwm());
            match filled {
                (None, None) => assert!(n < 199, "not filled at deadline {n}"),
                (Some(a), Some(b)) => {
                    assert!(n >= 199, "filled early, at deadline {n}");
                    assert!((a - b).abs() < 1e-3 * a, "hover estimates {a} vs {b}");
                }
                _ => panic!("one window filled before the other at deadline {n}: {filled:?}"),
            }
        }
        assert!(deadlines_only.axes[2].integral() > 0.0, "the altitude error was integrated at all");
    }

    #[test]
    fn a_late_step_integrates_one_period_as_a_fixed_rate_loop_does() {
        let (mut law, command) = flying(ControllerChoice::Pid);
        law.update(&command, SampleHeader::new(5 * MS, 0));
        let before = law.axes[2].integral();
        // 50 ms of silence (a stalled process): one period's worth, not ten.
        law.update(&command, SampleHeader::new(55 * MS, 1));
        let one_period = law.axes[2].integral() - before;
        law.update(&command, SampleHeader::new(60 * MS, 2));
        let next_period = law.axes[2].integral() - before - one_period;
        assert!((one_period - next_period).abs() < 1e-9 * one_period.abs().max(1.0), "{one_period} vs {next_period}");
    }
}
