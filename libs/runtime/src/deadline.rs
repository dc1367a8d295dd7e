//! A periodic loop timer on absolute deadlines: tick `n` is due at
//! `start + n * period` on the monotonic clock, so sleeping late never
//! accumulates drift (iceoryx2's WaitSet intervals round up to whole
//! milliseconds and drift). It sleeps with `clock_nanosleep(CLOCK_MONOTONIC,
//! TIMER_ABSTIME)` to the deadline itself, not for a computed duration (a
//! relative sleep wakes late by however long the thread was preempted
//! between reading the clock and sleeping), with the thread's timer slack at
//! 1 ns instead of the kernel's default 50 µs.

use std::time::{Duration, Instant};

/// One wake-up of a [`DeadlineTimer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Index of the deadline this tick serves (0 at the start).
    pub index: u64,
    /// How long after its deadline the loop woke, ns.
    pub lateness_ns: u64,
}

/// Sleeps until absolute deadlines `start + n * period` and counts the ticks
/// that woke late: *late* past 0.2 periods, *missed* past one whole period
/// (the missed deadlines are skipped, not run in a burst).
#[derive(Debug, Clone)]
pub struct DeadlineTimer {
    start: Instant,
    /// `start` on CLOCK_MONOTONIC, ns (what `Instant` reads on Linux).
    start_ns: u64,
    period: Duration,
    next: u64,
    late: u64,
    missed: u64,
}

impl DeadlineTimer {
    /// A timer whose first deadline is now, then every `period`.
    ///
    /// # Panics
    /// If `period` is zero.
    pub fn new(period: Duration) -> Self {
        assert!(!period.is_zero(), "a deadline timer needs a period above 0");
        minimal_timer_slack();
        Self { start: Instant::now(), start_ns: ipc_types::monotonic_now_ns(), period, next: 0, late: 0, missed: 0 }
    }

    /// A timer ticking at `rate_hz` (Hz, finite and above 0).
    ///
    /// # Panics
    /// If `rate_hz` is not finite and above 0.
    pub fn at_rate_hz(rate_hz: f64) -> Self {
        assert!(rate_hz.is_finite() && rate_hz > 0.0, "rate must be finite and above 0 Hz, got {rate_hz}");
        Self::new(Duration::from_secs_f64(1.0 / rate_hz))
    }

    /// Sleeps until the next deadline and returns it. If the loop is already
    /// more than a period behind, the deadlines it cannot make are counted as
    /// missed and skipped, and the newest due deadline is returned at once.
    pub fn wait(&mut self) -> Tick {
        sleep_until_ns(self.next_deadline_ns());
        self.expire()
    }

    /// The next deadline on CLOCK_MONOTONIC, ns (the bus clock).
    pub fn next_deadline_ns(&self) -> u64 {
        self.start_ns.saturating_add(self.period.as_nanos() as u64 * self.next)
    }

    /// Books the next deadline as come due now, for a loop that slept on
    /// something else until [`DeadlineTimer::next_deadline_ns`] (a timerfd in
    /// a WaitSet): the same accounting as [`DeadlineTimer::wait`].
    pub fn expire(&mut self) -> Tick {
        self.account_wake_up(Instant::now())
    }

    /// Books a wake-up at `woke` against the next deadline: skips (and counts
    /// as missed) every deadline already a whole period past, counts the tick
    /// as late past 0.2 periods. Kept apart from the sleep so the bookkeeping
    /// is tested on exact instants instead of a shared machine's scheduler.
    fn account_wake_up(&mut self, woke: Instant) -> Tick {
        let behind = woke.saturating_duration_since(self.deadline(self.next));
        let period_ns = self.period.as_nanos();
        let skipped = (behind.as_nanos() / period_ns) as u64;
        self.missed += skipped;
        let index = self.next + skipped;
        let lateness = woke.saturating_duration_since(self.deadline(index));
        if skipped > 0 || lateness.as_nanos() * 5 > period_ns {
            self.late += 1;
        }
        self.next = index + 1;
        Tick { index, lateness_ns: lateness.as_nanos() as u64 }
    }

    /// Ticks that woke more than 0.2 periods after their deadline (including those that missed).
    pub fn late_count(&self) -> u64 {
        self.late
    }

    /// Deadlines skipped because the loop was more than a period behind.
    pub fn missed_count(&self) -> u64 {
        self.missed
    }

    /// The period, s.
    pub fn period_s(&self) -> f64 {
        self.period.as_secs_f64()
    }

    fn deadline(&self, index: u64) -> Instant {
        self.start + self.period.mul_f64(index as f64)
    }
}

/// Asks the kernel to wake this thread's timers as exactly as it can (1 ns
/// of slack instead of 50 µs). Best effort: a kernel that refuses keeps its
/// default, which only costs wake-up precision.
fn minimal_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes plain integers and changes only the calling thread.
    unsafe {
        libc::prctl(
            libc::PR_SET_TIMERSLACK,
            1 as libc::c_ulong,
            0 as libc::c_ulong,
            0 as libc::c_ulong,
            0 as libc::c_ulong,
        );
    }
}

/// Sleeps until `deadline_ns` on CLOCK_MONOTONIC (ns); at once if it has
/// passed. Written on libc (already a dependency) because std has no
/// absolute sleep and the one call does not warrant another crate.
fn sleep_until_ns(deadline_ns: u64) {
    let deadline = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // A signal (SIGTERM, say) interrupts the sleep with EINTR; sleeping on to
    // the same absolute deadline loses nothing.
    loop {
        // SAFETY: `deadline` is a valid timespec; with TIMER_ABSTIME the
        // remaining-time pointer is not used and may be null.
        let rc = unsafe {
            libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &deadline, std::ptr::null_mut())
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_absolute_sleep_never_wakes_before_its_deadline_and_a_past_one_returns_at_once() {
        for ahead_ns in [0u64, 200_000, 3_000_000] {
            let deadline_ns = ipc_types::monotonic_now_ns() + ahead_ns;
            sleep_until_ns(deadline_ns);
            assert!(ipc_types::monotonic_now_ns() >= deadline_ns, "woke before a deadline {ahead_ns} ns ahead");
        }
        let started = Instant::now();
        sleep_until_ns(ipc_types::monotonic_now_ns().saturating_sub(1_000_000_000));
        assert!(started.elapsed() < Duration::from_millis(100), "a past deadline does not sleep");
    }

    const MS: Duration = Duration::from_millis(1);

    fn timer_at(start: Instant, period: Duration) -> DeadlineTimer {
        DeadlineTimer { start, start_ns: 0, period, next: 0, late: 0, missed: 0 }
    }

    #[test]
    fn deadlines_are_absolute_so_late_wake_ups_never_drift() {
        let start = Instant::now();
        let mut timer = timer_at(start, 2 * MS);
        // Every wake-up 0.3 ms late: relative sleeps would drift 75 ms over
        // 250 ticks; absolute deadlines keep tick n at n * 2 ms.
        for n in 0..250u32 {
            let tick = timer.account_wake_up(start + 2 * MS * n + MS * 3 / 10);
            assert_eq!(tick.index, u64::from(n));
            assert_eq!(tick.lateness_ns, 300_000);
        }
        assert_eq!(timer.missed_count(), 0);
        assert_eq!(timer.late_count(), 0, "0.15 periods late is on time");
        assert_eq!(timer.deadline(timer.next), start + 500 * MS);
    }

    #[test]
    fn a_stall_counts_missed_deadlines_and_skips_them() {
        let start = Instant::now();
        let mut timer = timer_at(start, MS);
        timer.account_wake_up(start);
        // Woken 20.4 ms after the start: deadlines 1..=19 are gone, 20 is due.
        let tick = timer.account_wake_up(start + MS * 204 / 10);
        assert_eq!(timer.missed_count(), 19);
        assert_eq!(tick.index, 20);
        assert_eq!(tick.lateness_ns, 400_000);
        assert_eq!(timer.late_count(), 1);
        // The next deadline is 21, not a burst of the skipped ones.
        assert_eq!(timer.account_wake_up(start + 21 * MS).index, 21);
    }

    #[test]
    fn a_wake_up_past_a_fifth_of_a_period_is_late_but_not_missed() {
        let start = Instant::now();
        let mut timer = timer_at(start, 5 * MS);
        let tick = timer.account_wake_up(start + 2 * MS);
        assert_eq!((tick.index, timer.late_count(), timer.missed_count()), (0, 1, 0));
    }

    #[test]
    fn wait_sleeps_until_the_deadline() {
        let mut timer = DeadlineTimer::at_rate_hz(200.0);
        timer.wait();
        let tick = timer.wait();
        // Lower bound only: a busy machine may wake us late, never early.
        assert!(Instant::now() >= timer.start + timer.period * tick.index as u32);
    }
}
