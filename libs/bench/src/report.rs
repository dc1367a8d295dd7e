//! The benchmark's verdicts against issue 14's targets, and its printout.

use launch::latency::Percentiles;
use launch::summary::{Summary, VehicleSummary};

use crate::flights::Wake;
use crate::{FlightResult, HopResult, Report, Verdict};

/// The controller's period, ms.
const PERIOD_MS: f64 = 5.0;
/// A stream "holds its rate" at this share of its rate with one vehicle.
const RATE_HELD: f64 = 0.98;
/// Largest peak RSS of any process, MB.
const RSS_LIMIT_MB: f64 = 20.0;

/// Each target of issue 14 against this run's figures.
pub(crate) fn verdicts(hops: &[HopResult], flights: &[FlightResult], realtime: &Result<(), String>) -> Vec<Verdict> {
    let mut verdicts = Vec::new();
    let hop = |transport: &str, waiting: &str| {
        hops.iter().find(|h| h.transport == transport && h.waiting == waiting).map(|h| h.latency)
    };
    for waiting in ["woken", "polling"] {
        if let (Some(iox), Some(udp)) = (hop("iceoryx2", waiting), hop("udp", waiting)) {
            verdicts.push(Verdict {
                target: format!("iceoryx2 hop p99 < 20 us (peer {waiting})"),
                measured: format!("{:.1} us", iox.p99_ms * 1e3),
                met: Some(iox.p99_ms * 1e3 < 20.0),
            });
            let ratio = udp.p99_ms / iox.p99_ms;
            verdicts.push(Verdict {
                target: format!("iceoryx2 hop >= 10x faster than UDP loopback, p99 (peer {waiting})"),
                measured: format!("{ratio:.1}x ({:.1} us against {:.1} us)", iox.p99_ms * 1e3, udp.p99_ms * 1e3),
                met: Some(ratio >= 10.0),
            });
        }
    }
    let find = |wake: Wake, realtime: bool, loaded: bool| {
        flights.iter().find(|f| {
            f.flight.vehicles == 1
                && f.flight.wake == wake
                && f.flight.realtime == realtime
                && f.flight.loaded == loaded
        })
    };
    if let Some(idle) = find(Wake::PoseAndDeadline, false, false) {
        let timing = &first_vehicle(&idle.summary).timing;
        verdicts.push(Verdict {
            target: "NatNet datagram to setpoint p99 < 0.2 ms, idle".to_owned(),
            measured: format!(
                "{:.3} ms (median {:.3} ms)",
                timing.pose_to_setpoint.p99_ms, timing.pose_to_setpoint.median_ms
            ),
            met: Some(timing.pose_to_setpoint.p99_ms < 0.2),
        });
        verdicts.push(Verdict {
            target: "each pose's first setpoint within 1 ms, p99".to_owned(),
            measured: format!("{:.3} ms", timing.pose_to_setpoint.p99_ms),
            met: Some(timing.pose_to_setpoint.p99_ms <= 1.0),
        });
        verdicts.push(period_verdict(
            "deadline period p0.1 to p99.9 within 5 +- 0.5 ms, idle",
            &timing.deadline_period,
            0.5,
            Some(true),
        ));
        let peak = idle.summary.processes.iter().filter_map(|p| p.peak_rss_mb.map(|m| (m, &p.name))).fold(
            None,
            |worst: Option<(f64, &String)>, (m, name)| match worst {
                Some((w, _)) if w >= m => worst,
                _ => Some((m, name)),
            },
        );
        if let Some((mb, name)) = peak {
            verdicts.push(Verdict {
                target: format!("every process under {RSS_LIMIT_MB} MB resident ({} s flight)", idle.flight.duration_s),
                measured: format!("largest {mb:.1} MB ({name})"),
                met: Some(mb < RSS_LIMIT_MB),
            });
        }
        for vehicles in [4, 8] {
            if let Some(fleet) = flights.iter().find(|f| f.flight.vehicles == vehicles) {
                verdicts.push(full_rates(vehicles, &fleet.summary, &idle.summary));
            }
        }
    }
    if let Some(loaded) = find(Wake::PoseAndDeadline, true, true) {
        let period = &first_vehicle(&loaded.summary).timing.deadline_period;
        let granted = realtime.is_ok().then_some(true);
        let mut verdict =
            period_verdict("deadline period within 5 +- 1 ms, both cores loaded, SCHED_FIFO", period, 1.0, granted);
        if let Err(reason) = realtime {
            verdict.measured += &format!("; SCHED_FIFO refused here ({reason}), so flown on the normal scheduler");
        }
        verdicts.push(verdict);
    }
    verdicts
}

/// The verdict on a period's p0.1 and p99.9 within `PERIOD_MS` +- `tolerance_ms`;
/// `judged` `None` reports the figures without a verdict.
fn period_verdict(target: &str, period: &Percentiles, tolerance_ms: f64, judged: Option<bool>) -> Verdict {
    let within =
        (period.p001_ms - PERIOD_MS).abs() <= tolerance_ms && (period.p999_ms - PERIOD_MS).abs() <= tolerance_ms;
    Verdict {
        target: target.to_owned(),
        measured: format!(
            "p0.1 {:.3} ms, p99.9 {:.3} ms (min {:.3}, max {:.3})",
            period.p001_ms, period.p999_ms, period.min_ms, period.max_ms
        ),
        met: judged.map(|_| within),
    }
}

/// The streams whose rate is the publisher's own (the controller's
/// outputs come on deadlines and on poses: their rate depends on how the
/// two fall together, so its deadlines are judged by the missed count).
const FIXED_RATE_STREAMS: [&str; 4] = ["pose", "position-command", "vehicle-telemetry", "truth"];

/// Whether every fixed-rate stream of every vehicle in `fleet` held
/// [`RATE_HELD`] of its rate in the one-vehicle flight `single`, and no
/// controller missed a deadline.
fn full_rates(vehicles: usize, fleet: &Summary, single: &Summary) -> Verdict {
    let mut short = Vec::new();
    for (name, stream) in &fleet.streams {
        let suffix = name.split_once('/').map_or(name.as_str(), |(_, s)| s);
        if !FIXED_RATE_STREAMS.contains(&suffix) {
            continue;
        }
        let reference = single.streams.iter().find(|(n, _)| n.ends_with(&format!("/{suffix}"))).map(|(_, s)| s.rate_hz);
        if let Some(reference) = reference.filter(|&r| r > 0.0) {
            if stream.rate_hz < RATE_HELD * reference {
                short.push(format!("{name} {:.1} Hz of {reference:.1}", stream.rate_hz));
            }
        }
    }
    let misses: u64 = fleet.vehicles.values().map(|v| v.deadline_misses).sum();
    let cpu: f64 = fleet.processes.iter().filter_map(|p| p.cpu_percent).sum();
    Verdict {
        target: format!(
            "{vehicles} simulated vehicles at full rates (pose, command, telemetry, truth >= 98 % of the 1-vehicle rate; no missed deadline)"
        ),
        measured: format!(
            "{} streams short{}; {misses} missed deadlines; CPU {:.1} % of a core per vehicle",
            short.len(),
            if short.is_empty() { String::new() } else { format!(" ({})", short.join(", ")) },
            cpu / vehicles as f64
        ),
        met: Some(short.is_empty() && misses == 0),
    }
}

fn first_vehicle(summary: &Summary) -> &VehicleSummary {
    summary.vehicles.values().next().expect("a flight has a vehicle")
}

/// Prints `report` for a terminal: the figures, then the verdicts.
pub fn print(report: &Report) {
    println!("machine: {}", report.machine);
    match &report.realtime {
        Ok(()) => println!("SCHED_FIFO: granted"),
        Err(reason) => println!("SCHED_FIFO: refused ({reason})"),
    }
    println!("\none Pose hop between two processes, us:");
    println!(
        "{:<10} {:<8} {:>9} {:>9} {:>9} {:>9} {:>6}",
        "transport", "peer", "median", "p99", "p99.9", "max", "lost"
    );
    for h in &report.hops {
        let us = |ms: f64| ms * 1e3;
        let l = &h.latency;
        println!(
            "{:<10} {:<8} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>6}",
            h.transport,
            h.waiting,
            us(l.median_ms),
            us(l.p99_ms),
            us(l.p999_ms),
            us(l.max_ms),
            h.lost
        );
    }
    println!("\nflights (cf1; ms unless marked):");
    println!("{:<62} {:>21} {:>29} {:>10}", "flight", "datagram to setpoint", "deadline period", "compute");
    println!("{:<62} {:>10} {:>10} {:>9} {:>9} {:>9} {:>10}", "", "median", "p99", "p0.1", "p99.9", "max", "p99 (us)");
    for f in &report.flights {
        let t = &first_vehicle(&f.summary).timing;
        println!(
            "{:<62} {:>10.3} {:>10.3} {:>9.3} {:>9.3} {:>9.3} {:>10.1}",
            f.flight.describe(),
            t.pose_to_setpoint.median_ms,
            t.pose_to_setpoint.p99_ms,
            t.deadline_period.p001_ms,
            t.deadline_period.p999_ms,
            t.deadline_period.max_ms,
            t.compute.p99_ms * 1e3
        );
    }
    if let Some(first) = report.flights.first() {
        println!("\nper process, {}:", first.flight.describe());
        println!("{:<24} {:>14} {:>14}", "process", "peak RSS (MB)", "CPU (% core)");
        for p in &first.summary.processes {
            let show = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
            println!("{:<24} {:>14} {:>14}", p.name, show(p.peak_rss_mb), show(p.cpu_percent));
        }
    }
    println!("\ntargets:");
    for v in &report.verdicts {
        let mark = match v.met {
            Some(true) => "met",
            Some(false) => "MISSED",
            None => "not judged",
        };
        println!("{mark:<11} {}: {}", v.target, v.measured);
    }
}
