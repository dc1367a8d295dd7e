//! `flightstack experiment --json` as a user runs it: the JSON's shape.

use std::process::Command;

#[test]
fn experiment_json_has_every_index_per_controller_and_kind() {
    let dir = std::env::temp_dir().join(format!("fs-experiment-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json_file = dir.join("out.json");
    let mission = concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/missions/ground-effect-short.toml");
    let output = Command::new(env!("CARGO_BIN_EXE_flightstack"))
        .args(["experiment", "--mission", mission, "--controllers", "pid,mrac-rbf", "--json"])
        .arg(&json_file)
        .arg("--report")
        .arg(dir.join("plots"))
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_file).unwrap()).unwrap();
    let plots =
        ["altitude-pid.png", "altitude-mrac-rbf.png", "weights-mrac-rbf.png"].map(|f| dir.join("plots").join(f));
    let plots_exist = plots.iter().all(|p| p.metadata().map(|m| m.len() > 1000).unwrap_or(false));
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(plots_exist, "the report's PNG plots");
    assert_eq!(json["sections"]["takeoff"], 2);
    assert_eq!(json["sections"]["landing"], 2);
    for controller in ["pid", "mrac-rbf"] {
        for kind in ["takeoff", "landing"] {
            for index in ["sse_cm", "mse_1e4", "rise_s", "overshoot_pct"] {
                let stat = &json["controllers"][controller][kind][index];
                assert!(stat.get("mean").is_some() && stat.get("std").is_some(), "{controller}.{kind}.{index}: {stat}");
            }
        }
    }
    assert!(json["controllers"]["mrac-rbf"]["takeoff"]["sse_cm"]["mean"].as_f64().unwrap() < 0.5);
    let rbf = &json["controllers"]["mrac-rbf"];
    for key in ["first_takeoff_rise_vs_later_pct", "first_takeoff_delay_s", "later_takeoffs_delay_s"] {
        assert!(rbf[key].is_number(), "mrac-rbf.{key}: {}", rbf[key]);
    }
    assert!(rbf["takeoff"]["sections"][0]["delay_s"].is_number(), "{}", rbf["takeoff"]["sections"][0]);
}

#[test]
fn an_unknown_controller_is_refused_by_name() {
    let output = Command::new(env!("CARGO_BIN_EXE_flightstack"))
        .args(["experiment", "--controllers", "pid,lqg"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("lqg"));
}
