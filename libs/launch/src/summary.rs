//! The launch summary: per stream the count, rate and largest gap, per
//! vehicle the tracking indices of the flight beside the lockstep
//! experiment's for the same mission, controller and span, per process how
//! it ended and when it hung; printed and as JSON.

use std::collections::BTreeMap;

use serde::Serialize;

use super::criticality::Criticality;
use super::latency::{ControlTiming, Percentiles};
use super::liveness::HangEpisode;
use super::monitor::VehicleMonitor;
use super::profile::{Profile, VehicleProfile};
use experiment::fleet::{fly_fleet, FleetMember};
use experiment::{score, ControllerResult, FlightTrace};

/// One stream's figures.
#[derive(Debug, Clone, Serialize)]
pub struct StreamSummary {
    /// Samples `launch` received.
    pub count: u64,
    /// The publisher's rate, Hz.
    pub rate_hz: f64,
    /// Largest gap between consecutive samples, s.
    pub largest_gap_s: f64,
    /// Samples `launch` did not see (by sequence number).
    pub sequence_gaps: u64,
}

/// One vehicle's flight.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleSummary {
    /// The altitude law.
    pub controller: String,
    /// Mission time flown, s.
    pub flown_s: f64,
    /// Deadlines the controller missed.
    pub deadline_misses: u64,
    /// The controller's timing: NatNet datagram to setpoint, deadline period, compute time.
    pub timing: ControlTiming,
    /// Largest motion-capture latency, ms.
    pub max_pose_latency_ms: f64,
    /// When the first attitude setpoint was sent, s after the processes were started.
    pub first_setpoint_s: Option<f64>,
    /// The thesis's indices of this multi-process flight.
    pub tracking: ControllerResult,
    /// The same indices of the lockstep experiment over the same span.
    pub lockstep: ControllerResult,
    /// Every change of the failsafe supervisor's action, in order.
    pub failsafe: Vec<FailsafeChange>,
}

/// One change of the failsafe supervisor's action.
#[derive(Debug, Clone, Serialize)]
pub struct FailsafeChange {
    /// When, s after the processes were started.
    pub at_s: f64,
    /// The new action (`None`, `Hold`, `Land`, `BlindDescent`, `MotorsOff`, `EmergencyStop`).
    pub action: String,
    /// Why.
    pub reason: String,
}

/// How one process ended.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessSummary {
    /// Its label, e.g. `cf1/controller`.
    pub name: String,
    /// Its exit status.
    pub exit: String,
    /// Whether it ran to the end and exited with 0.
    pub ok: bool,
    /// What its end means for the flight.
    pub criticality: Criticality,
    /// When it ended on its own (crashed, killed, failed), s after the start; `None` if it ran to the end.
    pub ended_early_at_s: Option<f64>,
    /// The times its heartbeat stopped (hung, e.g. SIGSTOP).
    pub hangs: Vec<HangEpisode>,
    /// What it reported for the summary (e.g. `mocap`: the NatNet version
    /// and camera clock negotiated with Motive).
    pub notes: Vec<String>,
    /// Its peak resident memory, MB; `None` if it had ended before the stop.
    pub peak_rss_mb: Option<f64>,
    /// The CPU time it used over the run's wall time, % of one core; `None`
    /// if it had ended before the stop.
    pub cpu_percent: Option<f64>,
}

impl Summary {
    /// Whether every process ran to the end and exited with 0.
    pub fn all_ok(&self) -> bool {
        self.processes.iter().all(|p| p.ok)
    }
}

/// Everything `launch --json` writes.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The profile file.
    pub profile: String,
    /// Wall time the processes ran, s.
    pub duration_s: f64,
    /// How each process ended.
    pub processes: Vec<ProcessSummary>,
    /// The link process whose end stopped the flight early; `None` if the flight ran to its end
    /// (or Ctrl-C), even when other processes failed.
    pub stopped_by: Option<String>,
    /// How the stop's landing ended (`Landed`, `TimedOut`, `Interrupted`);
    /// `None` when a link process's end stopped the flight.
    pub stop: Option<String>,
    /// Stream figures by `<vehicle>/<stream>`.
    pub streams: BTreeMap<String, StreamSummary>,
    /// Flights by vehicle.
    pub vehicles: BTreeMap<String, VehicleSummary>,
    /// The MCAP recording, if any.
    pub recording: Option<String>,
}

/// The lockstep flights of `profile`'s vehicles, by name: each airspace
/// flown together (`experiment::fly_fleet`, so a fleet's downwash, starting
/// places and separation watch are the multi-process flight's), each vehicle
/// from its initial position.
pub fn lockstep_flights(profile: &Profile) -> anyhow::Result<BTreeMap<String, FlightTrace>> {
    let mut flights = BTreeMap::new();
    for airspace in profile.airspaces() {
        let members: Vec<FleetMember> = airspace.iter().map(|v| v.lockstep_member(0)).collect();
        let flown = fly_fleet(&members, profile.separation.as_ref().map(|s| s.min_m), |_| {}, |_, _| {})?;
        flights.extend(airspace.iter().map(|v| v.name.clone()).zip(flown.traces));
    }
    Ok(flights)
}

/// The summary of `monitor`'s vehicle flown as `vehicle`, whose processes
/// started at `start_ns` (ns), beside its `lockstep` flight.
pub fn vehicle_summary(
    monitor: &VehicleMonitor,
    vehicle: &VehicleProfile,
    mut lockstep: FlightTrace,
    start_ns: u64,
) -> VehicleSummary {
    let flown_s = monitor.trace.last().map_or(0.0, |s| s.t_s);
    let dt_s = vehicle.controller.period_s();
    let multi_process = FlightTrace { samples: monitor.trace.clone(), dt_s };
    lockstep.samples.retain(|s| s.t_s <= flown_s);
    VehicleSummary {
        controller: vehicle.choice.name().to_owned(),
        flown_s,
        deadline_misses: monitor.deadline_misses,
        timing: monitor.timing.timing(),
        max_pose_latency_ms: monitor.max_pose_latency_s * 1e3,
        first_setpoint_s: monitor.first_setpoint_ns.map(|ns| ns.saturating_sub(start_ns) as f64 * 1e-9),
        tracking: score(&multi_process, &vehicle.mission, &vehicle.controller),
        lockstep: score(&lockstep, &vehicle.mission, &vehicle.controller),
        failsafe: monitor
            .failsafe_changes
            .iter()
            .map(|&(ns, action, reason)| FailsafeChange {
                at_s: ns.saturating_sub(start_ns) as f64 * 1e-9,
                action: format!("{action:?}"),
                reason: format!("{reason:?}"),
            })
            .collect(),
    }
}

/// The stream figures of `monitor`'s vehicle, keyed `<vehicle>/<stream>`.
pub fn stream_summaries(monitor: &VehicleMonitor) -> impl Iterator<Item = (String, StreamSummary)> + '_ {
    monitor.stats.iter().map(|(stream, s)| {
        let summary = StreamSummary {
            count: s.count,
            rate_hz: s.rate_hz(),
            largest_gap_s: s.largest_gap_s(),
            sequence_gaps: s.sequence_gaps,
        };
        (format!("{}/{stream}", monitor.name), summary)
    })
}

/// Prints `summary` for a terminal.
pub fn print(summary: &Summary) {
    println!("\n{:<32} {:>8} {:>10} {:>14} {:>8}", "stream", "count", "rate (Hz)", "largest gap", "missed");
    for (name, s) in &summary.streams {
        println!(
            "{name:<32} {:>8} {:>10.2} {:>12.1} ms {:>8}",
            s.count,
            s.rate_hz,
            s.largest_gap_s * 1e3,
            s.sequence_gaps
        );
    }
    for (name, v) in &summary.vehicles {
        println!(
            "\n{name}: {} flew {:.1} s; controller deadline misses {}; largest mocap latency {:.2} ms",
            v.controller, v.flown_s, v.deadline_misses, v.max_pose_latency_ms
        );
        print_timing(&v.timing);
        println!("{:<10} {:<16} {:>16} {:>16}", "section", "index", "multi-process", "lockstep");
        for (label, flight, lockstep) in [
            ("take-off", &v.tracking.takeoff, &v.lockstep.takeoff),
            ("landing", &v.tracking.landing, &v.lockstep.landing),
        ] {
            let rows = [
                ("SSE (cm)", flight.sse_cm, lockstep.sse_cm),
                ("MSE (1e-4 m^2)", flight.mse_1e4, lockstep.mse_1e4),
                ("rise time (s)", flight.rise_s, lockstep.rise_s),
                ("overshoot (%)", flight.overshoot_pct, lockstep.overshoot_pct),
            ];
            for (i, (index, a, b)) in rows.iter().enumerate() {
                let show = |m: Option<f64>, n: usize| m.map_or("-".to_owned(), |m| format!("{m:.3} (n={n})"));
                let section = if i == 0 { label } else { "" };
                println!("{section:<10} {index:<16} {:>16} {:>16}", show(a.mean, a.n), show(b.mean, b.n));
            }
        }
        if v.failsafe.is_empty() {
            println!("failsafe: no action");
        }
        for change in &v.failsafe {
            println!("failsafe at {:.2} s: {} ({})", change.at_s, change.action, change.reason);
        }
    }
    println!("\n{:<32} {:>14} {:>14}", "process", "peak RSS (MB)", "CPU (% core)");
    for p in &summary.processes {
        let show = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
        println!("{:<32} {:>14} {:>14}", p.name, show(p.peak_rss_mb), show(p.cpu_percent));
    }
    for p in &summary.processes {
        for note in &p.notes {
            println!("{}: {note}", p.name);
        }
        for hang in &p.hangs {
            let lasted = hang.duration_s.map_or("until the end".to_owned(), |d| format!("for {d:.2} s"));
            println!("process {} hung at {:.2} s, silent {lasted}", p.name, hang.detected_at_s);
        }
    }
    for p in summary.processes.iter().filter(|p| !p.ok) {
        match p.ended_early_at_s {
            Some(at_s) => {
                println!("process {} failed at {at_s:.2} s: {}; {}", p.name, p.exit, p.criticality.consequence())
            }
            None => println!("process {} failed: {}", p.name, p.exit),
        }
    }
    let failed = summary.processes.iter().any(|p| !p.ok);
    match &summary.stopped_by {
        Some(link) => println!("the flight stopped early: {link} ended"),
        None if failed => println!("the flight continued to its end despite the failures above"),
        None => {}
    }
}

/// The controller's timing, one line per figure.
fn print_timing(timing: &ControlTiming) {
    let row = |what: &str, p: &Percentiles, scale: f64, unit: &str| {
        println!(
            "{what:<36} median {:>8.3} {unit}  p99 {:>8.3} {unit}  p99.9 {:>8.3} {unit}  max {:>8.3} {unit}  (n={})",
            p.median_ms * scale,
            p.p99_ms * scale,
            p.p999_ms * scale,
            p.max_ms * scale,
            p.count
        )
    };
    row("NatNet datagram to setpoint", &timing.pose_to_setpoint, 1.0, "ms");
    row("deadline period", &timing.deadline_period, 1.0, "ms");
    row("compute", &timing.compute, 1e3, "us");
    println!(
        "steps: {} on deadlines, {} on fresh poses; {} poses used by no setpoint (on the ground, refused or overtaken)",
        timing.deadline_steps, timing.pose_steps, timing.poses_unused
    );
}
