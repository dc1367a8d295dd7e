//! `flightstack launch`: every process of a profile as its own OS process
//! on the iceoryx2 bus, watched until Ctrl-C or the duration (their streams,
//! their heartbeats, their exits: only the link process's end stops the
//! flight early), then landed ([`stop`]), stopped and summarized.

mod criticality;
pub mod defaults;
pub mod fleet;
pub mod latency;
mod liveness;
mod monitor;
pub mod process_table;
mod processes;
pub mod profile;
mod resources;
pub mod separation;
mod stop;
pub mod summary;

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::{cleanup_dead_nodes, monotonic_now_ns, node_with_prefix, BusNode};
use runtime::DeadlineTimer;

use liveness::Liveness;
use monitor::VehicleMonitor;
use process_table::spec;
pub use process_table::{embedded_main, EMBEDDED_PROCESS_ENV};
use processes::{Launched, ProcessBinaries, STOP_GRACE};
use profile::Profile;
use stop::{StopLanding, StopOutcome};
use summary::{ProcessSummary, Summary};

/// How often `launch` drains the streams it watches, Hz.
const MONITOR_HZ: f64 = 500.0;

/// What to launch and for how long.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The profile file.
    pub profile: PathBuf,
    /// How the output and the summary name the profile (`None`: by its path).
    pub shown_as: Option<String>,
    /// Stop after this many seconds (else on Ctrl-C only).
    pub duration_s: Option<f64>,
    /// Record every stream into this MCAP file.
    pub record: Option<PathBuf>,
    /// Write the summary as JSON here.
    pub json: Option<PathBuf>,
    /// Print no summary (the caller reports); progress and failures still go to stderr.
    pub quiet: bool,
}

/// Launches `options.profile`; returns the summary it printed (and wrote).
pub fn run(options: &LaunchOptions) -> anyhow::Result<Summary> {
    let profile = Profile::load(&options.profile)?;
    let shown_as = options.shown_as.clone().unwrap_or_else(|| profile.source.display().to_string());
    let planned = process_table::plan(&profile, options.record.as_deref());
    let mut needed: Vec<&str> = planned.iter().map(|(binary, _)| *binary).collect();
    needed.dedup();
    let dir = ProcessBinaries::find(&needed)?;
    runtime::shutdown::install();
    let node = node_with_prefix("launch", None)?;
    // What processes killed earlier on this prefix left behind (iceoryx2's
    // default config also does this when a node is created).
    report_dead_nodes(&node, "from an earlier run");
    let mut monitors = profile
        .vehicles
        .iter()
        .map(|v| VehicleMonitor::open(&node, &v.name, v.plant.floor_z_m + v.plant.vehicle.geometry.contact_offset_m))
        .collect::<Result<Vec<_>, _>>()?;

    let mut launched = Vec::new();
    // Whose heartbeat is whose: (vehicle, process name) to the process's label.
    let mut heartbeat_labels = HashMap::new();
    for (binary, instance) in planned {
        for vehicle in &instance.vehicles {
            heartbeat_labels.insert((vehicle.clone(), spec(binary).role.to_owned()), instance.label.clone());
        }
        launched.push(Launched::start(&dir, binary, instance)?);
    }
    for p in &launched {
        eprintln!("[launch] started {} (pid {})", p.label, p.pid());
    }
    eprintln!(
        "launched {} processes from {}{}",
        launched.len(),
        shown_as,
        options.duration_s.map_or(" (Ctrl-C stops them)".into(), |d| format!(" for {d} s"))
    );

    let started = Instant::now();
    let start_ns = monotonic_now_ns();
    let since_start_s = |ns: u64| ns.saturating_sub(start_ns) as f64 * 1e-9;
    let mut timer = DeadlineTimer::at_rate_hz(MONITOR_HZ);
    let mut liveness = Liveness::new(start_ns);
    let mut ended_early: Vec<Option<f64>> = vec![None; launched.len()];
    let mut setpoints_announced = vec![false; monitors.len()];
    let mut stopped_by = None;
    let mut stopping: Option<StopLanding> = None;
    let mut stop_outcome = None;
    loop {
        let stop_asked = runtime::shutdown::requested()
            || runtime::shutdown::orphaned()
            || options.duration_s.is_some_and(|d| started.elapsed().as_secs_f64() >= d);
        if stop_asked && stopping.is_none() {
            let now_ns = monotonic_now_ns();
            for monitor in &mut monitors {
                monitor.end_flight_at(now_ns);
            }
            stopping = Some(StopLanding::begin(&node, &monitors, &profile.vehicles)?);
        }
        if let Some(outcome) = stopping.as_mut().and_then(|landing| landing.outcome(&monitors)) {
            report_stop(outcome, stopping.as_ref().is_some_and(StopLanding::any_flying));
            stop_outcome = Some(outcome);
            break;
        }
        let tick = timer.wait();
        for (monitor, announced) in monitors.iter_mut().zip(&mut setpoints_announced) {
            monitor.poll()?;
            if let (false, Some(ns)) = (*announced, monitor.first_setpoint_ns) {
                *announced = true;
                eprintln!("[launch] {}: setpoints flowing {:.2} s after the start", monitor.name, since_start_s(ns));
            }
        }
        if tick.index.is_multiple_of(50) {
            stopped_by = check_exits(&mut launched, &mut ended_early, &mut liveness, &node, since_start_s);
            if stopped_by.is_some() {
                break;
            }
        }
        for monitor in &monitors {
            for (process, &stamp_ns) in &monitor.heartbeats {
                if let Some(label) = heartbeat_labels.get(&(monitor.name.clone(), process.clone())) {
                    if let Some(resumed) = liveness.beat(label, stamp_ns) {
                        eprintln!("[launch] {resumed}");
                    }
                }
            }
        }
        for hung in liveness.check(monotonic_now_ns()) {
            eprintln!("[launch] {hung}");
        }
    }
    let duration_s = started.elapsed().as_secs_f64();
    // Read while they still run: a process that has exited has no /proc entry.
    let usages: Vec<Option<resources::Usage>> = launched.iter().map(|p| resources::usage(p.pid())).collect();
    let statuses = stop_all(&mut launched);
    for monitor in &mut monitors {
        monitor.poll()?;
    }

    let processes: Vec<ProcessSummary> = launched
        .iter()
        .zip(&statuses)
        .zip(&ended_early)
        .zip(&usages)
        .map(|(((p, status), &ended_early_at_s), usage)| ProcessSummary {
            name: p.label.clone(),
            exit: status.to_string(),
            ok: status.success() && ended_early_at_s.is_none(),
            criticality: spec(&p.binary).criticality,
            ended_early_at_s,
            hangs: liveness.episodes(&p.label),
            notes: p.notes(),
            peak_rss_mb: usage.map(|u| u.peak_rss_mb),
            cpu_percent: usage.map(|u| 100.0 * u.cpu_s / duration_s),
        })
        .collect();
    let mut lockstep = summary::lockstep_flights(&profile)?;
    let summary = Summary {
        profile: shown_as.clone(),
        duration_s,
        streams: monitors.iter().flat_map(summary::stream_summaries).collect(),
        vehicles: monitors
            .iter()
            .zip(&profile.vehicles)
            .map(|(m, v)| {
                let lockstep = lockstep.remove(&v.name).expect("every vehicle flies in lockstep");
                (v.name.clone(), summary::vehicle_summary(m, v, lockstep, start_ns))
            })
            .collect(),
        recording: options.record.as_ref().map(|p| p.display().to_string()),
        processes,
        stopped_by,
        stop: stop_outcome.map(|o| format!("{o:?}")),
    };
    if !options.quiet {
        summary::print(&summary);
    }
    if let Some(file) = &options.json {
        std::fs::write(file, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("write {}", file.display()))?;
    }
    Ok(summary)
}

/// Books the processes that ended since the last call (`ended_early[i]`:
/// when, s after the start, from `since_start_s` of the bus clock), reports
/// each with what it means for the flight, and removes their nodes from the
/// bus if they died without leaving it. Returns the label of an ended link
/// process: the flight must stop.
fn check_exits(
    launched: &mut [Launched],
    ended_early: &mut [Option<f64>],
    liveness: &mut Liveness,
    node: &BusNode,
    since_start_s: impl Fn(u64) -> f64,
) -> Option<String> {
    let mut stop = None;
    let mut any = false;
    for (p, ended) in launched.iter_mut().zip(ended_early.iter_mut()).filter(|(_, e)| e.is_none()) {
        let Some(status) = p.poll() else { continue };
        let at_s = since_start_s(monotonic_now_ns());
        *ended = Some(at_s);
        any = true;
        liveness.ended(&p.label);
        let criticality = spec(&p.binary).criticality;
        eprintln!("[launch] {} ended at {at_s:.2} s ({status}); {}", p.label, criticality.consequence());
        if criticality.stops_flight() {
            stop.get_or_insert_with(|| p.label.clone());
        }
    }
    if any {
        report_dead_nodes(node, "of the ended process");
    }
    stop
}

/// Says how the stop's landing ended (`flew`: whether a vehicle was in the air when it began).
fn report_stop(outcome: StopOutcome, flew: bool) {
    match outcome {
        StopOutcome::Landed if flew => {
            eprintln!("[launch] every vehicle is down, its motors off: stopping the processes")
        }
        StopOutcome::Landed => {}
        StopOutcome::TimedOut => eprintln!(
            "[launch] the landing did not end in time: stopping the processes; a vehicle still in the air is left \
             to its link's fallback (the onboard land)"
        ),
        StopOutcome::Interrupted => eprintln!(
            "[launch] stopping at once (second signal): a vehicle still in the air is left to its link's fallback \
             (the onboard land)"
        ),
    }
}

/// Removes the dead nodes on `node`'s bus and says how many there were (`whose`: whose they were).
fn report_dead_nodes(node: &BusNode, whose: &str) {
    let cleanup = cleanup_dead_nodes(node);
    if cleanup.cleaned > 0 || cleanup.failed > 0 {
        eprintln!(
            "[launch] removed {} dead iceoryx2 node(s) {whose} ({} could not be removed)",
            cleanup.cleaned, cleanup.failed
        );
    }
}

/// Stops the flight processes, then the recorder (so it records to the
/// end); returns each one's exit status, in `launched` order.
fn stop_all(launched: &mut [Launched]) -> Vec<ExitStatus> {
    let is_recorder = |p: &Launched| p.label == "recorder";
    let mut statuses: Vec<Option<ExitStatus>> = vec![None; launched.len()];
    for last in [false, true] {
        for p in launched.iter_mut().filter(|p| is_recorder(p) == last) {
            p.terminate();
        }
        let deadline = Instant::now() + STOP_GRACE;
        for (i, p) in launched.iter_mut().enumerate().filter(|(_, p)| is_recorder(p) == last) {
            statuses[i] = Some(p.finish(deadline));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    statuses.into_iter().map(|s| s.expect("every process was stopped")).collect()
}

/// The repository root, for tests that read the deploy files.
#[cfg(test)]
fn repository_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}
