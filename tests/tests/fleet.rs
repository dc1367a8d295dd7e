//! A fleet in one airspace, flown by the real binaries: four simulated
//! Crazyflies crossing in pairs keep the minimum separation (measured on the
//! truth stream), a mission pair that would break it is refused at load, and
//! a vehicle pushed toward its neighbour trips both failsafes without a
//! collision or a climb.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{free_udp_port, repo, scratch, Bus};

/// A vehicle's true positions (m, world ENU), each with its simulated time (s).
type Track = Vec<(f64, [f64; 3])>;

/// `deploy/fleets/crossing.toml` for `dir`: its paths absolute, its NatNet
/// ports free ones, `edit` applied to its text.
fn crossing_fleet(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let deploy = repo().canonicalize().unwrap().join("deploy");
    let text = std::fs::read_to_string(deploy.join("fleets/crossing.toml")).unwrap();
    let ports = format!("listen = \"127.0.0.1:{}\", command_port = {}", free_udp_port(), free_udp_port());
    let text = text
        .replace("\"../", &format!("\"{}/", deploy.display()))
        .replace("listen = \"127.0.0.1:1511\", command_port = 1510", &ports);
    let file = dir.join("fleet.toml");
    std::fs::write(&file, edit(text)).unwrap();
    file
}

/// Every `/<vehicle>/<stream>` message of the recording as JSON, by topic.
fn recorded(file: &Path) -> BTreeMap<String, Vec<serde_json::Value>> {
    let bytes = std::fs::read(file).unwrap();
    let mut topics: BTreeMap<String, Vec<serde_json::Value>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        topics.entry(message.channel.topic.clone()).or_default().push(serde_json::from_slice(&message.data).unwrap());
    }
    topics
}

/// The true positions of `vehicles` sample by sample (m, world ENU), with the
/// simulated time of each (s).
fn truth_tracks(topics: &BTreeMap<String, Vec<serde_json::Value>>, vehicles: &[&str]) -> Vec<Track> {
    vehicles
        .iter()
        .map(|v| {
            topics[&format!("/{v}/truth")]
                .iter()
                .map(|t| {
                    let p = &t["position_m"];
                    (t["sim_time_s"].as_f64().unwrap(), [0, 1, 2].map(|i| p[i].as_f64().unwrap()))
                })
                .collect()
        })
        .collect()
}

/// The smallest distance between any two vehicles at one truth sample (m),
/// the pair and the time (s). One sim-plant steps them together, so sample
/// `i` of every vehicle is the same instant.
fn closest_approach(tracks: &[Track], names: &[&str]) -> (f64, String, f64) {
    let samples = tracks.iter().map(Vec::len).min().unwrap();
    let mut closest = (f64::INFINITY, String::new(), 0.0);
    for i in 0..samples {
        for a in 0..tracks.len() {
            for b in a + 1..tracks.len() {
                let (t, pa) = tracks[a][i];
                let pb = tracks[b][i].1;
                let d = (0..3).map(|k| (pa[k] - pb[k]).powi(2)).sum::<f64>().sqrt();
                if d < closest.0 {
                    closest = (d, format!("{}-{}", names[a], names[b]), t);
                }
            }
        }
    }
    closest
}

/// Fails on any collision the simulator logged.
fn assert_no_collision(said: &str) {
    let collisions: Vec<&str> = said.lines().filter(|l| l.contains("ERROR") && l.contains("collision")).collect();
    assert!(collisions.is_empty(), "{collisions:#?}");
}

/// Runs `flightstack launch fleet` for `seconds`, recording into `dir`;
/// returns the summary and everything it printed. The launch must succeed.
fn fly(bus: &Bus, fleet: &Path, seconds: u64, dir: &Path) -> (serde_json::Value, String) {
    let (recording, summary) = (dir.join("fleet.mcap"), dir.join("summary.json"));
    let out = bus
        .command("flightstack")
        .arg("launch")
        .arg(fleet)
        .args(["--duration", &seconds.to_string(), "--record"])
        .arg(&recording)
        .arg("--json")
        .arg(&summary)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "launch failed: {}\n{said}", out.status);
    (serde_json::from_slice(&std::fs::read(summary).unwrap()).unwrap(), said)
}

#[test]
fn four_crossing_crazyflies_keep_the_minimum_separation() {
    let bus = Bus::new("fleet-cross");
    let dir = scratch("fleet-cross");
    let fleet = crossing_fleet(&dir, |t| t);
    let (summary, said) = fly(&bus, &fleet, 43, &dir);
    let names = ["cf1", "cf2", "cf3", "cf4"];
    for v in names {
        let failsafe = &summary["vehicles"][v]["failsafe"];
        assert_eq!(failsafe.as_array().map(Vec::len), Some(0), "{v}: {failsafe:#}");
    }
    assert_no_collision(&said);
    let topics = recorded(&dir.join("fleet.mcap"));
    let tracks = truth_tracks(&topics, &names);
    let (closest, pair, at_s) = closest_approach(&tracks, &names);
    println!("crossing fleet: closest approach {closest:.3} m ({pair} at {at_s:.2} s)");
    assert!(closest >= 0.3, "{pair} came {closest:.3} m apart at {at_s:.2} s");
    // Each crossed to the far side: the end of its mission, 1.2 m from its start.
    let ends = [[0.6, 0.0], [-0.6, 0.0], [0.0, 0.6], [0.0, -0.6]];
    for ((v, track), end) in names.iter().zip(&tracks).zip(ends) {
        let (_, last) = track[track.len() - 1];
        let off = ((last[0] - end[0]).powi(2) + (last[1] - end[1]).powi(2)).sqrt();
        assert!(off < 0.05 && last[2] < 0.05, "{v} ended at {last:?}, not on the floor at {end:?}");
    }
}

#[test]
fn a_mission_pair_closer_than_the_separation_is_refused_at_load() {
    let bus = Bus::new("fleet-refuse");
    let dir = scratch("fleet-refuse");
    // cf2 crosses at cf1's height: head on.
    let west = repo().join("deploy/missions/crossing-west.toml");
    let level = std::fs::read_to_string(west).unwrap().replace("height_m = 0.8", "height_m = 0.4");
    std::fs::write(dir.join("level-west.toml"), level).unwrap();
    let level_file = dir.join("level-west.toml");
    let fleet = crossing_fleet(&dir, |t| {
        let west = t.lines().find(|l| l.contains("crossing-west.toml")).unwrap().to_owned();
        t.replace(&west, &format!("mission = \"{}\"", level_file.display()))
    });
    let mut launch = bus.command("flightstack");
    let started = Instant::now();
    let out = launch.arg("launch").arg(&fleet).output().unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "launched: {said}");
    assert!(started.elapsed() < Duration::from_secs(10), "refused at load, before any process");
    for part in ["fleet.toml", "separation.min_m", "cf1", "cf2", "level-west.toml"] {
        assert!(said.contains(part), "{part:?} not in {said}");
    }
}

/// A pair flown for `seconds`: cf1 resting at the origin hovers at 0.5 m;
/// cf2 resting at `cf2_at` (m, x and y) hovers at `cf2_height_m`, and from
/// 12 s `push_n` (N, world ENU) pushes it for 2 s. Returns each vehicle's
/// failsafe changes (action and reason) and the truth tracks, after checking
/// that nobody collided.
fn pushed_pair(
    name: &str,
    cf2_at: [f64; 2],
    cf2_height_m: f64,
    push_n: [f64; 3],
    seconds: u64,
) -> (Vec<Vec<(String, String)>>, Vec<Track>) {
    let bus = Bus::new(name);
    let dir = scratch(name);
    let deploy = repo().canonicalize().unwrap().join("deploy");
    let plant = std::fs::read_to_string(deploy.join("plants/thesis-ground-effect.toml"))
        .unwrap()
        .replace("\"../", &format!("\"{}/", deploy.display()))
        + &format!("\n[[effect]]\nid = \"push\"\nforce_n = {push_n:?}\nstart_s = 12.0\nduration_s = 2.0\n");
    let pushed = dir.join("pushed.toml");
    std::fs::write(&pushed, plant).unwrap();
    let hover = |height_m: f64| {
        let file = dir.join(format!("hover-{height_m}.toml"));
        let segments = format!(
            "[[segment]]\nkind = \"idle\"\nduration_s = 1.0\n[[segment]]\nkind = \"takeoff\"\nheight_m = {height_m}\n\
             duration_s = 6.0\n[[segment]]\nkind = \"hold\"\nduration_s = 60.0\n"
        );
        std::fs::write(&file, segments).unwrap();
        file
    };
    let fleet = dir.join("pair.toml");
    std::fs::write(
        &fleet,
        format!(
            "fleet_version = 1\n[separation]\nmin_m = 0.3\n\
             [all]\ncontroller = \"mrac-rbf\"\nplant = \"{deploy}/plants/thesis-ground-effect.toml\"\n\
             mocap = {{ listen = \"127.0.0.1:{}\", command_port = {} }}\n\
             [vehicles.cf1]\nrigid_body_id = 1\ninitial_position = [0.0, 0.0, 0.0]\nmission = \"{}\"\n\
             [vehicles.cf2]\nrigid_body_id = 2\ninitial_position = [{}, {}, 0.0]\nmission = \"{}\"\nplant = \"{}\"\n",
            free_udp_port(),
            free_udp_port(),
            hover(0.5).display(),
            cf2_at[0],
            cf2_at[1],
            hover(cf2_height_m).display(),
            pushed.display(),
            deploy = deploy.display(),
        ),
    )
    .unwrap();
    let (summary, said) = fly(&bus, &fleet, seconds, &dir);
    assert_no_collision(&said);
    let names = ["cf1", "cf2"];
    let changes = names
        .iter()
        .map(|v| {
            let changes = summary["vehicles"][v]["failsafe"].as_array().unwrap().iter();
            changes
                .map(|c| (c["action"].as_str().unwrap().to_owned(), c["reason"].as_str().unwrap().to_owned()))
                .collect()
        })
        .collect();
    (changes, truth_tracks(&recorded(&dir.join("fleet.mcap")), &names))
}

/// The highest (m) `track` flies from `from_s` on.
fn highest_from(track: &[(f64, [f64; 3])], from_s: f64) -> f64 {
    track.iter().filter(|(t, _)| *t >= from_s).map(|(_, p)| p[2]).fold(0.0, f64::max)
}

#[test]
fn a_vehicle_pushed_toward_its_neighbour_at_its_height_trips_both_failsafes_without_collision_or_climb() {
    // cf2 hovers 0.5 m east of cf1, both at 0.5 m; a 45 mN push (an eighth
    // of its weight) drives it west, toward cf1.
    let (changes, tracks) = pushed_pair("fleet-push", [0.5, 0.0], 0.5, [-0.045, 0.0, 0.0], 24);
    let breach = |action: &str| (action.to_owned(), "SeparationBreach".to_owned());
    // At one height cf2 (its name sorts after cf1's) gives way: it lands, cf1 holds, then lands once clear.
    assert_eq!(changes, [vec![breach("Hold"), breach("Land")], vec![breach("Land")]]);
    let (closest, _, at_s) = closest_approach(&tracks, &["cf1", "cf2"]);
    println!("pushed pair: closest approach {closest:.3} m at {at_s:.2} s");
    for (v, track) in ["cf1", "cf2"].iter().zip(&tracks) {
        let (before, after) = (highest_before(track, 12.0), highest_from(track, 12.0));
        assert!(after < before + 0.02, "{v} climbed: {after:.3} m after the push, {before:.3} m before");
    }
    let ((_, cf1), (_, cf2)) = (tracks[0][tracks[0].len() - 1], tracks[1][tracks[1].len() - 1]);
    // Both land, at least min_m apart (cf1 steps aside first if cf2 came down in its column).
    let horizontal = ((cf1[0] - cf2[0]).powi(2) + (cf1[1] - cf2[1]).powi(2)).sqrt();
    println!("pushed pair: cf1 ends at {cf1:?}, {horizontal:.3} m beside cf2 at {cf2:?}");
    assert!(cf1[2] < 0.05 && cf2[2] < 0.05, "both down at the end: cf1 {cf1:?}, cf2 {cf2:?}");
    assert!(horizontal >= 0.3, "they landed {horizontal:.3} m apart");
}

/// The highest (m) `track` flies before `to_s`.
fn highest_before(track: &[(f64, [f64; 3])], to_s: f64) -> f64 {
    track.iter().filter(|(t, _)| *t < to_s).map(|(_, p)| p[2]).fold(0.0, f64::max)
}

#[test]
fn a_vehicle_pushed_over_its_neighbour_holds_never_lands_onto_it_and_lands_beside_it() {
    // cf2 hovers at 0.75 m, 0.4 m east of cf1 at 0.5 m; a 50 mN push drives
    // it west, over cf1: 0.25 m above it, closer than 0.3 m.
    let (changes, tracks) = pushed_pair("fleet-stack", [0.4, 0.0], 0.75, [-0.05, 0.0, 0.0], 32);
    let breach = |action: &str| (action.to_owned(), "SeparationBreach".to_owned());
    assert_eq!(changes[0], [breach("Land")], "cf1, below, lands");
    assert_eq!(changes[1], [breach("Hold"), breach("Land")], "cf2, above, holds, then lands once clear");
    let (cf1, cf2) = (&tracks[0], &tracks[1]);
    // Never lower than 0.3 m over cf1 while over it (within 0.3 m horizontally), but for the tracking error.
    let mut lowest_over = f64::INFINITY;
    for ((t, below), (_, above)) in cf1.iter().zip(cf2) {
        let horizontal = ((above[0] - below[0]).powi(2) + (above[1] - below[1]).powi(2)).sqrt();
        if *t > 14.0 && horizontal < 0.3 {
            lowest_over = lowest_over.min(above[2] - below[2]);
        }
    }
    let (_, cf1_last) = cf1[cf1.len() - 1];
    let (_, cf2_last) = cf2[cf2.len() - 1];
    println!(
        "stacked pair: cf2 at least {lowest_over:.3} m over cf1 after the push; ends at {cf2_last:?} over {cf1_last:?}"
    );
    assert!(lowest_over > 0.25, "cf2 came down to {lowest_over:.3} m over cf1");
    assert!(cf1_last[2] < 0.05, "cf1 is down: {cf1_last:?}");
    // With cf1 on the floor under it, cf2 steps aside and lands beside it.
    let beside = ((cf2_last[0] - cf1_last[0]).powi(2) + (cf2_last[1] - cf1_last[1]).powi(2)).sqrt();
    assert!(cf2_last[2] < 0.05 && beside >= 0.3, "cf2 ends at {cf2_last:?}, {beside:.3} m beside cf1");
    assert!(highest_from(cf2, 12.0) < highest_before(cf2, 12.0) + 0.02, "cf2 climbed");
}

#[test]
fn a_controller_refuses_itself_as_its_own_neighbour() {
    let bus = Bus::new("fleet-self");
    let out = bus
        .command("controller")
        .args(["--vehicle", "cf1", "--neighbour", "cf1", "--min-separation-m", "0.3"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "started: {said}");
    assert!(said.contains("--neighbour cf1: a vehicle is not its own neighbour"), "{said}");
    assert!(bus.leftovers().is_empty(), "{:?}", bus.leftovers());
}
