//! SIGINT and SIGTERM as a flag: a process's loop polls [`requested`] and
//! stops cleanly (so a recorder finishes its file, nodes leave the bus);
//! [`signals`] counts them (a second Ctrl-C means "at once"). SIGHUP, which
//! `launch` sets as the parent-death signal of the processes a vehicle's
//! landing needs (the link, motion capture), as a flag of its own:
//! [`orphaned`], the launcher is gone; such a process lands its vehicle
//! before it stops, logging into [`orphan_log_path`] from then on.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::{Duration, Instant};

static SIGNALS: AtomicU32 = AtomicU32::new(0);
static ORPHANED: AtomicBool = AtomicBool::new(false);

/// The signal `launch` sends a landing-critical process when it dies
/// (`PR_SET_PDEATHSIG`): read as [`orphaned`], not as a stop.
pub const ORPHAN_SIGNAL: libc::c_int = libc::SIGHUP;

extern "C" fn on_stop(_signal: libc::c_int) {
    // Only an atomic add: async-signal-safe.
    SIGNALS.fetch_add(1, Ordering::SeqCst);
}

/// Where an orphaned process's standard output and error go once its
/// launcher (which read them) is gone, prepared at [`install`]: a signal
/// handler may not allocate.
static ORPHAN_LOG: std::sync::OnceLock<std::ffi::CString> = std::sync::OnceLock::new();

extern "C" fn on_orphan(_signal: libc::c_int) {
    ORPHANED.store(true, Ordering::SeqCst);
    // open(2) and dup2(2) are async-signal-safe: the process logs on into
    // its own file instead of the dead launcher's pipe.
    if let Some(path) = ORPHAN_LOG.get() {
        // SAFETY: `path` is a NUL-terminated string that lives for the
        // process; the calls only replace this process's fds 1 and 2.
        unsafe {
            let fd =
                libc::open(path.as_ptr(), libc::O_WRONLY | libc::O_CREAT | libc::O_APPEND | libc::O_CLOEXEC, 0o644);
            if fd >= 0 {
                libc::dup2(fd, 1);
                libc::dup2(fd, 2);
                libc::close(fd);
            }
        }
    }
}

/// The file an orphaned process logs into:
/// `$TMPDIR/flightstack-orphan-<pid>.log`.
pub fn orphan_log_path() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("flightstack-orphan-{}.log", std::process::id()))
}

/// Installs the handlers for SIGINT, SIGTERM and [`ORPHAN_SIGNAL`]; call once at start.
pub fn install() {
    use std::os::unix::ffi::OsStrExt;
    if let Ok(path) = std::ffi::CString::new(orphan_log_path().as_os_str().as_bytes()) {
        let _ = ORPHAN_LOG.set(path);
    }
    let handlers: [(libc::c_int, extern "C" fn(libc::c_int)); 3] =
        [(libc::SIGINT, on_stop), (libc::SIGTERM, on_stop), (ORPHAN_SIGNAL, on_orphan)];
    for (signal, handler) in handlers {
        // SAFETY: each handler is an `extern "C"` function that only touches
        // an atomic, which is async-signal-safe; replacing the default
        // disposition of these signals has no other effect on this process.
        unsafe {
            libc::signal(signal, handler as *const () as libc::sighandler_t);
        }
    }
}

/// True once SIGINT or SIGTERM arrived (or [`request`] was called).
pub fn requested() -> bool {
    signals() > 0
}

/// How many SIGINT and SIGTERM (and [`request`]s) arrived.
pub fn signals() -> u32 {
    SIGNALS.load(Ordering::SeqCst)
}

/// Asks the loops of this process to stop, as a signal would.
pub fn request() {
    SIGNALS.fetch_add(1, Ordering::SeqCst);
}

/// True once [`ORPHAN_SIGNAL`] arrived: the launcher that started this
/// process died.
pub fn orphaned() -> bool {
    ORPHANED.load(Ordering::SeqCst)
}

/// How long what an orphaned process waits for must hold before it stops.
pub const SETTLED_FOR: Duration = Duration::from_secs(1);
/// The longest an orphaned process waits: a landing from the fence's
/// ceiling takes well under it.
pub const ORPHAN_LIMIT: Duration = Duration::from_secs(60);

/// When a process that outlived its launcher ([`orphaned`]) stops: once
/// what it waits for (its vehicle down with the motors off, or its link
/// gone) has held for [`SETTLED_FOR`], at the latest [`ORPHAN_LIMIT`] after
/// the launcher died. Never while the launcher lives.
#[derive(Debug, Clone, Copy, Default)]
pub struct OrphanStop {
    orphaned_at: Option<Instant>,
    settled_at: Option<Instant>,
}

impl OrphanStop {
    /// Whether to stop now, `settled` saying whether what it waits for holds.
    pub fn due(&mut self, settled: bool) -> bool {
        // While the launcher lives (every tick of a 1 kHz loop) not even the clock is read.
        orphaned() && self.due_at(true, settled, Instant::now())
    }

    /// [`Self::due`] at `now` with the launcher dead (`orphaned`) or not: the
    /// bookkeeping apart from the signal and the clock, for tests.
    fn due_at(&mut self, orphaned: bool, settled: bool, now: Instant) -> bool {
        if !orphaned {
            return false;
        }
        let orphaned_at = *self.orphaned_at.get_or_insert(now);
        self.settled_at = if settled { Some(self.settled_at.unwrap_or(now)) } else { None };
        self.settled_at.is_some_and(|t| now - t >= SETTLED_FOR) || now - orphaned_at >= ORPHAN_LIMIT
    }
}

#[cfg(test)]
mod tests {
    // The signal handlers act on this process's globals, which every test
    // of the crate shares: the multi-process tests (tests/tests/no_drop.rs)
    // send the signals; here only the pure bookkeeping.
    use super::*;

    #[test]
    fn an_orphan_stops_once_settled_for_a_second_or_at_the_limit() {
        let t0 = Instant::now();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let mut stop = OrphanStop::default();
        assert!(!stop.due_at(false, true, at(0.0)), "not while the launcher lives");
        assert!(!stop.due_at(true, false, at(1.0)), "the vehicle still flies");
        assert!(!stop.due_at(true, true, at(2.0)), "down, but only just");
        assert!(!stop.due_at(true, false, at(2.5)), "up again: the second starts over");
        assert!(!stop.due_at(true, true, at(3.0)));
        assert!(stop.due_at(true, true, at(4.0)), "down for a second");
        let mut never_down = OrphanStop::default();
        assert!(!never_down.due_at(true, false, at(0.0)));
        assert!(never_down.due_at(true, false, at(60.0)), "at the limit whatever it waits for");
    }
}
