//! Stopping a flight lands it. The first Ctrl-C, SIGTERM (`systemctl
//! stop`), terminal hang-up or the end of `--duration` sends `land-now` to
//! every vehicle in the air (its controller's failsafe lands it where it
//! is) and waits until each one's controller has stopped its motors, the
//! controller's own touchdown judgement; only then are the processes
//! stopped. The wait is bounded by the controller's reference-model landing
//! time from the vehicle's height plus [`LANDING_MARGIN`]. A second signal
//! stops at once, and says so.

use std::time::{Duration, Instant};

use ipc_types::{open_publisher, BusNode, FlightEvent, FlightEventKind, SampleHeader, StreamPublisher};

use crate::monitor::VehicleMonitor;
use crate::profile::VehicleProfile;

/// Added to the reference model's landing time for the wait's bound.
pub const LANDING_MARGIN: Duration = Duration::from_secs(5);
/// The motors must stay off this long before a vehicle counts as down.
const DOWN_FOR: Duration = Duration::from_millis(500);

/// How a stop's landing ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopOutcome {
    /// Every vehicle was down (or none flew): the processes may stop.
    Landed,
    /// The bound ran out with a vehicle still flying.
    TimedOut,
    /// A second signal: stop at once.
    Interrupted,
}

/// The landing a stop waits for.
#[derive(Debug)]
pub struct StopLanding {
    deadline: Instant,
    signals_at_start: u32,
    /// Per vehicle: whether it was in the air at the stop, and since when its motors are off.
    flying: Vec<(bool, Option<Instant>)>,
    /// The land-now events' publishers: a sample lives while its publisher
    /// does, so they stay up until every process has taken it.
    _events: Vec<StreamPublisher<FlightEvent>>,
}

impl StopLanding {
    /// Sends `land-now` to each vehicle of `monitors` (flying `vehicles`, in
    /// the same order) whose controller has its motors on, and starts the wait.
    pub fn begin(node: &BusNode, monitors: &[VehicleMonitor], vehicles: &[VehicleProfile]) -> anyhow::Result<Self> {
        let mut bound = Duration::ZERO;
        let (mut flying, mut publishers) = (Vec::new(), Vec::new());
        for (monitor, vehicle) in monitors.iter().zip(vehicles) {
            let airborne = monitor.motors_on();
            flying.push((airborne, None));
            if !airborne {
                continue;
            }
            let height = monitor.height_m().unwrap_or(0.0).max(0.0);
            let landing_s =
                vehicle.controller.reference_landing_s(height, -controller::LAND_BELOW_FLOOR_M).unwrap_or(60.0);
            bound = bound.max(Duration::from_secs_f64(landing_s) + LANDING_MARGIN);
            let events = open_publisher::<FlightEvent>(node, &vehicle.name)?;
            let event = FlightEvent::new(SampleHeader::now(0), FlightEventKind::LandNow, std::process::id());
            let heard = events.publish(event)?;
            publishers.push(events);
            eprintln!(
                "[launch] stopping: {} is in the air at {height:.2} m; land-now sent ({heard} listening), waiting up \
                 to {:.1} s for its touchdown (Ctrl-C again stops at once)",
                vehicle.name,
                bound.as_secs_f64()
            );
        }
        let signals_at_start = runtime::shutdown::signals();
        Ok(Self { deadline: Instant::now() + bound, signals_at_start, flying, _events: publishers })
    }

    /// Whether the wait is over, and how, with the vehicles as `monitors` see them now.
    pub fn outcome(&mut self, monitors: &[VehicleMonitor]) -> Option<StopOutcome> {
        if runtime::shutdown::signals() > self.signals_at_start {
            return Some(StopOutcome::Interrupted);
        }
        let now = Instant::now();
        for ((was_flying, off_since), monitor) in self.flying.iter_mut().zip(monitors) {
            *off_since = match (*was_flying, monitor.motors_on()) {
                (false, _) => Some(off_since.unwrap_or(now - DOWN_FOR)),
                (true, true) => None,
                (true, false) => Some(off_since.unwrap_or(now)),
            };
        }
        if self.flying.iter().all(|(_, off)| off.is_some_and(|t| now - t >= DOWN_FOR)) {
            Some(StopOutcome::Landed)
        } else if now >= self.deadline {
            Some(StopOutcome::TimedOut)
        } else {
            None
        }
    }

    /// Whether any vehicle was in the air when the stop began.
    pub fn any_flying(&self) -> bool {
        self.flying.iter().any(|(flying, _)| *flying)
    }
}
