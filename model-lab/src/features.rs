//! The flight-envelope variables the residual is examined against.

use serde::Serialize;

use crate::derivatives::KinematicSample;

/// One flight-envelope variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feature {
    /// Centre-of-mass height above the floor, m.
    Height,
    /// Vertical speed, m/s (up positive).
    VerticalSpeed,
    /// Horizontal speed, m/s.
    HorizontalSpeed,
    /// Mean motor PWM command, counts.
    Thrust,
    /// Battery voltage, V.
    BatteryVoltage,
    /// Tilt from level, degrees.
    Tilt,
    /// Time since the log began, s.
    TimeInFlight,
}

/// Every feature, in report order.
pub const ALL_FEATURES: [Feature; 7] = [
    Feature::Height,
    Feature::VerticalSpeed,
    Feature::HorizontalSpeed,
    Feature::Thrust,
    Feature::BatteryVoltage,
    Feature::Tilt,
    Feature::TimeInFlight,
];

impl Feature {
    /// The feature's name in reports and JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Height => "height",
            Self::VerticalSpeed => "vertical-speed",
            Self::HorizontalSpeed => "horizontal-speed",
            Self::Thrust => "thrust",
            Self::BatteryVoltage => "battery-voltage",
            Self::Tilt => "tilt",
            Self::TimeInFlight => "time-in-flight",
        }
    }

    /// The unit of its values.
    pub fn unit(&self) -> &'static str {
        match self {
            Self::Height => "m",
            Self::VerticalSpeed | Self::HorizontalSpeed => "m/s",
            Self::Thrust => "PWM",
            Self::BatteryVoltage => "V",
            Self::Tilt => "deg",
            Self::TimeInFlight => "s",
        }
    }

    /// Its value at `sample` over a floor at `floor_z_m`; `None` when the log lacks it.
    pub fn value(&self, sample: &KinematicSample, floor_z_m: f64) -> Option<f64> {
        Some(match self {
            Self::Height => sample.position.z - floor_z_m,
            Self::VerticalSpeed => sample.velocity.z,
            Self::HorizontalSpeed => sample.velocity.xy().norm(),
            Self::Thrust => sample.pwm.iter().sum::<f64>() / 4.0,
            Self::BatteryVoltage => sample.vbat?,
            Self::Tilt => {
                let up = sample.attitude.transform_vector(&nalgebra::Vector3::z());
                up.z.clamp(-1.0, 1.0).acos().to_degrees()
            }
            Self::TimeInFlight => sample.time_in_flight_s,
        })
    }
}
