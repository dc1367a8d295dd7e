//! What `flightstack launch` watches on the bus while the processes fly: the
//! statistics of every stream of a vehicle, the newest heartbeat of each of
//! its processes, the flight trace (height, command, reference, weights at
//! the controller's deadlines) that the experiment's scoring reads, and the
//! controller's timing.

use std::collections::BTreeMap;

use ipc_types::{
    BusError, BusNode, ComputeTrigger, FailsafeAction, FailsafeReason, FlightPhase, Pose, PositionCommand, Stream,
};
use recorder::{AnySample, AnySubscriber, StreamStats};

use experiment::TraceSample;

use crate::latency::TimingWatch;

/// One vehicle's streams as `launch` sees them.
#[derive(Debug)]
pub struct VehicleMonitor {
    /// The vehicle's name.
    pub name: String,
    subscribers: Vec<AnySubscriber>,
    /// Statistics per stream (not the heartbeat stream: its publishers are many processes).
    pub stats: BTreeMap<&'static str, StreamStats>,
    /// Timestamp of the newest heartbeat by process name (`mocap`, `recorder`, ...), ns.
    pub heartbeats: BTreeMap<String, u64>,
    /// Bus time of the first attitude setpoint, ns.
    pub first_setpoint_ns: Option<u64>,
    /// The flight trace, from the mission start on (s since then).
    pub trace: Vec<TraceSample>,
    /// Largest motion-capture latency seen, s.
    pub max_pose_latency_s: f64,
    /// The controller's deadline misses so far.
    pub deadline_misses: u64,
    /// Bus time of the first position command (the mission start), ns.
    pub mission_start_ns: Option<u64>,
    /// Every change of the failsafe supervisor's action: (bus time ns, action, reason).
    pub failsafe_changes: Vec<(u64, FailsafeAction, FailsafeReason)>,
    /// The controller's timing: pose to setpoint, period, compute time.
    pub timing: TimingWatch,
    ground_z_m: f64,
    pose: Option<Pose>,
    command: Option<PositionCommand>,
    thrust_pwm: f64,
    /// From this bus time on (ns) the flight is being stopped: no more trace
    /// samples or failsafe changes are booked (the stop's landing is no
    /// part of the mission's scoring, nor a fault).
    flight_ended_ns: Option<u64>,
}

impl VehicleMonitor {
    /// Subscribes to every stream of `vehicle`, whose pose rests at `ground_z_m` (m) on the floor.
    pub fn open(node: &BusNode, vehicle: &str, ground_z_m: f64) -> Result<Self, BusError> {
        let subscribers =
            Stream::all().iter().map(|&s| AnySubscriber::open(node, vehicle, s)).collect::<Result<_, _>>()?;
        Ok(Self {
            name: vehicle.to_owned(),
            subscribers,
            stats: BTreeMap::new(),
            heartbeats: BTreeMap::new(),
            first_setpoint_ns: None,
            trace: Vec::new(),
            max_pose_latency_s: 0.0,
            deadline_misses: 0,
            mission_start_ns: None,
            failsafe_changes: Vec::new(),
            timing: TimingWatch::default(),
            ground_z_m,
            pose: None,
            command: None,
            thrust_pwm: 0.0,
            flight_ended_ns: None,
        })
    }

    /// The newest tracked pose's height above the ground, m.
    pub fn height_m(&self) -> Option<f64> {
        self.pose.map(|p| p.position_m[2] - self.ground_z_m)
    }

    /// Whether the newest attitude setpoint has thrust (the controller flies the vehicle).
    pub fn motors_on(&self) -> bool {
        self.thrust_pwm > 0.0
    }

    /// Ends the flight's scoring at bus time `now_ns` (ns): later samples
    /// still count in the stream statistics, not in the trace or the
    /// failsafe changes.
    pub fn end_flight_at(&mut self, now_ns: u64) {
        self.flight_ended_ns.get_or_insert(now_ns);
    }

    /// Takes every queued sample of every stream.
    pub fn poll(&mut self) -> Result<(), BusError> {
        let mut received = Vec::new();
        for subscriber in &self.subscribers {
            subscriber.drain(|s| received.push(s))?;
        }
        // Streams are drained one after another: put the samples back in bus
        // time order, so each controller tick is paired with the pose and
        // command of its own time even after a stall lumped many together.
        received.sort_by_key(|s| s.header().timestamp_ns);
        for sample in received {
            self.observe(sample);
        }
        Ok(())
    }

    fn observe(&mut self, sample: AnySample) {
        let scored = self.flight_ended_ns.is_none_or(|end| sample.header().timestamp_ns < end);
        if let AnySample::Heartbeat(beat) = sample {
            let newest = self.heartbeats.entry(beat.process_name().to_owned()).or_default();
            *newest = (*newest).max(beat.header.timestamp_ns);
            return;
        }
        self.stats.entry(sample.stream().suffix()).or_default().observe(&sample.header());
        match sample {
            AnySample::Pose(pose) => {
                self.timing.pose(&pose);
                self.max_pose_latency_s = self.max_pose_latency_s.max(f64::from(pose.latency_s));
                if pose.is_tracking_valid() {
                    self.pose = Some(pose);
                }
            }
            AnySample::PositionCommand(command) => {
                self.mission_start_ns.get_or_insert(command.header.timestamp_ns);
                self.command = Some(command);
            }
            AnySample::AttitudeSetpoint(setpoint) => {
                self.timing.setpoint(&setpoint);
                self.first_setpoint_ns.get_or_insert(setpoint.header.timestamp_ns);
                self.thrust_pwm = f64::from(setpoint.thrust_pwm);
            }
            AnySample::ControllerTelemetry(telemetry) => {
                self.deadline_misses = telemetry.deadline_misses;
                self.timing.telemetry(&telemetry);
                // The trace is sampled at the deadlines (a period apart, as
                // the scoring expects); steps a pose triggered fly between them.
                if telemetry.trigger() != Ok(ComputeTrigger::Deadline) || !scored {
                    return;
                }
                let (Some(start), Some(pose), Some(command)) = (self.mission_start_ns, self.pose, self.command) else {
                    return;
                };
                let weights: Vec<f64> = telemetry.used_adaptive_weights().iter().map(|&w| f64::from(w)).collect();
                self.trace.push(TraceSample {
                    t_s: telemetry.header.timestamp_ns.saturating_sub(start) as f64 * 1e-9,
                    height_m: pose.position_m[2] - self.ground_z_m,
                    true_position_m: pose.position_m,
                    height_cmd_m: command.position_m[2] - self.ground_z_m,
                    reference_height_m: (!weights.is_empty()).then_some(f64::from(telemetry.reference_model[0])),
                    weights,
                    thrust_pwm: self.thrust_pwm,
                    phase: command.phase().unwrap_or(FlightPhase::Idle),
                    failsafe: self.failsafe_changes.last().map_or(FailsafeAction::None, |&(_, action, _)| action),
                });
            }
            AnySample::FailsafeState(state) if scored => {
                let (Ok(action), Ok(reason)) = (state.action(), state.reason()) else { return };
                if self
                    .failsafe_changes
                    .last()
                    .map_or(action != FailsafeAction::None, |&(_, a, r)| (a, r) != (action, reason))
                {
                    self.failsafe_changes.push((state.header.timestamp_ns, action, reason));
                }
            }
            AnySample::FailsafeState(_)
            | AnySample::VehicleTelemetry(_)
            | AnySample::FlightEvent(_)
            | AnySample::Heartbeat(_)
            | AnySample::SimTruth(_) => {}
        }
    }
}
