//! The failsafe supervisor's decision (stream `failsafe`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{impl_payload, u8_enum};
use crate::{PayloadError, SampleHeader, Stream};

u8_enum! {
    /// What the failsafe supervisor makes the vehicle do. The order is the
    /// precedence: a later action overrides every earlier one.
    pub enum FailsafeAction {
        /// Nothing: the mission flies.
        None = 0,
        /// Hold the position where the vehicle was when the action began.
        Hold = 1,
        /// Descend at the current x, y to the floor, then motors off.
        Land = 2,
        /// No usable position: level attitude, thrust below the hover
        /// estimate, motors off after a timeout derived from the last known height.
        BlindDescent = 3,
        /// Motors off now, wherever the vehicle is.
        MotorsOff = 4,
        /// The operator's emergency stop: motors off, locked until restart.
        EmergencyStop = 5,
    }
}

u8_enum! {
    /// Why the supervisor chose its action.
    pub enum FailsafeReason {
        /// No fault.
        None = 0,
        /// The position command is older than its hold limit (waypointer hung or dead).
        CommandStale = 1,
        /// The position command stayed stale past its land limit.
        CommandLost = 2,
        /// No fresh tracked pose within the pose timeout (motion capture frozen,
        /// dead, untracked or rejected as an impossible jump).
        PoseLost = 3,
        /// Poses came back during a blind descent: land where the vehicle is.
        PoseRecovered = 4,
        /// The blind descent's timeout ran out: motors off.
        BlindDescentTimeout = 5,
        /// A flight-critical process stopped sending heartbeats.
        HeartbeatLost = 6,
        /// The radio link is lost.
        LinkLost = 7,
        /// The battery voltage fell below its landing threshold.
        BatteryLow = 8,
        /// The measured position or speed left the soft geofence.
        SoftFenceBreach = 9,
        /// The measured position left the hard geofence.
        HardFenceBreach = 10,
        /// The operator asked to land now.
        OperatorLand = 11,
        /// The operator's emergency stop.
        OperatorEmergencyStop = 12,
        /// A neighbour came closer than the fleet's minimum separation: hold
        /// while it is below (then land once it is clear), else land.
        SeparationBreach = 13,
        /// A position command asked for the ground (idle, or on the ground)
        /// while the vehicle flew above the touchdown height: a second or
        /// restarted waypointer, a land segment too short, a replayed or
        /// bridged command. Land where the vehicle is; motors off only at
        /// the touchdown the controller measures.
        GroundCommandInFlight = 14,
        /// The altitude law's output was not a finite number: the blind
        /// descent, the law's output unused.
        LawOutputNotFinite = 15,
        /// A position command pointed outside the geofence: it is not flown,
        /// the vehicle holds where it is until a command inside comes.
        CommandOutsideFence = 16,
    }
}

/// The supervisor's state after one control tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::FailsafeState")]
pub struct FailsafeState {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// When the current action began, ns (same clock as the header); 0 for [`FailsafeAction::None`].
    pub since_ns: u64,
    /// Poses rejected as impossible jumps since the controller started.
    pub rejected_poses: u64,
    /// Age of the newest usable pose (capture to now), s; -1 before the first.
    pub pose_age_s: f32,
    /// Age of the newest position command, s; -1 before the first.
    pub command_age_s: f32,
    /// [`FailsafeAction`] as u8; read it with [`FailsafeState::action`].
    pub action: u8,
    /// [`FailsafeReason`] as u8; read it with [`FailsafeState::reason`].
    pub reason: u8,
    /// 1 while the controller's adaptive weights and integrators are frozen (stale pose), else 0.
    pub adaptation_frozen: u8,
}

impl_payload!(FailsafeState, Stream::Failsafe, [pose_age_s, command_age_s]);

impl FailsafeState {
    /// The action; an error if the bus value is no [`FailsafeAction`].
    pub fn action(&self) -> Result<FailsafeAction, PayloadError> {
        FailsafeAction::from_u8(self.action)
    }

    /// The reason; an error if the bus value is no [`FailsafeReason`].
    pub fn reason(&self) -> Result<FailsafeReason, PayloadError> {
        FailsafeReason::from_u8(self.reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_are_ordered_by_precedence_and_decoded_checked() {
        use FailsafeAction::*;
        let order = [None, Hold, Land, BlindDescent, MotorsOff, EmergencyStop];
        assert!(order.windows(2).all(|w| w[0].as_u8() < w[1].as_u8()));
        for a in order {
            assert_eq!(FailsafeAction::from_u8(a.as_u8()), Ok(a));
        }
        assert!(FailsafeAction::from_u8(6).is_err());
        assert!(FailsafeReason::from_u8(200).is_err());
    }
}
