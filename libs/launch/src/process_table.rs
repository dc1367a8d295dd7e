//! The process table: every process `launch` can start, as data. Each entry
//! names the binary, the package that builds it, its name on the bus (its
//! heartbeat's process name and its label's last part), what its early end
//! means for the flight, the streams it reads and writes, how its instances
//! and their command lines follow from the profile, and its `main` (so
//! `flightstack` can run as it, [`embedded_main`]). `launch` builds, starts,
//! labels and judges every process from this table, in its order.
//!
//! A new process is a new crate (under `services/`, a workspace member by
//! its place), its dependency in this crate's `Cargo.toml`, and one entry
//! here with its instances function (ARCHITECTURE.md, "Adding a process").

use std::path::Path;

use runtime::realtime::RealtimeSettings;

use crate::criticality::Criticality;
use crate::profile::{Profile, VehicleLink, VehicleProfile};

/// A process's `main`: its command line from the process's arguments.
pub type ProcessMain = fn() -> anyhow::Result<()>;

/// One started copy of a process.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Label of its log lines and summary row: `cf1/controller`,
    /// `cf1+cf2/mocap` for a shared stream, `recorder`.
    pub label: String,
    /// The vehicles whose heartbeat it sends, in profile order.
    pub vehicles: Vec<String>,
    /// Its command line.
    pub args: Vec<String>,
    /// Its real-time settings (`[vehicle.realtime.<role>]` of its
    /// vehicles, which agree), passed as [`runtime::realtime::REALTIME_ENV`].
    pub realtime: Option<RealtimeSettings>,
}

/// One kind of process.
#[derive(Debug, Clone, Copy)]
pub struct ProcessSpec {
    /// The executable's name.
    pub binary: &'static str,
    /// The cargo package that builds it.
    pub package: &'static str,
    /// Its name on the bus: its heartbeat's process name and its label's last part.
    pub role: &'static str,
    /// What its early end means for the flight.
    pub criticality: Criticality,
    /// Whether a landing needs it (the link, motion capture for the
    /// onboard estimator): if `launch` dies, it gets
    /// [`runtime::shutdown::ORPHAN_SIGNAL`] instead of SIGTERM, and lands
    /// its vehicle (or waits for the link to) before it stops.
    pub outlives_launcher: bool,
    /// The streams (`<vehicle>/...`) and sockets it reads.
    pub reads: &'static [&'static str],
    /// The streams and sockets it writes.
    pub writes: &'static [&'static str],
    /// Its instances for a profile (and the recording, if one is asked for).
    pub instances: fn(&Profile, Option<&Path>) -> Vec<Instance>,
    /// Its `main`.
    pub main: ProcessMain,
}

/// Every process `launch` starts, in the order it starts them: the
/// recorder first (it sees every sample), the links before `mocap` (a
/// simulated Motive must be up for the handshake).
pub const PROCESSES: [ProcessSpec; 7] = [
    ProcessSpec {
        binary: "recorder",
        package: "recorder",
        role: "recorder",
        criticality: Criticality::Recording,
        outlives_launcher: false,
        reads: &["every stream"],
        writes: &["MCAP file", "heartbeat"],
        instances: recorder,
        main: run_recorder,
    },
    ProcessSpec {
        binary: "sim-plant",
        package: "sim-plant-process",
        role: "sim-plant",
        criticality: Criticality::Link,
        outlives_launcher: true,
        reads: &["setpoint", "NatNet command port"],
        writes: &["vehicle-telemetry", "truth", "heartbeat", "NatNet frames"],
        instances: sim_plant,
        main: sim_plant_process::process::main,
    },
    ProcessSpec {
        binary: "radio",
        package: "radio",
        role: "radio",
        criticality: Criticality::Link,
        outlives_launcher: true,
        reads: &["setpoint", "pose", "events"],
        writes: &["vehicle-telemetry", "heartbeat", "Crazyradio"],
        instances: radio,
        main: radio::process::main,
    },
    ProcessSpec {
        binary: "radio-sim",
        package: "sim-crazyflie",
        role: "radio",
        criticality: Criticality::Link,
        outlives_launcher: true,
        reads: &["setpoint", "pose", "events", "NatNet command port"],
        writes: &["vehicle-telemetry", "truth", "heartbeat", "NatNet frames"],
        instances: radio_sim,
        main: sim_crazyflie::radio_sim::main,
    },
    ProcessSpec {
        binary: "controller",
        package: "controller",
        role: "controller",
        criticality: Criticality::Flight,
        outlives_launcher: false,
        reads: &["pose", "position-command", "events", "vehicle-telemetry", "heartbeat"],
        writes: &["setpoint", "controller-telemetry", "failsafe", "heartbeat"],
        instances: controller,
        main: controller::process::main,
    },
    ProcessSpec {
        binary: "waypointer",
        package: "waypointer",
        role: "waypointer",
        criticality: Criticality::Flight,
        outlives_launcher: false,
        reads: &["pose", "events"],
        writes: &["position-command", "heartbeat"],
        instances: waypointer,
        main: waypointer::process::main,
    },
    ProcessSpec {
        binary: "mocap",
        package: "mocap",
        role: "mocap",
        criticality: Criticality::Flight,
        outlives_launcher: true,
        reads: &["NatNet frames"],
        writes: &["pose", "heartbeat", "NatNet command port"],
        instances: mocap,
        main: mocap::process::main,
    },
];

/// Every process to start for `profile` (and the recording, if any), in
/// start order: (binary, instance).
pub fn plan(profile: &Profile, record: Option<&Path>) -> Vec<(&'static str, Instance)> {
    PROCESSES.iter().flat_map(|p| (p.instances)(profile, record).into_iter().map(|i| (p.binary, i))).collect()
}

/// The entry of `binary`.
///
/// # Panics
/// When `binary` is not in [`PROCESSES`]: `launch` starts nothing else.
pub fn spec(binary: &str) -> &'static ProcessSpec {
    PROCESSES
        .iter()
        .find(|p| p.binary == binary)
        .unwrap_or_else(|| panic!("{binary} is not in the process table (libs/launch/src/process_table.rs)"))
}

/// The environment variable that makes an executable carrying the process
/// table (`flightstack`) run as the process it names.
pub const EMBEDDED_PROCESS_ENV: &str = "FLIGHTSTACK_PROCESS";

/// The `main` of the process this executable was started as, if any:
/// `launch` sets [`EMBEDDED_PROCESS_ENV`] to the binary's name and argv[0]
/// to the same name (a variable leaked into a shell, with argv[0] the
/// executable's own name, is ignored). A name the table lacks is an error.
pub fn embedded_main() -> Option<Result<ProcessMain, String>> {
    let name = std::env::var(EMBEDDED_PROCESS_ENV).ok()?;
    let argv0 = std::env::args_os().next()?;
    if Path::new(&argv0).file_name()? != name.as_str() {
        return None;
    }
    Some(
        PROCESSES
            .iter()
            .find(|p| p.binary == name)
            .map(|p| p.main)
            .ok_or_else(|| format!("{EMBEDDED_PROCESS_ENV}={name}: no such process in the process table")),
    )
}

/// The recorder's `main`, which ends the process itself on failure.
fn run_recorder() -> anyhow::Result<()> {
    recorder::process::main();
    Ok(())
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The real-time settings of the `role` process serving `vehicles`: the
/// first given (the profile has checked that those given agree).
fn realtime<'a>(vehicles: impl IntoIterator<Item = &'a VehicleProfile>, role: &str) -> Option<RealtimeSettings> {
    vehicles.into_iter().find_map(|v| v.realtime.get(role)).cloned()
}

/// One instance per vehicle for which `args` gives a command line.
fn per_vehicle(profile: &Profile, role: &str, args: impl Fn(&VehicleProfile) -> Option<Vec<String>>) -> Vec<Instance> {
    profile
        .vehicles
        .iter()
        .filter_map(|v| {
            args(v).map(|args| Instance {
                label: format!("{}/{role}", v.name),
                vehicles: vec![v.name.clone()],
                args,
                realtime: realtime([v], role),
            })
        })
        .collect()
}

fn recorder(profile: &Profile, record: Option<&Path>) -> Vec<Instance> {
    let Some(out) = record else { return Vec::new() };
    let mut args = vec!["--out".to_owned(), path(out)];
    args.extend(profile.vehicles.iter().flat_map(|v| ["--vehicle".to_owned(), v.name.clone()]));
    let vehicles = profile.vehicles.iter().map(|v| v.name.clone()).collect();
    vec![Instance { label: "recorder".into(), vehicles, args, realtime: realtime(&profile.vehicles, "recorder") }]
}

/// The simulated Motive's command port, unless the version is pinned (then
/// nobody connects, and it streams unasked).
fn natnet_command(v: &VehicleProfile) -> Vec<String> {
    match &v.natnet_version {
        Some(_) => Vec::new(),
        None => vec!["--natnet-command".into(), format!("{}:{}", v.mocap_server, v.mocap_command_port)],
    }
}

/// Where a simulated Motive sends its frames: the multicast group, or `mocap`'s address.
fn natnet_target(v: &VehicleProfile) -> String {
    match v.mocap_multicast {
        Some(group) => std::net::SocketAddr::new(group.into(), v.mocap_listen.port()).to_string(),
        None => v.mocap_listen.to_string(),
    }
}

/// One `sim-plant` per airspace (the simulated vehicles on one NatNet
/// stream), flying them all in one `Fleet` from their initial positions and
/// playing their one Motive.
fn sim_plant(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    profile
        .airspaces()
        .into_iter()
        .filter(|airspace| matches!(airspace[0].link, VehicleLink::SimPlant(_)))
        .map(|airspace| {
            let members: Vec<serde_json::Value> = airspace
                .iter()
                .map(|v| {
                    let plant = v.link.plant_file().map(path);
                    serde_json::json!({
                        "vehicle": v.name,
                        "plant": plant,
                        "rigid_body_id": v.rigid_body_id,
                        "start_m": [v.initial_position_m[0], v.initial_position_m[1]],
                        "seed": v.seed,
                    })
                })
                .collect();
            let first = airspace[0];
            let mut args = vec![
                "--fleet".into(),
                serde_json::Value::Array(members).to_string(),
                "--natnet-target".into(),
                natnet_target(first),
                "--natnet-bind".into(),
                format!("{}:0", first.mocap_server),
            ];
            args.extend(natnet_command(first));
            shared_instance(&airspace, "sim-plant", args)
        })
        .collect()
}

/// One instance serving `vehicles` (labelled `cf1+cf2/<role>`) with `args`.
fn shared_instance(vehicles: &[&VehicleProfile], role: &str, args: Vec<String>) -> Instance {
    let names: Vec<String> = vehicles.iter().map(|v| v.name.clone()).collect();
    Instance {
        label: format!("{}/{role}", names.join("+")),
        vehicles: names,
        args,
        realtime: realtime(vehicles.iter().copied(), role),
    }
}

/// What both radios take: the vehicle, its rigid body and the arming limits the profile sets.
fn radio_args(v: &VehicleProfile) -> Vec<String> {
    let mut args = vec!["--vehicle".into(), v.name.clone(), "--rigid-body-id".into(), v.rigid_body_id.to_string()];
    args.extend(arming_args(v));
    args
}

/// The arming limits the profile sets, as the radios' flags.
fn arming_args(v: &VehicleProfile) -> Vec<String> {
    let arming = [
        ("--min-battery-v", v.arming.min_battery_v),
        ("--max-yaw-disagreement-deg", v.arming.max_yaw_disagreement_deg),
    ];
    arming.into_iter().filter_map(|(flag, value)| Some([flag.into(), value?.to_string()])).flatten().collect()
}

/// One `radio` per Crazyradio (`radio://<n>/...`: every Crazyflie on
/// dongle `n` shares it, as crazyflie-link multiplexes them), and one per
/// `usb://` or `udp://` vehicle. The profile has checked that the
/// Crazyflies of one dongle agree on the arming limits.
fn radio(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    let mut radios: Vec<Vec<&VehicleProfile>> = Vec::new();
    for v in profile.vehicles.iter().filter(|v| matches!(v.link, VehicleLink::Radio(_))) {
        match radios.iter_mut().find(|r| crate::profile::shares_a_dongle(r[0], v)) {
            Some(radio) => radio.push(v),
            None => radios.push(vec![v]),
        }
    }
    radios
        .into_iter()
        .map(|radio| {
            let uri = |v: &VehicleProfile| match &v.link {
                VehicleLink::Radio(uri) => uri.clone(),
                _ => unreachable!("only radio links are grouped"),
            };
            let args = if let [only] = radio[..] {
                let mut args = radio_args(only);
                args.extend(["--uri".into(), uri(only)]);
                args
            } else {
                let fleet: Vec<serde_json::Value> = radio
                    .iter()
                    .map(|v| serde_json::json!({"vehicle": v.name, "uri": uri(v), "rigid_body_id": v.rigid_body_id}))
                    .collect();
                let mut args = vec!["--fleet".into(), serde_json::Value::Array(fleet).to_string()];
                args.extend(arming_args(radio[0]));
                args
            };
            shared_instance(&radio, "radio", args)
        })
        .collect()
}

fn radio_sim(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    per_vehicle(profile, "radio", |v| {
        let VehicleLink::RadioSim(plant) = &v.link else { return None };
        let mut args = radio_args(v);
        args.extend([
            "--plant".into(),
            path(plant),
            "--natnet-target".into(),
            natnet_target(v),
            "--seed".into(),
            v.seed.to_string(),
        ]);
        args.extend(natnet_command(v));
        Some(args)
    })
}

fn controller(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    per_vehicle(profile, "controller", |v| {
        let mut args = vec![
            "--vehicle".into(),
            v.name.clone(),
            "--controller".into(),
            v.choice.name().into(),
            "--floor-z-m".into(),
            v.plant.floor_z_m.to_string(),
        ];
        if let Some(file) = &v.plant.vehicle_file {
            args.extend(["--vehicle-file".into(), path(file)]);
        }
        if let Some(file) = &v.controller_file {
            args.extend(["--controller-config".into(), path(file)]);
        }
        if let Some(fence) = &v.geofence {
            args.extend(["--geofence".into(), serde_json::to_string(fence).expect("a fence is plain numbers")]);
        }
        if let Some(rule) = &profile.separation {
            let neighbours = profile.vehicles.iter().filter(|w| w.mocap_listen == v.mocap_listen && w.name != v.name);
            args.extend(neighbours.flat_map(|w| ["--neighbour".to_owned(), w.name.clone()]));
            args.extend(["--min-separation-m".into(), rule.min_m.to_string()]);
        }
        Some(args)
    })
}

fn waypointer(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    per_vehicle(profile, "waypointer", |v| {
        Some(vec!["--vehicle".into(), v.name.clone(), "--mission".into(), path(&v.mission_file)])
    })
}

/// One `mocap` per airspace (distinct `mocap.listen` address), in profile
/// order, shared by the vehicles that receive there: Motive sends every
/// rigid body in each frame, and streams unicast to one client port. The
/// profile has checked that vehicles sharing an address share the server
/// and its settings.
fn mocap(profile: &Profile, _: Option<&Path>) -> Vec<Instance> {
    profile.airspaces().into_iter().map(|airspace| mocap_instance(&airspace)).collect()
}

fn mocap_instance(stream: &[&VehicleProfile]) -> Instance {
    let first = stream[0];
    let mut args = vec![
        "--listen".into(),
        first.mocap_listen.to_string(),
        "--server".into(),
        first.mocap_server.to_string(),
        "--command-port".into(),
        first.mocap_command_port.to_string(),
    ];
    for v in stream {
        args.extend(["--body".into(), format!("{}={}", v.name, v.rigid_body_id)]);
    }
    if let Some(group) = first.mocap_multicast {
        args.extend(["--multicast".into(), group.to_string()]);
    }
    if let Some(pinned) = &first.natnet_version {
        args.extend(["--natnet-version".into(), pinned.clone()]);
    }
    shared_instance(stream, "mocap", args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::test_files::{vehicle, write};

    #[test]
    fn each_vehicle_gets_one_link_of_its_kind_and_the_recorder_starts_first() {
        let lab = "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\"";
        let profile = vehicle("real", Some("radio://0/80/2M/E7E7E7E7E7"), lab, "rigid_body_id = 1\n")
            + &vehicle("sitl", Some("udp://127.0.0.1:19850"), lab, "rigid_body_id = 2\n")
            + &vehicle("inproc", Some("sim://"), "listen = \"127.0.0.1:1541\", command_port = 1540", "")
            + &vehicle("plant", None, "listen = \"127.0.0.1:1551\", command_port = 1550", "");
        let profile = Profile::load(&write("plan-mixed", &profile)).unwrap();
        let planned: Vec<(&str, String)> =
            plan(&profile, Some(Path::new("out.mcap"))).into_iter().map(|(b, i)| (b, i.label)).collect();
        let labels = |binary: &str| -> Vec<&str> {
            planned.iter().filter(|(b, _)| *b == binary).map(|(_, l)| l.as_str()).collect()
        };
        assert_eq!(planned[0], ("recorder", "recorder".to_owned()));
        assert_eq!(labels("radio"), ["real/radio", "sitl/radio"]);
        assert_eq!(labels("radio-sim"), ["inproc/radio"]);
        assert_eq!(labels("sim-plant"), ["plant/sim-plant"]);
        assert_eq!(labels("controller").len(), 4);
        assert_eq!(labels("waypointer").len(), 4);
        assert_eq!(labels("mocap"), ["real+sitl/mocap", "inproc/mocap", "plant/mocap"]);
        let last_link = planned.iter().rposition(|(b, _)| spec(b).criticality == Criticality::Link).unwrap();
        let first_mocap = planned.iter().position(|(b, _)| *b == "mocap").unwrap();
        assert!(last_link < first_mocap, "a simulated Motive is up before mocap connects: {planned:?}");
        assert!(plan(&profile, None).iter().all(|(b, _)| *b != "recorder"), "no recording, no recorder");
    }

    /// The streams of the table form a graph: each is a bus stream or a
    /// named outside endpoint, and every stream read is written by a process
    /// of the table (`events` by the operator's `flightstack event` too).
    #[test]
    fn every_stream_read_is_written_by_some_process() {
        let outside = ["NatNet frames", "NatNet command port", "Crazyradio", "MCAP file", "every stream"];
        let streams: Vec<&str> = ipc_types::Stream::all().iter().map(|s| s.suffix()).collect();
        for p in &PROCESSES {
            for name in p.reads.iter().chain(p.writes) {
                assert!(streams.contains(name) || outside.contains(name), "{}: unknown stream {name}", p.binary);
            }
        }
        for p in &PROCESSES {
            for read in p.reads.iter().filter(|r| streams.contains(r) && **r != "events") {
                assert!(
                    PROCESSES.iter().any(|w| w.writes.contains(read)),
                    "{} reads {read}, nobody writes it",
                    p.binary
                );
            }
        }
    }

    /// The command reference's table of processes has a row for each.
    #[test]
    fn the_command_reference_describes_every_process() {
        let reference = std::fs::read_to_string(crate::repository_root().join("docs/cli.md")).unwrap();
        for p in &PROCESSES {
            let row = format!("\n| `{}` |", p.binary);
            assert!(reference.contains(&row), "docs/cli.md has no row for {}", p.binary);
        }
    }

    #[test]
    fn vehicles_on_one_motive_stream_share_one_mocap_and_simulated_ones_have_their_own() {
        let lab = "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\", multicast = \"239.255.42.99\"";
        let real = |name: &str, id: i32| {
            vehicle(name, Some("radio://0/80/2M/E7E7E7E7E7"), lab, &format!("rigid_body_id = {id}\n"))
        };
        let sim = vehicle("sim1", None, "listen = \"127.0.0.1:1531\", command_port = 1530", "");
        let file = write("mocap-streams", &(real("cf1", 1) + &sim + &real("cf2", 4)));
        let mocaps = mocap(&Profile::load(&file).unwrap(), None);
        assert_eq!(mocaps.len(), 2, "{mocaps:?}");
        assert_eq!(mocaps[0].label, "cf1+cf2/mocap");
        assert_eq!(mocaps[0].vehicles, ["cf1", "cf2"]);
        let args = mocaps[0].args.join(" ");
        assert_eq!(
            args,
            "--listen 0.0.0.0:1511 --server 10.0.0.5 --command-port 1510 --body cf1=1 --body cf2=4 \
             --multicast 239.255.42.99"
        );
        assert_eq!(mocaps[1].label, "sim1/mocap");
        assert!(mocaps[1].args.join(" ").contains("--listen 127.0.0.1:1531 --server 127.0.0.1 --command-port 1530"));
    }

    /// Each binary once, and built by the package the table names (from `cargo metadata`).
    #[test]
    fn every_binary_is_built_by_its_package() {
        let metadata = std::process::Command::new(env!("CARGO"))
            .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
            .current_dir(crate::repository_root())
            .output()
            .unwrap();
        assert!(metadata.status.success(), "{}", String::from_utf8_lossy(&metadata.stderr));
        let metadata: serde_json::Value = serde_json::from_slice(&metadata.stdout).unwrap();
        for p in &PROCESSES {
            assert_eq!(PROCESSES.iter().filter(|q| q.binary == p.binary).count(), 1, "{} twice", p.binary);
            let package = metadata["packages"].as_array().unwrap().iter().find(|q| q["name"] == p.package);
            let package = package.unwrap_or_else(|| panic!("{}: no package {}", p.binary, p.package));
            let bins: Vec<&str> = package["targets"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"))
                .map(|t| t["name"].as_str().unwrap())
                .collect();
            assert!(bins.contains(&p.binary), "package {} builds {bins:?}, not {}", p.package, p.binary);
        }
    }

    #[test]
    fn a_fleet_shares_one_sim_plant_and_each_controller_watches_its_neighbours() {
        let fleet = Profile::load(&crate::repository_root().join("deploy/fleets/crossing.toml")).unwrap();
        let plants = sim_plant(&fleet, None);
        assert_eq!(plants.len(), 1);
        assert_eq!(plants[0].label, "cf1+cf2+cf3+cf4/sim-plant");
        let json = &plants[0].args[plants[0].args.iter().position(|a| a == "--fleet").unwrap() + 1];
        let members: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(members[1]["vehicle"], "cf2");
        assert_eq!(members[1]["start_m"], serde_json::json!([0.6, 0.0]));
        assert_eq!(members[3]["rigid_body_id"], 4);
        let controllers = controller(&fleet, None);
        let cf2 = controllers[1].args.join(" ");
        assert!(cf2.contains("--neighbour cf1 --neighbour cf3 --neighbour cf4 --min-separation-m 0.3"), "{cf2}");
        assert_eq!(mocap(&fleet, None).len(), 1);
    }

    #[test]
    fn crazyflies_on_one_crazyradio_share_one_radio_process() {
        let lab = "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\"";
        let on = |name: &str, uri: &str, id: i32| vehicle(name, Some(uri), lab, &format!("rigid_body_id = {id}\n"));
        let text = on("cf1", "radio://0/80/2M/E7E7E7E701", 1)
            + &on("cf2", "radio://0/80/2M/E7E7E7E702", 2)
            + &on("cf3", "radio://1/90/2M/E7E7E7E703", 3)
            + &on("cf4", "udp://127.0.0.1:19850", 4);
        let radios = radio(&Profile::load(&write("radio-dongles", &text)).unwrap(), None);
        let labels: Vec<&str> = radios.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(labels, ["cf1+cf2/radio", "cf3/radio", "cf4/radio"]);
        let fleet = &radios[0].args[radios[0].args.iter().position(|a| a == "--fleet").unwrap() + 1];
        let fleet: serde_json::Value = serde_json::from_str(fleet).unwrap();
        assert_eq!(fleet[1]["uri"], "radio://0/80/2M/E7E7E7E702");
        assert_eq!(fleet[1]["rigid_body_id"], 2);
        assert!(radios[1].args.join(" ").contains("--vehicle cf3 --rigid-body-id 3"));
        let disagree =
            text.replacen("rigid_body_id = 2\n", "rigid_body_id = 2\n[vehicle.arming]\nmin_battery_v = 3.5\n", 1);
        let error = format!("{:#}", Profile::load(&write("radio-arming", &disagree)).unwrap_err());
        assert!(error.contains("key `arming`") && error.contains("cf1"), "{error}");
    }
}
