//! The fault campaign: each fault injected into a real multi-process flight
//! (`sim-plant`, `mocap`, `controller`, `waypointer` as their own processes),
//! in a hover at 0.5 m and in the thesis's 3 cm hover, judged from the
//! plant's truth stream (what the vehicle really did, whatever the motion
//! capture said) and the controller's failsafe stream.
//!
//! Every figure the fault table of docs/safety.md gives is printed here (run with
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
    monotonic_now_ns, node_with_prefix, open_subscriber, AttitudeSetpoint, ControllerTelemetry, FailsafeAction,
    FailsafeState, Pose, PositionCommand, SimTruth,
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

/// Which process simulates the vehicle: both speak the same streams.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Link {
    /// The `sim-plant` profile: the plant process.
    SimPlant,
    /// `radio = "sim://"`: the radio process flying its link-level simulated Crazyflie (`radio-sim`).
    Radio,
}

/// How a fault is injected.
#[derive(Debug, Clone, Copy)]
enum Fault {
    /// SIGSTOP the process for this long, then SIGCONT.
    Stop(&'static str, f64),
    /// SIGKILL the process.
    Kill(&'static str),
    /// The plant's NatNet output goes bad (`sim-plant --mocap-fault KIND`) for this long.
    Natnet(&'static str, f64),
    /// A lateral push (N, along +x) for this long (s) in the plant, with a
    /// geofence whose soft side is 0.3 m from the hover.
    Push(f64, f64),
}

/// The geofence of the push flights, as `controller --geofence` takes it.
const PUSH_FENCE: &str = r#"{"min_m":[-0.3,-0.3,-0.1],"max_m":[0.3,0.3,1.5],"hard_margin_m":0.3,"max_speed_m_s":1.0}"#;

/// The thesis plant file with a push along +x at [`NATNET_FAULT_AT_S`],
/// written into `dir` (its vehicle file named absolutely).
fn pushed_plant(dir: &Path, force_n: f64, for_s: f64) -> std::path::PathBuf {
    let root = repo();
    let text = std::fs::read_to_string(root.join("deploy/plants/thesis-ground-effect.toml")).unwrap().replace(
        "\"../vehicles/crazyflie-thesis.toml\"",
        &format!("{:?}", root.join("deploy/vehicles/crazyflie-thesis.toml").display().to_string()),
    );
    let file = dir.join("pushed.toml");
    let push = format!(
        "\n[[effect]]\nid = \"push\"\nforce_n = [{force_n}, 0.0, 0.0]\nstart_s = {NATNET_FAULT_AT_S}\nduration_s = {for_s}\n"
    );
    std::fs::write(&file, text + &push).unwrap();
    file
}

/// What the test buses recorded during one flight (bus time, ns).
#[derive(Debug, Default)]
struct Record {
    truth: Vec<SimTruth>,
    failsafe: Vec<FailsafeState>,
    telemetry: Vec<ControllerTelemetry>,
    commands: Vec<PositionCommand>,
    setpoints: Vec<AttitudeSetpoint>,
    poses: Vec<Pose>,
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
        let setpoints = open_subscriber::<AttitudeSetpoint>(&node, "cf1").unwrap();
        let poses = open_subscriber::<Pose>(&node, "cf1").unwrap();
        let mut record = Record::default();
        while !stop.load(Ordering::Relaxed) {
            truth.drain(|s| record.truth.push(s)).unwrap();
            failsafe.drain(|s| record.failsafe.push(s)).unwrap();
            telemetry.drain(|s| record.telemetry.push(s)).unwrap();
            commands.drain(|s| record.commands.push(s)).unwrap();
            setpoints.drain(|s| record.setpoints.push(s)).unwrap();
            poses.drain(|s| record.poses.push(s)).unwrap();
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
/// injects `fault` (a NatNet fault or push at [`NATNET_FAULT_AT_S`] of simulated
/// time, a process fault once the hover is steady); records until `watch_s` after it.
fn fly(name: &str, link: Link, height_m: f64, fault: Fault, watch_s: f64) -> Outcome {
    let _one = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::new(name);
    let dir = scratch(name);
    let root = repo();
    let plant = match fault {
        Fault::Push(force_n, for_s) => pushed_plant(&dir, force_n, for_s),
        _ => root.join("deploy/plants/thesis-ground-effect.toml"),
    };
    let listen = format!("127.0.0.1:{}", common::free_udp_port());
    let command_port = common::free_udp_port().to_string();
    let stop = Arc::new(AtomicBool::new(false));
    let collector = collect(bus.prefix.clone(), stop.clone());
    std::thread::sleep(Duration::from_millis(200));

    let mut sim = match link {
        Link::SimPlant => bus.command("sim-plant"),
        Link::Radio => {
            let mut radio = bus.command("radio-sim");
            radio.args(["--rigid-body-id", "1"]);
            radio
        }
    };
    sim.arg("--plant").arg(&plant).args(["--natnet-target", &listen]);
    sim.args(["--natnet-command", &format!("127.0.0.1:{command_port}")]);
    if let Fault::Natnet(kind, for_s) = fault {
        sim.args(["--mocap-fault", kind, "--mocap-fault-at-s", &NATNET_FAULT_AT_S.to_string()]);
        sim.args(["--mocap-fault-for-s", &for_s.to_string()]);
    }
    let started = Instant::now();
    let plant_process = Running::spawn(&mut sim);
    let mut mocap = bus.command("mocap");
    mocap.args(["--listen", &listen, "--server", "127.0.0.1", "--command-port", &command_port]);
    let mocap = Running::spawn(&mut mocap);
    let mut controller = bus.command("controller");
    controller.args(["--controller", "mrac-rbf", "--controller-config"]);
    controller.arg(root.join("deploy/controllers/thesis.toml"));
    if let Fault::Push(..) = fault {
        controller.args(["--geofence", PUSH_FENCE]);
    }
    let controller = Running::spawn(&mut controller);
    let waypointer = Running::spawn(bus.command("waypointer").arg("--mission").arg(hover_mission(&dir, height_m)));
    let mut processes =
        [("link", plant_process), ("mocap", mocap), ("controller", controller), ("waypointer", waypointer)];

    let ground_z = {
        let plant = sim_plant::plant_file::PlantConfig::load(&plant).unwrap();
        plant.floor_z_m + plant.vehicle.geometry.contact_offset_m
    };
    if let Fault::Natnet(..) | Fault::Push(..) = fault {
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
        Fault::Natnet(..) | Fault::Push(..) => {}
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
    let fault_ns = match fault {
        // Scheduled in simulated time, which on a loaded machine lags the
        // wall clock the test slept on: the bus time of the first true state
        // at or after the scheduled instant is when it struck.
        Fault::Natnet(..) | Fault::Push(..) => {
            record.truth.iter().find(|t| t.sim_time_s >= NATNET_FAULT_AT_S).map_or(fault_ns, |t| t.header.timestamp_ns)
        }
        Fault::Stop(..) | Fault::Kill(..) => fault_ns,
    };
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
    /// Fastest downward true speed in the 50 ms before a touchdown (the fastest of them), m/s.
    touchdown_speed_m_s: f64,
    /// The true (s after the fault, z m, vertical speed m/s) of the 100 ms before the fastest touchdown.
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
    let fastest_before = r
        .truth
        .iter()
        .filter(|t| t.header.timestamp_ns <= fault && fault - t.header.timestamp_ns < S / 2)
        .map(|t| t.velocity_mps[2].abs())
        .fold(0.0, f64::max);
    assert!(
        fastest_before < 0.05,
        "the vehicle was not hovering when the fault struck: vertical speed up to {fastest_before:.3} m/s in the 0.5 s before"
    );
    let commanded_z =
        r.commands.iter().rfind(|c| c.header.timestamp_ns <= fault).expect("commands before the fault").position_m[2];
    let after: Vec<&SimTruth> = r.truth.iter().filter(|t| t.header.timestamp_ns >= fault).collect();
    assert!(after.len() > 100, "too few truth samples after the fault: {}", after.len());
    let highest = after.iter().map(|t| t.position_m[2]).fold(f64::MIN, f64::max);
    let safe = after.iter().find(|t| t.on_floor == 1 && t.motor_pwm == [0; 4]).map(|t| since(t.header.timestamp_ns));
    // Every touchdown counts: the ground-effect cushion can throw a vehicle
    // back up, and the second fall can be the faster one.
    let speed_before = |i: usize, window_ns: u64| {
        let t_touch = after[i].header.timestamp_ns;
        after[..=i].iter().filter(move |t| t_touch - t.header.timestamp_ns <= window_ns)
    };
    let fastest_touchdown = (0..after.len())
        .filter(|&i| after[i].on_floor == 1 && (i == 0 || after[i - 1].on_floor == 0))
        .map(|i| (i, speed_before(i, 50_000_000).map(|t| -t.velocity_mps[2]).fold(0.0, f64::max)))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let touchdown_speed_m_s = fastest_touchdown.map_or(0.0, |(_, speed)| speed);
    let touchdown_trace = fastest_touchdown.map_or(Vec::new(), |(i, _)| {
        speed_before(i, 100_000_000)
            .map(|t| (since(t.header.timestamp_ns), t.position_m[2], t.velocity_mps[2]))
            .collect()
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

/// Flies `fault` at `height_m`, prints the figures and checks what every
/// fault must give: never more than 5 cm above the last command, on the
/// floor with motors off within `safe_within_s` of the fault, and every
/// touchdown slower than 0.5 m/s.
fn fly_and_judge(name: &str, height_m: f64, fault: Fault, safe_within_s: f64) -> Judgement {
    fly_and_judge_over(Link::SimPlant, name, height_m, fault, safe_within_s)
}

/// [`fly_and_judge`] with the vehicle simulated by `link`.
fn fly_and_judge_over(link: Link, name: &str, height_m: f64, fault: Fault, safe_within_s: f64) -> Judgement {
    let outcome = fly(name, link, height_m, fault, safe_within_s + 2.0);
    let j = judge(&outcome);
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
    assert!(safe <= safe_within_s, "{name}: safe only {safe:.2} s after the fault");
    assert!(
        j.touchdown_speed_m_s < 0.5,
        "{name}: touched down at {:.2} m/s: {:?}",
        j.touchdown_speed_m_s,
        j.touchdown_trace
    );
    j
}

/// A motion-capture fault: safe within 5 s, by a blind descent, the
/// adaptation frozen at once and unmoved while frozen.
fn assert_mocap_fault_is_safe(name: &str, height_m: f64, fault: Fault) {
    assert_mocap_fault_is_safe_over(Link::SimPlant, name, height_m, fault);
}

/// [`assert_mocap_fault_is_safe`] with the vehicle simulated by `link`.
fn assert_mocap_fault_is_safe_over(link: Link, name: &str, height_m: f64, fault: Fault) {
    let j = fly_and_judge_over(link, name, height_m, fault, 5.0);
    assert!(j.freeze_after_s.is_some(), "{name}: the adaptation never froze");
    assert_eq!(j.weight_changes_after_freeze, 0, "{name}: the weights changed while frozen");
    assert!(
        j.actions.iter().any(|&(a, _)| a == FailsafeAction::BlindDescent),
        "{name}: no blind descent: {:?}",
        j.actions
    );
}

/// A hung or dead waypointer: hold within 0.25 s, then land, safe within 5 s.
fn assert_waypointer_fault_is_safe(name: &str, fault: Fault) {
    let j = fly_and_judge(name, 0.5, fault, 5.0);
    let hold = j.actions.iter().find(|&&(a, _)| a == FailsafeAction::Hold);
    assert!(hold.is_some_and(|&(_, t)| t <= 0.25), "{name}: no hold within 0.25 s: {:?}", j.actions);
    assert!(j.actions.iter().any(|&(a, _)| a == FailsafeAction::Land), "{name}: no landing: {:?}", j.actions);
}

#[test]
fn mocap_frozen_for_3_s_at_half_a_metre() {
    assert_mocap_fault_is_safe("mocap-stop-05", 0.5, Fault::Stop("mocap", 3.0));
}

/// `mocap --max-age-ms`'s default: the controller's pose timeout, ns.
const MOCAP_MAX_AGE_NS: u64 = 100_000_000;

#[test]
fn mocap_stopped_for_2_s_publishes_no_pose_older_than_its_limit_afterwards() {
    let outcome = fly("mocap-stop-2", Link::SimPlant, 0.5, Fault::Stop("mocap", 2.0), 8.0);
    let (fault, resumed) = (outcome.fault_ns, outcome.fault_ns + 2 * S);
    let r = &outcome.record;
    // The frames queued in the socket during the stall carry their kernel
    // arrival: those older than the limit when read are dropped.
    let from_the_stall: Vec<&Pose> = r
        .poses
        .iter()
        .filter(|p| {
            p.header.timestamp_ns > fault + S / 50 && p.header.timestamp_ns + MOCAP_MAX_AGE_NS + S / 50 < resumed
        })
        .collect();
    // A pose is stamped with its capture: its position is the truth's then.
    let truth_at = |t_ns: u64| r.truth.iter().min_by_key(|s| s.header.timestamp_ns.abs_diff(t_ns)).expect("truth");
    let after: Vec<(f64, f64)> = r
        .poses
        .iter()
        .filter(|p| p.header.timestamp_ns >= resumed - MOCAP_MAX_AGE_NS && p.tracking_valid == 1)
        .map(|p| {
            let truth = truth_at(p.header.timestamp_ns);
            (
                p.position_m[2] - truth.position_m[2],
                truth.header.timestamp_ns.abs_diff(p.header.timestamp_ns) as f64 * 1e-9,
            )
        })
        .collect();
    let worst = after.iter().map(|(dz, _)| dz.abs()).fold(0.0, f64::max);
    println!(
        "FAULT mocap SIGSTOP 2 s at 0.5 m: {} poses captured during the stall published, {} after it, \
         their height off the truth at their stamp by at most {:.4} m",
        from_the_stall.len(),
        after.len(),
        worst
    );
    assert!(from_the_stall.is_empty(), "published frames captured during the stall: {:?}", from_the_stall.first());
    assert!(after.len() > 120, "too few poses after the stall: {}", after.len());
    assert!(after.iter().all(|&(_, gap_s)| gap_s < 0.01), "a pose with no truth sample near its stamp");
    assert!(worst < 0.02, "a pose's height was {worst:.3} m off the truth at its stamp");
    // Tracking is back after 2 s: the blind descent turns into a landing
    // where the vehicle is, the reference model's (about 3.5 s from 0.2 m).
    let j = judge(&outcome);
    assert!(j.safe_after_s.is_some() && j.touchdown_speed_m_s < 0.5, "{j:?}");
    assert!(j.actions.iter().any(|&(a, _)| a == FailsafeAction::Land), "tracking back: {:?}", j.actions);
}

#[test]
fn a_pose_outage_of_1_5_s_at_1_m_reacquires_tracking_and_lands_where_the_vehicle_is() {
    // Motive sends nothing for 1.5 s: the blind descent, then the returning
    // poses become the gate's new reference and the descent turns into a
    // landing from where the vehicle is (the reference model's, about 4 s).
    let j = fly_and_judge("outage-1", 1.0, Fault::Natnet("freeze", 1.5), 1.5 + 6.0);
    let kinds: Vec<FailsafeAction> = j.actions.iter().map(|&(a, _)| a).collect();
    assert_eq!(kinds, [FailsafeAction::BlindDescent, FailsafeAction::Land], "tracking back: {:?}", j.actions);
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
    for height in [0.5f64, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-untracked-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("untracked", 3.0),
        );
    }
}

#[test]
fn motive_sends_nan_positions_for_3_s() {
    for height in [0.5f64, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-nan-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("nan", 3.0),
        );
    }
}

#[test]
fn the_body_jumps_1_m_up_for_3_s() {
    for height in [0.5f64, 0.03] {
        assert_mocap_fault_is_safe(
            &format!("natnet-jump-{}cm", (height * 100.0).round()),
            height,
            Fault::Natnet("jump", 3.0),
        );
    }
}

#[test]
fn waypointer_stopped_holds_then_lands() {
    assert_waypointer_fault_is_safe("waypointer-stop", Fault::Stop("waypointer", 6.0));
}

#[test]
fn waypointer_killed_holds_then_lands() {
    assert_waypointer_fault_is_safe("waypointer-kill", Fault::Kill("waypointer"));
}

#[test]
fn controller_killed_the_plant_lands_onboard() {
    // The failsafe stream dies with the controller: only the truth judges.
    fly_and_judge("controller-kill", 0.5, Fault::Kill("controller"), 5.0);
}

#[test]
fn a_push_across_the_soft_fence_lands_where_the_vehicle_is() {
    // 0.08 N for 1 s carries the vehicle 0.3 m out (the soft fence) but not 0.6 m (the hard one).
    let j = fly_and_judge("push-soft", 0.5, Fault::Push(0.08, 1.0), 6.0);
    assert!(j.actions.first().is_some_and(|&(a, _)| a == FailsafeAction::Land), "{:?}", j.actions);
    assert!(j.actions.iter().all(|&(a, _)| a != FailsafeAction::MotorsOff), "{:?}", j.actions);
}

#[test]
fn a_push_across_the_hard_fence_stops_the_motors() {
    // 0.4 N, three times what 20 degrees of tilt hold, for 1.5 s.
    let outcome = fly("push-hard", Link::SimPlant, 0.5, Fault::Push(0.4, 1.5), 4.0);
    let j = judge(&outcome);
    println!(
        "FAULT push-hard: {:?}; safe after {:?} s; touchdown {:.2} m/s",
        j.actions, j.safe_after_s, j.touchdown_speed_m_s
    );
    assert!(j.actions.iter().any(|&(a, _)| a == FailsafeAction::MotorsOff), "{:?}", j.actions);
    assert!(j.safe_after_s.is_some(), "{j:?}");
}

#[test]
fn over_the_radio_mocap_frozen_or_killed_lands_blind() {
    for height in [0.5, 0.03] {
        let cm = (height * 100.0f64).round();
        assert_mocap_fault_is_safe_over(
            Link::Radio,
            &format!("radio-mocap-stop-{cm}cm"),
            height,
            Fault::Stop("mocap", 3.0),
        );
        assert_mocap_fault_is_safe_over(Link::Radio, &format!("radio-mocap-kill-{cm}cm"), height, Fault::Kill("mocap"));
    }
}

#[test]
fn over_the_radio_motive_untracked_nan_or_jumping_lands_blind() {
    for (kind, height) in ["untracked", "nan", "jump"].into_iter().flat_map(|kind| [(kind, 0.5), (kind, 0.03)]) {
        let name = format!("radio-natnet-{kind}-{}cm", (height * 100.0f64).round());
        assert_mocap_fault_is_safe_over(Link::Radio, &name, height, Fault::Natnet(kind, 3.0));
    }
}
