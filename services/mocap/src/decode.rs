//! NatNet frame-of-data datagrams to rigid-body observations in the bus
//! frame, with the `natnet` crate's strict decoder.

use natnet::{Decoder, Message, Version};

use crate::frames::{orientation_to_enu, position_to_enu};

/// Why a datagram gave no frame.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The bytes are no valid NatNet message of the configured version.
    #[error("not a NatNet {version} message: {source}")]
    Malformed {
        /// The protocol version decoded with.
        version: Version,
        /// What the decoder found.
        source: natnet::Error,
    },
    /// A valid message, but not a frame of data (id 7).
    #[error("NatNet message is not a frame of data")]
    NotAFrame,
}

/// One rigid body of a frame, in the bus frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyObservation {
    /// Motive's streaming id.
    pub id: i32,
    /// Position, m, world ENU.
    pub position_m: [f64; 3],
    /// Orientation w, x, y, z, body FLU to world ENU (identity when Motive sent none usable).
    pub orientation_wxyz: [f64; 4],
    /// Motive tracked the body and sent a finite pose.
    pub tracking_valid: bool,
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameObservation {
    /// Motive's frame number.
    pub frame_number: i32,
    /// Camera mid-exposure to transmit, s (`None` without a clock frequency or timing).
    pub latency_s: Option<f64>,
    /// The rigid bodies.
    pub bodies: Vec<BodyObservation>,
}

/// Decodes `datagram` as a NatNet `version` frame of data; `clock_hz` is the
/// server's camera clock (ticks per second) for the latency.
pub fn decode_frame(datagram: &[u8], version: Version, clock_hz: f64) -> Result<FrameObservation, DecodeError> {
    let malformed = |source| DecodeError::Malformed { version, source };
    let decoded = Decoder::new(version).map_err(malformed)?.parse(datagram).map_err(malformed)?;
    let Message::FrameOfData(frame) = decoded.message() else {
        return Err(DecodeError::NotAFrame);
    };
    let timing = frame.timing;
    let ticks = timing.transmit.checked_sub(timing.camera_mid_exposure);
    let latency_s = ticks.filter(|_| clock_hz > 0.0 && clock_hz.is_finite()).map(|t| t as f64 / clock_hz);
    let bodies = frame
        .rigid_bodies
        .iter()
        .map(|body| {
            let position = position_to_enu(body.position);
            let orientation = orientation_to_enu(body.orientation);
            let finite = position.iter().all(|v| v.is_finite());
            BodyObservation {
                id: body.id,
                position_m: if finite { position } else { [0.0; 3] },
                orientation_wxyz: orientation.unwrap_or([1.0, 0.0, 0.0, 0.0]),
                tracking_valid: body.tracking_valid() && finite && orientation.is_some(),
            }
        })
        .collect();
    Ok(FrameObservation { frame_number: frame.frame_number, latency_s, bodies })
}
