//! Process faults under `flightstack launch`: a recorder killed or out of
//! file space is reported and the flight goes on, a stopped (SIGSTOP)
//! process is reported hung within 0.5 s and resumed, and a launch whose
//! every process was killed with SIGKILL is relaunched on the same bus.

#[allow(dead_code)] // not every test binary uses every helper
mod common;

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{assert_setpoint_rate, mcap_topics, scratch, short_mission_profile, summary_missed_per_s, Bus, Running};

/// The flights share two cores: one at a time.
static ONE_FLIGHT_AT_A_TIME: Mutex<()> = Mutex::new(());

/// A running `flightstack launch` and its stderr lines with the instant each arrived.
struct Launch {
    process: Running,
    spawned: Instant,
    lines: Arc<Mutex<Vec<(Instant, String)>>>,
    summary_file: PathBuf,
}

impl Launch {
    /// Starts `launch profile --duration duration_s --json ...` (and
    /// `--record record`), with `file_size_limit` bytes as RLIMIT_FSIZE of
    /// launch and so of every process it starts.
    fn start(bus: &Bus, profile: &Path, duration_s: u64, record: Option<&Path>, file_size_limit: Option<u64>) -> Self {
        let summary_file = profile.with_file_name(format!("summary-{}.json", common::free_udp_port()));
        let mut command = bus.command("flightstack");
        command.arg("launch").arg(profile).args(["--duration", &duration_s.to_string()]);
        command.arg("--json").arg(&summary_file).stderr(Stdio::piped()).stdout(Stdio::null());
        if let Some(file) = record {
            command.arg("--record").arg(file);
        }
        if let Some(bytes) = file_size_limit {
            // SAFETY: setrlimit(2) is async-signal-safe and changes only the child's own limit.
            unsafe {
                command.pre_exec(move || {
                    let limit = libc::rlimit { rlim_cur: bytes, rlim_max: bytes };
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) == 0 {
                        Ok(())
                    } else {
                        Err(std::io::Error::last_os_error())
                    }
                });
            }
        }
        let spawned = Instant::now();
        let mut process = Running::spawn(&mut command);
        let lines = Arc::new(Mutex::new(Vec::new()));
        let stderr = process.0.stderr.take().unwrap();
        let sink = Arc::clone(&lines);
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                sink.lock().unwrap().push((Instant::now(), line));
            }
        });
        Self { process, spawned, lines, summary_file }
    }

    /// The first line containing `text` and when it arrived, waiting up to `timeout`.
    fn wait_line(&self, text: &str, timeout: Duration) -> (Instant, String) {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(found) = self.lines.lock().unwrap().iter().find(|(_, l)| l.contains(text)) {
                return found.clone();
            }
            assert!(Instant::now() < deadline, "no line with {text:?} within {timeout:?}:\n{}", self.log());
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// The pid of the process labelled `label`, from launch's `started` line.
    fn pid(&self, label: &str) -> libc::pid_t {
        let (_, line) = self.wait_line(&format!("[launch] started {label} (pid "), Duration::from_secs(20));
        line.rsplit("(pid ").next().unwrap().trim_end_matches(')').parse().unwrap()
    }

    /// Waits until the flight's setpoints flow; how long after the spawn that was.
    fn setpoints_flowing(&self) -> Duration {
        let (at, _) = self.wait_line("setpoints flowing", Duration::from_secs(30));
        at - self.spawned
    }

    /// Everything launch printed so far.
    fn log(&self) -> String {
        self.lines.lock().unwrap().iter().map(|(_, l)| format!("{l}\n")).collect()
    }

    /// Waits for launch to end; its status and JSON summary.
    fn finish(mut self, timeout: Duration) -> (ExitStatus, serde_json::Value, String) {
        let status = self.process.wait_until(Instant::now() + timeout, "launch");
        std::thread::sleep(Duration::from_millis(100)); // the last lines
        let summary = std::fs::read(&self.summary_file).unwrap_or_else(|e| panic!("no summary ({e}):\n{}", self.log()));
        (status, serde_json::from_slice(&summary).unwrap(), self.log())
    }
}

/// Sends `signal` to `pid`.
fn signal(pid: libc::pid_t, signal: libc::c_int) {
    // SAFETY: kill(2) on a process this test's launch started.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0, "kill({pid}, {signal})");
}

/// The summary's entry for the process labelled `name`.
fn process<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["processes"].as_array().unwrap().iter().find(|p| p["name"] == name).unwrap_or_else(|| panic!("{name}"))
}

/// The flight ran to its duration with the setpoints at their rate throughout, and only the recorder failed.
fn assert_flight_went_on(summary: &serde_json::Value, duration_s: f64) {
    assert!(summary["stopped_by"].is_null(), "{summary:#}");
    assert!(summary["duration_s"].as_f64().unwrap() >= duration_s - 0.1, "{summary:#}");
    for p in summary["processes"].as_array().unwrap().iter().filter(|p| p["name"] != "recorder") {
        assert_eq!(p["ok"], true, "{p}");
    }
    let setpoints = &summary["streams"]["cf1/setpoint"];
    let (rate, gap) = (setpoints["rate_hz"].as_f64().unwrap(), setpoints["largest_gap_s"].as_f64().unwrap());
    let missed_per_s = summary_missed_per_s(summary, "cf1");
    println!(
        "setpoints after the recorder's failure: {rate:.2} Hz ({missed_per_s:.2} deadlines a second missed), largest \
         gap {:.1} ms",
        gap * 1e3
    );
    // The publisher's rate (by sequence number) over the whole flight: they
    // kept flowing after the recorder ended, on every deadline the controller made.
    assert_setpoint_rate(rate, missed_per_s, 2.0, "cf1/setpoint");
    // A loaded two-core machine stalls the controller up to about 0.1 s now and then.
    assert!(gap < 0.25, "setpoints {rate} Hz, gap {gap} s");
    let pose = summary["streams"]["cf1/pose"]["rate_hz"].as_f64().unwrap();
    assert!((pose - 120.0).abs() <= 3.0, "pose {pose} Hz");
}

/// The recorder's summary entry: it failed at some time, s after the start.
fn recorder_failed_at(summary: &serde_json::Value) -> f64 {
    let recorder = process(summary, "recorder");
    assert_eq!(recorder["ok"], false, "{recorder}");
    assert_eq!(recorder["criticality"], "recording", "{recorder}");
    recorder["ended_early_at_s"].as_f64().unwrap_or_else(|| panic!("{recorder}"))
}

/// The recording of a recorder that ended early (at `end`) reads back, its
/// setpoints in the controller's order and numbering over at least
/// `at_least_s` of flight.
fn assert_recording_reads_back(record: &Path, end: &str, at_least_s: f64) {
    let topics = mcap_topics(record, true);
    let setpoints = topics["/cf1/setpoint"];
    println!("recording up to {end}: {setpoints:?}");
    let missed_per_s = topics.get("/cf1/controller-telemetry").map_or(0.0, |t| t.missed_per_s);
    assert_eq!(setpoints.out_of_order, 0, "/cf1/setpoint recorded: {setpoints:?}");
    assert_setpoint_rate(setpoints.publisher_hz, missed_per_s, 5.0, "/cf1/setpoint recorded");
    assert!(setpoints.span_s >= at_least_s, "only {:.2} s of setpoints survived", setpoints.span_s);
}

#[test]
fn a_killed_recorder_is_reported_and_the_flight_goes_on() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new("reckilled"), scratch("reckilled"));
    let record = dir.join("killed.mcap");
    let launch = Launch::start(&bus, &short_mission_profile(&dir), 15, Some(&record), None);
    let recorder = launch.pid("recorder");
    launch.setpoints_flowing();
    std::thread::sleep(Duration::from_secs(4));
    signal(recorder, libc::SIGKILL);
    let killed = launch.spawned.elapsed().as_secs_f64();
    let (status, summary, log) = launch.finish(Duration::from_secs(60));
    assert!(!status.success(), "a failed process makes launch fail:\n{log}");
    assert!(log.contains("recorder ended at") && log.contains("not flight-critical"), "{log}");
    assert_flight_went_on(&summary, 15.0);
    let failed_at = recorder_failed_at(&summary);
    println!("recorder SIGKILL {killed:.2} s after the spawn; launch booked it at {failed_at:.2} s after the start");
    assert!(process(&summary, "recorder")["exit"].as_str().unwrap().contains("signal: 9"), "{summary:#}");

    // The recording up to the kill reads back.
    assert_recording_reads_back(&record, "the kill", 2.0);
}

#[test]
fn a_recorder_out_of_file_space_fails_cleanly_and_the_flight_goes_on() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new("recfull"), scratch("recfull"));
    let record = dir.join("full.mcap");
    const LIMIT: u64 = 1_500_000;
    let launch = Launch::start(&bus, &short_mission_profile(&dir), 15, Some(&record), Some(LIMIT));
    let (status, summary, log) = launch.finish(Duration::from_secs(60));
    assert!(!status.success(), "a failed process makes launch fail:\n{log}");
    assert_flight_went_on(&summary, 15.0);
    let failed_at = recorder_failed_at(&summary);
    println!("recorder out of file space ({LIMIT} bytes) at {failed_at:.2} s");
    assert!(failed_at < 13.0, "the limit was hit late: {failed_at} s");
    assert_eq!(process(&summary, "recorder")["exit"], "exit status: 1", "{summary:#}");
    let error =
        log.lines().find(|l| l.starts_with("[recorder]") && l.contains("ERROR")).unwrap_or_else(|| panic!("{log}"));
    assert!(error.contains(&record.display().to_string()), "the error names the file: {error}");
    println!("{error}");
    assert!(!log.contains("panicked"), "{log}");

    assert!(std::fs::metadata(&record).unwrap().len() <= LIMIT);
    assert_recording_reads_back(&record, "the failure", 1.0);
}

#[test]
fn a_stopped_waypointer_is_reported_hung_within_half_a_second_and_resumed() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new("hung"), scratch("hung"));
    let launch = Launch::start(&bus, &short_mission_profile(&dir), 10, None, None);
    let waypointer = launch.pid("cf1/waypointer");
    launch.setpoints_flowing();
    std::thread::sleep(Duration::from_secs(2));
    signal(waypointer, libc::SIGSTOP);
    let stopped = Instant::now();
    std::thread::sleep(Duration::from_secs(1));
    signal(waypointer, libc::SIGCONT);
    let (hung_at, hung) = launch.wait_line("cf1/waypointer hung: no heartbeat for", Duration::from_secs(5));
    let (_, resumed) = launch.wait_line("cf1/waypointer resumed after", Duration::from_secs(5));
    let detected = hung_at - stopped;
    println!("SIGSTOP to `{hung}`: {:.0} ms; `{resumed}`", detected.as_secs_f64() * 1e3);
    assert!(detected < Duration::from_millis(500), "{detected:?}");

    let (status, summary, log) = launch.finish(Duration::from_secs(60));
    assert!(status.success(), "{log}");
    let hangs = process(&summary, "cf1/waypointer")["hangs"].as_array().unwrap().clone();
    assert_eq!(hangs.len(), 1, "{hangs:?}");
    let lasted = hangs[0]["duration_s"].as_f64().unwrap();
    assert!((0.9..1.5).contains(&lasted), "silent for {lasted} s");
    for p in summary["processes"].as_array().unwrap().iter().filter(|p| p["name"] != "cf1/waypointer") {
        assert!(p["hangs"].as_array().unwrap().is_empty(), "a false alarm: {p}");
    }
}

#[test]
fn a_launch_killed_with_sigkill_relaunches_on_the_same_bus() {
    let _flight = ONE_FLIGHT_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (bus, dir) = (Bus::new("relaunch"), scratch("relaunch"));
    let profile = short_mission_profile(&dir);
    let first = Launch::start(&bus, &profile, 60, None, None);
    let labels = ["cf1/sim-plant", "cf1/mocap", "cf1/controller", "cf1/waypointer"];
    let pids: Vec<libc::pid_t> = labels.iter().map(|l| first.pid(l)).collect();
    let clean_start = first.setpoints_flowing();
    std::thread::sleep(Duration::from_secs(2));
    for &pid in &pids {
        signal(pid, libc::SIGKILL);
    }
    signal(first.process.0.id() as libc::pid_t, libc::SIGKILL);
    drop(first);
    // Gone (reaped) once kill(pid, 0) fails.
    let deadline = Instant::now() + Duration::from_secs(5);
    // SAFETY: signal 0 only checks that the pid exists.
    while pids.iter().any(|&pid| unsafe { libc::kill(pid, 0) } == 0) {
        assert!(Instant::now() < deadline, "the killed processes linger");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(!bus.leftovers().is_empty(), "SIGKILL left nothing on the bus to clean");

    let second = Launch::start(&bus, &profile, 8, None, None);
    let relaunch = second.setpoints_flowing();
    println!(
        "setpoints flowing {:.2} s after a relaunch on the SIGKILLed bus ({:.2} s on a clean one)",
        relaunch.as_secs_f64(),
        clean_start.as_secs_f64()
    );
    let (status, summary, log) = second.finish(Duration::from_secs(60));
    assert!(status.success(), "{log}");
    let setpoints = &summary["streams"]["cf1/setpoint"];
    let rate = setpoints["rate_hz"].as_f64().unwrap();
    let missed_per_s = summary_missed_per_s(&summary, "cf1");
    assert_setpoint_rate(rate, missed_per_s, 2.0, &format!("cf1/setpoint ({setpoints})\n{log}"));
    assert!(relaunch < clean_start + Duration::from_secs(2), "relaunch {relaunch:?}, clean {clean_start:?}");
}
