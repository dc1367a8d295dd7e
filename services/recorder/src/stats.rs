//! Per-stream statistics from the sample headers: count, rate, largest gap,
//! sequence gaps and age.

use ipc_types::SampleHeader;
use serde::Serialize;

/// What one stream did, from its samples' headers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StreamStats {
    /// Samples seen.
    pub count: u64,
    /// Timestamp of the first sample, ns.
    pub first_ns: u64,
    /// Timestamp of the newest sample, ns.
    pub last_ns: u64,
    /// Largest time between consecutive samples, ns.
    pub largest_gap_ns: u64,
    /// Samples missing by sequence number (the publisher sent them, this reader did not see them).
    pub sequence_gaps: u64,
    last_sequence: Option<u64>,
}

impl StreamStats {
    /// Counts one sample.
    pub fn observe(&mut self, header: &SampleHeader) {
        if self.count == 0 {
            self.first_ns = header.timestamp_ns;
        } else {
            self.largest_gap_ns = self.largest_gap_ns.max(header.timestamp_ns.saturating_sub(self.last_ns));
        }
        if let Some(last) = self.last_sequence {
            self.sequence_gaps += header.sequence.saturating_sub(last + 1);
        }
        self.last_sequence = Some(header.sequence);
        self.last_ns = header.timestamp_ns;
        self.count += 1;
    }

    /// The publisher's mean rate from the first to the newest sample, Hz,
    /// counting by sequence number (samples this reader missed included);
    /// 0 with fewer than two samples.
    pub fn rate_hz(&self) -> f64 {
        let span_s = self.last_ns.saturating_sub(self.first_ns) as f64 * 1e-9;
        if self.count < 2 || span_s <= 0.0 {
            0.0
        } else {
            (self.count - 1 + self.sequence_gaps) as f64 / span_s
        }
    }

    /// Largest gap, s.
    pub fn largest_gap_s(&self) -> f64 {
        self.largest_gap_ns as f64 * 1e-9
    }

    /// Age of the newest sample at `now_ns`, s.
    pub fn age_s(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.last_ns) as f64 * 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_gap_and_sequence_gaps() {
        let mut stats = StreamStats::default();
        for (i, seq) in [0u64, 1, 2, 4, 5].iter().enumerate() {
            let t = if i < 3 { i as u64 * 5_000_000 } else { (i as u64 + 1) * 5_000_000 };
            stats.observe(&SampleHeader::new(t, *seq));
        }
        assert_eq!(stats.count, 5);
        assert_eq!(stats.largest_gap_ns, 10_000_000);
        assert_eq!(stats.sequence_gaps, 1);
        assert!((stats.rate_hz() - 5.0 / 0.025).abs() < 1e-9);
        assert!((stats.age_s(35_000_000) - 0.01).abs() < 1e-12);
    }
}
