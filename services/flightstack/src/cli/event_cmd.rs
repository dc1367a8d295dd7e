//! `flightstack event KIND [--vehicle V]`: send a flight event (land now,
//! emergency stop) to a running stack.

use std::time::Duration;

use clap::{Args, ValueEnum};
use ipc_types::{node_with_prefix, open_publisher, FlightEvent, FlightEventKind, SampleHeader};

/// How long the event's publisher stays up after sending, so every process
/// (the slowest polls at 50 Hz) takes the sample from its queue before it goes.
const LINGER: Duration = Duration::from_millis(300);

/// The events a user can send.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum EventKind {
    /// The waypointer lands where the vehicle is, then idles.
    LandNow,
    /// The radio stops the motors at once (supervisor emergency stop; restart the
    /// Crazyflie after) and the waypointer idles (with sim-plant: the controller then idles the motors).
    EmergencyStop,
}

impl From<EventKind> for FlightEventKind {
    fn from(kind: EventKind) -> Self {
        match kind {
            EventKind::LandNow => FlightEventKind::LandNow,
            EventKind::EmergencyStop => FlightEventKind::EmergencyStop,
        }
    }
}

/// Arguments of `flightstack event`.
#[derive(Debug, Args)]
pub struct EventArgs {
    /// The event.
    kind: EventKind,
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
}

/// Runs `flightstack event`.
pub fn run(args: EventArgs) -> anyhow::Result<()> {
    let node = node_with_prefix("event", None)?;
    let events = open_publisher::<FlightEvent>(&node, &args.vehicle.name)?;
    let event = FlightEvent::new(SampleHeader::now(0), args.kind.into(), std::process::id());
    let delivered = events.publish(event)?;
    anyhow::ensure!(
        delivered > 0,
        "nothing listens on {}: is the stack running, for vehicle {:?}, with the same FLIGHTSTACK_IOX_PREFIX ({})?",
        events.service_name(),
        args.vehicle.name,
        std::env::var(ipc_types::PREFIX_ENV).unwrap_or_else(|_| "unset".into())
    );
    std::thread::sleep(LINGER);
    println!(
        "sent {:?} to {} ({delivered} processes) at {} ns",
        args.kind,
        events.service_name(),
        event.header.timestamp_ns
    );
    Ok(())
}
