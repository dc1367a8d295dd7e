//! Discrete commands to the whole stack (stream `events`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{impl_payload, u8_enum};
use crate::{PayloadError, SampleHeader, Stream};

u8_enum! {
    /// What a [`FlightEvent`] asks for. 0 is deliberately no event, so a
    /// default or zeroed sample is never acted on.
    pub enum FlightEventKind {
        /// Allow the motors to spin and the flight to start.
        Arm = 1,
        /// Land at the current horizontal position now.
        LandNow = 2,
        /// Stop the motors at once, wherever the vehicle is.
        EmergencyStop = 3,
        /// Stop the motors and refuse to fly until armed again.
        Disarm = 4,
    }
}

/// A command that must not be lost: the events stream queues every one.
///
/// `Default` has kind 0, which is no valid [`FlightEventKind`]; build events
/// with [`FlightEvent::new`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::FlightEvent")]
pub struct FlightEvent {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// OS process id of the sender.
    pub source_pid: u32,
    /// [`FlightEventKind`] as u8; read it with [`FlightEvent::kind`].
    pub kind: u8,
}

impl_payload!(FlightEvent, Stream::Events, []);

impl FlightEvent {
    /// An event of `kind` sent by process `source_pid`.
    pub fn new(header: SampleHeader, kind: FlightEventKind, source_pid: u32) -> Self {
        Self { header, source_pid, kind: kind.as_u8() }
    }

    /// What the event asks for; an error if the bus value is no [`FlightEventKind`].
    pub fn kind(&self) -> Result<FlightEventKind, PayloadError> {
        FlightEventKind::from_u8(self.kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_conversion_is_checked() {
        for kind in
            [FlightEventKind::Arm, FlightEventKind::LandNow, FlightEventKind::EmergencyStop, FlightEventKind::Disarm]
        {
            assert_eq!(FlightEventKind::from_u8(kind.as_u8()), Ok(kind));
        }
        for value in [0, 5, 255] {
            assert_eq!(
                FlightEventKind::from_u8(value),
                Err(PayloadError::UnknownVariant { kind: "FlightEventKind", value })
            );
        }
        assert!(FlightEvent::default().kind().is_err());
    }
}
