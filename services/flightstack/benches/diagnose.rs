//! Benchmark: `flightstack model diagnose` on one hour of 200 Hz flight data
//! (40 flights of the excitation mission with a hidden ground effect, the
//! whole candidate library, held-out scoring), target under 5 s. The baseline,
//! measured in the same run on the same logs, is `flightstack model compare`
//! (reading, differentiating and one residual pass, no fitting).
//!
//! Run with `cargo bench -p flightstack --bench diagnose`. A hand-written
//! harness: it times whole commands as a user runs them and prints median,
//! p99 and the ratio to the baseline.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const FLIGHTS: usize = 40;
const RUNS: usize = 5;

fn flightstack(args: &[&str]) -> Duration {
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_flightstack")).args(args).output().expect("flightstack runs");
    let elapsed = started.elapsed();
    assert!(output.status.success(), "{args:?}: {}", String::from_utf8_lossy(&output.stderr));
    elapsed
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::temp_dir().join(format!("fs-bench-diagnose-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plant = dir.join("truth-200hz.toml");
    let vehicle = repo.join("deploy/vehicles/crazyflie-thesis.toml");
    std::fs::write(
        &plant,
        format!(
            "vehicle = {:?}\n[sensors.mocap]\nrate_hz = 200\n[[effect]]\nid = \"ground-effect\"\nform = \"linear\"\n",
            vehicle.display().to_string()
        ),
    )
    .unwrap();
    let mission = repo.join("deploy/missions/model-lab-excitation.toml");
    let logs = dir.join("logs");
    let p = |path: &Path| path.display().to_string();
    let flights = FLIGHTS.to_string();
    flightstack(&[
        "sim",
        "record",
        "--plant",
        &p(&plant),
        "--mission",
        &p(&mission),
        "--flights",
        &flights,
        "--out",
        &p(&logs),
    ]);
    let mut files: Vec<String> = std::fs::read_dir(&logs).unwrap().map(|e| p(&e.unwrap().path())).collect();
    files.sort();
    let model = p(&repo.join("deploy/models/crazyflie-base.toml"));
    let args = |command: &'static str| {
        let mut a = vec!["model", command];
        a.extend(files.iter().map(String::as_str));
        a.extend(["--model", model.as_str()]);
        a
    };
    let (diagnose, compare) = (args("diagnose"), args("compare"));
    let mut diagnose_times = Vec::new();
    let mut compare_times = Vec::new();
    for _ in 0..RUNS {
        diagnose_times.push(flightstack(&diagnose));
        compare_times.push(flightstack(&compare));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    diagnose_times.sort();
    compare_times.sort();
    let s = |d: Duration| d.as_secs_f64();
    let (median, p99) = (percentile(&diagnose_times, 0.5), percentile(&diagnose_times, 0.99));
    println!("model diagnose, {FLIGHTS} flights ({} files), one hour of 200 Hz data, {RUNS} runs:", files.len());
    println!("  median {:.2} s  p99 {:.2} s", s(median), s(p99));
    println!("baseline model compare on the same logs:");
    println!("  median {:.2} s  p99 {:.2} s", s(percentile(&compare_times, 0.5)), s(percentile(&compare_times, 0.99)));
    println!("ratio diagnose / compare (median): {:.2}", s(median) / s(percentile(&compare_times, 0.5)));
    println!("target under 5 s: {} (median {:.2} s)", if s(median) < 5.0 { "meets" } else { "MISSES" }, s(median));
}
