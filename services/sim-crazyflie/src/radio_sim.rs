//! The `radio-sim` process: the `radio` process flying the link-level simulated Crazyflie
//! in its own process, through the same crazyflie-lib code as a real one
//! (`flightstack launch` starts it for a profile's `radio = "sim://"`). It
//! serves NatNet frames like Motive when `--natnet-target` is given and
//! publishes the vehicle's true state on `<vehicle>/truth` (simulation only).

use std::sync::Arc;
use std::time::Duration;

use crate::sim_vehicle_args::{InProcess, SimVehicleArgs};
use clap::Parser;
use radio::process::{Link, LinkArgs};

/// Command line of `radio-sim`.
#[derive(Debug, Parser)]
#[command(name = "radio-sim", version, about)]
struct Args {
    #[command(flatten)]
    link: LinkArgs,
    #[command(flatten)]
    sim: SimVehicleArgs,
    /// Fault injection: take the simulated radio link down at this many
    /// seconds after the start ...
    #[arg(long)]
    sim_drop_link_at_s: Option<f64>,
    /// ... for this long, s.
    #[arg(long, default_value_t = 1.0)]
    sim_drop_link_for_s: f64,
    /// Rate of the simulated vehicle's true state on `<vehicle>/truth`, Hz
    /// (a divisor of the physics rate).
    #[arg(long, default_value_t = sim_io::truth::DEFAULT_TRUTH_HZ)]
    truth_hz: u32,
}

/// Runs the `radio-sim` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    // The simulated vehicle outlives its connections, like a real one.
    let (first, handle) = args.sim.start(args.link.rigid_body_id)?;
    if let Some(at_s) = args.sim_drop_link_at_s {
        let (handle, for_s) = (handle.clone(), args.sim_drop_link_for_s);
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(at_s));
            tracing::warn!("fault injection: simulated radio link down for {for_s} s");
            handle.set_link_up(false);
            std::thread::sleep(Duration::from_secs_f64(for_s));
            handle.set_link_up(true);
            tracing::warn!("fault injection: simulated radio link back");
        });
    }
    let vehicle = InProcess::new(first, handle, "--truth-hz", args.truth_hz)?;
    radio::process::fly(&args.link, Link::InProcess(Arc::new(vehicle)))
}
