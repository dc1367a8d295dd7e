//! `flightstack launch` with `radio` flying the link-level simulated
//! Crazyflie (`radio = "sim://"`) flies the whole ground-effect mission, and
//! tracks it as the `sim-plant` profile does: both stacks fly side by side,
//! each on a bus of its own, and their summaries' tracking indices are
//! compared section kind by section kind.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{assert_setpoint_rate, repo, scratch, summary_missed_per_s, Bus, Running};

/// The mission (2 s idle, five take-offs and landings of 15 s) and a little more, s.
const FLIGHT_S: u64 = 154;

fn profile(dir: &Path, radio: Option<&str>) -> std::path::PathBuf {
    let root = repo().canonicalize().unwrap();
    let link = radio.map(|uri| format!("radio = \"{uri}\"\n")).unwrap_or_default();
    let file = dir.join(if radio.is_some() { "radio.toml" } else { "sim-plant.toml" });
    let text = format!(
        "[[vehicle]]\nname = \"cf1\"\ncontroller = \"mrac-rbf\"\n\
         controller_config = \"{root}/deploy/controllers/thesis.toml\"\n\
         mission = \"{root}/deploy/missions/ground-effect-cycles.toml\"\n\
         plant = \"{root}/deploy/plants/thesis-ground-effect.toml\"\n{link}\
         [vehicle.mocap]\nlisten = \"127.0.0.1:{port}\"\ncommand_port = {command_port}\n",
        root = root.display(),
        port = common::free_udp_port(),
        command_port = common::free_udp_port(),
    );
    std::fs::write(&file, text).unwrap();
    file
}

fn launch(bus: &Bus, profile: &Path, summary: &Path) -> Running {
    Running::spawn(bus.command("flightstack").arg("launch").arg(profile).args([
        "--duration".as_ref(),
        FLIGHT_S.to_string().as_ref(),
        "--json".as_ref(),
        summary.as_os_str(),
    ]))
}

#[test]
fn the_radio_over_the_simulated_link_tracks_the_mission_like_sim_plant() {
    let (radio_bus, plant_bus) = (Bus::new("mission_radio"), Bus::new("mission_plant"));
    let dir = scratch("radio_mission");
    let (radio_summary, plant_summary) = (dir.join("radio.json"), dir.join("sim-plant.json"));
    let mut flights = [
        launch(&radio_bus, &profile(&dir, Some("sim://")), &radio_summary),
        launch(&plant_bus, &profile(&dir, None), &plant_summary),
    ];
    let started = Instant::now();
    for flight in &mut flights {
        let status = flight.wait_until(started + Duration::from_secs(FLIGHT_S + 60), "launch");
        assert!(status.success(), "launch failed: {status}");
    }

    let read = |file: &Path| -> serde_json::Value { serde_json::from_slice(&std::fs::read(file).unwrap()).unwrap() };
    let (radio, plant) = (read(&radio_summary), read(&plant_summary));
    let processes = |summary: &serde_json::Value| -> Vec<String> {
        summary["processes"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap().to_owned()).collect()
    };
    assert!(processes(&radio).iter().any(|p| p.ends_with("/radio")), "{:?}", processes(&radio));
    assert!(processes(&plant).iter().any(|p| p.ends_with("/sim-plant")), "{:?}", processes(&plant));
    let setpoint_hz = radio["streams"]["cf1/setpoint"]["rate_hz"].as_f64().unwrap();
    assert_setpoint_rate(setpoint_hz, summary_missed_per_s(&radio, "cf1"), 2.0, "cf1/setpoint");

    // Steady-state errors are about a millimetre (the take-offs hover that
    // high in the cushion, the landings aim that far into the floor): within
    // the motion-capture noise, 0.2 mm, they count as equal. And one
    // flight has five sections a side: the take-off MSE scatters about 35 %
    // from take-off to take-off in either profile, so where two standard
    // errors of the difference exceed 20 %, those are allowed. The standard
    // error of the difference comes from both profiles' scatter (Welch):
    // with five sections one side's standard deviation is itself too
    // uncertain to stand for both.
    const SSE_FLOOR_CM: f64 = 0.02;
    let mut table = String::new();
    let mut outside = Vec::new();
    for section in ["takeoff", "landing"] {
        for (index, floor) in [("sse_cm", SSE_FLOOR_CM), ("mse_1e4", 0.0), ("rise_s", 0.0), ("overshoot_pct", 0.0)] {
            let stat = |summary: &serde_json::Value| {
                let stat = &summary["vehicles"]["cf1"]["tracking"][section][index];
                assert_eq!(stat["n"], 5, "{section} {index}: five sections scored: {stat}");
                let (mean, std) = (stat["mean"].as_f64().unwrap(), stat["std"].as_f64().unwrap());
                (mean, std / 5f64.sqrt())
            };
            let ((over_radio, se_radio), (over_plant, se_plant)) = (stat(&radio), stat(&plant));
            let two_se = 2.0 * se_radio.hypot(se_plant);
            let allowed = (0.2 * over_plant.abs()).max(floor).max(two_se);
            table += &format!(
                "{section:<8} {index:<14} radio {over_radio:>8.3}  sim-plant {over_plant:>8.3}  allowed ±{allowed:.3} \
                 (2 SE {two_se:.3})\n"
            );
            if (over_radio - over_plant).abs() > allowed {
                outside.push(format!("{section} {index}"));
            }
        }
    }
    eprint!("{table}");
    assert!(outside.is_empty(), "apart by more than allowed: {outside:?}\n{table}");
}
