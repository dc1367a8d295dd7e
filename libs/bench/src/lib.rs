//! `flightstack bench`: in one run, the figures issue 14 asks for, each
//! against its target, measured on this machine and compared within the run:
//!
//! - one `Pose` hop between two processes over iceoryx2 against UDP loopback ([`hop`]);
//! - NatNet datagram received to setpoint published, the controller woken by
//!   poses against deadlines only; the deadline period idle and with every
//!   core loaded ([`load`]), with and without SCHED_FIFO; peak RSS and CPU of
//!   each process; 1, 4 and 8 simulated vehicles ([`flights`]).

pub mod flights;
pub mod hop;
pub mod load;
mod report;

use std::process::Command;

use launch::defaults::DefaultFiles;
use launch::latency::Percentiles;
use launch::summary::Summary;
use serde::Serialize;

use flights::{Flight, Wake};
use hop::{Transport, Waiting};
pub use report::print;

/// How long the benchmark runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Length {
    /// Every figure with few samples, well under a minute (CI).
    Short,
    /// The full run, about four minutes: a 60 s flight, 20 s for the others.
    Full,
}

/// One hop measurement.
#[derive(Debug, Clone, Serialize)]
pub struct HopResult {
    /// `iceoryx2` or `udp`.
    pub transport: &'static str,
    /// `woken` or `polling`.
    pub waiting: &'static str,
    /// The hop's latency.
    pub latency: Percentiles,
    /// Samples the peer did not receive (a state stream keeps the newest few).
    pub lost: usize,
}

/// One flight and what it showed.
#[derive(Debug, Clone, Serialize)]
pub struct FlightResult {
    /// What flew.
    pub flight: Flight,
    /// Launch's summary of it.
    pub summary: Summary,
}

/// One target of issue 14 and whether this run met it.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// What is measured and the target.
    pub target: String,
    /// What this run measured.
    pub measured: String,
    /// Met (`Some(true)`), missed (`Some(false)`), or not measurable here (`None`, e.g. SCHED_FIFO refused).
    pub met: Option<bool>,
}

/// Everything one run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The machine: cores, CPU model, kernel.
    pub machine: String,
    /// Whether this machine grants SCHED_FIFO (tried on a thread of the benchmark), and if not why.
    pub realtime: Result<(), String>,
    /// The hops.
    pub hops: Vec<HopResult>,
    /// The flights.
    pub flights: Vec<FlightResult>,
    /// Each target against its figure.
    pub verdicts: Vec<Verdict>,
}

/// Runs every measurement; `peer` starts the hop's receiving process with
/// the given arguments (see [`hop::measure`]); `progress` hears what runs.
pub fn run(
    length: Length,
    peer: impl Fn(&[String]) -> Command,
    mut progress: impl FnMut(&str),
) -> anyhow::Result<Report> {
    let (hops_each, long_s, short_s) = match length {
        Length::Short => (1_000, 6.0, 4.0),
        Length::Full => (5_000, 60.0, 20.0),
    };
    let prefix = |what: &str| format!("fsbench_{}_{what}_", std::process::id());
    let mut hops = Vec::new();
    for transport in [Transport::Iceoryx2, Transport::Udp] {
        for waiting in [Waiting::Woken, Waiting::Polling] {
            progress(&format!("{} hops over {}, peer {}", hops_each, transport.name(), waiting.name()));
            std::env::set_var(ipc_types::PREFIX_ENV, prefix("hop"));
            let measured = hop::measure(transport, waiting, hops_each, &peer)?;
            hops.push(HopResult {
                transport: transport.name(),
                waiting: waiting.name(),
                latency: Percentiles::of_ns(&measured.latencies_ns),
                lost: measured.lost,
            });
        }
    }
    let realtime = realtime_permitted();
    let one = |wake, realtime, loaded, duration_s| Flight { vehicles: 1, wake, realtime, loaded, duration_s };
    let plan = [
        one(Wake::PoseAndDeadline, false, false, long_s),
        one(Wake::Deadline, false, false, short_s),
        one(Wake::PoseAndDeadline, true, false, short_s),
        one(Wake::PoseAndDeadline, false, true, short_s),
        one(Wake::PoseAndDeadline, true, true, short_s),
        Flight { vehicles: 4, ..one(Wake::PoseAndDeadline, false, false, short_s) },
        Flight { vehicles: 8, ..one(Wake::PoseAndDeadline, false, false, short_s) },
    ];
    let files = DefaultFiles::write()?;
    let mut flights = Vec::new();
    for (i, flight) in plan.iter().enumerate() {
        progress(&format!("flight {}/{}: {}", i + 1, plan.len(), flight.describe()));
        let summary = flights::fly(flight, &files, &prefix(&format!("flight{i}")))?;
        flights.push(FlightResult { flight: *flight, summary });
    }
    let verdicts = report::verdicts(&hops, &flights, &realtime);
    Ok(Report { machine: machine(), realtime, hops, flights, verdicts })
}

/// Whether this process may use SCHED_FIFO: tried on a thread of its own,
/// which then ends (the rest of the benchmark keeps the normal scheduler).
fn realtime_permitted() -> Result<(), String> {
    let settings = runtime::realtime::RealtimeSettings { priority: Some(1), ..Default::default() };
    let outcome = std::thread::spawn(move || runtime::realtime::apply(&settings)).join();
    match outcome.map(|o| o.priority) {
        Ok(runtime::realtime::Setting::Applied) => Ok(()),
        Ok(runtime::realtime::Setting::Refused(reason)) => Err(reason),
        Ok(runtime::realtime::Setting::NotAsked) | Err(_) => Err("could not be tried".to_owned()),
    }
}

/// Cores, CPU model and kernel of this machine.
fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find_map(|l| l.strip_prefix("model name"))
                .map(|m| m.trim_start_matches([' ', '\t', ':']).to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".to_owned());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map_or("unknown kernel".to_owned(), |k| k.trim().to_owned());
    format!("{cores} cores, {model}, Linux {kernel}")
}
