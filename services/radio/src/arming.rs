//! The checks before the motors may unlock on the floor. The radio selects
//! the onboard Kalman estimator at connect and resets it once external poses
//! flow, on the floor only (a reset in the air would restart the attitude
//! estimate the onboard law flies on); until then, and while the onboard yaw and Motive's disagree or the
//! battery is low, it sends no setpoint (the thrust stays locked), and says
//! why. In flight (after a reconnect, say) nothing is refused: a refusal
//! there would drop the vehicle.
//!
//! Whether the firmware carries our attitude app is checked once, at
//! connect ([`carries_attitude_app`]): without it the legacy setpoints would
//! be flown by the stock controller with other gains.

use std::f64::consts::PI;

/// The log group our attitude app adds (`deploy/firmware/app_flightstack_attitude`).
pub const ATTITUDE_APP_LOG_VARIABLE: &str = "fsAtt.m1";
/// The parameter that selects the onboard estimator, and its Kalman value.
pub const ESTIMATOR_PARAM: (&str, u8) = ("stabilizer.estimator", 2);
/// The parameter whose 1 resets the Kalman filter (then written back to 0).
pub const KALMAN_RESET_PARAM: &str = "kalman.resetEstimation";
/// Poses forwarded before the Kalman filter is reset on them (about 80 ms at 120 Hz).
pub const POSES_BEFORE_RESET: u32 = 10;

/// The limits of the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmingLimits {
    /// Largest difference between the onboard yaw and Motive's, degrees.
    pub max_yaw_disagreement_deg: f64,
    /// Lowest battery voltage at rest, V (a 1S LiPo reads 3.7 V at about a
    /// fifth of its charge; under hover load it sags 0.2 to 0.3 V more).
    pub min_battery_v: f64,
}

impl Default for ArmingLimits {
    fn default() -> Self {
        Self { max_yaw_disagreement_deg: 10.0, min_battery_v: 3.7 }
    }
}

/// What the checks see.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmingInputs {
    /// The onboard yaw (`stabilizer.yaw`), rad; `None` before the first log block.
    pub onboard_yaw_rad: Option<f64>,
    /// Motive's yaw of the newest pose forwarded, rad; `None` before one.
    pub motive_yaw_rad: Option<f64>,
    /// The battery voltage (`pm.vbat`), V; `None` before the first log block.
    pub battery_v: Option<f64>,
    /// Whether the Kalman filter was reset on the external poses.
    pub estimator_reset: bool,
}

/// Why the motors stay locked.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// No log block or no pose yet.
    #[error("waiting for the onboard attitude, the battery voltage and Motive's pose before unlocking the motors")]
    Waiting,
    /// The Kalman filter has not been reset on the external poses yet.
    #[error("waiting for the Kalman filter to be reset on the external poses before unlocking the motors")]
    EstimatorNotReset,
    /// The onboard heading is not Motive's.
    #[error(
        "motors stay locked: the onboard yaw ({onboard_deg:.1} deg) and Motive's ({motive_deg:.1} deg) differ by more \
         than {limit_deg} deg; check that the rigid body's forward axis in Motive is the Crazyflie's front (x) and that \
         external poses reach it"
    )]
    YawDisagrees {
        /// Onboard yaw, degrees.
        onboard_deg: f64,
        /// Motive's yaw, degrees.
        motive_deg: f64,
        /// The limit, degrees.
        limit_deg: f64,
    },
    /// The battery is too low to take off.
    #[error("motors stay locked: the battery reads {battery_v:.2} V at rest, below {min_v:.2} V; charge or change it")]
    BatteryLow {
        /// What it reads, V.
        battery_v: f64,
        /// The limit, V.
        min_v: f64,
    },
}

/// The checks: `Ok` when the motors may unlock.
pub fn check(limits: &ArmingLimits, inputs: &ArmingInputs) -> Result<(), Refusal> {
    let (Some(onboard), Some(motive), Some(battery_v)) =
        (inputs.onboard_yaw_rad, inputs.motive_yaw_rad, inputs.battery_v)
    else {
        return Err(Refusal::Waiting);
    };
    if !inputs.estimator_reset {
        return Err(Refusal::EstimatorNotReset);
    }
    if battery_v < limits.min_battery_v {
        return Err(Refusal::BatteryLow { battery_v, min_v: limits.min_battery_v });
    }
    let difference = (onboard - motive + PI).rem_euclid(2.0 * PI) - PI;
    if difference.abs().to_degrees() > limits.max_yaw_disagreement_deg {
        return Err(Refusal::YawDisagrees {
            onboard_deg: onboard.to_degrees(),
            motive_deg: motive.to_degrees(),
            limit_deg: limits.max_yaw_disagreement_deg,
        });
    }
    Ok(())
}

/// Whether a firmware with these log variables (`group.name`) carries our attitude app.
pub fn carries_attitude_app<'a>(mut log_variables: impl Iterator<Item = &'a str>) -> bool {
    log_variables.any(|name| name == ATTITUDE_APP_LOG_VARIABLE)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ready() -> ArmingInputs {
        ArmingInputs {
            onboard_yaw_rad: Some(0.1),
            motive_yaw_rad: Some(0.05),
            battery_v: Some(4.1),
            estimator_reset: true,
        }
    }

    #[test]
    fn a_charged_vehicle_facing_motives_way_may_unlock() {
        assert_eq!(check(&ArmingLimits::default(), &ready()), Ok(()));
        // Across the +-180 degree seam: 179 against -179 is 2 degrees apart.
        let seam = ArmingInputs {
            onboard_yaw_rad: Some(179f64.to_radians()),
            motive_yaw_rad: Some(-179f64.to_radians()),
            ..ready()
        };
        assert_eq!(check(&ArmingLimits::default(), &seam), Ok(()));
    }

    #[test]
    fn each_check_refuses_with_its_reason() {
        let limits = ArmingLimits::default();
        assert_eq!(check(&limits, &ArmingInputs { battery_v: None, ..ready() }), Err(Refusal::Waiting));
        assert_eq!(
            check(&limits, &ArmingInputs { estimator_reset: false, ..ready() }),
            Err(Refusal::EstimatorNotReset)
        );
        let low = check(&limits, &ArmingInputs { battery_v: Some(3.6), ..ready() }).unwrap_err();
        assert!(matches!(low, Refusal::BatteryLow { .. }) && low.to_string().contains("3.60 V"), "{low}");
        let turned = ArmingInputs { onboard_yaw_rad: Some(0.0), motive_yaw_rad: Some(15f64.to_radians()), ..ready() };
        let refusal = check(&limits, &turned).unwrap_err();
        assert!(refusal.to_string().contains("15.0 deg") && refusal.to_string().contains("forward axis"), "{refusal}");
    }

    #[test]
    fn the_app_is_found_by_its_log_group() {
        assert!(carries_attitude_app(["stabilizer.roll", "fsAtt.m1"].into_iter()));
        assert!(!carries_attitude_app(["stabilizer.roll", "motor.m1"].into_iter()));
    }
}
