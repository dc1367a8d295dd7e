//! Liveness of each process (stream `heartbeat`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{impl_payload, u8_enum};
use crate::{PayloadError, SampleHeader, Stream};

/// Bytes available for a process name in a [`Heartbeat`].
pub const PROCESS_NAME_LEN: usize = 32;

u8_enum! {
    /// What a process says about itself.
    pub enum ProcessState {
        /// Initialising; not yet doing its job.
        Starting = 0,
        /// Doing its job.
        Running = 1,
        /// Running, but an input is missing or late.
        Degraded = 2,
        /// Shutting down.
        Stopping = 3,
    }
}

/// "I am alive": sent periodically by every process on the shared heartbeat stream.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::Heartbeat")]
pub struct Heartbeat {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Time since the process started, s.
    pub uptime_s: f64,
    /// Process name, UTF-8, NUL-padded; read it with [`Heartbeat::process_name`].
    pub process_name: [u8; PROCESS_NAME_LEN],
    /// [`ProcessState`] as u8; read it with [`Heartbeat::state`].
    pub state: u8,
}

impl_payload!(Heartbeat, Stream::Heartbeat, [uptime_s]);

impl Heartbeat {
    /// A heartbeat from `process_name` (truncated to 32 bytes at a character
    /// boundary) in `state`, up for `uptime_s` s.
    pub fn new(header: SampleHeader, process_name: &str, state: ProcessState, uptime_s: f64) -> Self {
        let mut end = process_name.len().min(PROCESS_NAME_LEN);
        while !process_name.is_char_boundary(end) {
            end -= 1;
        }
        let mut name = [0; PROCESS_NAME_LEN];
        name[..end].copy_from_slice(&process_name.as_bytes()[..end]);
        Self { header, uptime_s, process_name: name, state: state.as_u8() }
    }

    /// The process name up to the first NUL; bytes from the first invalid UTF-8 on are dropped.
    pub fn process_name(&self) -> &str {
        let bytes = &self.process_name;
        let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
        match core::str::from_utf8(&bytes[..len]) {
            Ok(name) => name,
            Err(e) => core::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or_default(),
        }
    }

    /// The process state; an error if the bus value is no [`ProcessState`].
    pub fn state(&self) -> Result<ProcessState, PayloadError> {
        ProcessState::from_u8(self.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn process_name_round_trips_and_truncates_at_char_boundary() {
        let h = Heartbeat::new(SampleHeader::default(), "controller", ProcessState::Running, 1.5);
        assert_eq!(h.process_name(), "controller");
        assert_eq!(h.state(), Ok(ProcessState::Running));

        let long = "a".repeat(31) + "é"; // 'é' is 2 bytes and would end at byte 33
        let h = Heartbeat::new(SampleHeader::default(), &long, ProcessState::Starting, 0.0);
        assert_eq!(h.process_name(), "a".repeat(31));

        let mut h = Heartbeat::default();
        h.process_name[..3].copy_from_slice(b"ok\xff");
        assert_eq!(h.process_name(), "ok");
        h.state = 9;
        assert!(h.state().is_err());
    }
}
