//! The benchmark's flights: the built-in default profile's vehicle, once or
//! several times side by side (each simulated, with its own sim-plant and
//! NatNet ports), with the controller woken by poses or by its deadlines
//! only, with or without a SCHED_FIFO priority for the controller, on an
//! idle machine or under [`crate::load::Load`]. Each is a real
//! `flightstack launch` on a bus of its own.

use std::path::PathBuf;

use anyhow::Context;
use launch::defaults::DefaultFiles;
use launch::summary::Summary;
use launch::LaunchOptions;

use crate::load::Load;

/// The SCHED_FIFO priority the real-time flights give the controller.
pub const CONTROLLER_PRIORITY: u8 = 80;

/// What triggers the controller's steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Wake {
    /// Every fresh pose and every deadline (`compute_on = "pose-and-deadline"`).
    PoseAndDeadline,
    /// The deadlines only, polling the newest pose (`compute_on = "deadline"`).
    Deadline,
}

/// One launch of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Flight {
    /// Simulated vehicles flying at once.
    pub vehicles: usize,
    /// What triggers the controller.
    pub wake: Wake,
    /// Whether the controller asks for SCHED_FIFO ([`CONTROLLER_PRIORITY`]).
    pub realtime: bool,
    /// Whether every core is kept busy meanwhile.
    pub loaded: bool,
    /// How long the processes fly, s.
    pub duration_s: f64,
}

impl Flight {
    /// A short description, e.g. `1 vehicle, pose-and-deadline, idle, normal scheduler`.
    pub fn describe(&self) -> String {
        let wake = match self.wake {
            Wake::PoseAndDeadline => "woken by poses",
            Wake::Deadline => "deadlines only",
        };
        format!(
            "{} vehicle{}, {wake}, {}, {}, {} s",
            self.vehicles,
            if self.vehicles == 1 { "" } else { "s" },
            if self.loaded { "both cores loaded" } else { "idle" },
            if self.realtime { "SCHED_FIFO controller" } else { "normal scheduler" },
            self.duration_s
        )
    }
}

/// Flies `flight` on a bus of its own (`prefix`), with the built-in files
/// copied to `files`; returns launch's summary.
pub fn fly(flight: &Flight, files: &DefaultFiles, prefix: &str) -> anyhow::Result<Summary> {
    let profile = write_profile(flight, files)?;
    // Every process launch starts inherits the bus prefix.
    std::env::set_var(ipc_types::PREFIX_ENV, prefix);
    let _load = flight.loaded.then(Load::on_every_core);
    let options = LaunchOptions {
        profile,
        shown_as: Some(flight.describe()),
        duration_s: Some(flight.duration_s),
        record: None,
        json: None,
        quiet: true,
    };
    let summary = launch::run(&options).with_context(|| format!("launch {}", flight.describe()))?;
    anyhow::ensure!(summary.all_ok(), "a process failed in the flight {}: {:?}", flight.describe(), summary.processes);
    Ok(summary)
}

/// Writes the profile of `flight` beside the built-in files and returns its path.
fn write_profile(flight: &Flight, files: &DefaultFiles) -> anyhow::Result<PathBuf> {
    let controller_file = match flight.wake {
        Wake::PoseAndDeadline => "controllers/thesis.toml".to_owned(),
        Wake::Deadline => {
            let thesis = files.dir().join("controllers/thesis.toml");
            let text = std::fs::read_to_string(&thesis).with_context(|| format!("read {}", thesis.display()))?;
            let deadline_only = text.replace("compute_on = \"pose-and-deadline\"", "compute_on = \"deadline\"");
            anyhow::ensure!(deadline_only != text, "{} names no compute_on to change", thesis.display());
            std::fs::write(files.dir().join("controllers/deadline-only.toml"), deadline_only)?;
            "controllers/deadline-only.toml".to_owned()
        }
    };
    let mut profile = String::new();
    for i in 0..flight.vehicles {
        // Free ports, not Motive's 1510/1511: a stack may be flying on those.
        let (port, command) = (free_udp_port()?, free_udp_port()?);
        profile += &format!(
            "[[vehicle]]\nname = \"cf{n}\"\ncontroller = \"mrac-rbf\"\ncontroller_config = \"{controller_file}\"\n\
             mission = \"missions/ground-effect-cycles.toml\"\nplant = \"plants/thesis-ground-effect.toml\"\n\
             seed = {n}\n[vehicle.mocap]\nlisten = \"127.0.0.1:{port}\"\nserver = \"127.0.0.1\"\n\
             command_port = {command}\n",
            n = i + 1,
        );
        if flight.realtime {
            profile += &format!("[vehicle.realtime.controller]\npriority = {CONTROLLER_PRIORITY}\n");
        }
    }
    let path = files.dir().join("bench.toml");
    std::fs::write(&path, profile).with_context(|| format!("write {}", path.display()))?;
    Ok(path)
}

/// A UDP port on loopback that nobody holds now.
fn free_udp_port() -> anyhow::Result<u16> {
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").context("find a free UDP port")?;
    Ok(socket.local_addr()?.port())
}
