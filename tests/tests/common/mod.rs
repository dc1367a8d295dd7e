//! What every multi-process test needs: the real binaries (built once with
//! cargo), a private iceoryx2 prefix whose shared memory is removed even
//! when the test fails, free UDP ports, and children killed on drop.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

/// The directory of the process binaries, freshly built in release
/// (target/release): real-time loops at 1 kHz on two cores need optimized code.
pub fn binaries() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let mut build = Command::new(env!("CARGO"));
        build.args(["build", "--release"]);
        // flightstack, every process of launch's process table, and the
        // bridge (started by hand, not by launch): one build, so cargo
        // resolves their features once and compiles the crates they share once.
        build.args(["-p", "flightstack", "-p", "bridge"]);
        for p in &launch::process_table::PROCESSES {
            build.args(["-p", p.package]);
        }
        let status = build.status().expect("run cargo build");
        assert!(status.success(), "cargo build of the process binaries failed");
        let exe = std::env::current_exe().expect("test executable");
        let target = exe.parent().and_then(Path::parent).and_then(Path::parent).expect("target/<profile>/deps");
        target.join("release")
    })
}

/// The controller's deadline rate, Hz.
pub const DEADLINE_HZ: f64 = 200.0;
/// The simulated Motive's frame rate, Hz.
pub const POSE_HZ: f64 = 120.0;

/// Asserts that `rate_hz` is a setpoint publisher's rate (Hz, counted by
/// sequence number, so a reader's losses do not lower it) that the
/// controller's design promises: a setpoint on every deadline it made and on
/// every fresh pose between two (a pose that arrives on a deadline serves
/// it). So at least the deadlines' rate less the `missed_per_s` deadlines a
/// second it skipped (it counts them: a loaded machine's stalls), and at
/// most deadlines and poses together; `tolerance_hz` either way, `what`
/// names the stream.
pub fn assert_setpoint_rate(rate_hz: f64, missed_per_s: f64, tolerance_hz: f64, what: &str) {
    let lowest = DEADLINE_HZ - missed_per_s - tolerance_hz;
    assert!(
        (lowest..=DEADLINE_HZ + POSE_HZ + tolerance_hz).contains(&rate_hz),
        "{what} at {rate_hz:.2} Hz: expected the {DEADLINE_HZ} Hz deadlines less the {missed_per_s:.2} a second \
         missed, plus up to {POSE_HZ} Hz of fresh poses"
    );
}

/// The deadlines a second the controller of `vehicle` skipped in a launch
/// summary's flight (its telemetry counts them).
pub fn summary_missed_per_s(summary: &serde_json::Value, vehicle: &str) -> f64 {
    let flight = &summary["vehicles"][vehicle];
    let (missed, flown_s) = (flight["deadline_misses"].as_f64().unwrap(), flight["flown_s"].as_f64().unwrap());
    if flown_s > 0.0 {
        missed / flown_s
    } else {
        0.0
    }
}

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A private iceoryx2 bus for one test: its prefix, and on drop the removal
/// of every file iceoryx2 made under it.
pub struct Bus {
    /// The `FLIGHTSTACK_IOX_PREFIX` of the test's processes.
    pub prefix: String,
}

impl Bus {
    /// A bus whose prefix no other test or run uses.
    pub fn new(test: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let prefix = format!("fsit_{}_{}_{test}_", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed));
        Self { prefix }
    }

    /// A command for `binary` on this bus.
    pub fn command(&self, binary: &str) -> Command {
        let mut command = Command::new(binaries().join(binary));
        command.env("FLIGHTSTACK_IOX_PREFIX", &self.prefix).env("RUST_LOG", "info").stdin(Stdio::null());
        command
    }

    /// Files iceoryx2 left under this prefix.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        for dir in ["/dev/shm", "/tmp/iceoryx2"] {
            files_with_prefix(Path::new(dir), &self.prefix, &mut found);
        }
        found
    }
}

impl Drop for Bus {
    fn drop(&mut self) {
        for file in self.leftovers() {
            let _ = std::fs::remove_file(&file);
            // iceoryx2 keeps a node's files in a directory of its own; only an empty one goes.
            if let Some(dir) = file.parent().filter(|d| d.starts_with("/tmp/iceoryx2/nodes/")) {
                let _ = std::fs::remove_dir(dir);
            }
        }
    }
}

fn files_with_prefix(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_with_prefix(&path, prefix, found);
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        }
    }
}

/// A child process killed (SIGKILL) and reaped on drop unless it ended.
pub struct Running(pub Child);

impl Running {
    /// Spawns `command`.
    pub fn spawn(command: &mut Command) -> Self {
        Self(command.spawn().expect("spawn a process binary"))
    }

    /// Everything the process writes to its (piped) stdout until it closes
    /// it, or `None` if that takes longer than `timeout`.
    pub fn stdout_within(&mut self, timeout: std::time::Duration) -> Option<String> {
        use std::io::Read;
        let mut pipe = self.0.stdout.take().expect("stdout piped");
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            let _ = send.send(text);
        });
        receive.recv_timeout(timeout).ok()
    }

    /// Waits until the process ends, at most until `deadline` (then panics, naming `what`).
    pub fn wait_until(&mut self, deadline: std::time::Instant, what: &str) -> std::process::ExitStatus {
        loop {
            if let Some(status) = self.0.try_wait().unwrap() {
                return status;
            }
            assert!(std::time::Instant::now() < deadline, "{what} did not stop");
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }

    /// Sends `signal` to the process.
    pub fn signal(&self, signal: libc::c_int) {
        // SAFETY: kill(2) on our own, not yet reaped, child.
        unsafe {
            libc::kill(self.0.id() as libc::pid_t, signal);
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Waits up to 10 s until a socket is bound to `addr` (`127.0.0.1:PORT`), from `/proc/net/udp`.
pub fn wait_for_udp_listener(addr: &str) {
    let port = addr.rsplit(':').next().unwrap().parse::<u16>().unwrap();
    let local = format!("0100007F:{port:04X}");
    for _ in 0..200 {
        let table = std::fs::read_to_string("/proc/net/udp").unwrap_or_default();
        if table.lines().any(|l| l.split_whitespace().nth(1) == Some(local.as_str())) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!("nothing listens on {addr}");
}

/// A UDP port on loopback that was free a moment ago.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fsit-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// What an MCAP recording holds of one topic.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RecordedTopic {
    /// Messages recorded.
    pub count: u64,
    /// The publisher's rate, Hz: how far the sample sequence numbers advanced
    /// over the span of the publish times, so the samples a loaded recorder
    /// (or bridge) did not keep still count. Meaningful for a topic of one
    /// publisher (not `heartbeat`, which every process publishes).
    pub publisher_hz: f64,
    /// Messages whose sequence number was not above the one before: a
    /// replayed, reordered or duplicated sample (0 where a single publisher's
    /// newest samples were kept in order).
    pub out_of_order: u64,
    /// Largest gap between two consecutive recorded messages, s.
    pub largest_gap_s: f64,
    /// From the first recorded message to the last, s (publish times).
    pub span_s: f64,
    /// The deadlines a second the controller skipped, from the last
    /// `controller-telemetry` sample (0 for other topics).
    pub missed_per_s: f64,
}

/// [`RecordedTopic`] of each topic in an MCAP file, from each message's
/// publish time and its JSON sample header; reads up to the first error
/// when `partial` (a killed recorder's file).
pub fn mcap_topics(file: &Path, partial: bool) -> std::collections::BTreeMap<String, RecordedTopic> {
    let bytes = std::fs::read(file).unwrap();
    let mut messages: std::collections::BTreeMap<String, Vec<(u64, Option<serde_json::Value>)>> = Default::default();
    let options = if partial { mcap::read::Options::IgnoreEndMagic.into() } else { Default::default() };
    for message in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        let message = match message {
            Ok(m) => m,
            Err(e) if partial => {
                eprintln!("partial recording ends: {e}");
                break;
            }
            Err(e) => panic!("{}: {e}", file.display()),
        };
        assert_eq!(message.channel.schema.as_ref().expect("a schema").encoding, "jsonschema");
        let sample: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON message");
        let header = sample.get("header").is_some().then_some(sample);
        messages.entry(message.channel.topic.clone()).or_default().push((message.publish_time, header));
    }
    messages.into_iter().map(|(topic, recorded)| (topic, recorded_topic(&recorded))).collect()
}

/// The figures of one topic's messages, in recorded order: (publish time,
/// the sample if it has a header).
fn recorded_topic(messages: &[(u64, Option<serde_json::Value>)]) -> RecordedTopic {
    let mut topic = RecordedTopic { count: messages.len() as u64, ..Default::default() };
    let times: Vec<u64> = messages.iter().map(|&(t, _)| t).collect();
    topic.largest_gap_s = times.windows(2).map(|w| w[1].saturating_sub(w[0])).max().unwrap_or(0) as f64 * 1e-9;
    let samples: Vec<&serde_json::Value> = messages.iter().filter_map(|(_, s)| s.as_ref()).collect();
    let sequence = |s: &serde_json::Value| s["header"]["sequence"].as_u64().expect("header.sequence");
    let sequences: Vec<u64> = samples.iter().map(|s| sequence(s)).collect();
    topic.out_of_order = sequences.windows(2).filter(|w| w[1] <= w[0]).count() as u64;
    let span_s = (times.iter().max().unwrap_or(&0) - times.iter().min().unwrap_or(&0)) as f64 * 1e-9;
    topic.span_s = span_s;
    if let (Some(first), Some(last)) = (sequences.first(), sequences.last()) {
        if span_s > 0.0 && last > first {
            topic.publisher_hz = (last - first) as f64 / span_s;
        }
    }
    if let Some(missed) = samples.last().and_then(|s| s.get("deadline_misses")).and_then(|m| m.as_u64()) {
        topic.missed_per_s = if span_s > 0.0 { missed as f64 / span_s } else { 0.0 };
    }
    topic
}

/// Writes a one-vehicle profile flying the short ground-effect mission into `dir`.
pub fn short_mission_profile(dir: &Path) -> PathBuf {
    short_mission_profile_on(dir, "thesis-ground-effect")
}

/// [`short_mission_profile`] with the plant `deploy/plants/<plant>.toml`.
pub fn short_mission_profile_on(dir: &Path, plant: &str) -> PathBuf {
    mission_profile(dir, "ground-effect-short", plant, None)
}

/// Writes a one-vehicle profile flying `deploy/missions/<mission>.toml` with
/// MRAC-RBF on the plant `deploy/plants/<plant>.toml` into `dir`, over `radio`
/// (a `radio` URI such as `sim://`) or, without one, `sim-plant`.
pub fn mission_profile(dir: &Path, mission: &str, plant: &str, radio: Option<&str>) -> PathBuf {
    let root = repo().canonicalize().unwrap();
    let file = dir.join("profile.toml");
    let link = radio.map(|uri| format!("radio = \"{uri}\"\n")).unwrap_or_default();
    std::fs::write(
        &file,
        format!(
            "[[vehicle]]\nname = \"cf1\"\ncontroller = \"mrac-rbf\"\n\
             controller_config = \"{root}/deploy/controllers/thesis.toml\"\n\
             mission = \"{root}/deploy/missions/{mission}.toml\"\n\
             plant = \"{root}/deploy/plants/{plant}.toml\"\n{link}\
             [vehicle.mocap]\nlisten = \"127.0.0.1:{port}\"\ncommand_port = {command_port}\n",
            root = root.display(),
            port = free_udp_port(),
            command_port = free_udp_port()
        ),
    )
    .unwrap();
    file
}

/// The pids of the processes running on `bus` (those whose environment
/// holds its prefix), from /proc: what a test must not leave behind.
pub fn processes_on(bus: &Bus) -> Vec<libc::pid_t> {
    let needle = format!("{}={}", "FLIGHTSTACK_IOX_PREFIX", bus.prefix);
    let Ok(entries) = std::fs::read_dir("/proc") else { return Vec::new() };
    entries
        .flatten()
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse::<libc::pid_t>().ok()))
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/environ"))
                .is_ok_and(|env| env.split(|&b| b == 0).any(|var| var == needle.as_bytes()))
        })
        .collect()
}
