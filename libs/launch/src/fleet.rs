//! Fleet files, in the manner of Crazyswarm2's `crazyflies.yaml`, in TOML:
//! a file version, defaults for every vehicle (`[all]`), vehicle types with
//! their defaults (`[types.<type>]`), and the vehicles (`[vehicles.<name>]`,
//! each with `enabled`, `type`, `initial_position` and overrides of any
//! vehicle key). A vehicle's keys are its type's over `[all]`'s, its own
//! over both; tables (`mocap`, `geofence`, ...) merge key by key. The
//! result is the same list of vehicles a profile's `[[vehicle]]`s give
//! (docs/file-formats.md#fleet-files).

use std::path::Path;

use anyhow::bail;
use toml::{Table, Value};

use crate::separation::Separation;

/// The one fleet-file version this build reads.
pub const FLEET_VERSION: i64 = 1;

/// Whether the parsed file is a fleet file (it has `fleet_version`).
pub fn is_fleet(file: &Table) -> bool {
    file.contains_key("fleet_version")
}

/// A fleet file's vehicles as `[[vehicle]]` tables (enabled ones only, in
/// file order, each with its `name`) and its separation rule.
pub struct FleetVehicles {
    /// Each enabled vehicle's merged keys, as a profile's `[[vehicle]]` table.
    pub vehicles: Vec<Table>,
    /// The `[separation]` table, if any.
    pub separation: Option<Separation>,
}

/// The top-level keys of a fleet file.
const TOP_KEYS: [&str; 5] = ["fleet_version", "separation", "all", "types", "vehicles"];

/// The keys a `[vehicles.<name>]` table has besides the vehicle keys.
const FLEET_ONLY_KEYS: [&str; 2] = ["enabled", "type"];

/// Reads `file`'s parsed table (`path` names it in errors) as a fleet.
pub fn vehicles(file: &Table, path: &Path) -> anyhow::Result<FleetVehicles> {
    let at = |key: &str| format!("fleet {}: key `{key}`", path.display());
    if let Some(key) = file.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
        bail!("{}: unknown (a fleet file has {})", at(key), TOP_KEYS.join(", "));
    }
    match file.get("fleet_version") {
        Some(Value::Integer(FLEET_VERSION)) => {}
        other => bail!("{}: {other:?} is not a version this build reads ({FLEET_VERSION})", at("fleet_version")),
    }
    let separation = match file.get("separation") {
        Some(value) => {
            let rule: Separation =
                value.clone().try_into().map_err(|e| anyhow::anyhow!("{}: {}", at("separation"), e.message()))?;
            rule.check().map_err(|(key, reason)| anyhow::anyhow!("{}: {reason}", at(&format!("separation.{key}"))))?;
            Some(rule)
        }
        None => None,
    };
    let all = table(file, "all", path)?;
    let types = table(file, "types", path)?;
    let listed = table(file, "vehicles", path)?;
    if listed.is_empty() {
        bail!("{}: at least one [vehicles.<name>] is needed", at("vehicles"));
    }
    let mut defaults: Vec<(String, &Table)> = vec![("all".into(), &all)];
    for (kind, value) in &types {
        let Some(table) = value.as_table() else { bail!("{}: must be a table", at(&format!("types.{kind}"))) };
        defaults.push((format!("types.{kind}"), table));
    }
    for (place, table) in &defaults {
        if let Some(key) = table.keys().find(|k| *k == "name" || FLEET_ONLY_KEYS.contains(&k.as_str())) {
            bail!("{}: `{key}` belongs in a [vehicles.<name>] table", at(&format!("{place}.{key}")));
        }
    }
    let mut vehicles = Vec::new();
    for (name, entry) in &listed {
        let key = format!("vehicles.{name}");
        let Some(entry) = entry.as_table() else { bail!("{}: must be a table", at(&key)) };
        if entry.contains_key("name") {
            bail!("{}: the vehicle's name is its table's key ({name})", at(&format!("{key}.name")));
        }
        match entry.get("enabled") {
            None | Some(Value::Boolean(true)) => {}
            Some(Value::Boolean(false)) => continue,
            Some(other) => bail!("{}: {other} is not true or false", at(&format!("{key}.enabled"))),
        }
        let mut merged = all.clone();
        match entry.get("type") {
            None => {}
            Some(Value::String(kind)) => {
                let Some(defaults) = types.get(kind).and_then(Value::as_table) else {
                    let known: Vec<&String> = types.keys().collect();
                    bail!("{}: no [types.{kind}] (types: {known:?})", at(&format!("{key}.type")));
                };
                merge(&mut merged, defaults);
            }
            Some(other) => bail!("{}: {other} is not a type name", at(&format!("{key}.type"))),
        }
        let own: Table = entry
            .iter()
            .filter(|(k, _)| !FLEET_ONLY_KEYS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        merge(&mut merged, &own);
        merged.insert("name".into(), Value::String(name.clone()));
        vehicles.push(merged);
    }
    if vehicles.is_empty() {
        bail!("{}: every vehicle is disabled", at("vehicles"));
    }
    Ok(FleetVehicles { vehicles, separation })
}

/// The table at top-level `key` (empty when absent).
fn table(file: &Table, key: &str, path: &Path) -> anyhow::Result<Table> {
    match file.get(key) {
        None => Ok(Table::new()),
        Some(Value::Table(t)) => Ok(t.clone()),
        Some(_) => bail!("fleet {}: key `{key}`: must be a table", path.display()),
    }
}

/// `over`'s keys written over `base`'s; tables merge key by key.
fn merge(base: &mut Table, over: &Table) {
    for (key, value) in over {
        match (base.get_mut(key), value) {
            (Some(Value::Table(inner)), Value::Table(over_inner)) => merge(inner, over_inner),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

/// Where in the fleet file an unknown key `key` of `vehicle` was written,
/// for an error: `vehicles.<name>.key`, its type's `types.<t>.key` or
/// `all.key` (dotted through tables), the first place that has it.
pub fn locate_key(file: &Table, vehicle: &str, key: &str) -> Option<String> {
    let mut places: Vec<(String, &Table)> = Vec::new();
    if let Some(Value::Table(t)) = file.get("vehicles").and_then(|v| v.get(vehicle)) {
        places.push((format!("vehicles.{vehicle}"), t));
    }
    let kind = file.get("vehicles").and_then(|v| v.get(vehicle)).and_then(|v| v.get("type")).and_then(Value::as_str);
    if let Some((kind, Some(Value::Table(t)))) = kind.map(|k| (k, file.get("types").and_then(|t| t.get(k)))) {
        places.push((format!("types.{kind}"), t));
    }
    if let Some(Value::Table(all)) = file.get("all") {
        places.push(("all".into(), all));
    }
    places.into_iter().find_map(|(at, t)| find(t, key).map(|path| format!("{at}.{path}")))
}

/// The dotted path to `key` in `table` or a table inside it.
fn find(table: &Table, key: &str) -> Option<String> {
    if table.contains_key(key) {
        return Some(key.to_owned());
    }
    table.iter().find_map(|(k, v)| find(v.as_table()?, key).map(|inner| format!("{k}.{inner}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> anyhow::Result<FleetVehicles> {
        vehicles(&toml::from_str(text).unwrap(), Path::new("fleet.toml"))
    }

    const FLEET: &str = r#"
        fleet_version = 1
        [separation]
        min_m = 0.3
        [all]
        seed = 4
        mocap = { listen = "127.0.0.1:1511", command_port = 1510 }
        [types.thesis]
        controller = "mrac-rbf"
        plant = "p.toml"
        [vehicles.cf1]
        type = "thesis"
        initial_position = [0.5, 0.0, 0.0]
        rigid_body_id = 1
        mission = "m.toml"
        [vehicles.cf2]
        type = "thesis"
        controller = "pid"
        rigid_body_id = 2
        mission = "m.toml"
        mocap = { command_port = 1520 }
        [vehicles.cf3]
        enabled = false
        mission = "m.toml"
    "#;

    #[test]
    fn vehicles_take_their_types_keys_over_all_and_their_own_over_both() {
        let fleet = parse(FLEET).unwrap();
        assert_eq!(fleet.separation, Some(Separation { min_m: 0.3, settle_s: 3.0 }));
        let names: Vec<&str> = fleet.vehicles.iter().map(|v| v["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["cf1", "cf2"], "cf3 is disabled");
        let cf2 = &fleet.vehicles[1];
        assert_eq!(cf2["controller"].as_str(), Some("pid"), "its own key wins");
        assert_eq!(cf2["plant"].as_str(), Some("p.toml"), "its type's");
        assert_eq!(cf2["seed"].as_integer(), Some(4), "all's");
        assert_eq!(cf2["mocap"]["listen"].as_str(), Some("127.0.0.1:1511"), "tables merge key by key");
        assert_eq!(cf2["mocap"]["command_port"].as_integer(), Some(1520));
        assert!(!cf2.contains_key("type"));
    }

    #[test]
    fn mistakes_name_the_file_and_the_key() {
        let cases = [
            (FLEET.replace("fleet_version = 1", "fleet_version = 2"), "key `fleet_version`"),
            (FLEET.replace("[separation]", "flights = 1\n[separation]"), "key `flights`"),
            (
                FLEET.replace("type = \"thesis\"\n        controller", "type = \"other\"\n        controller"),
                "vehicles.cf2.type",
            ),
            (FLEET.replace("enabled = false", "enabled = \"no\""), "vehicles.cf3.enabled"),
            (FLEET.replace("rigid_body_id = 2", "rigid_body_id = 2\nname = \"x\""), "vehicles.cf2.name"),
            (FLEET.replace("min_m = 0.3", "min_m = -1.0"), "separation.min_m"),
            (FLEET.replace("seed = 4", "seed = 4\ntype = \"thesis\""), "key `all.type`"),
        ];
        for (text, want) in cases {
            let err = parse(&text).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(err.contains("fleet.toml") && err.contains(want), "want {want:?} in {err:?}");
        }
    }

    #[test]
    fn an_unknown_key_is_found_where_it_was_written() {
        let file: Table = toml::from_str(&FLEET.replace("listen = \"127.0.0.1:1511\"", "lisen = \"x\"")).unwrap();
        assert_eq!(locate_key(&file, "cf1", "lisen").as_deref(), Some("all.mocap.lisen"));
        assert_eq!(locate_key(&file, "cf1", "rigid_body_id").as_deref(), Some("vehicles.cf1.rigid_body_id"));
    }
}
