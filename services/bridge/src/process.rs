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
use ipc_types::{link_alive, node_with_prefix, BusListener, ProcessState, Stream};
use runtime::{DeadlineTimer, HeartbeatSender};
use zenoh::Wait;

use crate::access::{self, Permissions};
use crate::export::{self, Exports};
use crate::import::Imports;
use crate::session::{self, ZenohArgs};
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
         application/octet-stream;flightstack.<Type>, and the sample's own time as its Zenoh timestamp; \
         docs/file-formats.md (\"Zenoh bridge\") gives the layouts. An imported sample older than --max-age-ms \
         on arrival (the two machines' clocks must agree: NTP or chrony), out of order, of the wrong size or \
         holding a NaN is dropped and counted; the rest are stamped with their age on this machine's clock and \
         keep their sequence numbers. docs/security.md says who can do what.\n\n\
         Streams: {}.\n\n\
         Example, the lab PC flying cf1 and a ground station, each with its user in a Zenoh config \
         (deploy/bridge/zenoh-secure.json5):\n  \
         lab PC:         bridge --zenoh-config lab-pc.json5 --listen tcp/192.168.1.10:7447 \\\n  \
         \x20                      --export cf1/pose --export cf1/controller-telemetry \\\n  \
         \x20                      --import cf1/position-command --allow-command-import\n  \
         ground station: bridge --zenoh-config ground.json5 --connect tcp/192.168.1.10:7447 \\\n  \
         \x20                      --import cf1/pose --import cf1/controller-telemetry --export cf1/position-command",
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
    /// Allow importing the streams that command a vehicle (position-command,
    /// events); the Zenoh config must make every peer authenticate.
    #[arg(long)]
    allow_command_import: bool,
    /// Tests on one machine only: command imports without authentication,
    /// accepted only with every endpoint on loopback and no multicast scouting.
    #[arg(long)]
    insecure_loopback_commands: bool,
    /// An imported sample older than this on arrival (ms, by its sender's
    /// timestamp) is dropped and counted; stops and landings pass however old.
    #[arg(long, default_value_t = 150)]
    max_age_ms: u64,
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
    let node = node_with_prefix("bridge", None)?;
    let link_flies = link_alive(&node)?;
    let permissions = Permissions {
        command_import: args.allow_command_import,
        authenticated: session::authenticates(&config, &args.zenoh),
        loopback_only: args.insecure_loopback_commands
            && !args.zenoh.multicast_scouting
            && args.zenoh.endpoints().next().is_some()
            && args.zenoh.endpoints().all(access::on_loopback),
        link_flies,
    };
    if let Err(refused) = access::check_imports(&routes.imports, permissions) {
        Args::command().error(clap::error::ErrorKind::ArgumentConflict, refused).exit();
    }
    let session = zenoh::open(config).wait().map_err(|e| anyhow::anyhow!("open the Zenoh session: {e}"))?;
    let result = bridge(&node, &session, &routes, args.max_age_ms.saturating_mul(1_000_000));
    // Stops Zenoh's runtime whatever happened; a failure here is only worth a warning.
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the Zenoh session: {e}");
    }
    result
}

/// Bridges `routes` between `node`'s bus and `session` until SIGINT/SIGTERM;
/// imports older than `max_age_ns` (ns) are dropped.
fn bridge(node: &ipc_types::BusNode, session: &zenoh::Session, routes: &Routes, max_age_ns: u64) -> anyhow::Result<()> {
    let mut heartbeats = routes
        .vehicles()
        .into_iter()
        .map(|vehicle| HeartbeatSender::open(node, vehicle, "bridge"))
        .collect::<Result<Vec<_>, _>>()?;
    let imports = Imports::start(session, &routes.imports, max_age_ns)?;
    let listeners = export::listeners(node, &routes.exports)?;
    let mut exports = Exports::open(node, session, &routes.exports)?;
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
