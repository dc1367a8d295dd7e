//! The lockstep harness: plant, sensors and the firmware attitude loop
//! stepped together in simulated time, in process, as fast as the CPU allows.
//! Outer loops (position control, missions) drive it through
//! [`Simulation::set_command`] and read [`Simulation::step`]'s motion-capture
//! frames, exactly as the real-time processes do over the bus.

use attitude_lqr::{AttitudeCommand, AttitudeController, AttitudeState, MotorPwm};

use crate::plant::Plant;
use crate::plant_file::{PlantConfig, FIRMWARE_RATE_HZ};
use crate::sensors::{Mocap, MocapSample, Onboard, OnboardReading};

/// Where the vehicle starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// Resting on the floor at x, y (m), heading yaw (rad).
    OnFloor {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// Heading, rad.
        yaw: f64,
    },
    /// In free flight, level and still, at this position (m), motors at hover.
    Hovering {
        /// Position, m, world ENU.
        position: [f64; 3],
    },
}

/// How many physics steps at `physics_hz` lie between samples of a
/// `rate_hz` stream set by `flag`; an error names the flag when the rate
/// does not divide the physics rate.
pub fn steps_per_sample(flag: &str, rate_hz: u32, physics_hz: u32) -> Result<u64, String> {
    if rate_hz > 0 && physics_hz.is_multiple_of(rate_hz) {
        Ok(u64::from(physics_hz / rate_hz))
    } else {
        Err(format!("{flag} {rate_hz} must divide the physics rate {physics_hz} Hz"))
    }
}

/// Plant, sensors and firmware in lockstep.
#[derive(Debug, Clone)]
pub struct Simulation {
    plant: Plant,
    firmware: AttitudeController,
    mocap: Mocap,
    onboard: Onboard,
    physics_dt_s: f64,
    steps_per_firmware_tick: u64,
    step_index: u64,
    command: AttitudeCommand,
    motor_command: MotorPwm,
    last_reading: Option<OnboardReading>,
}

impl Simulation {
    /// A simulation of `config` from `start`; `seed` fixes every random draw.
    pub fn new(config: &PlantConfig, start: Start, seed: u64) -> Self {
        let model = config.force_model();
        let plant = match start {
            Start::OnFloor { x, y, yaw } => Plant::on_floor(model, x, y, yaw),
            Start::Hovering { position } => {
                let hover = config.vehicle.hover_pwm();
                let flight = crate::state::FlightState::at_rest(position.into());
                Plant::airborne(model, flight, [hover; 4])
            }
        };
        Self {
            plant,
            firmware: AttitudeController::default(),
            mocap: Mocap::new(&config.mocap, seed),
            onboard: Onboard::new(&config.onboard, seed.wrapping_add(0x9e37_79b9_7f4a_7c15)),
            physics_dt_s: 1.0 / f64::from(config.physics_rate_hz),
            steps_per_firmware_tick: u64::from(config.physics_rate_hz / FIRMWARE_RATE_HZ),
            step_index: 0,
            command: AttitudeCommand::default(),
            motor_command: [0; 4],
            last_reading: None,
        }
    }

    /// Sets the attitude setpoint the firmware tracks from its next tick on.
    pub fn set_command(&mut self, command: AttitudeCommand) {
        self.command = command;
    }

    /// Sets the force other vehicles exert on this one (a neighbour's
    /// downwash), N, world ENU, held until set again.
    pub fn set_interaction_force(&mut self, force_world: nalgebra::Vector3<f64>) {
        self.plant.set_interaction_force(force_world);
    }

    /// Advances one physics step; returns the motion-capture frame delivered
    /// during it, if any. The firmware runs on every
    /// `physics_rate / 500`-th step, before the physics, with zero-order hold.
    pub fn step(&mut self) -> Option<MocapSample> {
        if self.step_index.is_multiple_of(self.steps_per_firmware_tick) {
            let reading = self.onboard.read(&self.plant.state().flight);
            let state = AttitudeState {
                rates_flu: [reading.gyro.x as f32, reading.gyro.y as f32, reading.gyro.z as f32],
                euler: reading.euler.map(|a| a as f32),
            };
            self.motor_command = self.firmware.step(&state, &self.command);
            self.last_reading = Some(reading);
        }
        self.plant.step(self.physics_dt_s, self.motor_command);
        self.step_index += 1;
        self.mocap.update(self.time_s(), &self.plant.state().flight)
    }

    /// Runs `seconds` of simulated time, discarding motion-capture frames.
    pub fn run_for(&mut self, seconds: f64) {
        let steps = (seconds / self.physics_dt_s).round() as u64;
        for _ in 0..steps {
            self.step();
        }
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.step_index as f64 * self.physics_dt_s
    }

    /// Simulated time, ns (the bus timestamp in lockstep runs).
    pub fn time_ns(&self) -> u64 {
        (self.step_index as f64 * self.physics_dt_s * 1e9).round() as u64
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The motor commands the firmware is holding, PWM.
    pub fn motor_command(&self) -> MotorPwm {
        self.motor_command
    }

    /// The last onboard reading the firmware used.
    pub fn last_reading(&self) -> Option<&OnboardReading> {
        self.last_reading.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn firmware_runs_at_500_hz_with_1_khz_physics() {
        let config = PlantConfig::thesis_default();
        let mut sim = Simulation::new(&config, Start::Hovering { position: [0.0, 0.0, 1.0] }, 1);
        sim.set_command(AttitudeCommand { euler: [0.0; 3], thrust_pwm: 40000.0 });
        let mut changes = 0;
        let mut last = sim.motor_command();
        for _ in 0..1000 {
            sim.step();
            if sim.motor_command() != last {
                changes += 1;
                last = sim.motor_command();
            }
        }
        // Gyro noise changes the output on every firmware tick: 500 in 1 s.
        assert!((480..=500).contains(&changes), "{changes}");
    }

    #[test]
    fn same_seed_same_flight_other_seed_other_noise() {
        let config = PlantConfig::thesis_default();
        let fly = |seed| {
            let mut sim = Simulation::new(&config, Start::Hovering { position: [0.0, 0.0, 1.0] }, seed);
            sim.set_command(AttitudeCommand { euler: [0.05, 0.0, 0.0], thrust_pwm: config.vehicle.hover_pwm() as f32 });
            let frames: Vec<_> = (0..500).filter_map(|_| sim.step()).collect();
            (frames, sim.plant().state().flight)
        };
        assert_eq!(fly(3), fly(3));
        assert_ne!(fly(3).1, fly(4).1);
    }

    #[test]
    fn a_rate_must_divide_the_physics_rate() {
        assert_eq!(steps_per_sample("--truth-hz", 200, 1000), Ok(5));
        let err = steps_per_sample("--truth-hz", 300, 1000).unwrap_err();
        assert!(err.contains("--truth-hz 300") && err.contains("1000 Hz"), "{err}");
        assert!(steps_per_sample("--truth-hz", 0, 1000).is_err());
    }
}
