//! A periodic loop timer on absolute deadlines: tick `n` is due at
//! `start + n * period` on the monotonic clock, so sleeping late never
//! accumulates drift (iceoryx2's WaitSet intervals round up to whole
//! milliseconds and drift, see design.md).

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
        Self { start: Instant::now(), period, next: 0, late: 0, missed: 0 }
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
        let deadline = self.deadline(self.next);
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        }
        let woke = Instant::now();
        let behind = woke.saturating_duration_since(deadline);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_the_rate_without_drift() {
        let mut timer = DeadlineTimer::at_rate_hz(500.0);
        let start = Instant::now();
        let mut last = 0;
        for _ in 0..250 {
            last = timer.wait().index;
        }
        let elapsed = start.elapsed().as_secs_f64();
        // 250 ticks at 2 ms end at deadline 249 = 0.498 s.
        assert!((0.49..0.56).contains(&elapsed), "{elapsed}");
        assert_eq!(last + timer.missed_count(), 249);
    }

    #[test]
    fn a_stall_counts_missed_deadlines_and_skips_them() {
        let mut timer = DeadlineTimer::at_rate_hz(1000.0);
        timer.wait();
        std::thread::sleep(Duration::from_millis(20));
        let tick = timer.wait();
        assert!(timer.missed_count() >= 18, "{}", timer.missed_count());
        assert_eq!(tick.index, 1 + timer.missed_count());
        assert!(timer.late_count() >= 1);
        assert!(tick.lateness_ns < 1_000_000);
    }
}
