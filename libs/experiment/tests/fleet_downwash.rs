//! The model lab on fleet logs, through its library: four vehicles flown in
//! one airspace (deploy/missions/downwash-*.toml: cf1 hovers 0.4 m over cf2
//! for 14 s, cf3 and cf4 cross elsewhere) and recorded into one MCAP file,
//! then cf2's flight diagnosed against the base model with the others as its
//! neighbours, the named effect added and the flight diagnosed again.

use std::path::{Path, PathBuf};

use controller::{ControllerChoice, ControllerConfig};
use experiment::fleet::FleetMember;
use experiment::record::record_fleet;
use experiment::FlightSetup;
use model_lab::derivatives::{differentiate, DEFAULT_HALF_WINDOW_S};
use model_lab::diagnose::{diagnose, DiagnoseOptions, Diagnosis, Verdict};
use model_lab::edit::add_from_diagnosis;
use model_lab::ground_contact::drop_ground_contact;
use model_lab::mcap_log::read_mcap_log;
use model_lab::model_file::Model;
use sim_plant::plant_file::PlantConfig;
use waypointer::Mission;

/// The hidden coefficient of deploy/plants/truth-downwash.toml.
const TRUE_COEFFICIENT: f64 = 0.5;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch directory, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("fleet-downwash-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Flies the downwash fleet with `truth` (a file in deploy/plants) into
/// `dir/fleet.mcap`; returns the recording's path.
fn record(truth: &str, dir: &Path) -> PathBuf {
    let plant = PlantConfig::load(&repo().join("deploy/plants").join(truth)).unwrap();
    let missions: Vec<Mission> = ["above", "below", "cross-east", "cross-west"]
        .map(|m| Mission::load(repo().join(format!("deploy/missions/downwash-{m}.toml"))).unwrap())
        .into();
    let starts = [[0.0, 0.0], [0.5, 0.0], [-0.8, 0.8], [0.8, 0.8]];
    let members: Vec<FleetMember> = missions
        .iter()
        .zip(starts)
        .enumerate()
        .map(|(i, (mission, start_xy_m))| FleetMember {
            name: format!("cf{}", i + 1),
            setup: FlightSetup {
                plant: &plant,
                controller: ControllerConfig::thesis(),
                choice: ControllerChoice::Pid,
                mission,
                seed: 21 + i as u64,
            },
            start_xy_m,
        })
        .collect();
    let path = dir.join("fleet.mcap");
    // The fleet file's separation (deploy/fleets/downwash.toml): the 0.4 m
    // stack keeps it, and the failsafes watch it as in a launch.
    let recording = record_fleet(&members, Some(0.3), &path, |_| {}).unwrap();
    assert!(recording.collisions.is_empty(), "{:?}", recording.collisions);
    path
}

/// Diagnoses `vehicle`'s flight in `log` against the model at `model`, as
/// `flightstack model diagnose --vehicle` does.
fn diagnose_flight(log: &Path, vehicle: &str, model: &Path) -> Diagnosis {
    let model = Model::load(model).unwrap();
    let flight = read_mcap_log(log, Some(vehicle)).unwrap();
    assert_eq!(flight.neighbours.len(), 3, "the other three are its neighbours");
    let mut data = differentiate(&[flight], DEFAULT_HALF_WINDOW_S);
    drop_ground_contact(&mut data, &model.vehicle, DEFAULT_HALF_WINDOW_S);
    diagnose(&model, &data, &DiagnoseOptions::default(), &|_, _| {})
}

fn summary(d: &Diagnosis) -> String {
    let ranking: Vec<String> = d
        .ranking
        .iter()
        .map(|r| format!("{} {:.1} % z {:.1} {:?}", r.name(), r.reduction_pct, r.significance_z, r.params))
        .collect();
    let skipped: Vec<String> = d.skipped.iter().map(|s| format!("{}: {}", s.name(), s.reason)).collect();
    format!("{:?}: {}\n  ranking: {ranking:#?}\n  skipped: {skipped:#?}", d.verdict, d.explanation)
}

#[test]
fn a_hidden_downwash_is_named_with_its_neighbour_fitted_and_added_and_the_error_falls() {
    let dir = Scratch::new("hidden");
    let log = record("truth-downwash.toml", &dir.0);
    let model = dir.0.join("model.toml");
    std::fs::copy(repo().join("deploy/models/crazyflie-base.toml"), &model).unwrap();

    let first = diagnose_flight(&log, "cf2", &model);
    eprintln!("before: {}", summary(&first));
    assert_eq!(first.verdict, Verdict::MissingEffect, "{}", first.explanation);
    let best = &first.ranking[0];
    assert_eq!(best.name(), "downwash from cf1", "{}", summary(&first));
    // The fits start from no downwash and twice the round jet's spread.
    let recovered = |key: &str, truth: f64| {
        let fitted = best.params[key].as_f64().unwrap();
        let sigma = best.param_uncertainty.get(key).and_then(|v| v.as_f64());
        eprintln!("{key}: fitted {fitted} +- {sigma:?}, truth {truth}");
        let sigma = sigma.unwrap_or_else(|| panic!("{key} was not fitted: {:?}", best.param_uncertainty));
        assert!((fitted - truth).abs() <= (0.1 * truth).max(3.0 * sigma), "{key}: {fitted} +- {sigma}, truth {truth}");
    };
    recovered("coefficient", TRUE_COEFFICIENT);
    // cf1's approach samples the wake across its width: the spread is told apart.
    recovered("spread", sim_plant::effects::Downwash::with_coefficient(TRUE_COEFFICIENT).spread);
    for far in ["downwash from cf3", "downwash from cf4"] {
        let skipped = first.skipped.iter().find(|s| s.name() == far).unwrap_or_else(|| panic!("{far} not skipped"));
        assert!(skipped.reason.contains("never flies above"), "{far}: {}", skipped.reason);
    }

    let json = dir.0.join("diagnosis-1.json");
    std::fs::write(&json, serde_json::to_string_pretty(&first).unwrap()).unwrap();
    let outcome = add_from_diagnosis(&model, &json, "downwash", None).unwrap();
    assert_eq!((outcome.added.as_str(), outcome.warning), ("downwash", None));

    let second = diagnose_flight(&log, "cf2", &model);
    eprintln!("after: {}", summary(&second));
    let (before, after) = (first.heldout_rmse_before, second.heldout_rmse_before);
    eprintln!("held-out force RMSE {before:.5} N -> {after:.5} N (noise floor {:.5} N)", second.noise_floor_rmse_n);
    assert!(after <= 0.5 * before, "held-out force RMSE {before} N -> {after} N is not a 50 % fall");
    assert!(second.skipped.iter().any(|s| s.effect == "downwash" && s.reason.contains("already")));
}

#[test]
fn without_a_hidden_downwash_no_downwash_is_named() {
    let dir = Scratch::new("none");
    let log = record("truth-none.toml", &dir.0);
    let diagnosis = diagnose_flight(&log, "cf2", &repo().join("deploy/models/crazyflie-base.toml"));
    eprintln!("{}", summary(&diagnosis));
    assert_eq!(diagnosis.verdict, Verdict::Adequate, "{}", diagnosis.explanation);
    assert!(diagnosis.ranking.iter().all(|r| !(r.effect == "downwash" && r.significant)), "{}", summary(&diagnosis));
}
