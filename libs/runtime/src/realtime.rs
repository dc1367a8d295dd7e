//! Opt-in real-time settings of a process (issue 14): a SCHED_FIFO
//! priority, all memory locked (`mlockall`), a CPU affinity. `launch` passes
//! a process its profile's `[vehicle.realtime.<process>]` table as JSON in
//! [`REALTIME_ENV`]; the process applies it with [`apply_from_env`] at the
//! start of its `main`, before it starts any thread, so every thread it
//! starts later inherits the priority and the affinity. Each setting is tried
//! on its own: one the system refuses is logged as a warning saying what to
//! configure ([`hints`]) and the process flies on without it.
//!
//! The calls are libc's, by hand: three syscalls do not need a crate.

mod hints;

use serde::{Deserialize, Serialize};

/// The environment variable carrying a process's [`RealtimeSettings`] as
/// JSON (`{"priority":80,"lock_memory":true,"cpus":[1]}`); absent or empty:
/// none.
pub const REALTIME_ENV: &str = "FLIGHTSTACK_REALTIME";

/// The SCHED_FIFO priorities Linux has: 1 (lowest) to 99 (highest).
const PRIORITIES: std::ops::RangeInclusive<u8> = 1..=99;

/// What a process asks of the scheduler and the memory manager. Nothing by
/// default.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSettings {
    /// SCHED_FIFO priority, 1 (lowest) to 99 (highest); `None`: the normal
    /// scheduler.
    #[serde(default)]
    pub priority: Option<u8>,
    /// Lock every page now and later into RAM (`mlockall(MCL_CURRENT |
    /// MCL_FUTURE)`): no page fault to disk in the loop.
    #[serde(default)]
    pub lock_memory: bool,
    /// The CPUs (indices from 0) the process may run on; empty: any.
    #[serde(default)]
    pub cpus: Vec<usize>,
}

impl RealtimeSettings {
    /// Checks what does not depend on the machine (the priority's range);
    /// the error names the key.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        match self.priority {
            Some(priority) if !PRIORITIES.contains(&priority) => Err(("priority", priority_range(priority))),
            _ => Ok(()),
        }
    }
}

fn priority_range(priority: u8) -> String {
    format!("{priority} is not a SCHED_FIFO priority ({} lowest to {} highest)", PRIORITIES.start(), PRIORITIES.end())
}

/// What became of one setting.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum Setting {
    /// Not asked for.
    #[default]
    NotAsked,
    /// Asked for and in effect.
    Applied,
    /// Asked for and refused, for this reason (what to configure).
    Refused(String),
}

/// What [`apply`] did with each setting.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcome {
    /// The SCHED_FIFO priority.
    pub priority: Setting,
    /// Locking the memory.
    pub lock_memory: Setting,
    /// The CPU affinity.
    pub cpus: Setting,
}

/// Applies the settings in [`REALTIME_ENV`], if any (see [`apply`]). A
/// value that does not parse is logged as an error naming the variable, and
/// nothing is applied: the process flies on.
pub fn apply_from_env() -> Outcome {
    match settings_in(std::env::var(REALTIME_ENV)) {
        Ok(Some(settings)) => apply(&settings),
        Ok(None) => Outcome::default(),
        Err(reason) => {
            tracing::error!("{REALTIME_ENV}: {reason}; flying on without real-time settings");
            Outcome::default()
        }
    }
}

/// The settings in the variable's value `var`: none when it is absent.
fn settings_in(var: Result<String, std::env::VarError>) -> Result<Option<RealtimeSettings>, String> {
    match var {
        Ok(text) => parse(&text),
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(e @ std::env::VarError::NotUnicode(_)) => Err(e.to_string()),
    }
}

/// The settings in `text` (JSON; empty: none), checked; the error names the key.
fn parse(text: &str) -> Result<Option<RealtimeSettings>, String> {
    if text.trim().is_empty() {
        return Ok(None);
    }
    let settings: RealtimeSettings = serde_json::from_str(text).map_err(|e| format!("{text:?}: {e}"))?;
    settings.check().map_err(|(key, reason)| format!("key `{key}`: {reason}"))?;
    Ok(Some(settings))
}

/// Applies each asked-for setting to this process on its own: the affinity,
/// then the memory lock, then the priority (the priority and the affinity
/// of the calling thread, which threads started later inherit). Logs each
/// refusal as a warning with what to configure, and what was applied at
/// info, once.
pub fn apply(settings: &RealtimeSettings) -> Outcome {
    let outcome = Outcome {
        cpus: (!settings.cpus.is_empty()).then(|| set_affinity(&settings.cpus)).into(),
        lock_memory: settings.lock_memory.then(lock_memory).into(),
        priority: settings.priority.map(set_fifo).into(),
    };
    let described = [
        (&outcome.priority, format!("SCHED_FIFO priority {}", settings.priority.unwrap_or_default())),
        (&outcome.lock_memory, "memory locked (mlockall)".to_owned()),
        (&outcome.cpus, format!("CPUs {:?}", settings.cpus)),
    ];
    let mut applied = Vec::new();
    for (setting, what) in described {
        match setting {
            Setting::NotAsked => {}
            Setting::Applied => applied.push(what),
            Setting::Refused(reason) => tracing::warn!("real-time: {reason}; flying on without it"),
        }
    }
    if !applied.is_empty() {
        tracing::info!("real-time: {}", applied.join(", "));
    }
    outcome
}

/// A setting not asked for (`None`), or what trying it gave.
impl From<Option<Result<(), String>>> for Setting {
    fn from(tried: Option<Result<(), String>>) -> Self {
        match tried {
            None => Self::NotAsked,
            Some(Ok(())) => Self::Applied,
            Some(Err(reason)) => Self::Refused(reason),
        }
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority`.
fn set_fifo(priority: u8) -> Result<(), String> {
    if !PRIORITIES.contains(&priority) {
        return Err(format!("SCHED_FIFO refused: {}", priority_range(priority)));
    }
    let param = libc::sched_param { sched_priority: priority.into() };
    // SAFETY: sched_setscheduler only reads `param`, a valid sched_param that
    // outlives the call; pid 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        return Ok(());
    }
    let error = std::io::Error::last_os_error();
    Err(match error.raw_os_error() {
        Some(libc::EPERM) => hints::fifo_not_permitted(priority),
        _ => format!("SCHED_FIFO priority {priority} refused: {error}"),
    })
}

/// Locks every page of the process, now and later, into RAM.
fn lock_memory() -> Result<(), String> {
    hints::memory_lock_allowed()?;
    // SAFETY: mlockall takes flags only and changes no memory of ours.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        return Ok(());
    }
    let error = std::io::Error::last_os_error();
    Err(match error.raw_os_error() {
        Some(libc::ENOMEM | libc::EPERM) => hints::memory_lock_refused(&error),
        _ => format!("mlockall refused: {error}"),
    })
}

/// Lets the calling thread run only on `cpus`, each of which the process
/// may run on now (else it is refused naming those).
fn set_affinity(cpus: &[usize]) -> Result<(), String> {
    let allowed = allowed_cpus().map_err(|e| format!("CPU affinity {cpus:?} not set: sched_getaffinity: {e}"))?;
    if let Some(cpu) = cpus.iter().find(|cpu| !allowed.contains(cpu)) {
        return Err(hints::not_cpus_here(&[*cpu], &allowed));
    }
    let mut set = empty_cpu_set();
    for &cpu in cpus {
        // SAFETY: `cpu` is one sched_getaffinity reported, so below
        // CPU_SETSIZE, the bits `set` holds.
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    // SAFETY: `set` is a valid cpu_set_t of the size passed, read only; pid
    // 0 is the calling thread.
    if unsafe { libc::sched_setaffinity(0, std::mem::size_of_val(&set), &set) } == 0 {
        return Ok(());
    }
    let error = std::io::Error::last_os_error();
    Err(match error.raw_os_error() {
        Some(libc::EINVAL) => hints::not_cpus_here(cpus, &allowed),
        _ => format!("CPU affinity {cpus:?} refused: {error}"),
    })
}

/// The CPUs the calling thread may run on (sched_getaffinity), ascending.
fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    let mut set = empty_cpu_set();
    // SAFETY: sched_getaffinity writes at most size_of(set) bytes into `set`,
    // which is that large; pid 0 is the calling thread.
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of_val(&set), &mut set) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    let size = usize::try_from(libc::CPU_SETSIZE).expect("CPU_SETSIZE is positive");
    // SAFETY: every index is below CPU_SETSIZE, the bits `set` holds.
    Ok((0..size).filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, &set) }).collect())
}

fn empty_cpu_set() -> libc::cpu_set_t {
    // SAFETY: cpu_set_t is a plain array of bits; all zero is the empty set.
    unsafe { std::mem::zeroed() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settings_parse_from_json_and_nothing_is_none() {
        let settings = parse(r#"{"priority":80,"lock_memory":true,"cpus":[1]}"#).unwrap().unwrap();
        assert_eq!(settings, RealtimeSettings { priority: Some(80), lock_memory: true, cpus: vec![1] });
        assert_eq!(parse(r#"{"priority":80}"#).unwrap().unwrap().cpus, Vec::<usize>::new());
        assert_eq!(parse("").unwrap(), None);
        assert_eq!(parse("  ").unwrap(), None);
        assert_eq!(settings_in(Err(std::env::VarError::NotPresent)).unwrap(), None, "no variable, nothing");
        let json = serde_json::to_string(&settings).unwrap();
        assert_eq!(parse(&json).unwrap(), Some(settings), "what launch writes parses back");
    }

    #[test]
    fn a_priority_outside_1_to_99_and_an_unknown_key_are_refused_naming_the_key() {
        for bad in [0, 100, 255] {
            let error = parse(&format!(r#"{{"priority":{bad}}}"#)).unwrap_err();
            assert!(error.contains("key `priority`") && error.contains(&bad.to_string()), "{error}");
        }
        let error = parse(r#"{"priority":80,"lock":true}"#).unwrap_err();
        assert!(error.contains("lock"), "{error}");
        assert!(parse("priority=80").is_err());
    }

    #[test]
    fn nothing_asked_applies_nothing() {
        assert_eq!(apply(&RealtimeSettings::default()), Outcome::default());
    }

    /// Whether SCHED_FIFO and the affinity are granted depends on the
    /// machine: either way there is an outcome, and no panic. On a thread of
    /// its own, which ends with them; the memory lock is process-wide, so
    /// not tried here.
    #[test]
    fn a_granted_or_refused_request_returns_an_outcome() {
        let outcome =
            std::thread::spawn(|| apply(&RealtimeSettings { priority: Some(1), lock_memory: false, cpus: vec![0] }))
                .join()
                .unwrap();
        assert_ne!(outcome.priority, Setting::NotAsked);
        assert_ne!(outcome.cpus, Setting::NotAsked);
        assert_eq!(outcome.lock_memory, Setting::NotAsked);
        for setting in [&outcome.priority, &outcome.cpus] {
            if let Setting::Refused(reason) = setting {
                assert!(!reason.is_empty());
            }
        }
    }

    #[test]
    fn a_cpu_beyond_the_machine_and_priority_0_are_refused_with_what_there_is() {
        let outcome =
            std::thread::spawn(|| apply(&RealtimeSettings { priority: Some(0), lock_memory: false, cpus: vec![4096] }))
                .join()
                .unwrap();
        let Setting::Refused(reason) = &outcome.cpus else { panic!("CPU 4096 applied: {outcome:?}") };
        let allowed = allowed_cpus().unwrap();
        assert!(reason.contains("4096") && reason.contains(&format!("{allowed:?}")), "{reason}");
        let Setting::Refused(reason) = &outcome.priority else { panic!("priority 0 applied: {outcome:?}") };
        assert!(reason.contains("1 lowest to 99 highest"), "{reason}");
    }
}
