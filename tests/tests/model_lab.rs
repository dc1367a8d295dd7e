//! The model lab's whole loop through the CLI, on data with a hidden effect:
//! `sim record` with a truth plant (or a fleet file), then `model diagnose`,
//! `model add`, `model diagnose` again and `model history`, as a user runs them.

#[allow(dead_code)]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// Runs `flightstack` with `args`, asserting success; returns stdout.
fn flightstack(args: &[&str]) -> String {
    let output = Command::new(common::binaries().join("flightstack")).args(args).output().expect("flightstack runs");
    assert!(output.status.success(), "flightstack {args:?} failed:\n{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A scratch folder with logs of flights of the excitation mission flown
/// with `truth` (a file in deploy/plants), or of a fleet, and a copy of the
/// base model.
struct Lab {
    dir: PathBuf,
    logs: Vec<String>,
    model: String,
    /// The vehicle diagnosed in fleet recordings.
    vehicle: Option<&'static str>,
}

impl Lab {
    /// Three flights.
    fn record(test: &str, truth: &str) -> Self {
        Self::record_flights(test, truth, 3)
    }

    fn record_flights(test: &str, truth: &str, flights: usize) -> Self {
        let repo = common::repo();
        let plant = repo.join("deploy/plants").join(truth);
        let mission = repo.join("deploy/missions/model-lab-excitation.toml");
        let (plant, mission) = (path(&plant), path(&mission));
        Self::recorded(test, flights, "csv", None, &["--plant", plant, "--mission", mission, "--seed", "21"])
    }

    /// `flights` flights of the fleet file `fleet`, `vehicle`'s diagnosed.
    fn record_fleet(test: &str, fleet: &Path, flights: usize, vehicle: &'static str) -> Self {
        Self::recorded(test, flights, "mcap", Some(vehicle), &["--fleet", path(fleet)])
    }

    /// Runs `sim record` with `what` to fly into the scratch folder `test`.
    fn recorded(test: &str, flights: usize, extension: &str, vehicle: Option<&'static str>, what: &[&str]) -> Self {
        let dir = common::scratch(test);
        let logs_dir = dir.join("logs");
        let count = flights.to_string();
        let mut args = vec!["sim", "record", "--flights", &count, "--out", path(&logs_dir)];
        args.extend(what);
        flightstack(&args);
        let model = dir.join("model.toml");
        std::fs::copy(common::repo().join("deploy/models/crazyflie-base.toml"), &model).unwrap();
        let logs =
            (0..flights).map(|i| path(&logs_dir.join(format!("flight-{i:03}.{extension}"))).to_string()).collect();
        Self { dir, logs, model: path(&model).to_string(), vehicle }
    }

    /// Diagnoses the logs against the current model; returns the JSON.
    fn diagnose(&self, round: usize) -> (Value, String) {
        let json = path(&self.dir.join(format!("diagnosis-{round}.json"))).to_string();
        let mut args = vec!["model", "diagnose"];
        args.extend(self.logs.iter().map(String::as_str));
        args.extend(["--model", &self.model, "--json", &json]);
        if let Some(vehicle) = self.vehicle {
            args.extend(["--vehicle", vehicle]);
        }
        flightstack(&args);
        (serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap(), json)
    }

    fn add(&self, effect: &str, form: Option<&str>, diagnosis: &str) {
        let mut args = vec!["model", "add", effect, "--model", &self.model, "--from", diagnosis];
        if let Some(form) = form {
            args.extend(["--form", form]);
        }
        flightstack(&args);
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn best(diagnosis: &Value) -> (&str, Option<&str>) {
    let top = &diagnosis["ranking"][0];
    (top["effect"].as_str().unwrap(), top["form"].as_str())
}

/// Asserts the best candidate's fitted `key` (element `index` of an array)
/// within `tolerance` of the truth plant's `truth`, or within three of its
/// reported standard errors when those are wider; the fits start from
/// neutral values, so this is recovery, not the start value kept.
fn assert_recovered(diagnosis: &Value, key: &str, index: Option<usize>, truth: f64, tolerance: f64) {
    let top = &diagnosis["ranking"][0];
    let value = |v: &Value| match index {
        Some(i) => v[key][i].as_f64(),
        None => v[key].as_f64(),
    };
    let fitted = value(&top["params"]).unwrap_or_else(|| panic!("no {key} in {}", top["params"]));
    let sigma = value(&top["param_uncertainty"]).unwrap_or(0.0);
    let allowed = tolerance.max(3.0 * sigma);
    eprintln!("{key}{index:?}: fitted {fitted}, truth {truth}, sigma {sigma}, allowed {allowed}");
    assert!((fitted - truth).abs() <= allowed, "{key}{index:?}: fitted {fitted}, truth {truth}, allowed +-{allowed}");
}

#[test]
fn hidden_ground_effect_is_found_added_and_its_height_dependence_disappears() {
    let lab = Lab::record("ge-hidden", "truth-ground-effect.toml");
    let (first, first_json) = lab.diagnose(1);
    assert_eq!(first["verdict"], "missing-effect", "{}", first["explanation"]);
    assert_eq!(best(&first).0, "ground-effect");
    let region = &first["regions"][0];
    assert_eq!(region["feature"], "height", "the low-height region comes first: {}", first["regions"]);
    assert!(region["to"].as_f64().unwrap() < 0.15, "{region}");
    for key in ["from", "to", "mean_residual_n", "share"] {
        assert!(region[key].is_number(), "regions[0].{key}");
    }
    for key in ["params", "heldout_rmse_before", "heldout_rmse_after", "reduction_pct"] {
        assert!(!first["ranking"][0][key].is_null(), "ranking[0].{key}");
    }
    // truth-ground-effect.toml: linear, slope -0.0623, intercept 1.1868 (the
    // fit starts at slope -0.001, intercept 1.01).
    assert_eq!(best(&first).1, Some("linear"));
    assert_recovered(&first, "slope", None, -0.0623, 0.2 * 0.0623);
    assert_recovered(&first, "intercept", None, 1.1868, 0.03);

    lab.add("ground-effect", best(&first).1, &first_json);
    let (second, _) = lab.diagnose(2);
    let (before, after) =
        (first["heldout_rmse_before"].as_f64().unwrap(), second["heldout_rmse_before"].as_f64().unwrap());
    assert!(after <= 0.5 * before, "held-out force RMSE {before} N -> {after} N is not a 50 % fall");
    let height_regions: Vec<&Value> =
        second["regions"].as_array().unwrap().iter().filter(|r| r["feature"] == "height").collect();
    assert!(height_regions.is_empty(), "height dependence left: {height_regions:?}");
    assert_eq!(second["verdict"], "adequate", "{}", second["explanation"]);

    let history = flightstack(&["model", "history", &lab.model]);
    assert!(history.contains("ground-effect"), "{history}");
}

/// One flight is validated on interleaved blocks, so the floor's regime is
/// in every fold's training: the hidden ground effect is found from it alone.
#[test]
fn one_flight_is_enough_to_find_a_hidden_ground_effect() {
    let lab = Lab::record_flights("ge-one-flight", "truth-ground-effect.toml", 1);
    let (diagnosis, _) = lab.diagnose(1);
    let validation = diagnosis["validation"].as_str().unwrap();
    assert!(validation.starts_with("one flight") && validation.contains("blocks of 1 s"), "{validation}");
    assert_eq!(diagnosis["verdict"], "missing-effect", "{}", diagnosis["explanation"]);
    assert_eq!(best(&diagnosis).0, "ground-effect", "{}", diagnosis["explanation"]);
}

#[test]
fn nothing_hidden_is_adequate() {
    let lab = Lab::record("none-hidden", "truth-none.toml");
    let (diagnosis, _) = lab.diagnose(1);
    assert_eq!(diagnosis["verdict"], "adequate", "{}", diagnosis["explanation"]);
}

#[test]
fn drag_battery_sag_and_motor_lag_are_each_found() {
    for (truth, effect) in
        [("truth-drag.toml", "drag"), ("truth-battery-sag.toml", "battery-sag"), ("truth-motor-lag.toml", "motor-lag")]
    {
        let lab = Lab::record(&format!("hidden-{effect}"), truth);
        let (diagnosis, _) = lab.diagnose(1);
        assert_eq!(diagnosis["verdict"], "missing-effect", "{truth}: {}", diagnosis["explanation"]);
        assert_eq!(best(&diagnosis).0, effect, "{truth}: {}", diagnosis["explanation"]);
        // The truth plants' parameters (the fits start from no effect).
        match effect {
            "drag" => {
                // quadratic [0.025, 0.025, 0.03]; the mission flies level, so z is not asked for.
                for axis in [0, 1] {
                    assert_recovered(&diagnosis, "coefficients", Some(axis), 0.025, 0.25 * 0.025);
                }
            }
            "battery-sag" => assert_recovered(&diagnosis, "reference_voltage_v", None, 4.0, 0.1),
            _ => assert_recovered(&diagnosis, "time_constant_s", None, 0.05, 0.3 * 0.05),
        }
    }
}

#[test]
fn two_hidden_effects_are_found_in_two_rounds() {
    let lab = Lab::record("two-hidden", "truth-ground-effect-and-drag.toml");
    let (first, first_json) = lab.diagnose(1);
    assert_eq!(best(&first).0, "ground-effect", "{}", first["explanation"]);
    lab.add("ground-effect", best(&first).1, &first_json);
    let (second, second_json) = lab.diagnose(2);
    assert_eq!(second["verdict"], "missing-effect", "{}", second["explanation"]);
    assert_eq!(best(&second).0, "drag", "{}", second["explanation"]);
    lab.add("drag", best(&second).1, &second_json);
    let (third, _) = lab.diagnose(3);
    assert_eq!(third["verdict"], "adequate", "{}", third["explanation"]);
    let rmse = |d: &Value| d["heldout_rmse_before"].as_f64().unwrap();
    assert!(rmse(&third) < rmse(&second) && rmse(&second) < rmse(&first));
}

/// A hidden downwash in fleet logs (deploy/fleets/downwash.toml: cf1
/// hovers 0.4 m over cf2 for 14 s of each flight, cf3 and cf4 cross
/// elsewhere): diagnosing cf2 names the downwash from cf1, with the truth
/// plant's coefficient and spread, and once it is added the error falls to
/// the noise; the same fleet with nothing hidden names no downwash.
#[test]
fn a_hidden_downwash_in_fleet_logs_is_named_with_its_neighbour_and_added() {
    let fleet = common::repo().join("deploy/fleets/downwash.toml");
    let lab = Lab::record_fleet("fleet-downwash", &fleet, 2, "cf2");
    let (first, first_json) = lab.diagnose(1);
    assert_eq!(first["verdict"], "missing-effect", "{}", first["explanation"]);
    let top = &first["ranking"][0];
    assert_eq!((best(&first).0, top["neighbour"].as_str()), ("downwash", Some("cf1")), "{}", first["explanation"]);
    assert!(first["explanation"].as_str().unwrap().starts_with("downwash from cf1 cuts"), "{}", first["explanation"]);
    // truth-downwash.toml: coefficient 0.5, the round jet's spread 0.15 (the
    // fit starts from no downwash and a spread of 0.3).
    assert_recovered(&first, "coefficient", None, 0.5, 0.1 * 0.5);
    assert_recovered(&first, "spread", None, 0.15, 0.1 * 0.15);
    for far in ["cf3", "cf4"] {
        let skipped = first["skipped"].as_array().unwrap().iter().find(|s| s["neighbour"] == far);
        let reason = skipped.unwrap_or_else(|| panic!("downwash from {far} not skipped"))["reason"].as_str().unwrap();
        assert!(reason.contains("never flies above"), "{far}: {reason}");
    }

    lab.add("downwash", None, &first_json);
    assert!(std::fs::read_to_string(&lab.model).unwrap().contains("id = \"downwash\""));
    let (second, _) = lab.diagnose(2);
    let (before, after) =
        (first["heldout_rmse_before"].as_f64().unwrap(), second["heldout_rmse_before"].as_f64().unwrap());
    eprintln!("held-out force RMSE {before} N -> {after} N");
    assert!(after <= 0.5 * before, "held-out force RMSE {before} N -> {after} N is not a 50 % fall");
    assert_eq!(second["verdict"], "adequate", "{}", second["explanation"]);

    // Nothing hidden: the same fleet in truth-none.toml.
    let deploy = path(&common::repo().join("deploy")).to_string();
    let clean = std::fs::read_to_string(&fleet)
        .unwrap()
        .replace("\"../", &format!("\"{deploy}/"))
        .replace("truth-downwash.toml", "truth-none.toml");
    let clean_fleet = lab.dir.join("clean-fleet.toml");
    std::fs::write(&clean_fleet, clean).unwrap();
    let clean = Lab::record_fleet("fleet-no-downwash", &clean_fleet, 2, "cf2");
    let (diagnosis, _) = clean.diagnose(1);
    assert_eq!(diagnosis["verdict"], "adequate", "{}", diagnosis["explanation"]);
}

/// Rewrites the data rows of a CSV log as `sim record` writes it (the
/// leading comments and the header kept): `edit` gets every row's fields,
/// in order, and may change them.
fn rewrite_rows(log: &str, edit: impl FnOnce(&mut [Vec<String>])) {
    let text = std::fs::read_to_string(log).unwrap();
    let (mut head, mut rows, mut header_seen) = (Vec::new(), Vec::new(), false);
    for line in text.lines() {
        if header_seen {
            rows.push(line.split(',').map(str::to_string).collect::<Vec<_>>());
        } else {
            head.push(line);
            header_seen = !line.starts_with('#');
        }
    }
    edit(&mut rows);
    let body: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    std::fs::write(log, format!("{}\n{}\n", head.join("\n"), body.join("\n"))).unwrap();
}

/// A field as a number.
fn number(field: &str) -> f64 {
    field.parse().unwrap()
}

/// Rewrites a log's motor commands with a slow gain wave (+-6 % over 7 s):
/// a disturbance none of the library's effects can produce.
fn with_thrust_wave(log: &str) {
    rewrite_rows(log, |rows| {
        for fields in rows {
            let gain = 1.0 + 0.06 * (2.0 * std::f64::consts::PI * number(&fields[0]) / 7.0).sin();
            for field in &mut fields[8..12] {
                *field = format!("{:.1}", (number(field) * gain).min(65535.0));
            }
        }
    });
}

#[test]
fn structure_no_effect_explains_is_unexplained_not_a_false_effect() {
    let lab = Lab::record("unexplained", "truth-none.toml");
    lab.logs.iter().for_each(|log| with_thrust_wave(log));
    let (diagnosis, _) = lab.diagnose(1);
    assert_eq!(diagnosis["verdict"], "unexplained", "{}", diagnosis["explanation"]);
    assert!(!diagnosis["regions"].as_array().unwrap().is_empty(), "it says where");
}

/// The NanoBench fixture (`model-lab/tests/fixtures/nanobench/`): a real
/// Crazyflie 2.1 flight recorded by another lab, with its own column names.
fn nanobench(file: &str) -> String {
    path(&common::repo().join("model-lab/tests/fixtures/nanobench").join(file)).to_string()
}

/// Runs `model diagnose` on the NanoBench log against `model`; returns the
/// JSON and stderr (the reader's notes).
fn diagnose_real(model: &str, json: &Path) -> (Value, String) {
    let output = Command::new(common::binaries().join("flightstack"))
        .args(["model", "diagnose", &nanobench("B2_circle_slow_rep1.csv"), "--model", model, "--json", path(json)])
        .output()
        .expect("flightstack runs");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{stderr}");
    (serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap(), stderr)
}

#[test]
fn a_real_log_from_another_lab_reads_without_a_column_map_and_is_judged_honestly() {
    let dir = common::scratch("nanobench");
    // With the nominal model of that vehicle: read through its own header,
    // validated on one flight, and never `adequate` (its residual is several
    // times the noise floor, which the verdict states).
    let (nominal, notes) = diagnose_real(&nanobench("crazyflie-2.1-nominal.toml"), &dir.join("nominal.json"));
    assert!(notes.contains("columns recognised from the header") && notes.contains("m1 = motor_motor_m1"), "{notes}");
    assert!(nominal["validation"].as_str().unwrap().starts_with("one flight"), "{}", nominal["validation"]);
    let ratio = nominal["heldout_rmse_before"].as_f64().unwrap() / nominal["noise_floor_rmse_n"].as_f64().unwrap();
    eprintln!("nominal model: {} ({ratio:.2} times the noise floor): {}", nominal["verdict"], nominal["explanation"]);
    assert_ne!(nominal["verdict"], "adequate", "{}", nominal["explanation"]);
    assert!(nominal["explanation"].as_str().unwrap().contains(&format!("{ratio:.2} times the noise floor")));

    // With the thesis's vehicle (41 % heavier, a thrust map measured without
    // battery compensation): the vehicle-level error is named first, and the
    // user is told to fix the vehicle before hunting for effects.
    let thesis = dir.join("thesis.toml");
    std::fs::copy(common::repo().join("deploy/models/crazyflie-base.toml"), &thesis).unwrap();
    let first_json = dir.join("thesis-1.json");
    let (first, _) = diagnose_real(path(&thesis), &first_json);
    eprintln!("thesis model: {}: {}", first["verdict"], first["explanation"]);
    assert_eq!(first["verdict"], "missing-effect", "{}", first["explanation"]);
    let named = best(&first).0;
    assert!(["mass-offset", "thrust-map", "thrust-curve"].contains(&named), "{named}: {}", first["explanation"]);
    assert!(first["explanation"].as_str().unwrap().contains("fix the vehicle first"), "{}", first["explanation"]);

    // Added, the held-out error falls by more than two thirds.
    flightstack(&["model", "add", named, "--model", path(&thesis), "--from", path(&first_json)]);
    let (second, _) = diagnose_real(path(&thesis), &dir.join("thesis-2.json"));
    let rmse = |d: &Value| d["heldout_rmse_before"].as_f64().unwrap();
    assert!(rmse(&second) < rmse(&first) / 3.0, "{} N -> {} N", rmse(&first), rmse(&second));
    assert_ne!(second["verdict"], "adequate", "{}", second["explanation"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Hidden effects outside the library, which the lab must not mistake for
/// one of its own: it names the right kind of thing, or none, and reports
/// what remains. Each rewrites the logs of a plant with nothing hidden.
#[test]
fn effects_outside_the_library_get_the_right_category_and_the_rest_is_reported() {
    // The PWM clock 20 ms behind the pose clock: each row carries the command
    // applied 20 ms later, so thrust lags the logged command as a motor's
    // would. Category: the command-to-thrust dynamics (motor-lag).
    let skewed = Lab::record("off-skew", "truth-none.toml");
    for log in &skewed.logs {
        rewrite_rows(log, |rows| {
            let times: Vec<f64> = rows.iter().map(|r| number(&r[0])).collect();
            let pwm: Vec<Vec<String>> = rows.iter().map(|r| r[8..12].to_vec()).collect();
            for (i, row) in rows.iter_mut().enumerate() {
                let later = times.partition_point(|&t| t < times[i] + 0.020).min(times.len() - 1);
                row[8..12].clone_from_slice(&pwm[later]);
            }
        });
    }
    let (diagnosis, _) = skewed.diagnose(1);
    report("20 ms PWM clock skew", &diagnosis);
    assert_eq!(best(&diagnosis).0, "motor-lag", "{}", diagnosis["explanation"]);

    // Coloured position noise (first-order, 0.5 mm, 50 ms correlation) and
    // outliers (1 sample in 200 off by 2 cm): no physical effect is named.
    let noisy = Lab::record("off-noise", "truth-none.toml");
    let mut state = 12345u64;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for (k, log) in noisy.logs.iter().enumerate() {
        rewrite_rows(log, |rows| {
            let (dt, tau, sigma): (f64, f64, f64) = (1.0 / 120.0, 0.05, 0.0005);
            let a = (-dt / tau).exp();
            let mut colour = [0.0f64; 3];
            for (i, row) in rows.iter_mut().enumerate() {
                for (axis, c) in colour.iter_mut().enumerate() {
                    // Sum of 12 uniforms: near-Gaussian, unit variance.
                    let white = (0..12).map(|_| uniform()).sum::<f64>() - 6.0;
                    *c = a * *c + sigma * (1.0 - a * a).sqrt() * white;
                    let outlier = if k == 0 && i % 200 == 7 && axis == 2 { 0.02 } else { 0.0 };
                    row[1 + axis] = format!("{:.6}", number(&row[1 + axis]) + *c + outlier);
                }
            }
        });
    }
    let (diagnosis, _) = noisy.diagnose(1);
    report("coloured noise and outliers", &diagnosis);
    assert_ne!(diagnosis["verdict"], "missing-effect", "{}", diagnosis["explanation"]);

    // A ground effect of a law the library does not have (an exponential
    // decay): named a ground effect, in the nearest form it knows.
    let exponential = Lab::record("off-ground-law", "truth-ground-effect-exponential.toml");
    let (diagnosis, _) = exponential.diagnose(1);
    report("an exponential ground-effect law", &diagnosis);
    assert_eq!(best(&diagnosis).0, "ground-effect", "{}", diagnosis["explanation"]);
}

/// Prints what the lab concluded and asserts the remaining error is reported
/// with its ratio to the noise floor.
fn report(case: &str, diagnosis: &Value) {
    let explanation = diagnosis["explanation"].as_str().unwrap();
    eprintln!("{case}: {}: {explanation}", diagnosis["verdict"]);
    let ratio = diagnosis["heldout_rmse_before"].as_f64().unwrap() / diagnosis["noise_floor_rmse_n"].as_f64().unwrap();
    assert!(explanation.contains(&format!("{ratio:.2} times the noise floor")), "{case}: {explanation}");
}
