//! The launched OS processes: finding their binaries next to `flightstack`,
//! starting them with their logs prefixed and forwarded, and stopping them
//! (SIGTERM, then SIGKILL after a grace period). Each runs in a process group
//! of its own (a terminal's Ctrl-C reaches `flightstack` alone). If
//! `flightstack` itself dies, each child gets SIGTERM, except those a
//! landing needs (the link, `mocap`), which get SIGHUP and land the vehicle
//! first.

use std::io::{BufRead, BufReader, Read};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use runtime::realtime::REALTIME_ENV;

use crate::process_table::{spec, Instance};

/// How long a process may take to stop after SIGTERM before it is killed.
pub const STOP_GRACE: Duration = Duration::from_secs(5);

/// Where the process binaries come from: all from the directory
/// `flightstack` runs from (a cargo build of the workspace), or all from the
/// running executable itself, run as each process (it links the process
/// table, so it carries every process's `main`: an installed `flightstack`).
/// Never a mix, so a stale binary of an older install is never flown beside
/// newer ones.
#[derive(Debug, Clone)]
pub enum ProcessBinaries {
    /// Every binary beside `flightstack`, in this directory.
    Beside(PathBuf),
    /// `flightstack` itself, this executable, as each process.
    Embedded(PathBuf),
}

impl ProcessBinaries {
    /// Finds the binaries `needed` (names of the process table): beside
    /// `flightstack` when all are there; when some are missing from a cargo
    /// target directory and `flightstack` runs under `cargo run` (`$CARGO`
    /// set), after building their packages with the same cargo profile;
    /// otherwise `flightstack` itself.
    pub fn find(needed: &[&str]) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("locate the flightstack executable")?;
        let dir = exe.parent().context("the flightstack executable has no directory")?.to_owned();
        let missing: Vec<&str> = needed.iter().copied().filter(|b| !dir.join(b).is_file()).collect();
        if missing.is_empty() {
            return Ok(Self::Beside(dir));
        }
        // A cargo profile directory keeps its build fingerprints there.
        let cargo_target = dir.join(".fingerprint").is_dir();
        let Some(cargo) = std::env::var_os("CARGO").filter(|_| cargo_target) else { return Ok(Self::Embedded(exe)) };
        let profile = dir.file_name().and_then(|n| n.to_str()).unwrap_or("debug");
        let mut build = vec!["build".to_owned(), "--profile".to_owned(), cargo_profile(profile).to_owned()];
        let mut packages: Vec<&str> = needed.iter().map(|b| crate::process_table::spec(b).package).collect();
        packages.sort_unstable();
        packages.dedup();
        build.extend(packages.iter().flat_map(|p| ["-p".to_owned(), (*p).to_owned()]));
        eprintln!("building the process binaries ({}): cargo {}", missing.join(", "), build.join(" "));
        let status = Command::new(cargo).args(&build).status().context("run cargo build")?;
        if !status.success() {
            bail!("cargo {} failed: {status}", build.join(" "));
        }
        Ok(Self::Beside(dir))
    }

    /// The command that starts `binary`.
    fn command(&self, binary: &str) -> Command {
        match self {
            Self::Beside(dir) => Command::new(dir.join(binary)),
            Self::Embedded(exe) => {
                let mut command = Command::new(exe);
                command.arg0(binary).env(crate::EMBEDDED_PROCESS_ENV, binary);
                command
            }
        }
    }
}

/// The command that starts `instance` of `binary`: its arguments, and its
/// real-time settings as JSON in [`REALTIME_ENV`] (without any, none: not
/// even one `flightstack` inherited).
fn instance_command(binaries: &ProcessBinaries, binary: &str, instance: &Instance) -> Command {
    let mut command = binaries.command(binary);
    command.args(&instance.args);
    match &instance.realtime {
        Some(settings) => command.env(REALTIME_ENV, serde_json::to_string(settings).expect("plain numbers and flags")),
        None => command.env_remove(REALTIME_ENV),
    };
    command
}

/// The cargo profile whose output directory is `dir_name`.
fn cargo_profile(dir_name: &str) -> &str {
    match dir_name {
        "debug" => "dev",
        other => other,
    }
}

/// One started process.
#[derive(Debug)]
pub struct Launched {
    /// Label of its log lines, e.g. `cf1/controller`.
    pub label: String,
    /// Its binary's name, e.g. `controller`.
    pub binary: String,
    child: Child,
    status: Option<ExitStatus>,
    notes: Arc<Mutex<Vec<String>>>,
}

/// A line a process prints with this prefix goes into the launch summary
/// (what `mocap` negotiated with Motive, say), and to stderr like any other.
pub const SUMMARY_PREFIX: &str = "SUMMARY: ";

impl Launched {
    /// Starts `instance` of `binary` from `binaries`, forwarding its stdout
    /// and stderr line by line to stderr as `[label] line` and keeping its
    /// [`SUMMARY_PREFIX`] lines.
    pub fn start(binaries: &ProcessBinaries, binary: &str, instance: Instance) -> anyhow::Result<Self> {
        let mut command = instance_command(binaries, binary, &instance);
        command.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
        // If launch dies, what a landing needs lands the vehicle first; the
        // rest stops (the controller's end is a lost controller to the link).
        let death_signal =
            if spec(binary).outlives_launcher { runtime::shutdown::ORPHAN_SIGNAL } else { libc::SIGTERM };
        // SAFETY: prctl(PR_SET_PDEATHSIG) and setpgid(2) are async-signal-safe
        // and touch only the calling (child) process.
        unsafe {
            command.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, death_signal);
                // A process group of its own: a terminal's Ctrl-C reaches
                // launch alone, which lands the vehicle before it stops them.
                libc::setpgid(0, 0);
                Ok(())
            });
        }
        let mut child = command.spawn().with_context(|| format!("start {binary} ({:?})", command.get_program()))?;
        let notes = Arc::new(Mutex::new(Vec::new()));
        forward(child.stdout.take(), instance.label.clone(), notes.clone());
        forward(child.stderr.take(), instance.label.clone(), notes.clone());
        let label = instance.label;
        Ok(Self { label, binary: binary.to_owned(), child, status: None, notes })
    }

    /// The [`SUMMARY_PREFIX`] lines it printed so far, without the prefix.
    pub fn notes(&self) -> Vec<String> {
        self.notes.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if the process has ended.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self.child.try_wait().ok().flatten();
        }
        self.status
    }

    /// Sends SIGTERM (unless the process has ended already).
    pub fn terminate(&mut self) {
        if self.poll().is_none() {
            // SAFETY: kill(2) on our own child's pid, which is not reaped yet.
            unsafe {
                libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM);
            }
        }
    }

    /// Waits until `deadline` for the process to end, then kills it; returns its status.
    pub fn finish(&mut self, deadline: Instant) -> ExitStatus {
        while self.poll().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Some(status) = self.poll() {
            return status;
        }
        eprintln!("[{}] did not stop within {STOP_GRACE:?}; killing it", self.label);
        let _ = self.child.kill();
        let status = self.child.wait().expect("wait for a killed child");
        self.status = Some(status);
        status
    }
}

impl Drop for Launched {
    fn drop(&mut self) {
        if self.poll().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Forwards `pipe`'s lines to stderr as `[label] line` on a thread of its
/// own, keeping the text of its [`SUMMARY_PREFIX`] lines in `notes`.
fn forward(pipe: Option<impl Read + Send + 'static>, label: String, notes: Arc<Mutex<Vec<String>>>) {
    let Some(pipe) = pipe else { return };
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if let Some(note) = line.strip_prefix(SUMMARY_PREFIX) {
                notes.lock().unwrap_or_else(|e| e.into_inner()).push(note.to_owned());
            }
            eprintln!("[{label}] {line}");
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::process_table::plan;
    use crate::profile::test_files::{vehicle, write};
    use crate::profile::Profile;

    /// The env var's value in `command`: `Some(None)` when removed.
    fn realtime_env(command: &Command) -> Option<Option<String>> {
        command
            .get_envs()
            .find(|(key, _)| *key == REALTIME_ENV)
            .map(|(_, value)| value.map(|v| v.to_string_lossy().into_owned()))
    }

    #[test]
    fn the_controller_gets_its_realtime_settings_in_its_environment_and_the_others_none() {
        let table = "[vehicle.realtime.controller]\npriority = 80\nlock_memory = true\ncpus = [1]\n";
        let file = write("realtime-command", &vehicle("cf1", None, "listen = \"127.0.0.1:1511\"", table));
        let profile = Profile::load(&file).unwrap();
        let binaries = ProcessBinaries::Beside(PathBuf::from("/nowhere"));
        for (binary, instance) in plan(&profile, None) {
            let command = instance_command(&binaries, binary, &instance);
            let expected =
                (binary == "controller").then(|| r#"{"priority":80,"lock_memory":true,"cpus":[1]}"#.to_owned());
            assert_eq!(realtime_env(&command), Some(expected), "{binary}");
            assert_eq!(command.get_args().count(), instance.args.len());
        }
    }
}
