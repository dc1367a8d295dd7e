//! Internals of the position controller (stream `controller-telemetry`).

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{impl_payload, u8_enum};
use crate::{PayloadError, SampleHeader, Stream};

/// How many adaptive weights [`ControllerTelemetry`] can carry.
pub const MAX_ADAPTIVE_WEIGHTS: usize = 8;

u8_enum! {
    /// Which position control law produced the sample.
    pub enum ControllerKind {
        /// PID on all three axes.
        Pid = 0,
        /// PID plus MRAC on altitude with the linear regressor [Z, 1].
        MracLinear = 1,
        /// PID plus MRAC on altitude with the radial-basis-function regressor.
        MracRbf = 2,
    }
}

u8_enum! {
    /// What made the controller compute a step.
    pub enum ComputeTrigger {
        /// Its 200 Hz deadline came due.
        Deadline = 0,
        /// A fresh pose arrived before the deadline.
        Pose = 1,
    }
}

/// One controller step: PID terms, MRAC state and timing health.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[type_name("flightstack::ControllerTelemetry")]
pub struct ControllerTelemetry {
    /// Timestamp (ns) and sequence number.
    pub header: SampleHeader,
    /// Capture time (ns) of the pose this step was computed from; 0 when none was.
    pub pose_timestamp_ns: u64,
    /// Control steps that missed their deadline since the controller started.
    pub deadline_misses: u64,
    /// Wake-up to setpoint computed, ns; the setpoint went out right after.
    /// `header.timestamp_ns` is the wake-up.
    #[cfg_attr(feature = "serde", serde(default))]
    pub compute_ns: u64,
    /// PID proportional term per world axis x, y, z, in the controller's output units
    /// (x, y: attitude command, rad; z: thrust, PWM).
    pub pid_proportional: [f32; 3],
    /// PID integral term per world axis x, y, z, same units as `pid_proportional`.
    pub pid_integral: [f32; 3],
    /// PID derivative term per world axis x, y, z, same units as `pid_proportional`.
    pub pid_derivative: [f32; 3],
    /// MRAC reference-model state: altitude, m (world z, up), and vertical speed, m/s (up).
    pub reference_model: [f32; 2],
    /// Position tracking error, command minus measured, world ENU, m.
    pub tracking_error_m: [f32; 3],
    /// Adaptive weights; only the first `weight_count` are used, the rest are 0.
    pub adaptive_weights: [f32; MAX_ADAPTIVE_WEIGHTS],
    /// Adaptive thrust correction added to the PID output, PWM.
    pub adaptive_output_pwm: f32,
    /// Number of used entries in `adaptive_weights`, 0..=8.
    pub weight_count: u8,
    /// [`ControllerKind`] as u8; read it with [`ControllerTelemetry::kind`].
    pub controller_kind: u8,
    /// [`ComputeTrigger`] as u8: what woke this step; read it with [`ControllerTelemetry::trigger`].
    #[cfg_attr(feature = "serde", serde(default))]
    pub trigger: u8,
}

impl_payload!(
    ControllerTelemetry,
    Stream::ControllerTelemetry,
    [
        pid_proportional,
        pid_integral,
        pid_derivative,
        reference_model,
        tracking_error_m,
        adaptive_weights,
        adaptive_output_pwm
    ]
);

impl ControllerTelemetry {
    /// All-zero telemetry from a controller of the given kind.
    pub fn new(header: SampleHeader, kind: ControllerKind) -> Self {
        Self { header, controller_kind: kind.as_u8(), ..Self::default() }
    }

    /// The control law; an error if the bus value is no [`ControllerKind`].
    pub fn kind(&self) -> Result<ControllerKind, PayloadError> {
        ControllerKind::from_u8(self.controller_kind)
    }

    /// What woke this step; an error if the bus value is no [`ComputeTrigger`].
    pub fn trigger(&self) -> Result<ComputeTrigger, PayloadError> {
        ComputeTrigger::from_u8(self.trigger)
    }

    /// The used adaptive weights (`weight_count` of them, at most 8).
    pub fn used_adaptive_weights(&self) -> &[f32] {
        let count = usize::from(self.weight_count).min(MAX_ADAPTIVE_WEIGHTS);
        &self.adaptive_weights[..count]
    }

    /// Stores `weights` and sets `weight_count`; more than 8 is an error and changes nothing.
    pub fn set_adaptive_weights(&mut self, weights: &[f32]) -> Result<(), PayloadError> {
        if weights.len() > MAX_ADAPTIVE_WEIGHTS {
            return Err(PayloadError::TooManyWeights { given: weights.len(), capacity: MAX_ADAPTIVE_WEIGHTS });
        }
        self.adaptive_weights = [0.0; MAX_ADAPTIVE_WEIGHTS];
        self.adaptive_weights[..weights.len()].copy_from_slice(weights);
        // Fits: at most MAX_ADAPTIVE_WEIGHTS (8).
        self.weight_count = weights.len() as u8;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_weights_round_trip_and_overflow_is_refused() {
        let mut t = ControllerTelemetry::new(SampleHeader::default(), ControllerKind::MracRbf);
        assert_eq!(t.kind(), Ok(ControllerKind::MracRbf));
        t.set_adaptive_weights(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(t.used_adaptive_weights(), &[1.0, 2.0, 3.0]);
        assert_eq!(t.set_adaptive_weights(&[0.0; 9]), Err(PayloadError::TooManyWeights { given: 9, capacity: 8 }));
        assert_eq!(t.used_adaptive_weights(), &[1.0, 2.0, 3.0]);
        t.weight_count = 200;
        assert_eq!(t.used_adaptive_weights().len(), MAX_ADAPTIVE_WEIGHTS);
    }
}
