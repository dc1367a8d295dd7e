//! `bridge`: the bus beyond one machine. Publishes chosen local streams on
//! Zenoh (`--export cf1/pose` puts each `cf1/pose` sample on the key
//! expression `flightstack/cf1/pose`) and publishes chosen Zenoh streams on
//! the local bus (`--import cf1/position-command`), so a ground station
//! records and tails a flying machine's streams and sends it commands. The
//! export side is a loop woken by the exported streams' listeners (and a
//! 10 Hz deadline for the heartbeats); the import side a thread fed by
//! Zenoh's callbacks ([`crate::import`]). Zenoh's own runtime does the
//! network I/O; its `Wait` API keeps both sides synchronous, since iceoryx2
//! ports stay on their thread.

use std::ops::ControlFlow;

use anyhow::Context;
use clap::{CommandFactory, Parser};
use ipc_types::{node_with_prefix, BusListener, ProcessState, Stream};
use runtime::{DeadlineTimer, HeartbeatSender};
use zenoh::Wait;

use crate::export::{self, Exports};
use crate::import::Imports;
use crate::session::ZenohArgs;
use crate::{Route, Routes};

/// The export loop's deadline rate, Hz: the heartbeats' rate, and how
/// often the shutdown flag is looked at when no sample comes.
const DEADLINE_HZ: f64 = 10.0;

/// What `bridge --help` says after the options: the wire format, the
/// streams and an example.
fn after_help() -> String {
    let streams: Vec<&str> = Stream::all().iter().map(Stream::suffix).collect();
    format!(
        "Each sample crosses as its payload's repr(C) bytes (little-endian, padding zeroed) with the encoding \
         application/octet-stream;flightstack.<Type>; docs/file-formats.md (\"Zenoh bridge\") gives the layouts. \
         An imported sample is stamped with this machine's clock (header.timestamp_ns) and keeps its sequence \
         number; one of the wrong size or holding a NaN is dropped with a warning.\n\n\
         Streams: {}.\n\n\
         Example, the lab PC flying cf1 and a ground station:\n  \
         lab PC:         bridge --listen tcp/0.0.0.0:7447 --export cf1/pose --export cf1/controller-telemetry \\\n  \
         \x20                      --import cf1/position-command\n  \
         ground station: bridge --connect tcp/<lab-pc>:7447 --import cf1/pose --import cf1/controller-telemetry \\\n  \
         \x20                      --export cf1/position-command",
        streams.join(", ")
    )
}

/// Command line of the `bridge` process.
#[derive(Debug, Parser)]
#[command(version, about, after_help = after_help())]
struct Args {
    /// A local stream to publish on Zenoh as flightstack/<vehicle>/<stream> (repeat for several).
    #[arg(long = "export", value_name = "VEHICLE/STREAM", value_parser = Route::parse)]
    exports: Vec<Route>,
    /// A stream to take from Zenoh's flightstack/<vehicle>/<stream> onto the local bus (repeat for several).
    #[arg(long = "import", value_name = "VEHICLE/STREAM", value_parser = Route::parse)]
    imports: Vec<Route>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs the `bridge` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    let routes = Routes::new(args.exports, args.imports)
        .unwrap_or_else(|e| Args::command().error(clap::error::ErrorKind::ArgumentConflict, e).exit());
    let config = args
        .zenoh
        .config()
        .unwrap_or_else(|e| Args::command().error(clap::error::ErrorKind::InvalidValue, format!("{e:#}")).exit());
    let session = zenoh::open(config).wait().map_err(|e| anyhow::anyhow!("open the Zenoh session: {e}"))?;
    let result = bridge(&session, &routes);
    // Stops Zenoh's runtime whatever happened; a failure here is only worth a warning.
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the Zenoh session: {e}");
    }
    result
}

/// Bridges `routes` through `session` until SIGINT/SIGTERM.
fn bridge(session: &zenoh::Session, routes: &Routes) -> anyhow::Result<()> {
    let node = node_with_prefix("bridge", None)?;
    let mut heartbeats = routes
        .vehicles()
        .into_iter()
        .map(|vehicle| HeartbeatSender::open(&node, vehicle, "bridge"))
        .collect::<Result<Vec<_>, _>>()?;
    let imports = Imports::start(session, &routes.imports)?;
    let listeners = export::listeners(&node, &routes.exports)?;
    let mut exports = Exports::open(&node, session, &routes.exports)?;
    let names = |routes: &[Route]| match routes {
        [] => "none".to_owned(),
        _ => routes.iter().map(Route::to_string).collect::<Vec<_>>().join(" "),
    };
    tracing::info!(
        zenoh_id = %session.zid(),
        exports = names(&routes.exports),
        imports = names(&routes.imports),
        "bridging"
    );
    let wake_on: Vec<&BusListener> = listeners.iter().collect();
    let mut timer = DeadlineTimer::at_rate_hz(DEADLINE_HZ);
    let exported = runtime::wake_loop(&wake_on, &mut timer, |_| -> anyhow::Result<ControlFlow<()>> {
        for heartbeat in &mut heartbeats {
            heartbeat.beat(ProcessState::Running);
        }
        exports.pass_on()?;
        Ok(ControlFlow::Continue(()))
    });
    // The import thread ends at the flag, also when the export loop failed.
    runtime::shutdown::request();
    let imported = imports.stop();
    exported.context("export")?;
    imported.context("import")?;
    tracing::info!("stopped");
    Ok(())
}
