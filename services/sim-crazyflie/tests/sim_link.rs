//! The radio path through the real crazyflie-lib code against the link-level
//! simulated Crazyflie: connect, absolute-yaw mode, log blocks, the 200 Hz
//! setpoint stream (unlock first, layout and signs), external poses at the
//! mocap rate, stop packets, emergency stop, the high-level commander's land
//! (decoded, flown, ended by a setpoint, beaten by an emergency stop).

use std::time::{Duration, Instant};

use crazyflie_link::Connection;
use ipc_types::{monotonic_now_ns, AttitudeSetpoint, Pose, SampleHeader};
use radio::convert::{external_pose_args, LegacyPacket};
use radio::service::{self, LandPlan, Outgoing, SetpointGate, TelemetryAssembler};
use sim_crazyflie::sim_link::{SimCrazyflie, SimHandle, Uplink};
use sim_plant::plant_file::PlantConfig;

const TIMEOUT: Duration = Duration::from_secs(5);

async fn connected() -> (crazyflie_lib::Crazyflie, SimHandle) {
    let (sim, handle) = SimCrazyflie::new(&PlantConfig::thesis_default(), 1);
    let cf = service::connect_link(Connection::new(Box::new(sim)), TIMEOUT).await.expect("connect");
    (cf, handle)
}

/// A level setpoint at 30 000 PWM, computed `age_ns` ago (from no pose).
fn level_setpoint(age_ns: u64) -> AttitudeSetpoint {
    AttitudeSetpoint {
        header: SampleHeader::new(monotonic_now_ns() - age_ns, 0),
        pose_timestamp_ns: 0,
        compute_ns: 0,
        roll_rad: 0.0,
        pitch_rad: 0.0,
        yaw_rad: 0.0,
        thrust_pwm: 30000.0,
    }
}

fn rate_hz(times: &[Instant]) -> f64 {
    let span = (*times.last().unwrap() - times[0]).as_secs_f64();
    (times.len() - 1) as f64 / span
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn setpoints_reach_the_link_at_200_hz_with_the_legacy_layout_and_signs() {
    let (cf, sim) = connected().await;
    let (info, mut logs) = service::configure(&cf, 10, TIMEOUT).await.expect("configure");
    assert!(info.firmware.contains("2026.04"), "{}", info.firmware);

    let mut gate = SetpointGate::default();
    let mut telemetry = TelemetryAssembler::default();
    let mut published = Vec::new();
    let mut setpoint_timer = tokio::time::interval(Duration::from_millis(5));
    let mut mocap_timer = tokio::time::interval(Duration::from_secs_f64(1.0 / 120.0));
    let (mut poses, mut sequence) = (0u32, 0u64);
    let start = tokio::time::Instant::now();
    let (end, controller_dies) = (start + Duration::from_millis(2300), start + Duration::from_secs(2));
    let (mut newest, mut last_published) = (None, Instant::now());
    while tokio::time::Instant::now() < end {
        tokio::select! {
            _ = setpoint_timer.tick() => {
                // The controller publishes for 2 s, then dies: the newest setpoint only ages.
                if tokio::time::Instant::now() < controller_dies {
                    newest = Some(AttitudeSetpoint {
                    header: SampleHeader::now(sequence),
                    pose_timestamp_ns: 0,
                    compute_ns: 0,
                    roll_rad: 0.1,
                    pitch_rad: 0.05,
                    yaw_rad: 0.3,
                    thrust_pwm: 50000.0,
                    });
                    sequence += 1;
                    last_published = Instant::now();
                }
                let decision = gate.tick(monotonic_now_ns(), newest.as_ref());
                service::send(&cf, decision, newest.as_ref()).await.expect("send");
            }
            _ = mocap_timer.tick(), if tokio::time::Instant::now() < controller_dies => {
                let pose = Pose::new(SampleHeader::now(poses.into()), [0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0], 1, true, 0.004);
                let (pos, quat) = external_pose_args(&pose);
                cf.localization.external_pose.send_external_pose(pos, quat).await.expect("pose");
                poses += 1;
            }
            Some(sample) = logs.recv() => {
                published.extend(telemetry.push(&sample, service::LinkHealth::default()));
            }
        }
    }
    tokio::time::sleep(Duration::from_millis(20)).await;

    let uplink = sim.uplink();
    assert!(uplink.iter().any(|r| r.packet == Uplink::ParamWrite(0, 1)), "absolute-yaw mode selected");
    let setpoints: Vec<_> = uplink
        .iter()
        .filter_map(|r| match r.packet {
            Uplink::Setpoint(p) => Some((r.at, p)),
            _ => None,
        })
        .collect();
    assert_eq!(setpoints[0].1.thrust, 0, "the thrust-unlock zero packet comes first");
    assert_eq!((setpoints[0].1.roll, setpoints[0].1.pitch, setpoints[0].1.yaw), (0.0, 0.0, 0.0));
    let flying: Vec<LegacyPacket> = setpoints[1..].iter().map(|(_, p)| *p).collect();
    for p in &flying {
        assert!((p.roll - 5.729578).abs() < 1e-4, "roll right down, degrees: {p:?}");
        assert!((p.pitch + 2.864789).abs() < 1e-4, "nose down travels negated (lib and cflib): {p:?}");
        assert!((p.yaw - 17.18873).abs() < 1e-3, "absolute yaw, degrees, counter-clockwise: {p:?}");
        assert_eq!(p.thrust, 50000);
    }
    let times: Vec<Instant> = setpoints[1..].iter().map(|(t, _)| *t).collect();
    let rate = rate_hz(&times);
    eprintln!("setpoints: {} at {rate:.2} Hz", times.len());
    assert!((rate - 200.0).abs() <= 5.0, "setpoint rate {rate:.2} Hz");

    let pose_times: Vec<Instant> = uplink
        .iter()
        .filter(|r| matches!(r.packet, Uplink::ExternalPose(p, q) if p == [0.1, 0.2, 0.3] && q == [0.0, 0.0, 0.0, 1.0]))
        .map(|r| r.at)
        .collect();
    let pose_rate = rate_hz(&pose_times);
    eprintln!("external poses: {} at {pose_rate:.2} Hz", pose_times.len());
    assert!((pose_rate - 120.0).abs() <= 5.0, "external pose rate {pose_rate:.2} Hz");

    let tail: Vec<Uplink> = uplink.iter().rev().take(2).rev().map(|r| r.packet).collect();
    assert_eq!(tail, [Uplink::Stop, Uplink::NotifySetpointStop(0)], "stop packets at the end, nothing after");
    let stop_at = uplink.iter().find(|r| r.packet == Uplink::Stop).unwrap().at;
    // The newest setpoint is resent while it is at most 50 ms old, then the stop.
    let after_last = stop_at - last_published;
    eprintln!("stop {after_last:?} after the controller's last setpoint");
    assert!(after_last <= Duration::from_millis(205), "motors stopped {after_last:?} after the last setpoint");
    assert!(
        after_last >= Duration::from_millis(45),
        "no setpoint older than 50 ms, but not stopped early: {after_last:?}"
    );
    assert_eq!(sim.motor_command(), [0; 4], "the motors are off");
    assert!(sim.thrust_locked(), "notify_setpoint_stop locks the thrust again");

    let telemetry_rate = published.len() as f64 / 2.3;
    eprintln!("vehicle telemetry: {} samples, {telemetry_rate:.1} Hz", published.len());
    assert!(telemetry_rate > 90.0, "log blocks at 100 Hz, got {telemetry_rate:.1} Hz");
    let flying = published.iter().rev().find(|t| t.motor_pwm.iter().all(|&m| m > 20000)).expect("the motors ran");
    assert!(flying.battery_v > 3.0 && flying.battery_v < 4.3, "{flying:?}");
    assert!(flying.roll_rad > 0.05 && flying.pitch_rad > 0.02, "airborne, the vehicle leans as commanded: {flying:?}");
    assert_eq!(published.last().unwrap().motor_pwm, [0; 4], "the telemetry shows the stop");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_emergency_stop_reaches_the_link_within_10_ms_and_stops_the_motors() {
    let (cf, sim) = connected().await;
    let unlock = radio::convert::Rpyt::UNLOCK;
    for _ in 0..40 {
        cf.commander.setpoint_rpyt(unlock.roll_deg, 0.0, 0.0, 0).await.unwrap();
        cf.commander.setpoint_rpyt(0.0, 0.0, 0.0, 40000).await.unwrap();
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert!(sim.motor_command().iter().all(|&m| m > 0));
    let sent = Instant::now();
    cf.supervisor.send_emergency_stop().await.unwrap();
    let deadline = sent + Duration::from_millis(10);
    let arrived = loop {
        if let Some(r) = sim.uplink().iter().find(|r| r.packet == Uplink::EmergencyStop) {
            break r.at;
        }
        assert!(Instant::now() < deadline + Duration::from_millis(100), "no emergency stop arrived");
        tokio::time::sleep(Duration::from_micros(200)).await;
    };
    eprintln!("emergency stop after {:?}", arrived - sent);
    assert!(arrived <= deadline, "emergency stop after {:?}", arrived - sent);
    cf.commander.setpoint_rpyt(0.0, 0.0, 0.0, 40000).await.unwrap();
    tokio::time::sleep(Duration::from_millis(20)).await;
    assert_eq!(sim.motor_command(), [0; 4], "the motors stay stopped");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_link_times_out_instead_of_hanging() {
    let (sim, handle) = SimCrazyflie::new(&PlantConfig::thesis_default(), 1);
    handle.set_link_up(false);
    let started = Instant::now();
    let err = service::connect_link(Connection::new(Box::new(sim)), Duration::from_millis(300)).await.err().unwrap();
    assert!(matches!(err, service::RadioError::Timeout { .. }), "{err}");
    assert!(started.elapsed() < Duration::from_secs(1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_link_loss_the_lib_sees_the_disconnect_and_a_new_connection_finds_the_same_vehicle() {
    let (cf, sim) = connected().await;
    let (_, _logs) = service::configure(&cf, 10, TIMEOUT).await.expect("configure");
    tokio::time::sleep(Duration::from_millis(200)).await;
    let dropped = Instant::now();
    sim.set_link_up(false);
    let reason = tokio::time::timeout(Duration::from_secs(3), cf.wait_disconnect()).await.expect("disconnect seen");
    let seen = dropped.elapsed();
    eprintln!("link loss seen after {seen:?}: {reason}");
    assert!(seen >= sim_crazyflie::sim_link::LINK_TIMEOUT && seen < Duration::from_millis(1500), "{seen:?}");
    assert!(service::send(&cf, service::Outgoing::Stop, None).await.is_err(), "a lost link refuses packets");

    let before = sim.time_s();
    sim.set_link_up(true);
    let cf = service::connect_link(Connection::new(Box::new(sim.connect())), TIMEOUT).await.expect("reconnect");
    let (_, mut logs) = service::configure(&cf, 10, TIMEOUT).await.expect("configure again");
    let sample = tokio::time::timeout(Duration::from_secs(1), logs.recv()).await.expect("log data").unwrap();
    assert!(sample.data.timestamp as f64 / 1000.0 >= before, "the same vehicle, its clock running on");
    let mut gate = SetpointGate::default();
    gate.new_link();
    let sp = level_setpoint(0);
    let decision = gate.tick(monotonic_now_ns(), Some(&sp));
    assert!(matches!(decision, service::Outgoing::UnlockThen(_)), "a new link unlocks first");
    service::send(&cf, decision, Some(&sp)).await.unwrap();
}

#[test]
fn the_tapped_truth_comes_at_its_rate_stamped_by_simulated_time() {
    let (_sim, handle) = SimCrazyflie::new(&PlantConfig::thesis_default(), 1);
    let err = handle.tap_truth("--truth-hz", 300).unwrap_err();
    assert!(err.contains("--truth-hz 300") && err.contains("1000 Hz"), "{err}");
    handle.tap_truth("--truth-hz", 200).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let truth = handle.take_truth();
    assert!((80..=120).contains(&truth.len()), "{} samples in 0.5 s at 200 Hz", truth.len());
    for pair in truth.windows(2) {
        assert_eq!(pair[1].header.sequence, pair[0].header.sequence + 1);
        assert!((pair[1].sim_time_s - pair[0].sim_time_s - 0.005).abs() < 1e-9);
        assert_eq!(pair[1].header.timestamp_ns - pair[0].header.timestamp_ns, 5_000_000);
    }
    assert!(truth.iter().all(|t| t.on_floor == 1 && t.motor_pwm == [0; 4]), "resting, motors off");
    assert!(handle.take_truth().len() < truth.len(), "a take empties the queue");
}

/// Sends the simulated vehicle's own position as external pose every 10 ms for `span`.
async fn forward_poses(cf: &crazyflie_lib::Crazyflie, sim: &SimHandle, span: Duration) {
    let end = Instant::now() + span;
    while Instant::now() < end {
        let [x, y, z] = sim.position_m().map(|v| v as f32);
        cf.localization.external_pose.send_external_pose([x, y, z], [0.0, 0.0, 0.0, 1.0]).await.unwrap();
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// Forwards poses until `time_s` of simulated time: the physics follows the
/// wall clock, a debug build on a loaded machine only roughly.
async fn fly_until(cf: &crazyflie_lib::Crazyflie, sim: &SimHandle, time_s: f64) {
    while sim.time_s() < time_s {
        forward_poses(cf, sim, Duration::from_millis(10)).await;
    }
}

/// Connected, configured, and climbing at a little above hover thrust for 0.6 s with external poses.
async fn airborne() -> (crazyflie_lib::Crazyflie, SimHandle) {
    let (cf, sim) = connected().await;
    let _logs = service::configure(&cf, 10, TIMEOUT).await.expect("configure");
    let climb = (PlantConfig::thesis_default().vehicle.hover_pwm() + 3000.0) as u16;
    cf.commander.setpoint_rpyt(0.0, 0.0, 0.0, 0).await.unwrap();
    for _ in 0..60 {
        cf.commander.setpoint_rpyt(0.0, 0.0, 0.0, climb).await.unwrap();
        forward_poses(&cf, &sim, Duration::from_millis(10)).await;
    }
    assert!(sim.position_m()[2] > 0.01 && sim.motor_command().iter().all(|&m| m > 0), "{:?}", sim.position_m());
    (cf, sim)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_high_level_commanders_land_flies_down_and_stops_the_motors_at_its_end() {
    let (cf, sim) = airborne().await;
    assert!(sim.uplink().iter().any(|r| r.packet == Uplink::ParamWrite(3, 1)), "commander.enHighLevel set to 1");
    let start_z = sim.position_m()[2];
    let plan = LandPlan::from_height(start_z);
    let height = start_z - f64::from(service::LAND_TARGET_Z_M);
    assert!(plan.duration_s >= 1.0 && (plan.duration_s - (height / 0.2) as f32).abs() < 1e-3, "{plan:?}");
    let sent_s = sim.time_s();
    service::send(&cf, Outgoing::Land(plan), None).await.unwrap();
    fly_until(&cf, &sim, sent_s + f64::from(plan.duration_s) / 2.0).await;
    let half_way = sim.position_m()[2];
    assert!(sim.motor_command().iter().all(|&m| m > 0), "landing, the motors run");
    assert!(half_way < start_z, "coming down: {half_way:.3} m from {start_z:.3} m");
    fly_until(&cf, &sim, sent_s + f64::from(plan.duration_s) + 0.05).await;
    assert_eq!(sim.motor_command(), [0; 4], "the land's end stops the motors");
    assert!(sim.position_m()[2] < 0.02, "on the floor (resting 15 mm up): {:?}", sim.position_m());
    let packets: Vec<Uplink> =
        sim.uplink().iter().map(|r| r.packet).filter(|p| !matches!(p, Uplink::ExternalPose(..))).collect();
    let tail = &packets[packets.len() - 2..];
    let land = Uplink::Land { target_z_m: plan.target_z_m, duration_s: plan.duration_s };
    assert_eq!(tail, [Uplink::NotifySetpointStop(0), land], "the lib's bytes decode to what was sent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_legacy_setpoint_ends_the_land_and_an_emergency_stop_wins_over_it() {
    let (cf, sim) = airborne().await;
    service::send(&cf, Outgoing::Land(LandPlan { target_z_m: 0.0, duration_s: 3.0 }), None).await.unwrap();
    forward_poses(&cf, &sim, Duration::from_millis(100)).await;
    assert!(sim.motor_command().iter().all(|&m| m > 0), "landing");
    // The land locked the legacy thrust (notify_setpoint_stop): a setpoint now ends the land, motors off.
    cf.commander.setpoint_rpyt(0.0, 0.0, 0.0, 40000).await.unwrap();
    forward_poses(&cf, &sim, Duration::from_millis(20)).await;
    assert_eq!(sim.motor_command(), [0; 4], "the CRTP setpoint took over, its thrust still locked");

    let (cf, sim) = airborne().await;
    service::send(&cf, Outgoing::Land(LandPlan { target_z_m: 0.0, duration_s: 3.0 }), None).await.unwrap();
    forward_poses(&cf, &sim, Duration::from_millis(100)).await;
    cf.supervisor.send_emergency_stop().await.unwrap();
    forward_poses(&cf, &sim, Duration::from_millis(20)).await;
    assert_eq!(sim.motor_command(), [0; 4], "the emergency stop wins over the land");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_setpoint_after_a_thrust_unlock_goes_only_while_it_is_fresh() {
    let (cf, sim) = connected().await;
    let setpoint_at = level_setpoint;
    let unlock_then =
        service::Outgoing::UnlockThen(radio::convert::Rpyt { thrust: 30000, ..radio::convert::Rpyt::UNLOCK });
    let sent = |sim: &SimHandle| sim.uplink().iter().filter(|r| matches!(r.packet, Uplink::Setpoint(_))).count();
    // 1 ms old: the unlock, then the setpoint.
    service::send(&cf, unlock_then, Some(&setpoint_at(1_000_000))).await.unwrap();
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(sent(&sim), 2, "unlock and setpoint");
    // Past the age limit by the time the unlock is handed over: the unlock only.
    let stale = setpoint_at(service::MAX_SETPOINT_AGE_NS + 1_000_000);
    service::send(&cf, unlock_then, Some(&stale)).await.unwrap();
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(sent(&sim), 3, "the unlock only");
}
