//! `flightstack experiment`: the thesis's ground-effect experiment (ch. 5)
//! flown in lockstep with each controller, scored with the thesis's indices.

pub mod fleet;
mod flight;
mod metrics;
mod plots;
pub mod record;
pub mod sweep;
mod thesis_tables;

use std::collections::BTreeMap;
use std::path::Path;

use controller::reference_model::ReferenceModel;
use controller::{ControllerChoice, ControllerConfig};
use nalgebra::{Matrix2, Vector2};
use serde::Serialize;
use sim_plant::plant_file::PlantConfig;
use waypointer::{Mission, SegmentKind};

pub use flight::{fly, FlightSetup, FlightTrace, FrameRecord, TraceSample, VehicleAt};
pub use metrics::{KindSummary, SectionKind};

/// One controller's scored flight.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerResult {
    /// Indices of the take-off sections.
    pub takeoff: KindSummary,
    /// Indices of the landing sections.
    pub landing: KindSummary,
    /// First take-off's rise time against the later take-offs' mean,
    /// (first - later) / later in percent; `None` without enough rise times.
    pub first_takeoff_rise_vs_later_pct: Option<f64>,
    /// The first take-off's delay from the step to 10 %, s.
    pub first_takeoff_delay_s: Option<f64>,
    /// The later take-offs' mean delay from the step to 10 %, s.
    pub later_takeoffs_delay_s: Option<f64>,
}

/// The first scored section's value and the mean of the later sections'
/// values; `None` unless the first and at least one later section have one.
fn first_and_later_mean(values: &[Option<f64>]) -> Option<(f64, f64)> {
    let (first, later) = values.split_first()?;
    let later: Vec<f64> = later.iter().flatten().copied().collect();
    if later.is_empty() {
        return None;
    }
    first.map(|first| (first, later.iter().sum::<f64>() / later.len() as f64))
}

/// Take-off and landing sections of a mission: (kind, start s, end s).
pub fn mission_sections(mission: &Mission) -> Vec<(SectionKind, f64, f64)> {
    let mut t = 0.0;
    let mut sections = Vec::new();
    for segment in mission.segments() {
        let end = t + segment.duration_s;
        match segment.kind() {
            SegmentKind::Takeoff => sections.push((SectionKind::Takeoff, t, end)),
            SegmentKind::Land => sections.push((SectionKind::Landing, t, end)),
            _ => {}
        }
        t = end;
    }
    sections
}

/// Scores `trace` of `mission` with the thesis's indices; `config` supplies
/// the reference model (eq 4.33).
pub fn score(trace: &FlightTrace, mission: &Mission, config: &ControllerConfig) -> ControllerResult {
    let mrac = &config.mrac;
    let a = Matrix2::from_fn(|i, j| mrac.reference_a[i][j]);
    let mut reference = ReferenceModel::new(a, Vector2::from(mrac.reference_b), trace.dt_s);
    let mut by_kind: BTreeMap<bool, Vec<metrics::SectionIndices>> = BTreeMap::new();
    for (kind, start, end) in mission_sections(mission) {
        let in_section: Vec<&flight::TraceSample> =
            trace.samples.iter().filter(|s| s.t_s >= start - 1e-9 && s.t_s < end - 1e-9).collect();
        let Some(last) = in_section.last() else { continue };
        let samples: Vec<metrics::HeightSample> =
            in_section.iter().map(|s| metrics::HeightSample { t_s: s.t_s - start, height_m: s.height_m }).collect();
        if let Some(indices) = metrics::section_indices(kind, start, last.height_cmd_m, &samples, &mut reference) {
            by_kind.entry(kind == SectionKind::Takeoff).or_default().push(indices);
        }
    }
    let takeoff = KindSummary::of(by_kind.remove(&true).unwrap_or_default());
    let landing = KindSummary::of(by_kind.remove(&false).unwrap_or_default());
    let of_takeoffs = |index: fn(&metrics::SectionIndices) -> Option<f64>| {
        first_and_later_mean(&takeoff.sections.iter().map(index).collect::<Vec<_>>())
    };
    let rise = of_takeoffs(|s| s.rise_s);
    let delay = of_takeoffs(|s| s.delay_s);
    ControllerResult {
        first_takeoff_rise_vs_later_pct: rise.map(|(first, later)| 100.0 * (first - later) / later),
        first_takeoff_delay_s: delay.map(|(first, _)| first),
        later_takeoffs_delay_s: delay.map(|(_, later)| later),
        takeoff,
        landing,
    }
}

/// The whole experiment's inputs.
#[derive(Debug, Clone)]
pub struct Experiment<'a> {
    /// The plant flown.
    pub plant: &'a PlantConfig,
    /// The mission.
    pub mission: &'a Mission,
    /// The controller file.
    pub controller: ControllerConfig,
    /// Which controllers, in order.
    pub choices: Vec<ControllerChoice>,
    /// Seed of the sensor noise (the same for every controller).
    pub seed: u64,
}

/// Flies every controller (in parallel, one thread each) and scores them;
/// `progress` receives simulated seconds flown so far over all controllers.
pub fn run(
    experiment: &Experiment,
    progress: &(dyn Fn(f64) + Sync),
) -> Vec<(ControllerChoice, FlightTrace, ControllerResult)> {
    let flown = std::sync::Mutex::new(vec![0.0; experiment.choices.len()]);
    std::thread::scope(|scope| {
        let handles: Vec<_> = experiment
            .choices
            .iter()
            .enumerate()
            .map(|(i, &choice)| {
                let flown = &flown;
                scope.spawn(move || {
                    let setup = FlightSetup {
                        plant: experiment.plant,
                        controller: experiment.controller.clone(),
                        choice,
                        mission: experiment.mission,
                        seed: experiment.seed,
                    };
                    let trace = fly(&setup, |t| {
                        let mut all = flown.lock().unwrap_or_else(|e| e.into_inner());
                        all[i] = t;
                        progress(all.iter().sum());
                    });
                    let result = score(&trace, experiment.mission, &experiment.controller);
                    (choice, trace, result)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a flight thread panicked")).collect()
    })
}

pub use plots::write_sweep_plot;

/// Writes the PNG plots of every flight into `dir`.
pub fn write_report(
    dir: &Path,
    flights: &[(ControllerChoice, FlightTrace, ControllerResult)],
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    let mut files = Vec::new();
    for (choice, trace, _) in flights {
        files.extend(plots::write_plots(dir, choice.name(), trace)?);
    }
    Ok(files)
}

/// Prints our indices beside the thesis's Tables 5.1 and 5.2.
pub fn print_table(flights: &[(ControllerChoice, FlightTrace, ControllerResult)]) {
    let fmt = |stat: &metrics::Stat| match (stat.mean, stat.std) {
        (Some(m), Some(s)) => format!("{m:.2} ± {s:.2}"),
        _ => "-".to_string(),
    };
    let fmt_pub = |p: Option<(f64, f64)>| p.map(|(m, s)| format!("{m:.2} ± {s:.2}")).unwrap_or_else(|| "-".into());
    for kind in [SectionKind::Takeoff, SectionKind::Landing] {
        let table = if kind == SectionKind::Takeoff { "5.1 (take-off)" } else { "5.2 (landing)" };
        println!(
            "\n{:<12} {:<16} {:>16} {:>16}   (thesis Table {table})",
            "controller", "index", "flightstack", "thesis"
        );
        for (choice, _, result) in flights {
            let summary = if kind == SectionKind::Takeoff { &result.takeoff } else { &result.landing };
            let published = thesis_tables::published(choice.name(), kind);
            let rows = [
                ("SSE (cm)", &summary.sse_cm),
                ("MSE (1e-4 m^2)", &summary.mse_1e4),
                ("rise time (s)", &summary.rise_s),
                ("overshoot (%)", &summary.overshoot_pct),
            ];
            for (i, (label, stat)) in rows.iter().enumerate() {
                let name = if i == 0 { choice.name() } else { "" };
                println!("{name:<12} {label:<16} {:>16} {:>16}", fmt(stat), fmt_pub(published[i]));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use controller::config::AdaptationLaw;
    use ipc_types::FailsafeAction;

    use super::*;

    fn short_mission() -> Mission {
        Mission::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/missions/ground-effect-short.toml"))
            .unwrap()
    }

    fn fly_all(reset: bool) -> Vec<(ControllerChoice, FlightTrace, ControllerResult)> {
        fly_all_with(reset, ControllerConfig::thesis().mrac.adaptation)
    }

    fn fly_all_with(reset: bool, law: AdaptationLaw) -> Vec<(ControllerChoice, FlightTrace, ControllerResult)> {
        let plant = PlantConfig::thesis_default();
        let mission = short_mission();
        let mut controller = ControllerConfig::thesis();
        controller.mrac.reset_on_touchdown = reset;
        controller.mrac.adaptation = law;
        if law == AdaptationLaw::Gradient {
            // The rate the thesis law flew with before issue 16.
            controller.mrac.adaptation_rate = 60.0;
        }
        let choices = vec![ControllerChoice::Pid, ControllerChoice::MracLinear, ControllerChoice::MracRbf];
        run(&Experiment { plant: &plant, mission: &mission, controller, choices, seed: 3 }, &|_| {})
    }

    fn mean(stat: &metrics::Stat) -> f64 {
        stat.mean.expect("a value")
    }

    #[test]
    fn mrac_removes_the_ground_effect_error_that_pid_leaves() {
        let flights = fly_all(true);
        let [(_, _, pid), (_, _, linear), (_, _, rbf)] = &flights[..] else { panic!("three flights") };
        for (kind, p, l, r) in [
            ("take-off", &pid.takeoff, &linear.takeoff, &rbf.takeoff),
            ("landing", &pid.landing, &linear.landing, &rbf.landing),
        ] {
            let (p, l, r) = (mean(&p.sse_cm), mean(&l.sse_cm), mean(&r.sse_cm));
            assert!(p >= 5.0 * l && p >= 5.0 * r, "{kind} SSE: pid {p} cm, mrac-linear {l}, mrac-rbf {r}");
        }
        // At the same loop gain the two regressor sets are one controller near
        // the floor: over 0 to 3 cm the Gaussians are all but constant, like [h, 1].
        let (l, r) = (mean(&linear.takeoff.mse_1e4), mean(&rbf.takeoff.mse_1e4));
        assert!((r - l).abs() < 0.05 * l, "take-off MSE: mrac-rbf {r}, mrac-linear {l}");
        for result in [linear, rbf] {
            let pct = result.first_takeoff_rise_vs_later_pct.expect("two take-offs with a rise time");
            assert!(pct.abs() < 10.0, "with the reset, the first take-off differs by {pct} %");
        }
    }

    #[test]
    fn under_the_thesis_gradient_law_the_rbf_set_tracks_closer_by_its_larger_gain() {
        let flights = fly_all_with(true, AdaptationLaw::Gradient);
        let [_, (_, _, linear), (_, _, rbf)] = &flights[..] else { panic!("three flights") };
        let (l, r) = (mean(&linear.takeoff.mse_1e4), mean(&rbf.takeoff.mse_1e4));
        assert!(r < 0.8 * l, "take-off MSE: mrac-rbf {r} must be below mrac-linear {l}");
    }

    /// Issue 10's "no false alarm": the full ground-effect mission on a plant
    /// with ordinary trouble (Cheeseman-Bennett ground effect, battery sag,
    /// 30 ms motor lag, motion-capture jitter, 1 % occluded frames) flies
    /// without a failsafe action, and both MRACs still end their take-offs
    /// far closer to the command than PID (seed 3: PID 1.58 cm, both MRACs
    /// 0.009 cm, overshoot 3.3 %; with the thesis's gradient law before issue
    /// 16 they overshot by more than 100 %). Not asserted, because it does not
    /// hold here: MRAC below PID on landing. Every controller comes to rest on
    /// the floor, so every landing SSE is the 1 mm the landings aim into it
    /// (on this plant's weaker cushion PID does not hover in it as on the
    /// thesis's).
    #[test]
    fn realistic_trouble_raises_no_false_alarm_and_mrac_stays_ahead_on_take_off() {
        let deploy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy");
        let plant = PlantConfig::load(&deploy.join("plants/realistic-trouble.toml")).unwrap();
        let mission = Mission::load(deploy.join("missions/ground-effect-cycles.toml")).unwrap();
        let choices = vec![ControllerChoice::Pid, ControllerChoice::MracLinear, ControllerChoice::MracRbf];
        let experiment =
            Experiment { plant: &plant, mission: &mission, controller: ControllerConfig::thesis(), choices, seed: 3 };
        let flights = run(&experiment, &|_| {});
        // The motion capture draws nothing from the vehicle's state, so its own
        // model with the flight's seed delivers the flights' frames' tracking and timing.
        let mut mocap = sim_plant::sensors::Mocap::new(&plant.mocap, experiment.seed);
        let rest = sim_plant::state::FlightState::at_rest(nalgebra::Vector3::zeros());
        let steps = (mission.duration_s() * f64::from(plant.physics_rate_hz)).round() as u64;
        let frames: Vec<_> =
            (1..=steps).filter_map(|k| mocap.update(k as f64 / f64::from(plant.physics_rate_hz), &rest)).collect();
        let tracked: Vec<f64> = frames.iter().filter(|f| f.tracked).map(|f| f.delivery_time_s).collect();
        let longest_gap_s = tracked.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        eprintln!(
            "motion capture: {} frames, {} occluded, longest gap between tracked frames {:.1} ms",
            frames.len(),
            frames.len() - tracked.len(),
            1e3 * longest_gap_s
        );
        for (choice, trace, result) in &flights {
            let alarms: Vec<_> = trace
                .samples
                .iter()
                .filter(|s| s.failsafe != FailsafeAction::None)
                .map(|s| (s.t_s, s.failsafe))
                .collect();
            for (kind, summary) in [("take-off", &result.takeoff), ("landing", &result.landing)] {
                eprintln!(
                    "{:<11} {kind:<8} SSE {:.3} cm, MSE {:.3} 1e-4 m^2, overshoot {:.1} %",
                    choice.name(),
                    mean(&summary.sse_cm),
                    mean(&summary.mse_1e4),
                    summary.overshoot_pct.mean.unwrap_or(f64::NAN)
                );
            }
            eprintln!("{:<11} failsafe ticks other than none: {}", choice.name(), alarms.len());
            assert!(alarms.is_empty(), "{}: failsafe acted (first at {:?})", choice.name(), alarms.first());
        }
        let [(_, _, pid), (_, _, linear), (_, _, rbf)] = &flights[..] else { panic!("three flights") };
        let (p, l, r) = (mean(&pid.takeoff.sse_cm), mean(&linear.takeoff.sse_cm), mean(&rbf.takeoff.sse_cm));
        assert!(p > 2.0 * l && p > 2.0 * r, "take-off SSE: pid {p} cm, mrac-linear {l}, mrac-rbf {r}");
        for (choice, _, result) in &flights {
            let sse = mean(&result.landing.sse_cm);
            assert!((sse - 0.1).abs() < 0.02, "{}: landing SSE {sse} cm, not resting on the floor", choice.name());
        }
    }

    /// Flies the full mission on the realistic corner (`deploy/plants/realistic-corner.toml`)
    /// over seeds 1 to 3 with `controller`; the take-off summaries of PID,
    /// MRAC-linear and MRAC-RBF, each a mean over the seeds of (SSE cm, MSE
    /// 1e-4 m^2, overshoot %).
    fn realistic_corner_takeoffs(controller: &ControllerConfig) -> [(f64, f64, f64); 3] {
        let deploy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy");
        let plant = PlantConfig::load(&deploy.join("plants/realistic-corner.toml")).unwrap();
        let mission = Mission::load(deploy.join("missions/ground-effect-cycles.toml")).unwrap();
        let mut sums = [(0.0, 0.0, 0.0); 3];
        for seed in 1..=3 {
            let choices = vec![ControllerChoice::Pid, ControllerChoice::MracLinear, ControllerChoice::MracRbf];
            let experiment =
                Experiment { plant: &plant, mission: &mission, controller: controller.clone(), choices, seed };
            for (sum, (choice, trace, result)) in sums.iter_mut().zip(run(&experiment, &|_| {})) {
                let alarm = trace.samples.iter().find(|s| s.failsafe != FailsafeAction::None);
                assert!(alarm.is_none(), "{} seed {seed}: failsafe acted at {:?}", choice.name(), alarm.map(|s| s.t_s));
                let t = &result.takeoff;
                sum.0 += mean(&t.sse_cm) / 3.0;
                sum.1 += mean(&t.mse_1e4) / 3.0;
                sum.2 += t.overshoot_pct.mean.unwrap_or(f64::INFINITY) / 3.0;
            }
        }
        sums
    }

    /// Issue 16's criteria: on the realistic corner both MRACs' take-offs
    /// overshoot under 10 %, end within 0.21 cm and track the reference to
    /// MSE 0.80e-4 m^2 (the thesis's MRAC-RBF), PID's SSE at least 3 times
    /// theirs. MRAC-RBF's MSE below MRAC-linear's is printed, not asserted:
    /// at the same loop gain they are one controller near the floor (the
    /// test above), and giving the RBF set its larger gain back is what
    /// made it unstable (the next test).
    #[test]
    fn on_the_realistic_corner_the_normalized_mracs_track_without_overshoot() {
        let [pid, linear, rbf] = realistic_corner_takeoffs(&ControllerConfig::thesis());
        eprintln!("realistic corner, seeds 1-3, take-off (SSE cm, MSE 1e-4 m^2, overshoot %): pid {pid:?}, mrac-linear {linear:?}, mrac-rbf {rbf:?}");
        for (name, (sse, mse, overshoot)) in [("mrac-linear", linear), ("mrac-rbf", rbf)] {
            assert!(
                overshoot < 10.0 && sse < 0.21 && mse < 0.80,
                "{name}: SSE {sse} cm, MSE {mse}, overshoot {overshoot} %"
            );
            assert!(pid.0 >= 3.0 * sse, "{name}: SSE {sse} cm against PID's {} cm", pid.0);
        }
    }

    #[test]
    fn on_the_realistic_corner_the_thesis_gradient_law_overshoots_its_whole_step() {
        let mut controller = ControllerConfig::thesis();
        controller.mrac.adaptation = AdaptationLaw::Gradient;
        controller.mrac.adaptation_rate = 60.0;
        let [_, linear, rbf] = realistic_corner_takeoffs(&controller);
        eprintln!("realistic corner, gradient law: mrac-linear {linear:?}, mrac-rbf {rbf:?}");
        assert!(linear.2 > 100.0 && rbf.2 > 100.0, "overshoot: mrac-linear {} %, mrac-rbf {} %", linear.2, rbf.2);
    }

    #[test]
    fn without_the_reset_carried_weights_make_the_next_take_off_unlike_the_first() {
        let second_takeoff_start = |flights: &[(ControllerChoice, FlightTrace, ControllerResult)]| {
            let (_, trace, result) = &flights[2];
            let start = result.takeoff.sections[1].start_s;
            let sample = trace.samples.iter().find(|s| s.t_s >= start + 0.05).expect("a sample after the step");
            sample.weights.iter().map(|w| w.abs()).fold(0.0, f64::max)
        };
        // Within a few ticks of the step the reset weights have barely moved;
        // carried weights still hold what the last landing learnt.
        let with_reset = second_takeoff_start(&fly_all(true));
        let flights = fly_all(false);
        let without = second_takeoff_start(&flights);
        assert!(without > 10.0 * with_reset && without > 0.1, "reset {with_reset}, carried {without}");
        for (choice, _, result) in &flights[1..] {
            let name = choice.name();
            let pct = result.first_takeoff_rise_vs_later_pct.expect("two take-offs with a rise time");
            assert!(pct.abs() >= 10.0, "{name}: without the reset the first take-off differs by only {pct} %");
            // Weights wound up on the floor hold the vehicle down at the next step.
            let (first, later) = (result.first_takeoff_delay_s.unwrap(), result.later_takeoffs_delay_s.unwrap());
            assert!(later > first + 0.3, "{name}: 10 % reached {first} s after the first step, {later} s later on");
        }
    }
}
