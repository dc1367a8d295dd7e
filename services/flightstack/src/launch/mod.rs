//! `flightstack launch`: every process of a profile as its own OS process
//! on the iceoryx2 bus, watched until Ctrl-C or the duration, then stopped
//! and summarized.

mod monitor;
mod processes;
pub mod profile;
mod summary;

use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::node_with_prefix;
use runtime::DeadlineTimer;

use monitor::VehicleMonitor;
use processes::{binary_dir, Launched, STOP_GRACE};
use profile::{Profile, VehicleProfile};
use summary::{ProcessSummary, Summary};

/// How often `launch` drains the streams it watches, Hz.
const MONITOR_HZ: f64 = 500.0;

/// What to launch and for how long.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The profile file.
    pub profile: PathBuf,
    /// Stop after this many seconds (else on Ctrl-C only).
    pub duration_s: Option<f64>,
    /// Record every stream into this MCAP file.
    pub record: Option<PathBuf>,
    /// Write the summary as JSON here.
    pub json: Option<PathBuf>,
}

/// The command lines of one vehicle's processes: (binary, arguments).
fn vehicle_processes(v: &VehicleProfile) -> Vec<(&'static str, Vec<String>)> {
    let path = |p: &std::path::Path| p.display().to_string();
    let mut mocap = vec![
        "--vehicle".into(),
        v.name.clone(),
        "--listen".into(),
        v.mocap_listen.to_string(),
        "--server".into(),
        v.mocap_server.to_string(),
        "--rigid-body-id".into(),
        v.rigid_body_id.to_string(),
    ];
    if let Some(group) = v.mocap_multicast {
        mocap.extend(["--multicast".into(), group.to_string()]);
    }
    let mut controller = vec![
        "--vehicle".into(),
        v.name.clone(),
        "--controller".into(),
        v.choice.name().into(),
        "--plant".into(),
        path(&v.plant_file),
    ];
    if let Some(file) = &v.controller_file {
        controller.extend(["--controller-config".into(), path(file)]);
    }
    let natnet_target = match v.mocap_multicast {
        Some(group) => std::net::SocketAddr::new(group.into(), v.mocap_listen.port()),
        None => v.mocap_listen,
    };
    let link = match &v.radio {
        Some(uri) => {
            let mut radio = vec![
                "--vehicle".into(),
                v.name.clone(),
                "--uri".into(),
                uri.clone(),
                "--rigid-body-id".into(),
                v.rigid_body_id.to_string(),
            ];
            if uri.starts_with("sim://") {
                radio.extend([
                    "--plant".into(),
                    path(&v.plant_file),
                    "--natnet-target".into(),
                    natnet_target.to_string(),
                    "--seed".into(),
                    v.seed.to_string(),
                ]);
            }
            ("radio", radio)
        }
        None => (
            "sim-plant",
            vec![
                "--vehicle".into(),
                v.name.clone(),
                "--plant".into(),
                path(&v.plant_file),
                "--natnet-target".into(),
                natnet_target.to_string(),
                "--natnet-bind".into(),
                format!("{}:0", v.mocap_server),
                "--rigid-body-id".into(),
                v.rigid_body_id.to_string(),
                "--seed".into(),
                v.seed.to_string(),
            ],
        ),
    };
    vec![
        link,
        ("mocap", mocap),
        ("controller", controller),
        ("waypointer", vec!["--vehicle".into(), v.name.clone(), "--mission".into(), path(&v.mission_file)]),
    ]
}

/// Launches `options.profile`; returns whether every process ended well.
pub fn run(options: &LaunchOptions) -> anyhow::Result<bool> {
    let profile = Profile::load(&options.profile)?;
    let mut needed: Vec<&str> =
        profile.vehicles.iter().flat_map(|v| vehicle_processes(v).into_iter().map(|(binary, _)| binary)).collect();
    if options.record.is_some() {
        needed.push("recorder");
    }
    needed.sort_unstable();
    needed.dedup();
    let dir = binary_dir(&needed)?;
    runtime::shutdown::install();
    let node = node_with_prefix("launch", None)?;
    let mut monitors = profile
        .vehicles
        .iter()
        .map(|v| VehicleMonitor::open(&node, &v.name, v.plant.floor_z_m + v.plant.vehicle.geometry.contact_offset_m))
        .collect::<Result<Vec<_>, _>>()?;

    let mut launched = Vec::new();
    if let Some(out) = &options.record {
        let mut args = vec!["--out".to_owned(), out.display().to_string()];
        args.extend(profile.vehicles.iter().flat_map(|v| ["--vehicle".to_owned(), v.name.clone()]));
        launched.push(Launched::start(&dir, "recorder", "recorder".into(), &args)?);
    }
    for vehicle in &profile.vehicles {
        for (binary, args) in vehicle_processes(vehicle) {
            launched.push(Launched::start(&dir, binary, format!("{}/{binary}", vehicle.name), &args)?);
        }
    }
    eprintln!(
        "launched {} processes from {}{}",
        launched.len(),
        profile.source.display(),
        options.duration_s.map_or(" (Ctrl-C stops them)".into(), |d| format!(" for {d} s"))
    );

    let started = Instant::now();
    let mut timer = DeadlineTimer::at_rate_hz(MONITOR_HZ);
    let mut early_exit = None;
    while !runtime::shutdown::requested() && options.duration_s.is_none_or(|d| started.elapsed().as_secs_f64() < d) {
        let tick = timer.wait();
        for monitor in &mut monitors {
            monitor.poll()?;
        }
        if tick.index.is_multiple_of(50) {
            if let Some(p) = launched.iter_mut().find_map(|p| p.poll().map(|_| p.label.clone())) {
                early_exit = Some(p);
                break;
            }
        }
    }
    if let Some(label) = &early_exit {
        eprintln!("{label} ended early; stopping the others");
    }
    let duration_s = started.elapsed().as_secs_f64();
    let statuses = stop_all(&mut launched);
    for monitor in &mut monitors {
        monitor.poll()?;
    }

    let processes: Vec<ProcessSummary> = launched
        .iter()
        .zip(&statuses)
        .map(|(p, status)| ProcessSummary {
            name: p.label.clone(),
            exit: status.to_string(),
            ok: status.success() && early_exit.as_deref() != Some(p.label.as_str()),
        })
        .collect();
    let summary = Summary {
        profile: profile.source.display().to_string(),
        duration_s,
        streams: monitors.iter().flat_map(summary::stream_summaries).collect(),
        vehicles: monitors
            .iter()
            .zip(&profile.vehicles)
            .map(|(m, v)| (v.name.clone(), summary::vehicle_summary(m, v)))
            .collect(),
        recording: options.record.as_ref().map(|p| p.display().to_string()),
        processes,
    };
    summary::print(&summary);
    if let Some(file) = &options.json {
        std::fs::write(file, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("write {}", file.display()))?;
    }
    Ok(summary.processes.iter().all(|p| p.ok))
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
