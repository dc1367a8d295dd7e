//! Nothing drops a vehicle from height, judged on the truth stream of a
//! vehicle hovering at half a metre (`deploy/missions/hover-half-metre.toml`):
//!
//! - stopping a flight lands it: Ctrl-C (SIGINT to `flightstack launch`)
//!   with `sim-plant` and with `radio = "sim://"` lands the vehicle before
//!   the processes stop, and `launch` exits 0; a launcher killed with
//!   SIGKILL leaves a vehicle that lands (the link and motion capture outlive
//!   it until it is down);
//! - touchdown is the controller's judgement: a second waypointer (whose
//!   first commands are `idle`), commands for the ground in the air (what a
//!   land segment too short to reach the floor sends) and commands with a
//!   phase byte that is no phase land the vehicle, never stop its motors in
//!   the air;
//! - `flightstack replay` of an earlier flight's recording, run beside the
//!   hovering stack from the same shell, changes nothing of its flight.
//!
//! Each touches down slower than 0.5 m/s with the motors off after it; the
//! controller's own landings (a stop, a stray command) never sink faster
//! than 0.5 m/s on the way.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::time::{Duration, Instant};

use common::{mission_profile, processes_on, scratch, Bus, Running};
use ipc_types::{
    node_with_prefix, open_publisher, open_subscriber, FlightPhase, PositionCommand, SampleHeader, SimTruth,
};

/// The flights share two cores: one at a time.
static ONE_FLIGHT_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The fastest sink allowed before a touchdown, m/s.
const MAX_SINK_M_S: f64 = 0.5;

/// What the test does to the hovering flight.
#[derive(Debug, Clone, Copy)]
enum Fault {
    /// SIGINT to launch, as Ctrl-C in its terminal.
    CtrlC,
    /// SIGKILL to launch: the launcher dies.
    KillLauncher,
    /// A second waypointer with launch's arguments.
    SecondWaypointer,
    /// Position commands for the ground (on-ground at the floor) for 1 s at
    /// 50 Hz, as a land segment too short to reach the floor ends.
    GroundCommands,
    /// Position commands whose phase byte is no phase, for 1 s at 50 Hz.
    UnknownPhase,
    /// `flightstack replay` of this recording from the flight's shell (its bus prefix set).
    Replay(&'static str),
}

/// What the truth stream showed from the fault on.
#[derive(Debug)]
struct Descent {
    /// Height above the floor when the fault came, m.
    from_m: f64,
    /// Fastest sink while in the air, m/s (positive down).
    fastest_sink_m_s: f64,
    /// Sink speed just before the first touchdown, m/s.
    touchdown_m_s: f64,
    /// Highest height above the fault's, m.
    rose_m: f64,
    /// From the fault to resting with the motors off, s.
    down_after_s: Option<f64>,
}

/// Flies the half-metre hover over `radio` (or `sim-plant`), injects
/// `fault` once it hovers, and judges the truth stream until 15 s later;
/// also launch's exit status if it ended, and its JSON summary.
fn hover_then(name: &str, radio: Option<&str>, fault: Fault) -> (Descent, Option<std::process::ExitStatus>, String) {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new(name), scratch(name));
    let profile = mission_profile(&dir, "hover-half-metre", "thesis-ground-effect", radio);
    let summary_file = dir.join("summary.json");
    let node = node_with_prefix("no-drop-test", Some(&bus.prefix)).unwrap();
    let truth = open_subscriber::<SimTruth>(&node, "cf1").unwrap();
    let mut launch =
        Running::spawn(bus.command("flightstack").arg("launch").arg(&profile).arg("--json").arg(&summary_file));
    let mut states: Vec<SimTruth> = Vec::new();
    let give_up = Instant::now() + Duration::from_secs(40);
    while !hovering(&states) {
        assert!(Instant::now() < give_up, "never hovered; the last state {:?}", states.last());
        truth.drain(|s| states.push(s)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let fault_at = states.len();
    let children = processes_on(&bus);
    let mut second_waypointer = None;
    // Stray commands go out every 20 ms for the first second, between the truth reads.
    let stray_phase = match fault {
        Fault::GroundCommands => Some(FlightPhase::OnGround.as_u8()),
        Fault::UnknownPhase => Some(99),
        _ => None,
    };
    let stray = stray_phase.map(|_| open_publisher::<PositionCommand>(&node, "cf1").unwrap());
    let mut replay = None;
    match fault {
        Fault::CtrlC => launch.signal(libc::SIGINT),
        Fault::KillLauncher => launch.signal(libc::SIGKILL),
        Fault::SecondWaypointer => {
            let loaded = launch::profile::Profile::load(&profile).unwrap();
            let (_, instance) =
                launch::process_table::plan(&loaded, None).into_iter().find(|(b, _)| *b == "waypointer").unwrap();
            second_waypointer = Some(Running::spawn(bus.command("waypointer").args(&instance.args)));
        }
        Fault::Replay(recording) => {
            let mut command = bus.command("flightstack");
            command.arg("replay").arg(dir.join(recording)).stderr(std::process::Stdio::piped());
            let mut running = Running::spawn(&mut command);
            // What it says as it goes and at its end ("replayed N samples ..."), read as it writes.
            let mut pipe = running.0.stderr.take().expect("stderr piped");
            let said = std::thread::spawn(move || {
                let mut text = String::new();
                let _ = std::io::Read::read_to_string(&mut pipe, &mut text);
                text
            });
            replay = Some((running, said));
        }
        Fault::GroundCommands | Fault::UnknownPhase => {}
    }
    let (floor, started) = (states[0].position_m, Instant::now());
    let mut sent = 0u64;
    while started.elapsed() < Duration::from_secs(15) {
        truth.drain(|s| states.push(s)).unwrap();
        if let (Some(publisher), Some(phase)) = (&stray, stray_phase) {
            if started.elapsed() < Duration::from_secs(1) && started.elapsed() >= Duration::from_millis(20 * sent) {
                let mut command =
                    PositionCommand::new(SampleHeader::now(sent), floor, 0.0, [0.0; 3], 1, FlightPhase::OnGround);
                command.phase = phase;
                publisher.publish(command).unwrap();
                sent += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    drop(second_waypointer);
    if let Some((mut replay, said)) = replay {
        let ended = replay.wait_until(Instant::now() + Duration::from_secs(10), "the replay");
        let said = said.join().unwrap();
        assert!(ended.success(), "the replay failed: {ended}: {said}");
        // It did publish the earlier flight, onto a bus of its own.
        let published: u64 = said
            .lines()
            .find_map(|l| l.split("replayed ").nth(1)?.split(' ').next()?.parse().ok())
            .unwrap_or_else(|| panic!("no 'replayed N samples' from the replay: {said}"));
        println!("the replay published {published} samples beside the flight");
        assert!(published > 1000, "the replay published only {published} samples: {said}");
    }
    if matches!(fault, Fault::SecondWaypointer | Fault::GroundCommands | Fault::UnknownPhase | Fault::Replay(_)) {
        launch.signal(libc::SIGINT);
        launch.wait_until(Instant::now() + Duration::from_secs(30), "launch");
    }
    let status = launch.0.try_wait().unwrap();
    let summary = std::fs::read_to_string(&summary_file).unwrap_or_default();
    drop((truth, node));
    // Whatever outlived the launcher must be gone by now.
    let left = processes_on(&bus);
    for &pid in &left {
        // SAFETY: kill(2) on a process this test started (its environment holds the test's prefix).
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }
    for pid in children {
        // What an orphaned link or mocap logged (runtime::shutdown::orphan_log_path).
        let _ = std::fs::remove_file(std::env::temp_dir().join(format!("flightstack-orphan-{pid}.log")));
    }
    assert!(left.is_empty(), "processes still running 15 s after the fault: {left:?}");
    (judge(&states[fault_at..]), status, summary)
}

/// Whether the last second of `states` hovered within 3 cm of 0.5 m, slower than 2 cm/s.
fn hovering(states: &[SimTruth]) -> bool {
    let Some(last) = states.last() else { return false };
    let second: Vec<_> =
        states.iter().filter(|s| s.header.timestamp_ns + 1_000_000_000 >= last.header.timestamp_ns).collect();
    second.len() >= 190
        && second
            .iter()
            .all(|s| (s.position_m[2] - 0.5).abs() < 0.03 && s.velocity_mps[2].abs() < 0.02 && s.on_floor == 0)
}

/// The descent in `after` (the truth from the stop on).
fn judge(after: &[SimTruth]) -> Descent {
    let start = after.first().expect("truth after the stop");
    let airborne: Vec<&SimTruth> = after.iter().take_while(|s| s.on_floor == 0).collect();
    let touchdown = after.windows(2).find(|w| w[0].on_floor == 0 && w[1].on_floor == 1).map(|w| -w[0].velocity_mps[2]);
    let down = after.iter().position(|s| s.on_floor == 1 && s.motor_pwm == [0; 4]);
    let stays_down = down.is_some_and(|i| after[i..].iter().all(|s| s.on_floor == 1));
    Descent {
        from_m: start.position_m[2],
        fastest_sink_m_s: airborne.iter().map(|s| -s.velocity_mps[2]).fold(0.0, f64::max),
        touchdown_m_s: touchdown.unwrap_or(f64::NAN),
        rose_m: after.iter().map(|s| s.position_m[2] - start.position_m[2]).fold(0.0, f64::max),
        down_after_s: down
            .filter(|_| stays_down)
            .map(|i| (after[i].header.timestamp_ns - start.header.timestamp_ns) as f64 * 1e-9),
    }
}

/// The vehicle came down, touched down slower than [`MAX_SINK_M_S`] and
/// stayed down with its motors off, never more than 5 cm up.
fn assert_landed(what: &str, descent: &Descent) {
    println!("{what}: {descent:?}");
    assert!(descent.from_m > 0.45, "{what}: not at the hover when the fault came: {descent:?}");
    assert!(descent.down_after_s.is_some(), "{what}: never down with the motors off: {descent:?}");
    assert!(descent.touchdown_m_s < MAX_SINK_M_S, "{what}: touched down at {:.2} m/s", descent.touchdown_m_s);
    assert!(descent.rose_m < 0.05, "{what}: rose {:.3} m", descent.rose_m);
}

/// The motors never stopped in the air: no sink faster than
/// [`MAX_SINK_M_S`] before the touchdown (nor a climb).
fn assert_never_fell(what: &str, descent: &Descent) {
    println!("{what}: {descent:?}");
    assert!(descent.from_m > 0.45, "{what}: not at the hover when the fault came: {descent:?}");
    assert!(descent.fastest_sink_m_s < MAX_SINK_M_S, "{what}: sank at {:.2} m/s", descent.fastest_sink_m_s);
    assert!(descent.rose_m < 0.05, "{what}: rose {:.3} m", descent.rose_m);
}

#[test]
fn ctrl_c_at_half_a_metre_lands_before_the_processes_stop() {
    for (name, radio) in [("stopctrlc", None), ("stopctrlcradio", Some("sim://"))] {
        let (descent, status, summary) = hover_then(name, radio, Fault::CtrlC);
        let what = format!("Ctrl-C over {}", radio.unwrap_or("sim-plant"));
        assert_landed(&what, &descent);
        assert_never_fell(&what, &descent);
        assert!(status.is_some_and(|s| s.success()), "{what}: launch ended with {status:?}");
        let summary: serde_json::Value = serde_json::from_str(&summary).expect("a JSON summary");
        assert_eq!(summary["stop"], "Landed", "{what}: {summary:#}");
    }
}

#[test]
fn a_launcher_killed_at_half_a_metre_leaves_a_vehicle_that_lands() {
    for (name, radio) in [("stopkill", None), ("stopkillradio", Some("sim://"))] {
        // The link's onboard land flies the firmware's own profile (its peak
        // sink from 0.5 m is about 0.47 m/s): judged by its touchdown.
        let (descent, _, _) = hover_then(name, radio, Fault::KillLauncher);
        assert_landed(&format!("launch SIGKILLed over {}", radio.unwrap_or("sim-plant")), &descent);
    }
}

#[test]
fn a_second_waypointer_or_ground_commands_in_the_air_land_the_vehicle() {
    for (name, fault) in [("twowaypointers", Fault::SecondWaypointer), ("groundcommands", Fault::GroundCommands)] {
        let (descent, _, _) = hover_then(name, None, fault);
        let what = format!("{fault:?} at half a metre");
        assert_landed(&what, &descent);
        assert_never_fell(&what, &descent);
    }
}

#[test]
fn a_replay_beside_a_hovering_stack_changes_nothing_of_its_flight() {
    // A recording of the same hover: its commands, setpoints and poses
    // would drop or move the vehicle if they reached its bus.
    let (bus, dir) = (Bus::new("replayrec"), scratch("replaybeside"));
    let profile = mission_profile(&dir, "hover-half-metre", "thesis-ground-effect", None);
    let recorded = bus
        .command("flightstack")
        .arg("launch")
        .arg(&profile)
        .args(["--duration", "12", "--record"])
        .arg(dir.join("earlier.mcap"))
        .status()
        .unwrap();
    assert!(recorded.success(), "the recorded flight: {recorded}");
    let (descent, _, _) = hover_then("replaybeside", None, Fault::Replay("earlier.mcap"));
    assert_never_fell("a replay beside the hover", &descent);
    assert!(descent.down_after_s.is_none(), "the replay landed the vehicle: {descent:?}");
    assert!(descent.fastest_sink_m_s < 0.05, "the replay moved the vehicle: {descent:?}");
}

#[test]
fn commands_with_an_unknown_phase_are_refused_and_never_stop_the_motors() {
    // Between the mission's own commands: refused, the mission flies on.
    let (descent, _, _) = hover_then("unknownphase", None, Fault::UnknownPhase);
    assert_never_fell("an unknown phase byte at half a metre", &descent);
    assert!(descent.down_after_s.is_none(), "the refused commands stopped the motors: {descent:?}");
}
