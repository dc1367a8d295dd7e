//! A loop woken by a new sample on any of its streams or by its own absolute
//! deadline, whichever comes first: an iceoryx2 `WaitSet` holding each
//! stream's listener and a timerfd armed at the next deadline of a
//! [`DeadlineTimer`]. The WaitSet's own deadlines and intervals go through
//! `epoll_wait`, which rounds every timeout up to a whole millisecond; a
//! timerfd armed with `TFD_TIMER_ABSTIME` fires at the nanosecond deadline
//! and wakes the same `epoll_wait`. The timerfd is three libc calls (already
//! a dependency), not worth another crate.

use std::ops::ControlFlow;

use iceoryx2::prelude::{
    CallbackProgression, FileDescriptor, FileDescriptorBased, SignalHandlingMode, SynchronousMultiplexing,
    WaitSetBuilder,
};
use iceoryx2::service::ipc;
use ipc_types::{monotonic_now_ns, BusListener};

use crate::{DeadlineTimer, Tick};

/// What woke one turn of [`wake_loop`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// A watched stream was notified of a new sample.
    pub samples: bool,
    /// The deadline that came due, if one did.
    pub deadline: Option<Tick>,
    /// Deadlines skipped so far because the loop was a whole period behind.
    pub missed_deadlines: u64,
    /// Monotonic time of the wake-up, ns (the bus clock).
    pub woke_ns: u64,
}

/// The wait itself failed (iceoryx2's WaitSet or the timerfd); the text says which.
#[derive(Debug, thiserror::Error)]
#[error("waiting for samples or the next deadline: {0}")]
pub struct WakeError(String);

/// Calls `turn` on every wake-up, a notification on any of `listeners` or
/// the next deadline of `timer`, until [`crate::shutdown::requested`] or
/// until `turn` breaks. The notifications are cleared before `turn` runs:
/// a sample published while it runs wakes the loop again.
pub fn wake_loop<E: From<WakeError>>(
    listeners: &[&BusListener],
    timer: &mut DeadlineTimer,
    mut turn: impl FnMut(Wake) -> Result<ControlFlow<()>, E>,
) -> Result<(), E> {
    let failed = |what: &str, e: &dyn std::fmt::Display| WakeError(format!("{what}: {e}"));
    // The process's own SIGINT/SIGTERM flag ends the loop, not iceoryx2's handler.
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| failed("create the iceoryx2 WaitSet", &e))?;
    let deadline_fd = DeadlineFd::new().map_err(|e| failed("create a timerfd", &e))?;
    let deadline_guard = waitset.attach_notification(&deadline_fd).map_err(|e| failed("attach the timerfd", &e))?;
    let mut stream_guards = Vec::with_capacity(listeners.len());
    for listener in listeners {
        stream_guards.push(waitset.attach_notification(*listener).map_err(|e| failed("attach a listener", &e))?);
    }
    while !crate::shutdown::requested() {
        deadline_fd.arm_at(timer.next_deadline_ns()).map_err(|e| failed("arm the timerfd", &e))?;
        let (mut samples, mut deadline_fired) = (false, false);
        // A signal interrupts the wait (Ok(Interrupt)); the loop condition then decides.
        waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&deadline_guard) {
                    deadline_fired = true;
                } else {
                    samples = true;
                }
                CallbackProgression::Continue
            })
            .map_err(|e| failed("wait", &e))?;
        let woke_ns = monotonic_now_ns();
        for listener in listeners {
            listener.try_wait(|_| {}).map_err(|e| failed("clear notifications", &e))?;
        }
        // A sample that arrives at the deadline serves it too: one turn, not two.
        let deadline = if deadline_fired || woke_ns >= timer.next_deadline_ns() {
            deadline_fd.clear();
            Some(timer.expire())
        } else {
            None
        };
        if !samples && deadline.is_none() {
            continue;
        }
        let wake = Wake { samples, deadline, missed_deadlines: timer.missed_count(), woke_ns };
        if turn(wake)?.is_break() {
            break;
        }
    }
    Ok(())
}

/// A non-blocking CLOCK_MONOTONIC timerfd, armed for one absolute deadline at a time.
#[derive(Debug)]
struct DeadlineFd {
    fd: FileDescriptor,
}

impl DeadlineFd {
    fn new() -> std::io::Result<Self> {
        // SAFETY: timerfd_create takes plain integers and returns a new descriptor or -1.
        let raw = unsafe { libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_NONBLOCK | libc::TFD_CLOEXEC) };
        let fd = FileDescriptor::new(raw).ok_or_else(std::io::Error::last_os_error)?;
        Ok(Self { fd })
    }

    /// Fires once at `deadline_ns` on CLOCK_MONOTONIC (at once if it has passed).
    fn arm_at(&self, deadline_ns: u64) -> std::io::Result<()> {
        // it_value 0 would disarm the timer: a deadline at 0 is long past, so 1 ns.
        let deadline_ns = deadline_ns.max(1);
        let spec = libc::itimerspec {
            it_interval: libc::timespec { tv_sec: 0, tv_nsec: 0 },
            it_value: libc::timespec {
                tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
            },
        };
        // SAFETY: the descriptor is a live timerfd owned by `self`; `spec` is a
        // valid itimerspec and the old-value pointer may be null.
        let rc = unsafe { libc::timerfd_settime(self.raw(), libc::TFD_TIMER_ABSTIME, &spec, std::ptr::null_mut()) };
        if rc == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    /// Reads away the expiry count, so the descriptor is no longer readable.
    fn clear(&self) {
        let mut expirations = 0u64;
        // SAFETY: reads at most 8 bytes into a live u64 from a descriptor owned
        // by `self`; non-blocking, so EAGAIN (nothing expired) returns at once.
        unsafe {
            libc::read(self.raw(), (&mut expirations as *mut u64).cast(), std::mem::size_of::<u64>());
        }
    }

    fn raw(&self) -> i32 {
        // SAFETY: only used for syscalls while `self` (the owner) lives.
        unsafe { self.fd.native_handle() }
    }
}

impl FileDescriptorBased for DeadlineFd {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for DeadlineFd {}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{node_with_prefix, open_listener, open_publisher, open_subscriber, Pose, SampleHeader};

    fn pose(sequence: u64) -> Pose {
        Pose { header: SampleHeader::now(sequence), orientation_wxyz: [1.0, 0.0, 0.0, 0.0], ..Pose::default() }
    }

    #[test]
    fn a_sample_wakes_the_loop_long_before_its_deadline_and_deadlines_keep_their_grid() {
        let prefix = format!("fs_wake_{}_", std::process::id());
        let node = node_with_prefix("wake-test", Some(&prefix)).unwrap();
        let poses = open_subscriber::<Pose>(&node, "cf1").unwrap();
        let pose_listener = open_listener::<Pose>(&node, "cf1").unwrap();
        let publisher = open_publisher::<Pose>(&node, "cf1").unwrap();
        // 20 ms between deadlines; a pose published 2 ms after a deadline.
        let mut timer = DeadlineTimer::at_rate_hz(50.0);
        let mut wakes = Vec::new();
        let result: Result<(), WakeError> = wake_loop(&[&pose_listener], &mut timer, |wake| {
            let received = poses.latest().unwrap();
            wakes.push((wake, received.is_some(), monotonic_now_ns()));
            if wake.deadline.is_some_and(|t| t.index == 1) {
                std::thread::sleep(std::time::Duration::from_millis(2));
                publisher.publish(pose(1)).unwrap();
            }
            Ok(if wakes.len() >= 4 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) })
        });
        result.unwrap();
        let kinds: Vec<(bool, Option<u64>, bool)> =
            wakes.iter().map(|(w, received, _)| (w.samples, w.deadline.map(|t| t.index), *received)).collect();
        assert_eq!(
            kinds,
            [(false, Some(0), false), (false, Some(1), false), (true, None, true), (false, Some(2), false)],
            "deadline 0, deadline 1, the pose on its own, deadline 2"
        );
        // The pose's wake came 2 ms after deadline 1, not at deadline 2.
        let after_deadline_ms = (wakes[2].2 - wakes[1].2) as f64 * 1e-6;
        assert!(after_deadline_ms < 15.0, "the pose woke the loop {after_deadline_ms:.1} ms after the deadline");
    }
}
