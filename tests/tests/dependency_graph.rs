//! The crate graph keeps its promises (from `cargo metadata`, normal
//! dependencies, followed transitively): no flight process links the
//! simulator, and the simulator library links neither the bus nor a command
//! line.

use std::collections::{BTreeSet, HashMap};
use std::process::Command;

/// The packages `package` needs to build (normal dependencies, transitively), by name.
fn normal_dependencies(package: &str) -> BTreeSet<String> {
    let output = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--offline"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("run cargo metadata");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let metadata: serde_json::Value = serde_json::from_slice(&output.stdout).expect("cargo metadata is JSON");
    let name_of: HashMap<&str, &str> = metadata["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let nodes: HashMap<&str, &serde_json::Value> =
        metadata["resolve"]["nodes"].as_array().unwrap().iter().map(|n| (n["id"].as_str().unwrap(), n)).collect();
    let normal = |node: &serde_json::Value| -> Vec<String> {
        node["deps"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].is_null()))
            .map(|d| d["pkg"].as_str().unwrap().to_owned())
            .collect()
    };
    let start = name_of.iter().find(|(_, name)| **name == package).map(|(id, _)| id.to_string());
    let mut todo = vec![start.unwrap_or_else(|| panic!("no package {package}"))];
    let mut seen = BTreeSet::new();
    while let Some(id) = todo.pop() {
        for dep in normal(nodes[id.as_str()]) {
            if seen.insert(name_of[dep.as_str()].to_owned()) {
                todo.push(dep);
            }
        }
    }
    seen
}

#[test]
fn no_flight_process_links_the_simulator() {
    for process in ["controller", "waypointer", "mocap", "radio", "bridge"] {
        let deps = normal_dependencies(process);
        let simulated: Vec<_> =
            ["sim-plant", "sim-io", "sim-crazyflie"].into_iter().filter(|s| deps.contains(*s)).collect();
        assert!(simulated.is_empty(), "{process} links {simulated:?}");
    }
    assert!(normal_dependencies("sim-crazyflie").contains("sim-plant"), "the graph was read");
}

#[test]
fn the_simulator_library_links_no_bus_and_no_command_line() {
    let deps = normal_dependencies("sim-plant");
    for io in ["ipc-types", "iceoryx2", "runtime", "clap", "tokio", "anyhow", "tracing", "natnet"] {
        assert!(!deps.contains(io), "sim-plant links {io}: {deps:?}");
    }
    assert!(deps.contains("vehicle") && deps.contains("nalgebra"), "the graph was read: {deps:?}");
}
