//! The fault campaign: each fault injected into a real multi-process flight
//! (`sim-plant`, `mocap`, `controller`, `waypointer` as their own processes),
//! in a hover at 0.5 m and in the thesis's 3 cm hover, judged from the
//! plant's truth stream (what the vehicle really did, whatever the motion
//! capture said) and the controller's failsafe stream.
//!
//! Every figure the README's fault table gives is printed here (run with
//! `--nocapture`).

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use common::{repo, scratch, Bus, Running};
use ipc_types::{
    monotonic_now_ns, node_with_prefix, open_subscriber, ControllerTelemetry, FailsafeAction, FailsafeState,
    PositionCommand, SimTruth,
};

const S: u64 = 1_000_000_000;

/// One flight at a time: each is five real-time processes on two cores.
static ONE_FLIGHT_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// When a fault scheduled in the plant strikes, s of simulated time: the
/// vehicle has been hovering for seconds by then (mission start about 0.6 s,
/// a 6 s take-off); the judgement checks that it was.
const NATNET_FAULT_AT_S: f64 = 12.0;

/// A process fault strikes once the vehicle has hovered steadily (within
/// 1 cm of the command, under 2 cm/s) for this long, s.
const STEADY_FOR_S: f64 = 1.0;

/// How a fault is injected.
#[derive(Debug, Clone, Copy)]
enum Fault {
    /// SIGSTOP the process for this long, then SIGCONT.
    Stop(&'static str, f64),
    /// SIGKILL the process.
    Kill(&'static str),
    /// The plant's NatNet output goes bad (`sim-plant --mocap-fault KIND`) for this long.
    Natnet(&'static str, f64),
}

/// What the test buses recorded during one flight (bus time, ns).
#[derive(Debug, Default)]
struct Record {
    truth: Vec<SimTruth>,
    failsafe: Vec<FailsafeState>,
    telemetry: Vec<ControllerTelemetry>,
    commands: Vec<PositionCommand>,
}

/// Subscribes to the streams the judgement needs and drains them every
/// millisecond until told to stop.
fn collect(prefix: String, stop: Arc<AtomicBool>) -> JoinHandle<Record> {
    std::thread::spawn(move || {
        let node = node_with_prefix("fault-campaign", Some(&prefix)).unwrap();
        let truth = open_subscriber::<SimTruth>(&node, "cf1").unwrap();
        let failsafe = open_subscriber::<FailsafeState>(&node, "cf1").unwrap();
        let telemetry = open_subscriber::<ControllerTelemetry>(&node, "cf1").unwrap();
        let commands = open_subscriber::<PositionCommand>(&node, "cf1").unwrap();
        let mut record = Record::default();
        while !stop.load(Ordering::Relaxed) {
            truth.drain(|s| record.truth.push(s)).unwrap();
            failsafe.drain(|s| record.failsafe.push(s)).unwrap();
            telemetry.drain(|s| record.telemetry.push(s)).unwrap();
            commands.drain(|s| record.commands.push(s)).unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        record
    })
}

/// A mission file: 1 s idle, a 6 s take-off to `height_m`, a long hold.
fn hover_mission(dir: &Path, height_m: f64) -> std::path::PathBuf {
    let file = dir.join(format!("hover-{height_m}.toml"));
    let text = format!(
        "name = \"hover\"\n[[segment]]\nkind = \"idle\"\nduration_s = 1.0\n\
         [[segment]]\nkind = \"takeoff\"\nheight_m = {height_m}\nduration_s = 6.0\n\
         [[segment]]\nkind = \"hold\"\nduration_s = 60.0\n"
    );
    std::fs::write(&file, text).unwrap();
    file
}

/// What one faulty flight showed.
#[derive(Debug)]
struct Outcome {
    /// Bus time of the fault, ns.
    fault_ns: u64,
    record: Record,
}

/// Flies a hover at `height_m` with the sim-plant profile's processes and
/// injects `fault` at [`FAULT_AT_S`]; records until `watch_s` after it.
fn fly(name: &str, height_m: f64, fault: Fault, watch_s: f64) -> Outcome {
    let _one = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new(name);
    let dir = scratch(name);
    let root = repo();
    let plant = root.join("deploy/plants/thesis-ground-effect.toml");
    let listen = format!("127.0.0.1:{}", common::free_udp_port());
    let stop = Arc::new(AtomicBool::new(false));
    let collector = collect(bus.prefix.clone(), stop.clone());
    std::thread::sleep(Duration::from_millis(200));

    let mut sim = bus.command("sim-plant");
    sim.arg("--plant").arg(&plant).args(["--natnet-target", &listen]);
    if let Fault::Natnet(kind, for_s) = fault {
        sim.args(["--mocap-fault", kind, "--mocap-fault-at-s", &NATNET_FAULT_AT_S.to_string()]);
        sim.args(["--mocap-fault-for-s", &for_s.to_string()]);
    }
    let started = Instant::now();
    let plant_process = Running::spawn(&mut sim);
    let mocap = Running::spawn(bus.command("mocap").args(["--listen", &listen, "--server", "127.0.0.1"]));
    let controller = Running::spawn(
        bus.command("controller")
            .args(["--controller", "mrac-rbf", "--controller-config"])
            .arg(root.join("deploy/controllers/thesis.toml"))
            .arg("--plant")
            .arg(&plant),
    );
    let waypointer = Running::spawn(bus.command("waypointer").arg("--mission").arg(hover_mission(&dir, height_m)));
    let mut processes =
        [("sim-plant", plant_process), ("mocap", mocap), ("controller", controller), ("waypointer", waypointer)];

    let ground_z = {
        let plant = sim_plant::plant_file::PlantConfig::load(&plant).unwrap();
        plant.floor_z_m + plant.vehicle.geometry.contact_offset_m
    };
    if let Fault::Natnet(..) = fault {
        std::thread::sleep(Duration::from_secs_f64(NATNET_FAULT_AT_S).saturating_sub(started.elapsed()));
    } else {
        wait_for_steady_hover(&bus.prefix, ground_z + height_m);
    }
    let fault_ns = monotonic_now_ns();
    let target = |name: &str| processes.iter().position(|(n, _)| *n == name).expect("a started process");
    match fault {
        Fault::Stop(process, for_s) => {
            let p = &processes[target(process)].1;
            p.signal(libc::SIGSTOP);
            std::thread::sleep(Duration::from_secs_f64(for_s));
            p.signal(libc::SIGCONT);
        }
        Fault::Kill(process) => processes[target(process)].1.signal(libc::SIGKILL),
        Fault::Natnet(..) => {}
    }
    let watched = Duration::from_secs_f64(watch_s);
    std::thread::sleep(watched.saturating_sub(Duration::from_nanos(monotonic_now_ns() - fault_ns)));
    for (_, p) in &mut processes {
        p.signal(libc::SIGINT);
    }
    for (_, p) in &mut processes {
        p.wait_until(Instant::now() + Duration::from_secs(10), "a flight process");
    }
    stop.store(true, Ordering::Relaxed);
    let record = collector.join().unwrap();
    Outcome { fault_ns, record }
}

/// Waits (at most 30 s) until the true height has stayed within 1 cm of
/// `z_m` with a vertical speed under 2 cm/s for [`STEADY_FOR_S`].
fn wait_for_steady_hover(prefix: &str, z_m: f64) {
    let node = node_with_prefix("fault-campaign-hover", Some(prefix)).unwrap();
    let truth = open_subscriber::<SimTruth>(&node, "cf1").unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut steady_since: Option<u64> = None;
    while Instant::now() < deadline {
        truth
            .drain(|t| {
                let ok = (t.position_m[2] - z_m).abs() < 0.01 && t.velocity_mps[2].abs() < 0.02;
                steady_since = if ok { steady_since.or(Some(t.header.timestamp_ns)) } else { None };
            })
            .unwrap();
        if steady_since.is_some_and(|since| monotonic_now_ns() - since >= (STEADY_FOR_S * 1e9) as u64) {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("the vehicle never hovered steadily at z = {z_m:.3} m");
}

/// The figures a fault is judged by, all from the truth and failsafe streams.
#[derive(Debug)]
struct Judgement {
    /// The failsafe actions after the fault, in order, with their delay from the fault, s.
    actions: Vec<(FailsafeAction, f64)>,
    /// Highest true height after the fault above the last commanded height before it, m.
    rise_above_command_m: f64,
    /// From the fault to resting on the floor with the motors off, s (`None`: never).
    safe_after_s: Option<f64>,
    /// Fastest downward true speed in the 50 ms before touchdown, m/s.
    touchdown_speed_m_s: f64,
    /// The true (s after the fault, z m, vertical speed m/s) of the 100 ms before touchdown.
    touchdown_trace: Vec<(f64, f64, f64)>,
    /// From the first frozen tick to the last change of the adaptive weights, in control ticks.
    weight_changes_after_freeze: usize,
    /// From the fault to the first frozen tick, s.
    freeze_after_s: Option<f64>,
}

fn judge(outcome: &Outcome) -> Judgement {
    let fault = outcome.fault_ns;
    let r = &outcome.record;
    let since = |t: u64| t.saturating_sub(fault) as f64 / S as f64;
    let hover_before = r
        .truth
        .iter()
        .filter(|t| t.header.timestamp_ns <= fault && fault - t.header.timestamp_ns < S / 2)
        .all(|t| t.velocity_mps[2].abs() < 0.05);
    assert!(hover_before, "the vehicle was not hovering when the fault struck");
    let commanded_z =
        r.commands.iter().rfind(|c| c.header.timestamp_ns <= fault).expect("commands before the fault").position_m[2];
    let after: Vec<&SimTruth> = r.truth.iter().filter(|t| t.header.timestamp_ns >= fault).collect();
    assert!(after.len() > 100, "too few truth samples after the fault: {}", after.len());
    let highest = after.iter().map(|t| t.position_m[2]).fold(f64::MIN, f64::max);
    let safe = after.iter().find(|t| t.on_floor == 1 && t.motor_pwm == [0; 4]).map(|t| since(t.header.timestamp_ns));
    let touchdown = after.iter().position(|t| t.on_floor == 1);
    let touchdown_trace = touchdown.map_or(Vec::new(), |i| {
        let t_touch = after[i].header.timestamp_ns;
        after[..=i]
            .iter()
            .filter(|t| t_touch - t.header.timestamp_ns <= 100_000_000)
            .map(|t| (since(t.header.timestamp_ns), t.position_m[2], t.velocity_mps[2]))
            .collect()
    });
    let touchdown_speed_m_s = touchdown.map_or(0.0, |i| {
        let t_touch = after[i].header.timestamp_ns;
        after[..=i]
            .iter()
            .filter(|t| t_touch - t.header.timestamp_ns <= 50_000_000)
            .map(|t| -t.velocity_mps[2])
            .fold(0.0, f64::max)
    });
    let mut actions: Vec<(FailsafeAction, f64)> = Vec::new();
    for state in r.failsafe.iter().filter(|s| s.header.timestamp_ns >= fault) {
        let action = state.action().unwrap();
        if actions.last().is_none_or(|&(a, _)| a != action) && action != FailsafeAction::None {
            actions.push((action, since(state.header.timestamp_ns)));
        }
    }
    let first_frozen = r.failsafe.iter().find(|s| s.header.timestamp_ns >= fault && s.adaptation_frozen == 1);
    let weight_changes_after_freeze = first_frozen.map_or(0, |frozen| {
        let frozen_run: Vec<u64> = r
            .failsafe
            .iter()
            .skip_while(|s| s.header.sequence < frozen.header.sequence)
            .take_while(|s| s.adaptation_frozen == 1)
            .map(|s| s.header.sequence)
            .collect();
        let weights: Vec<Vec<f32>> = r
            .telemetry
            .iter()
            .filter(|t| frozen_run.contains(&t.header.sequence))
            .map(|t| t.used_adaptive_weights().to_vec())
            .collect();
        weights.windows(2).filter(|w| w[0] != w[1]).count()
    });
    Judgement {
        actions,
        rise_above_command_m: highest - commanded_z,
        safe_after_s: safe,
        touchdown_speed_m_s,
        touchdown_trace,
        weight_changes_after_freeze,
        freeze_after_s: first_frozen.map(|s| since(s.header.timestamp_ns)),
    }
}

/// The criteria of a motion-capture fault: no climb over 5 cm, safe on the
/// floor within 5 s, a gentle touchdown, the adaptation frozen at once.
fn assert_mocap_fault_is_safe(name: &str, height_m: f64, fault: Fault) {
    let outcome = fly(name, height_m, fault, 7.0);
    let j = judge(&outcome);
    if std::env::var_os("FAULT_TRACE").is_some() {
        for t in
            outcome.record.telemetry.iter().filter(|t| t.header.timestamp_ns + 200_000_000 >= outcome.fault_ns).take(60)
        {
            println!(
                "tel {:.3} i {:.0} a {:.0} pose {:.3}",
                (t.header.timestamp_ns as f64 - outcome.fault_ns as f64) * 1e-9,
                t.pid_integral[2],
                t.adaptive_output_pwm,
                (t.pose_timestamp_ns as f64 - outcome.fault_ns as f64) * 1e-9
            );
        }
        for t in outcome.record.truth.iter().filter(|t| t.header.timestamp_ns >= outcome.fault_ns).step_by(20) {
            println!(
                "truth {:.3} z {:.4} vz {:.3} m {:?} floor {}",
                (t.header.timestamp_ns - outcome.fault_ns) as f64 * 1e-9,
                t.position_m[2],
                t.velocity_mps[2],
                t.motor_pwm,
                t.on_floor
            );
        }
    }
    println!(
        "FAULT {name}: hover {height_m} m, {fault:?}: actions {:?}; frozen after {:?} s; rise above command {:.3} m; \
         safe after {:?} s; touchdown {:.3} m/s; weight changes while frozen {}",
        j.actions,
        j.freeze_after_s,
        j.rise_above_command_m,
        j.safe_after_s,
        j.touchdown_speed_m_s,
        j.weight_changes_after_freeze
    );
    assert!(j.rise_above_command_m <= 0.05, "{name}: rose {:.3} m above the command", j.rise_above_command_m);
    let safe = j.safe_after_s.unwrap_or_else(|| panic!("{name}: never on the floor with motors off: {j:?}"));
    assert!(safe <= 5.0, "{name}: safe only {safe:.2} s after the fault");
    assert!(
        j.touchdown_speed_m_s < 0.5,
        "{name}: touched down at {:.2} m/s: {:?}",
        j.touchdown_speed_m_s,
        j.touchdown_trace
    );
    assert!(j.freeze_after_s.is_some(), "{name}: the adaptation never froze");
    assert_eq!(j.weight_changes_after_freeze, 0, "{name}: the weights changed while frozen");
    assert!(
        j.actions.iter().any(|&(a, _)| a == FailsafeAction::BlindDescent),
        "{name}: no blind descent: {:?}",
        j.actions
    );
}

#[test]
fn mocap_frozen_for_3_s_at_half_a_metre() {
    assert_mocap_fault_is_safe("mocap-stop-05", 0.5, Fault::Stop("mocap", 3.0));
}

#[test]
fn mocap_frozen_for_3_s_in_the_3_cm_hover() {
    assert_mocap_fault_is_safe("mocap-stop-003", 0.03, Fault::Stop("mocap", 3.0));
}

#[test]
fn mocap_killed_at_half_a_metre() {
    assert_mocap_fault_is_safe("mocap-kill-05", 0.5, Fault::Kill("mocap"));
}

#[test]
fn mocap_killed_in_the_3_cm_hover() {
    assert_mocap_fault_is_safe("mocap-kill-003", 0.03, Fault::Kill("mocap"));
}

#[test]
fn motive_reports_the_body_untracked_for_3_s() {
    for height in [0.5, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-untracked-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("untracked", 3.0),
        );
    }
}

#[test]
fn motive_sends_nan_positions_for_3_s() {
    for height in [0.5, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-nan-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("nan", 3.0),
        );
    }
}

#[test]
fn the_body_jumps_1_m_up_for_3_s() {
    for height in [0.5, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-jump-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("jump", 3.0),
        );
    }
}
