//! The header every payload starts with, and the bus clock.

use iceoryx2::prelude::ZeroCopySend;

/// The first field of every payload: when the sample was taken and its place
/// in its publisher's sequence, so consumers can measure rate, gaps and age.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::SampleHeader")]
pub struct SampleHeader {
    /// Time of the sample in ns of CLOCK_MONOTONIC, or simulated ns in lockstep.
    pub timestamp_ns: u64,
    /// Per-publisher counter, incremented by one for each sample sent.
    pub sequence: u64,
}

impl SampleHeader {
    /// A header with the given time (ns) and sequence number.
    pub fn new(timestamp_ns: u64, sequence: u64) -> Self {
        Self { timestamp_ns, sequence }
    }

    /// A header stamped with [`monotonic_now_ns`] and the given sequence number.
    pub fn now(sequence: u64) -> Self {
        Self::new(monotonic_now_ns(), sequence)
    }
}

/// The bus clock: CLOCK_MONOTONIC in ns.
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec and CLOCK_MONOTONIC exists on
    // every platform this crate builds for, so the call cannot fail.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
    // Monotonic time is never negative.
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances() {
        let a = SampleHeader::now(1);
        let b = monotonic_now_ns();
        assert!(a.timestamp_ns > 0);
        assert!(b >= a.timestamp_ns);
        assert_eq!(a.sequence, 1);
    }
}
