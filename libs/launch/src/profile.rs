//! Launch profiles: which processes fly which vehicles, with which
//! controller, mission and plant (simulated) or radio and vehicle file (real). TOML; paths are relative to the
//! profile file; every error names the file and the key.

use std::collections::BTreeMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use controller::{ControllerChoice, ControllerConfig};
use failsafe::Geofence;
use runtime::realtime::RealtimeSettings;
use serde::Deserialize;
use sim_plant::plant_file::PlantConfig;
use toml::Table;
use vehicle::VehicleParams;
use waypointer::{Mission, MissionRunner, SegmentKind, StartPose};

use crate::fleet;
use crate::separation::{check_missions, Separation};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    #[serde(rename = "vehicle")]
    vehicles: Vec<VehicleFile>,
    separation: Option<Separation>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleFile {
    name: String,
    controller: String,
    controller_config: Option<PathBuf>,
    mission: PathBuf,
    plant: Option<PathBuf>,
    vehicle: Option<PathBuf>,
    floor_z_m: Option<f64>,
    radio: Option<String>,
    #[serde(default = "default_rigid_body")]
    rigid_body_id: i32,
    #[serde(default = "default_seed")]
    seed: u64,
    mocap: MocapFile,
    geofence: Option<Geofence>,
    #[serde(default)]
    arming: ArmingFile,
    #[serde(default)]
    realtime: BTreeMap<String, RealtimeSettings>,
    initial_position: Option<[f64; 3]>,
}

/// The radio's checks before the motors unlock (`[vehicle.arming]`): each
/// key given goes to the radio as its flag; the defaults are the radio's
/// (`radio --help`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmingFile {
    /// Lowest battery voltage at rest, V.
    pub min_battery_v: Option<f64>,
    /// Largest difference between the onboard yaw and Motive's, degrees.
    pub max_yaw_disagreement_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MocapFile {
    listen: SocketAddr,
    #[serde(default = "localhost")]
    server: IpAddr,
    multicast: Option<Ipv4Addr>,
    #[serde(default = "motive_command_port")]
    command_port: u16,
    natnet_version: Option<String>,
}

/// Motive's default command port.
fn motive_command_port() -> u16 {
    1510
}

fn default_rigid_body() -> i32 {
    1
}
fn default_seed() -> u64 {
    1
}
fn localhost() -> IpAddr {
    IpAddr::V4(Ipv4Addr::LOCALHOST)
}

/// One vehicle of a profile, its files loaded and checked.
#[derive(Debug, Clone)]
pub struct VehicleProfile {
    /// Vehicle name (the streams' `<vehicle>/` part).
    pub name: String,
    /// Altitude law.
    pub choice: ControllerChoice,
    /// The controller file, if one is named (else the thesis's).
    pub controller_file: Option<PathBuf>,
    /// The loaded controller configuration.
    pub controller: ControllerConfig,
    /// The mission file.
    pub mission_file: PathBuf,
    /// The loaded mission.
    pub mission: Mission,
    /// How the vehicle is reached: which link process flies it.
    pub link: VehicleLink,
    /// The plant the simulator flies; for a real vehicle the embedded thesis
    /// plant with its vehicle file and floor (`vehicle`, `floor_z_m`), which
    /// the controller flies and the summary's lockstep comparison simulates.
    pub plant: PlantConfig,
    /// Motive's streaming id of the rigid body.
    pub rigid_body_id: i32,
    /// Seed of the simulator's sensor noise.
    pub seed: u64,
    /// Where the mocap process receives NatNet data.
    pub mocap_listen: SocketAddr,
    /// The NatNet server whose datagrams count.
    pub mocap_server: IpAddr,
    /// The multicast group, if Motive multicasts.
    pub mocap_multicast: Option<Ipv4Addr>,
    /// Motive's command port on `mocap_server` (the handshake; in simulation
    /// the simulated Motive's).
    pub mocap_command_port: u16,
    /// A pinned NatNet version (major.minor) instead of the handshake, for a
    /// server that cannot answer one.
    pub natnet_version: Option<String>,
    /// The box and speed limit the vehicle must keep to, if any.
    pub geofence: Option<Geofence>,
    /// The radio's checks before the motors unlock.
    pub arming: ArmingFile,
    /// Opt-in real-time settings by process name (`[vehicle.realtime.<process>]`,
    /// the process's role in the process table: `controller`, `radio`, ...).
    pub realtime: BTreeMap<String, RealtimeSettings>,
    /// Where the vehicle rests at the start, m, world ENU (z on its floor):
    /// the simulator starts it there, and the fence and separation checks
    /// place its mission from there (the origin unless the file says).
    pub initial_position_m: [f64; 3],
}

impl VehicleProfile {
    /// The vehicle as a member of a lockstep fleet flight, its noise seeded
    /// with its seed plus `seed_offset`.
    pub fn lockstep_member(&self, seed_offset: u64) -> experiment::fleet::FleetMember<'_> {
        experiment::fleet::FleetMember {
            name: self.name.clone(),
            setup: experiment::FlightSetup {
                plant: &self.plant,
                controller: self.controller.clone(),
                choice: self.choice,
                mission: &self.mission,
                seed: self.seed.wrapping_add(seed_offset),
            },
            start_xy_m: [self.initial_position_m[0], self.initial_position_m[1]],
        }
    }
}

/// How a vehicle is reached, from its `radio` and `plant` keys.
#[derive(Debug, Clone, PartialEq)]
pub enum VehicleLink {
    /// No `radio`: the `sim-plant` process flies this plant file.
    SimPlant(PathBuf),
    /// `radio = "sim://"`: the radio process with the link-level simulated
    /// Crazyflie in process (`radio-sim`) flies this plant file.
    RadioSim(PathBuf),
    /// A real Crazyflie, or one simulated outside (`udp://` to a firmware
    /// SITL or `sim-crazyflie`): the `radio` process at this URI
    /// (`radio://0/80/2M/E7E7E7E7E7`, `usb://0`, `udp://127.0.0.1:19850`).
    Radio(String),
}

impl VehicleLink {
    /// The plant file, when the vehicle is simulated here.
    pub fn plant_file(&self) -> Option<&Path> {
        match self {
            Self::SimPlant(file) | Self::RadioSim(file) => Some(file),
            Self::Radio(_) => None,
        }
    }
}

/// A loaded launch profile or fleet file.
#[derive(Debug, Clone)]
pub struct Profile {
    /// The file it came from.
    pub source: PathBuf,
    /// The vehicles, each with its own processes.
    pub vehicles: Vec<VehicleProfile>,
    /// The minimum separation between vehicles of one airspace, if set.
    pub separation: Option<Separation>,
}

impl Profile {
    /// Loads and checks `file`, a profile (`[[vehicle]]` tables) or a fleet
    /// file (`fleet_version`, [`crate::fleet`]), and every file it names.
    pub fn load(file: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(file).with_context(|| format!("read profile {}", file.display()))?;
        let table: Table = toml::from_str(&text).with_context(|| format!("profile {}", file.display()))?;
        let (vehicles, separation, labels) = if fleet::is_fleet(&table) {
            let fleet = fleet::vehicles(&table, file)?;
            let labels: Vec<String> = fleet
                .vehicles
                .iter()
                .map(|v| format!("fleet {}: vehicles.{}", file.display(), v["name"].as_str().unwrap_or("?")))
                .collect();
            let vehicles = fleet
                .vehicles
                .into_iter()
                .zip(&labels)
                .map(|(v, label)| vehicle_file(v, &table, label))
                .collect::<anyhow::Result<Vec<_>>>()?;
            (vehicles, fleet.separation, labels)
        } else {
            let parsed: ProfileFile =
                toml::Value::Table(table).try_into().with_context(|| format!("profile {}", file.display()))?;
            if let Some(rule) = &parsed.separation {
                rule.check().map_err(|(key, reason)| {
                    anyhow::anyhow!("profile {}: key `separation.{key}`: {reason}", file.display())
                })?;
            }
            let labels =
                (0..parsed.vehicles.len()).map(|i| format!("profile {}: vehicle[{i}]", file.display())).collect();
            (parsed.vehicles, parsed.separation, labels)
        };
        let dir = file.parent().unwrap_or(Path::new("."));
        if vehicles.is_empty() {
            bail!("profile {}: key `vehicle`: at least one [[vehicle]] is needed", file.display());
        }
        let vehicles = vehicles
            .into_iter()
            .zip(&labels)
            .map(|(v, label)| resolve(v, dir).with_context(|| label.clone()))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for (i, v) in vehicles.iter().enumerate() {
            check_against_earlier(v, &vehicles[..i]).map_err(|reason| anyhow::anyhow!("{}: {reason}", labels[i]))?;
        }
        let profile = Self { source: file.to_owned(), vehicles, separation };
        if let Some(rule) = &profile.separation {
            for airspace in profile.airspaces() {
                check_missions(&airspace, rule).map_err(|reason| anyhow::anyhow!("{}: {reason}", file.display()))?;
            }
        }
        check_realtime(&profile)?;
        Ok(profile)
    }

    /// The vehicles grouped by airspace, in profile order: those on one
    /// NatNet stream (one `mocap.listen`) fly in one room, and in simulation
    /// in one `sim-plant`.
    pub fn airspaces(&self) -> Vec<Vec<&VehicleProfile>> {
        let mut airspaces: Vec<Vec<&VehicleProfile>> = Vec::new();
        for v in &self.vehicles {
            match airspaces.iter_mut().find(|a| a[0].mocap_listen == v.mocap_listen) {
                Some(airspace) => airspace.push(v),
                None => airspaces.push(vec![v]),
            }
        }
        airspaces
    }
}

/// A fleet vehicle's merged table as a profile's `[[vehicle]]`; an unknown
/// key is named where the fleet file (`file`) wrote it.
fn vehicle_file(merged: Table, file: &Table, label: &str) -> anyhow::Result<VehicleFile> {
    let name = merged["name"].as_str().unwrap_or_default().to_owned();
    toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| {
        let message = e.message().to_owned();
        let unknown = message.strip_prefix("unknown field `").and_then(|rest| rest.split('`').next());
        match unknown.and_then(|key| fleet::locate_key(file, &name, key)) {
            Some(place) => anyhow::anyhow!("{label}: key `{place}`: {message}"),
            None => anyhow::anyhow!("{label}: {message}"),
        }
    })
}

/// Refuses a `[vehicle.realtime.<process>]` table naming no process of its
/// vehicle, and vehicles sharing a process (`mocap` on one NatNet stream,
/// the `recorder`) that give it different settings.
fn check_realtime(profile: &Profile) -> anyhow::Result<()> {
    // Every process that could run, the recorder too.
    let planned = crate::process_table::plan(profile, Some(Path::new("recording.mcap")));
    let role = |binary: &str| crate::process_table::spec(binary).role;
    for (i, v) in profile.vehicles.iter().enumerate() {
        let mut roles: Vec<&str> =
            planned.iter().filter(|(_, instance)| instance.vehicles.contains(&v.name)).map(|(b, _)| role(b)).collect();
        roles.dedup();
        if let Some(name) = v.realtime.keys().find(|name| !roles.contains(&name.as_str())) {
            bail!(
                "profile {}: vehicle[{i}]: key `realtime.{name}`: {} runs no process {name:?} (its processes: {})",
                profile.source.display(),
                v.name,
                roles.join(", ")
            );
        }
    }
    for (binary, instance) in &planned {
        let given = |name: &String| {
            profile.vehicles.iter().find(|v| v.name == *name).and_then(|v| v.realtime.get(role(binary)))
        };
        let mut settings = instance.vehicles.iter().filter_map(|name| given(name).map(|s| (name, s)));
        if let Some((first, theirs)) = settings.next() {
            if let Some((other, _)) = settings.find(|(_, s)| *s != theirs) {
                bail!(
                    "profile {}: key `realtime.{}`: {first} and {other} share one {} process but give it \
                     different settings",
                    profile.source.display(),
                    role(binary),
                    instance.label
                );
            }
        }
    }
    Ok(())
}

/// Whether the vehicle's own link process plays its Motive (`sim-plant`, or
/// the radio's `sim://`), answering the handshake on its command port.
fn simulates_its_motive(v: &VehicleProfile) -> bool {
    v.link.plant_file().is_some()
}

/// Refuses what clashes between `v` and the vehicles before it: a name
/// twice; two simulated Motives on one command port; and a shared NatNet
/// stream (one `mocap.listen`, so one `mocap` process and one room) whose
/// vehicles disagree on the server, mix simulated and real vehicles, hold a
/// vehicle that simulates its own Motive (`radio = "sim://"`), or share a
/// rigid body. Simulated vehicles of one stream fly in one `sim-plant`,
/// which plays their one Motive.
fn check_against_earlier(v: &VehicleProfile, earlier: &[VehicleProfile]) -> Result<(), String> {
    if earlier.iter().any(|w| w.name == v.name) {
        return Err(format!("key `name`: {:?} is taken by an earlier vehicle", v.name));
    }
    let handshakes = |w: &VehicleProfile| simulates_its_motive(w) && w.natnet_version.is_none();
    let other_motive = |w: &&VehicleProfile| w.mocap_listen != v.mocap_listen && handshakes(w);
    if handshakes(v) && earlier.iter().filter(other_motive).any(|w| w.mocap_command_port == v.mocap_command_port) {
        return Err("mocap.command_port must differ between simulated Motives (each NatNet stream's own)".into());
    }
    if let Some(w) = earlier.iter().find(|w| shares_a_dongle(w, v) && w.arming != v.arming) {
        return Err(format!(
            "key `arming`: {} shares {}'s Crazyradio (one radio process), so its arming limits must be {}'s too",
            v.name, w.name, w.name
        ));
    }
    let Some(stream) = earlier.iter().find(|w| w.mocap_listen == v.mocap_listen) else { return Ok(()) };
    let shared =
        format!("mocap.listen {} is {}'s too (one NatNet stream, one mocap process)", v.mocap_listen, stream.name);
    let in_process_motive = |w: &VehicleProfile| matches!(w.link, VehicleLink::RadioSim(_));
    if in_process_motive(v) || in_process_motive(stream) {
        return Err(format!("{shared}, but `radio = \"sim://\"` streams its own Motive: give it its own mocap.listen"));
    }
    if simulates_its_motive(v) != simulates_its_motive(stream) {
        return Err(format!("{shared}, but one is simulated and the other real: a room is one or the other"));
    }
    let settings =
        |w: &VehicleProfile| (w.mocap_server, w.mocap_command_port, w.mocap_multicast, w.natnet_version.clone());
    if settings(v) != settings(stream) {
        return Err(format!("{shared}, so mocap.server, command_port, multicast and natnet_version must be its too"));
    }
    if let Some(twin) = earlier.iter().find(|w| w.mocap_listen == v.mocap_listen && w.rigid_body_id == v.rigid_body_id)
    {
        return Err(format!(
            "key `rigid_body_id`: {} is {}'s too, on the same NatNet stream",
            v.rigid_body_id, twin.name
        ));
    }
    Ok(())
}

/// The Crazyradio of a `radio://<n>/...` URI (`radio://<n>`).
fn dongle(v: &VehicleProfile) -> Option<&str> {
    let VehicleLink::Radio(uri) = &v.link else { return None };
    let rest = uri.strip_prefix("radio://")?;
    Some(&uri[..("radio://".len() + rest.find('/').unwrap_or(rest.len()))])
}

/// Whether `a` and `b` are Crazyflies on one Crazyradio (one `radio` process).
pub fn shares_a_dongle(a: &VehicleProfile, b: &VehicleProfile) -> bool {
    dongle(a).is_some() && dongle(a) == dongle(b)
}

fn resolve(v: VehicleFile, dir: &Path) -> anyhow::Result<VehicleProfile> {
    ipc_types::validate_vehicle_name(&v.name).context("key `name`")?;
    let choice = ControllerChoice::parse(&v.controller)
        .with_context(|| format!("key `controller`: {:?} is none of pid, mrac-linear, mrac-rbf", v.controller))?;
    if let Some(uri) = &v.radio {
        if !["radio://", "usb://", "udp://", "sim://"].iter().any(|scheme| uri.starts_with(scheme)) {
            bail!(
                "key `radio`: {uri:?}: expected radio://<n>/<channel>/<rate>/<address>, usb://<n>, udp://<host>:<port> \
                 (a firmware SITL or sim-crazyflie) or sim://"
            );
        }
    }
    let simulated = v.radio.as_deref().is_none_or(|uri| uri.starts_with("sim://"));
    let (link, plant) = if simulated {
        if let Some(key) = [("vehicle", v.vehicle.is_some()), ("floor_z_m", v.floor_z_m.is_some())]
            .into_iter()
            .find_map(|(key, given)| given.then_some(key))
        {
            bail!("key `{key}`: a simulated vehicle takes its vehicle file and floor from its `plant`");
        }
        let file = dir.join(v.plant.context("key `plant`: missing (the plant file the simulator flies)")?);
        let plant = PlantConfig::load(&file).context("key `plant`")?;
        let link = if v.radio.is_some() { VehicleLink::RadioSim(file) } else { VehicleLink::SimPlant(file) };
        (link, plant)
    } else {
        let uri = v.radio.clone().unwrap_or_default();
        if v.geofence.is_none() && ["radio://", "usb://"].iter().any(|scheme| uri.starts_with(scheme)) {
            bail!(
                "key `geofence`: missing; a real Crazyflie (radio {uri:?}) flies only inside a fence: add a \
                 [vehicle.geofence] table (min_m, max_m, hard_margin_m, max_speed_m_s; see deploy/lab.toml)"
            );
        }
        if v.plant.is_some() {
            bail!(
                "key `plant`: a real vehicle (radio {uri:?}) is not simulated; name its `vehicle` file and `floor_z_m` instead"
            );
        }
        let vehicle_file = v.vehicle.map(|f| dir.join(f));
        let vehicle = match &vehicle_file {
            Some(f) => VehicleParams::load(f).context("key `vehicle`")?,
            None => VehicleParams::thesis(),
        };
        let floor_z_m = v.floor_z_m.unwrap_or(0.0);
        if !floor_z_m.is_finite() {
            bail!("key `floor_z_m`: must be a finite height, got {floor_z_m}");
        }
        let plant = PlantConfig { vehicle_file, vehicle, floor_z_m, ..PlantConfig::thesis_default() };
        (VehicleLink::Radio(uri), plant)
    };
    let controller_file = v.controller_config.map(|f| dir.join(f));
    let controller = match &controller_file {
        Some(f) => ControllerConfig::load(f).context("key `controller_config`")?,
        None => ControllerConfig::thesis(),
    };
    let mission_file = dir.join(&v.mission);
    let mission = Mission::load(&mission_file).context("key `mission`")?;
    let initial_position_m = initial_position(v.initial_position, plant.floor_z_m)?;
    let ground_z = plant.floor_z_m + plant.vehicle.geometry.contact_offset_m;
    if let Some(fence) = &v.geofence {
        fence.check().map_err(|(key, reason)| anyhow::anyhow!("key `geofence.{key}`: {reason}"))?;
        mission_inside(&mission, &mission_file, fence, initial_position_m, ground_z)?;
    }
    landings_reach_the_floor(&mission, &mission_file, &controller, ground_z)?;
    for (name, settings) in &v.realtime {
        settings.check().map_err(|(key, reason)| anyhow::anyhow!("key `realtime.{name}.{key}`: {reason}"))?;
    }
    Ok(VehicleProfile {
        name: v.name,
        choice,
        controller_file,
        controller,
        mission_file,
        mission,
        link,
        plant,
        rigid_body_id: v.rigid_body_id,
        seed: v.seed,
        mocap_listen: v.mocap.listen,
        mocap_server: v.mocap.server,
        mocap_multicast: v.mocap.multicast,
        mocap_command_port: v.mocap.command_port,
        natnet_version: v.mocap.natnet_version,
        geofence: v.geofence,
        arming: v.arming,
        realtime: v.realtime,
        initial_position_m,
    })
}

/// Farthest an initial position's z may lie from the floor, m.
const INITIAL_Z_TOLERANCE_M: f64 = 0.05;

/// The `initial_position` key: finite, resting on the floor at `floor_z_m`
/// (m); the origin on the floor when absent.
fn initial_position(given: Option<[f64; 3]>, floor_z_m: f64) -> anyhow::Result<[f64; 3]> {
    let Some(p) = given else { return Ok([0.0, 0.0, floor_z_m]) };
    if !p.iter().all(|c| c.is_finite()) {
        bail!("key `initial_position`: {p:?} is not a finite position");
    }
    if (p[2] - floor_z_m).abs() > INITIAL_Z_TOLERANCE_M {
        bail!(
            "key `initial_position`: z = {} m is not on the floor at {floor_z_m} m (vehicles start resting on the floor)",
            p[2]
        );
    }
    Ok(p)
}

/// Refuses a mission that commands a position outside `fence`, naming the
/// mission file and the segment. The mission is placed as the simulator
/// flies it, from the floor (`ground_z_m`, m) at the initial position (m,
/// world ENU): in the lab, start the vehicle there.
fn mission_inside(
    mission: &Mission,
    file: &Path,
    fence: &Geofence,
    initial_m: [f64; 3],
    ground_z_m: f64,
) -> anyhow::Result<()> {
    let start = StartPose { x_m: initial_m[0], y_m: initial_m[1], yaw_rad: 0.0, ground_z_m };
    for section in MissionRunner::new(mission.clone(), start).sections() {
        let [x, y, z] = section.setpoint.position_m;
        if !fence.contains([x, y, z]) {
            bail!(
                "key `geofence`: mission {} segment {} ({:?}) commands ({x:.3}, {y:.3}, {z:.3}) m, outside the fence \
                 from {:?} to {:?} m (missions start at the vehicle's initial_position)",
                file.display(),
                section.index,
                section.kind,
                fence.min_m,
                fence.max_m
            );
        }
    }
    Ok(())
}

/// Refuses a mission with a land segment that ends on the ground (an idle
/// segment follows, or the mission's end) before the controller's reference
/// model can bring the vehicle below its touchdown height
/// ([`ControllerConfig::reference_landing_s`]), naming the mission file, the
/// segment and the time it needs: the commands for the ground would then
/// come in the air, and the controller would land the vehicle as a failsafe.
fn landings_reach_the_floor(
    mission: &Mission,
    file: &Path,
    controller: &ControllerConfig,
    ground_z_m: f64,
) -> anyhow::Result<()> {
    let start = StartPose { x_m: 0.0, y_m: 0.0, yaw_rad: 0.0, ground_z_m };
    let runner = MissionRunner::new(mission.clone(), start);
    let sections = runner.sections();
    for (i, land) in sections.iter().enumerate().filter(|(_, s)| s.kind == SegmentKind::Land) {
        if sections.get(i + 1).is_some_and(|next| next.kind != SegmentKind::Idle) {
            continue;
        }
        let from_m = i.checked_sub(1).map_or(0.0, |before| sections[before].setpoint.position_m[2] - ground_z_m);
        let to_m = land.setpoint.position_m[2] - ground_z_m;
        let lasts_s = land.end_s - land.start_s;
        let needs_s = controller.reference_landing_s(from_m, to_m);
        if needs_s.is_none_or(|needs| needs > lasts_s) {
            bail!(
                "key `mission`: mission {} segment {} (land from {from_m:.3} m) lasts {lasts_s:.2} s, but the \
                 controller's reference model needs {} to come below its touchdown height ({} m) before the ground \
                 phase that follows: lengthen the segment",
                file.display(),
                land.index,
                needs_s.map_or("more than 60 s".to_owned(), |s| format!("{s:.2} s")),
                controller.touchdown.height_m
            );
        }
    }
    Ok(())
}

#[cfg(test)]
pub(super) mod test_files {
    //! Profiles written for tests.

    use std::path::PathBuf;

    /// Writes `text` as `profile.toml` in a directory of its own named after `name`.
    pub fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fs-profile-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("profile.toml");
        std::fs::write(&file, text).unwrap();
        file
    }

    /// A `[[vehicle]]` flying the box mission with PID over `radio` (`None`:
    /// simulated, with the default plant), its `mocap` table and further keys from `extra`.
    pub fn vehicle(name: &str, radio: Option<&str>, mocap: &str, extra: &str) -> String {
        let root = crate::repository_root();
        let link = match radio {
            Some(uri) if !uri.starts_with("sim://") => format!("radio = \"{uri}\"\n"),
            _ => format!(
                "plant = \"{}\"\n{}",
                root.join("deploy/plants/thesis-ground-effect.toml").display(),
                radio.map_or(String::new(), |uri| format!("radio = \"{uri}\"\n"))
            ),
        };
        // A real Crazyflie needs a fence: the lab's, unless the test gives its own.
        let real = radio.is_some_and(|uri| uri.starts_with("radio://") || uri.starts_with("usb://"));
        let fence = if real && !extra.contains("geofence") {
            "geofence = { min_m = [-2.0, -2.0, -1.0], max_m = [2.0, 2.0, 2.0], hard_margin_m = 0.3, max_speed_m_s = 1.5 }\n"
        } else {
            ""
        };
        format!(
            "[[vehicle]]\nname = \"{name}\"\ncontroller = \"pid\"\nmission = \"{}\"\n\
             {link}mocap = {{ {mocap} }}\n{fence}{extra}",
            root.join("deploy/missions/box.toml").display(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::test_files::{vehicle, write};
    use super::*;

    #[test]
    fn the_default_profile_loads() {
        let file = crate::repository_root().join(crate::defaults::DEFAULT_PROFILE);
        let profile = Profile::load(&file).unwrap();
        assert_eq!(profile.vehicles.len(), 1);
        assert_eq!(profile.vehicles[0].choice, ControllerChoice::MracRbf);
        assert_eq!(profile.vehicles[0].mission.name(), Some("ground-effect-cycles"));
        assert!(matches!(profile.vehicles[0].link, VehicleLink::SimPlant(_)));
    }

    #[test]
    fn the_lab_profile_flies_the_radio() {
        let profile = Profile::load(&crate::repository_root().join("deploy/lab.toml")).unwrap();
        assert_eq!(profile.vehicles[0].link, VehicleLink::Radio("radio://0/80/2M/E7E7E7E7E7".into()));
        let bad = std::fs::read_to_string(crate::repository_root().join("deploy/lab.toml"))
            .unwrap()
            .replace("radio://0/80/2M/E7E7E7E7E7", "tcp://cf");
        let dir = crate::repository_root().join("deploy");
        let file = dir.join(format!(".lab-bad-{}.toml", std::process::id()));
        std::fs::write(&file, bad).unwrap();
        let error = format!("{:#}", Profile::load(&file).unwrap_err());
        std::fs::remove_file(&file).unwrap();
        assert!(error.contains("`radio`") && error.contains("tcp://cf"), "{error}");
    }

    #[test]
    fn a_real_vehicle_names_its_vehicle_file_and_floor_and_a_simulated_one_its_plant() {
        let root = crate::repository_root();
        let lab = Profile::load(&root.join("deploy/lab.toml")).unwrap();
        let cf1 = &lab.vehicles[0];
        assert_eq!(cf1.link.plant_file(), None, "nothing is simulated");
        assert_eq!(
            cf1.plant.vehicle_file.as_deref(),
            Some(root.join("deploy/vehicles/crazyflie-thesis.toml").as_path())
        );
        let mocap = "listen = \"127.0.0.1:1511\"";
        let real = |extra: &str| vehicle("cf1", Some("radio://0/80/2M/E7E7E7E7E7"), mocap, extra);
        let lower = Profile::load(&write("real-floor", &real("floor_z_m = -0.25\n"))).unwrap();
        assert_eq!(lower.vehicles[0].plant.floor_z_m, -0.25);
        assert_eq!(lower.vehicles[0].plant.vehicle, VehicleParams::thesis(), "the thesis vehicle by default");
        let plant =
            format!("plant = {:?}\n", root.join("deploy/plants/thesis-ground-effect.toml").display().to_string());
        let error = format!("{:#}", Profile::load(&write("real-plant", &real(&plant))).unwrap_err());
        assert!(error.contains("key `plant`") && error.contains("`vehicle`"), "{error}");
        let simulated = vehicle("cf1", None, mocap, "floor_z_m = 0.1\n");
        let error = format!("{:#}", Profile::load(&write("sim-floor", &simulated)).unwrap_err());
        assert!(error.contains("key `floor_z_m`") && error.contains("`plant`"), "{error}");
    }

    #[test]
    fn a_mission_leaving_the_fence_is_refused_naming_the_mission_and_segment() {
        let profile = |fence: &str| vehicle("cf1", None, "listen = \"127.0.0.1:1511\"", fence);
        let wide = "geofence = { min_m = [-2.0, -2.0, -0.1], max_m = [2.0, 2.0, 2.0], hard_margin_m = 0.3, max_speed_m_s = 1.5 }\n";
        let loaded = Profile::load(&write("fence-wide", &profile(wide))).unwrap();
        assert!(loaded.vehicles[0].geofence.is_some());
        let narrow = wide.replace("max_m = [2.0, 2.0, 2.0]", "max_m = [0.2, 2.0, 2.0]");
        let error = format!("{:#}", Profile::load(&write("fence-narrow", &profile(&narrow))).unwrap_err());
        assert!(
            error.contains("box.toml") && error.contains("segment") && error.contains("outside the fence"),
            "{error}"
        );
        let empty = wide.replace("max_m = [2.0, 2.0, 2.0]", "max_m = [-3.0, 2.0, 2.0]");
        let error = format!("{:#}", Profile::load(&write("fence-empty", &profile(&empty))).unwrap_err());
        assert!(error.contains("geofence.max_m"), "{error}");
    }

    #[test]
    fn a_real_crazyflie_without_a_fence_is_refused_naming_the_file() {
        let mocap = "listen = \"127.0.0.1:1511\"";
        let bare = vehicle("cf1", Some("radio://0/80/2M/E7E7E7E7E7"), mocap, "")
            .lines()
            .filter(|l| !l.starts_with("geofence"))
            .collect::<Vec<_>>()
            .join("\n");
        let error = format!("{:#}", Profile::load(&write("no-fence", &bare)).unwrap_err());
        assert!(error.contains("profile.toml") && error.contains("key `geofence`: missing"), "{error}");
        Profile::load(&write("fenced", &vehicle("cf1", Some("radio://0/80/2M/E7E7E7E7E7"), mocap, "")))
            .expect("with the fence it loads");
    }

    #[test]
    fn a_land_segment_too_short_to_reach_the_floor_is_refused_naming_the_file_and_segment() {
        let mission = |land_s: f64| {
            format!(
                "[[segment]]\nkind = \"idle\"\nduration_s = 1.0\n[[segment]]\nkind = \"takeoff\"\nheight_m = 0.5\n\
                 duration_s = 6.0\n[[segment]]\nkind = \"land\"\nheight_m = 0.0\nduration_s = {land_s}\n\
                 [[segment]]\nkind = \"idle\"\nduration_s = 1.0\n"
            )
        };
        let profile = |name: &str, land_s: f64| {
            let file = write(name, "");
            let mission_file = file.with_file_name("short-land.toml");
            std::fs::write(&mission_file, mission(land_s)).unwrap();
            let text = vehicle("cf1", None, "listen = \"127.0.0.1:1511\"", "").replace(
                &crate::repository_root().join("deploy/missions/box.toml").display().to_string(),
                "short-land.toml",
            );
            std::fs::write(&file, text).unwrap();
            file
        };
        let error = format!("{:#}", Profile::load(&profile("short-land", 1.0)).unwrap_err());
        assert!(
            error.contains("short-land.toml") && error.contains("segment 2") && error.contains("touchdown"),
            "{error}"
        );
        Profile::load(&profile("long-land", 8.0)).expect("an 8 s landing from 0.5 m reaches the floor");
    }

    #[test]
    fn every_shipped_mission_lands_on_the_floor_before_its_ground_phase() {
        let dir = crate::repository_root().join("deploy/missions");
        for entry in std::fs::read_dir(&dir).unwrap() {
            let file = entry.unwrap().path();
            let mission = Mission::load(&file).unwrap();
            landings_reach_the_floor(&mission, &file, &ControllerConfig::thesis(), 0.0).unwrap();
        }
    }

    #[test]
    fn errors_name_the_file_and_the_key() {
        let bad_key = write("bad-key", "[[vehicle]]\nname = \"cf1\"\ncontroler = \"pid\"\n");
        let error = format!("{:#}", Profile::load(&bad_key).unwrap_err());
        assert!(error.contains("profile.toml") && error.contains("controler"), "{error}");

        let pid = vehicle("cf1", None, "listen = \"127.0.0.1:1511\"", "");
        let bad_controller = write("bad-controller", &pid.replace("\"pid\"", "\"lqr\""));
        let error = format!("{:#}", Profile::load(&bad_controller).unwrap_err());
        assert!(error.contains("vehicle[0]") && error.contains("`controller`") && error.contains("lqr"), "{error}");
    }

    #[test]
    fn realtime_tables_name_a_process_of_the_vehicle_and_a_priority_from_1_to_99() {
        let sim = |name: &str, extra: &str| vehicle(name, None, "listen = \"127.0.0.1:1511\"", extra);
        let table = "[vehicle.realtime.controller]\npriority = 80\nlock_memory = true\ncpus = [1]\n\
                     [vehicle.realtime.sim-plant]\ncpus = [0]\n";
        let loaded = Profile::load(&write("realtime-ok", &sim("cf1", table))).unwrap();
        let realtime = &loaded.vehicles[0].realtime;
        assert_eq!(realtime["controller"], RealtimeSettings { priority: Some(80), lock_memory: true, cpus: vec![1] });
        assert_eq!(realtime["sim-plant"].priority, None);
        assert!(Profile::load(&write("realtime-none", &sim("cf1", ""))).unwrap().vehicles[0].realtime.is_empty());

        let refused = |name: &str, text: String| format!("{:#}", Profile::load(&write(name, &text)).unwrap_err());
        let error = refused("realtime-unknown", sim("cf1", "[vehicle.realtime.controler]\npriority = 80\n"));
        assert!(
            error.contains("profile.toml") && error.contains("`realtime.controler`") && error.contains("controller"),
            "{error}"
        );
        let error = refused("realtime-not-here", sim("cf1", "[vehicle.realtime.radio]\npriority = 80\n"));
        assert!(error.contains("`realtime.radio`") && error.contains("sim-plant"), "{error}");
        let error = refused("realtime-zero", sim("cf1", "[vehicle.realtime.controller]\npriority = 0\n"));
        assert!(error.contains("profile.toml") && error.contains("`realtime.controller.priority`"), "{error}");
        let error = refused("realtime-key", sim("cf1", "[vehicle.realtime.controller]\nprio = 80\n"));
        assert!(error.contains("profile.toml") && error.contains("prio"), "{error}");
    }

    /// The commented-out example of the deploy profiles loads once uncommented.
    #[test]
    fn the_deploy_profiles_realtime_example_loads() {
        let example = "# [vehicle.realtime.controller]\n# priority = 80\n# lock_memory = true\n# cpus = [1]\n";
        for name in ["sim", "lab"] {
            let file = crate::repository_root().join(format!("deploy/{name}.toml"));
            let text = std::fs::read_to_string(&file).unwrap();
            assert!(text.contains(example), "{name}.toml has no realtime example");
            let uncommented = file.with_file_name(format!(".{name}-realtime-{}.toml", std::process::id()));
            std::fs::write(&uncommented, text.replace(example, &example.replace("# ", ""))).unwrap();
            let loaded = Profile::load(&uncommented);
            std::fs::remove_file(&uncommented).unwrap();
            assert_eq!(loaded.unwrap().vehicles[0].realtime["controller"].cpus, [1], "{name}.toml");
        }
    }

    #[test]
    fn vehicles_sharing_a_process_agree_on_its_realtime_settings() {
        let lab = "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\"";
        let real = |name: &str, id: i32, priority: u8| {
            let extra = format!("rigid_body_id = {id}\n[vehicle.realtime.mocap]\npriority = {priority}\n");
            vehicle(name, Some("radio://0/80/2M/E7E7E7E7E7"), lab, &extra)
        };
        let agreed = Profile::load(&write("realtime-shared", &(real("cf1", 1, 70) + &real("cf2", 2, 70)))).unwrap();
        let mocap = crate::process_table::plan(&agreed, None).into_iter().find(|(b, _)| *b == "mocap").unwrap().1;
        assert_eq!(mocap.realtime.and_then(|s| s.priority), Some(70));
        let error = format!(
            "{:#}",
            Profile::load(&write("realtime-disagree", &(real("cf1", 1, 70) + &real("cf2", 2, 60)))).unwrap_err()
        );
        assert!(error.contains("`realtime.mocap`") && error.contains("cf1+cf2/mocap"), "{error}");
    }

    #[test]
    fn two_simulated_vehicles_on_one_command_port_are_refused() {
        let sim = |name: &str, port: u16, command_port: u16| {
            vehicle(name, None, &format!("listen = \"127.0.0.1:{port}\", command_port = {command_port}"), "")
        };
        let clash = write("command-clash", &(sim("cf1", 1511, 1510) + &sim("cf2", 1521, 1510)));
        let error = format!("{:#}", Profile::load(&clash).unwrap_err());
        assert!(error.contains("vehicle[1]") && error.contains("mocap.command_port"), "{error}");
        let apart = write("command-apart", &(sim("cf1", 1511, 1510) + &sim("cf2", 1521, 1520)));
        let profile = Profile::load(&apart).unwrap();
        assert_eq!(profile.vehicles[1].mocap_command_port, 1520);
        assert_eq!(profile.vehicles[0].natnet_version, None, "the handshake by default");
    }

    #[test]
    fn vehicles_share_a_natnet_stream_only_from_one_real_motive_with_distinct_bodies() {
        let real = |name: &str, id: i32, mocap: &str| {
            vehicle(name, Some("radio://0/80/2M/E7E7E7E7E7"), mocap, &format!("rigid_body_id = {id}\n"))
        };
        let lab = "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\"";
        let shared = write("stream-shared", &(real("cf1", 1, lab) + &real("cf2", 2, lab)));
        assert_eq!(Profile::load(&shared).unwrap().vehicles.len(), 2);

        let refused = |name: &str, text: String| format!("{:#}", Profile::load(&write(name, &text)).unwrap_err());
        let error = refused("stream-twin", real("cf1", 1, lab) + &real("cf2", 1, lab));
        assert!(error.contains("vehicle[1]") && error.contains("`rigid_body_id`") && error.contains("cf1"), "{error}");
        let other_server = lab.replace("10.0.0.5", "10.0.0.6");
        let error = refused("stream-servers", real("cf1", 1, lab) + &real("cf2", 2, &other_server));
        assert!(error.contains("mocap.listen 0.0.0.0:1511 is cf1's too") && error.contains("mocap.server"), "{error}");
        let sim = vehicle("cf2", None, "listen = \"0.0.0.0:1511\", server = \"10.0.0.5\"", "rigid_body_id = 2\n");
        let error = refused("stream-sim", real("cf1", 1, lab) + &sim);
        assert!(error.contains("one is simulated and the other real"), "{error}");
        let in_process = vehicle("cf2", Some("sim://"), "listen = \"0.0.0.0:1511\"", "rigid_body_id = 2\n");
        let error = refused("stream-sim-radio", real("cf1", 1, lab) + &in_process);
        assert!(error.contains("streams its own Motive"), "{error}");
        let error = refused("stream-name", real("cf1", 1, lab) + &real("cf1", 2, &lab.replace("1511", "1521")));
        assert!(error.contains("`name`") && error.contains("cf1"), "{error}");
    }

    #[test]
    fn the_crossing_fleet_loads_into_one_airspace_with_its_separation() {
        let file = crate::repository_root().join("deploy/fleets/crossing.toml");
        let fleet = Profile::load(&file).unwrap();
        let names: Vec<&str> = fleet.vehicles.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["cf1", "cf2", "cf3", "cf4"]);
        assert_eq!(fleet.separation.map(|s| s.min_m), Some(0.3));
        assert_eq!(fleet.airspaces().len(), 1);
        assert_eq!(fleet.vehicles[1].initial_position_m, [0.6, 0.0, 0.0]);
        assert_eq!(fleet.vehicles[3].choice, ControllerChoice::MracLinear, "cf4 overrides its type");
        assert_eq!(fleet.vehicles[0].choice, ControllerChoice::MracRbf);
    }

    /// The crossing fleet with `edit` applied to its text, written beside the original (its paths hold).
    fn crossing_with(name: &str, edit: impl Fn(String) -> String) -> anyhow::Result<Profile> {
        let dir = crate::repository_root().join("deploy/fleets");
        let text = edit(std::fs::read_to_string(dir.join("crossing.toml")).unwrap());
        let file = dir.join(format!(".test-{}-{name}.toml", std::process::id()));
        std::fs::write(&file, text).unwrap();
        let loaded = Profile::load(&file);
        std::fs::remove_file(&file).unwrap();
        loaded
    }

    #[test]
    fn a_mission_pair_closer_than_the_separation_is_refused_naming_both() {
        // cf2 crosses at cf1's height: they meet head on.
        let head_on = crossing_with("head-on", |t| t.replace("crossing-west.toml", "crossing-east-back.toml"));
        let missions = crate::repository_root().join("deploy/missions");
        assert!(
            format!("{:#}", head_on.unwrap_err()).contains("crossing-east-back.toml"),
            "a missing mission is named"
        );
        let level = std::fs::read_to_string(missions.join("crossing-west.toml"))
            .unwrap()
            .replace("height_m = 0.8", "height_m = 0.4");
        let tmp = missions.join(format!(".test-{}-level.toml", std::process::id()));
        std::fs::write(&tmp, level).unwrap();
        let name = tmp.file_name().unwrap().to_str().unwrap().to_owned();
        let refused = crossing_with("level", |t| t.replace("crossing-west.toml", &name));
        std::fs::remove_file(&tmp).unwrap();
        let error = format!("{:#}", refused.unwrap_err());
        assert!(error.contains("separation.min_m") && error.contains("cf1") && error.contains("cf2"), "{error}");
        assert!(error.contains("segment 3"), "the crossing goto is named: {error}");
        // Far enough apart vertically, but the north-south pair crosses during the east-west crossing.
        let overlapping = crossing_with("overlap", |t| t.replace("min_m = 0.3", "min_m = 0.45"));
        assert!(format!("{:#}", overlapping.unwrap_err()).contains("0.400 m apart"));
    }

    #[test]
    fn fleet_vehicles_start_on_the_floor() {
        let floating = crossing_with("floating", |t| t.replace("[0.6, 0.0, 0.0]", "[0.6, 0.0, 0.5]"));
        let error = format!("{:#}", floating.unwrap_err());
        assert!(error.contains("vehicles.cf2") && error.contains("initial_position"), "{error}");
        let unknown = crossing_with("unknown", |t| t.replace("seed = 2", "seed = 2\nsead = 3"));
        let error = format!("{:#}", unknown.unwrap_err());
        assert!(error.contains("vehicles.cf2.sead"), "{error}");
    }
}
