//! Position command from the waypointer (stream `position-command`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{impl_payload, u8_enum};
use crate::{PayloadError, SampleHeader, Stream};

u8_enum! {
    /// Phase of the flight the waypointer is in.
    pub enum FlightPhase {
        /// On the ground, not armed for flight.
        Idle = 0,
        /// Climbing to the first waypoint.
        TakingOff = 1,
        /// Holding a position.
        Holding = 2,
        /// Flying a segment between waypoints.
        Moving = 3,
        /// Descending to the ground.
        Landing = 4,
        /// Touched down; motors may be stopped.
        OnGround = 5,
    }
}

/// Where the controller should put the vehicle now.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::PositionCommand")]
pub struct PositionCommand {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Commanded position in world ENU, m.
    pub position_m: [f64; 3],
    /// Velocity feed-forward in world ENU, m/s.
    pub velocity_ff_mps: [f64; 3],
    /// Commanded yaw, rad, about world z (up), 0 = body x pointing east.
    pub yaw_rad: f64,
    /// Id of the trajectory segment this command belongs to.
    pub segment_id: u32,
    /// [`FlightPhase`] as u8; read it with [`PositionCommand::phase`].
    pub phase: u8,
}

impl_payload!(PositionCommand, Stream::PositionCommand, [position_m, velocity_ff_mps, yaw_rad]);

impl PositionCommand {
    /// A command to reach `position_m` (m, world ENU) at `yaw_rad` (rad) with
    /// velocity feed-forward `velocity_ff_mps` (m/s, world ENU).
    pub fn new(
        header: SampleHeader,
        position_m: [f64; 3],
        yaw_rad: f64,
        velocity_ff_mps: [f64; 3],
        segment_id: u32,
        phase: FlightPhase,
    ) -> Self {
        Self { header, position_m, velocity_ff_mps, yaw_rad, segment_id, phase: phase.as_u8() }
    }

    /// The flight phase; an error if the bus value is no [`FlightPhase`].
    pub fn phase(&self) -> Result<FlightPhase, PayloadError> {
        FlightPhase::from_u8(self.phase)
    }
}
