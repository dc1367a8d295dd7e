//! Controller files (`deploy/controllers/*.toml`): gains, limits and the MRAC design.

use std::path::Path;

use crate::pose_gate::PoseGateConfig;
use failsafe::FailsafeLimits;
use serde::Deserialize;
use vehicle::config_error::{parse_toml, read_toml, require_non_negative, require_positive, ConfigError};

/// Repository path of the default controller file (thesis gains).
pub const DEFAULT_CONTROLLER_PATH: &str = "deploy/controllers/thesis.toml";
const DEFAULT_CONTROLLER_TOML: &str = include_str!("../../../deploy/controllers/thesis.toml");

/// When the controller computes a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ComputeOn {
    /// On every deadline of `rate_hz` and on every fresh pose between them:
    /// a pose is acted on within microseconds, and the rate never falls
    /// below `rate_hz` when poses come slower.
    #[default]
    PoseAndDeadline,
    /// On the deadlines only, reading the newest pose (the thesis's
    /// fixed-rate loop; a pose then waits up to a period).
    Deadline,
}

/// PID gains of the horizontal axes (vehicle-1 frame).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LateralGains {
    /// Proportional, rad per m.
    pub kp: f64,
    /// Integral, rad per (m s).
    pub ki: f64,
    /// Derivative, rad per (m/s).
    pub kd: f64,
    /// Bound of the integral term, rad.
    pub integral_limit_rad: f64,
}

/// PID gains of the altitude axis.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltitudeGains {
    /// Proportional, PWM per m.
    pub kp: f64,
    /// Integral, PWM per (m s).
    pub ki: f64,
    /// Derivative, PWM per (m/s).
    pub kd: f64,
    /// Bound of the integral term, PWM.
    pub integral_limit_pwm: f64,
}

/// Output limits.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Largest tilt command, degrees.
    pub tilt_deg: f64,
    /// Smallest thrust command in flight, PWM per motor.
    pub thrust_min_pwm: f64,
    /// Largest thrust command, PWM per motor.
    pub thrust_max_pwm: f64,
}

/// The velocity estimate from motion capture.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocityFilter {
    /// Low-pass cut-off, Hz.
    pub cutoff_hz: f64,
}

/// When a landing vehicle counts as on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchdownConfig {
    /// Height above ground below which it may be down, m.
    pub height_m: f64,
    /// Vertical speed below which it may be down, m/s.
    pub speed_m_s: f64,
}

/// The radial-basis regressors (eqs 4.36, 4.37).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfConfig {
    /// Gaussian centres, m above ground.
    pub centres_m: Vec<f64>,
    /// Width epsilon, 1/m.
    pub epsilon: f64,
}

/// What the MRAC compares the measured vertical speed with (`mrac.error_signal`).
///
/// Eq 4.33's input vector has `B[0]` = -0.1145, so the reference model's
/// second state is not the derivative of its first: the two differ by
/// `B[0] h_cmd` (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorSignal {
    /// The reference height's derivative `A[0] x_ref + B[0] h_cmd`, m/s: the
    /// error is a true height and speed pair (`e[0]' = e[1]`).
    #[default]
    ReferenceDerivative,
    /// The reference model's second state `x_ref[1]`, m/s (the controller
    /// before issue 10), kept for comparison.
    SecondState,
}

/// How the MRAC moves its weights (`mrac.adaptation`).
///
/// On the altitude loop the adaptive term acts as an integral controller of
/// `e^T P B` whose gain is Gamma times the regressors' squared norm
/// `Phi^T Phi` (m/s^2 of thrust correction per second, per unit of
/// `e^T P B`): that gain, not Gamma alone, sets how much phase margin the
/// adaptation takes from the loop (docs/robust-control.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AdaptationLaw {
    /// Normalized gradient, `Theta' = Gamma Phi e^T P B / (Phi^T Phi)`: the
    /// loop gain is Gamma at every height with every regressor set, so Gamma
    /// is designed once from the actuator and sensor lags.
    Normalized,
    /// The thesis's gradient law (eq 4.35), `Theta' = Gamma Phi e^T P B`:
    /// the loop gain grows with `Phi^T Phi` (about 2 for the RBF set near
    /// the floor, 1 for the linear set), kept for comparison.
    Gradient,
}

/// The MRAC design (Table 4.2).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MracConfig {
    /// Reference model state matrix (eq 4.33), rows.
    pub reference_a: [[f64; 2]; 2],
    /// Reference model input vector (eq 4.33).
    pub reference_b: [f64; 2],
    /// What the measured vertical speed is compared with; by default the
    /// reference height's derivative.
    #[serde(default)]
    pub error_signal: ErrorSignal,
    /// Diagonal of the Lyapunov weight Q.
    pub q: [f64; 2],
    /// How the weights move: normalized (the default file) or the thesis's gradient.
    pub adaptation: AdaptationLaw,
    /// Adaptation rate Gamma (scalar times identity): m/s^2 of thrust
    /// correction per second per unit of e^T P B, divided by Phi^T Phi under
    /// the gradient law.
    pub adaptation_rate: f64,
    /// Projection bound of every weight, m/s^2.
    pub weight_limit: f64,
    /// Whether touchdown resets weights and reference model.
    pub reset_on_touchdown: bool,
    /// The RBF regressors.
    pub rbf: RbfConfig,
}

/// A whole controller file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Loop rate, Hz: the deadlines' rate.
    pub rate_hz: f64,
    /// What triggers a step besides the deadlines (`pose-and-deadline` when not given).
    #[serde(default)]
    pub compute_on: ComputeOn,
    /// Horizontal PID.
    pub lateral: LateralGains,
    /// Altitude PID.
    pub altitude: AltitudeGains,
    /// Output limits.
    pub limits: Limits,
    /// Velocity estimate.
    pub velocity: VelocityFilter,
    /// Touchdown detection.
    pub touchdown: TouchdownConfig,
    /// MRAC design.
    pub mrac: MracConfig,
    /// Which poses are believed.
    pub pose_gate: PoseGateConfig,
    /// When the failsafe supervisor acts, and how it flies.
    pub failsafe: FailsafeLimits,
}

impl ControllerConfig {
    /// The thesis controller, from the embedded copy of [`DEFAULT_CONTROLLER_PATH`].
    pub fn thesis() -> Self {
        let config: Self = parse_toml(DEFAULT_CONTROLLER_TOML, Path::new(DEFAULT_CONTROLLER_PATH))
            .expect("the embedded controller file parses (tested)");
        config.validate(Path::new(DEFAULT_CONTROLLER_PATH)).expect("the embedded controller file is valid (tested)");
        config
    }

    /// Reads and validates a controller file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        let config: Self = read_toml(file)?;
        config.validate(file)?;
        Ok(config)
    }

    /// The loop period, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// How long the altitude loop's reference model (`mrac.reference_a`,
    /// `reference_b`), settled at the command `from_m`, takes after a step
    /// to `to_m` to come below the touchdown height (heights above the
    /// ground, m): the shortest land segment after which the controller
    /// judges the vehicle on the floor. `None` if it does not within 60 s
    /// (a landing aimed above the touchdown height).
    pub fn reference_landing_s(&self, from_m: f64, to_m: f64) -> Option<f64> {
        let a = nalgebra::Matrix2::from_fn(|i, j| self.mrac.reference_a[i][j]);
        let b = nalgebra::Vector2::from(self.mrac.reference_b);
        let mut model = crate::reference_model::ReferenceModel::new(a, b, self.period_s());
        model.reset(a.try_inverse().map_or(nalgebra::Vector2::new(from_m, 0.0), |inv| -(inv * b) * from_m));
        let periods = (60.0 * self.rate_hz).ceil() as u64;
        (1..=periods).find(|_| model.step(to_m)[0] < self.touchdown.height_m).map(|n| n as f64 * self.period_s())
    }

    fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        require_positive(file, "rate_hz", self.rate_hz)?;
        let gains = [
            ("lateral.kp", self.lateral.kp),
            ("lateral.ki", self.lateral.ki),
            ("lateral.kd", self.lateral.kd),
            ("lateral.integral_limit_rad", self.lateral.integral_limit_rad),
            ("altitude.kp", self.altitude.kp),
            ("altitude.ki", self.altitude.ki),
            ("altitude.kd", self.altitude.kd),
            ("altitude.integral_limit_pwm", self.altitude.integral_limit_pwm),
            ("limits.thrust_min_pwm", self.limits.thrust_min_pwm),
            ("mrac.adaptation_rate", self.mrac.adaptation_rate),
            ("mrac.weight_limit", self.mrac.weight_limit),
        ];
        for (key, value) in gains {
            require_non_negative(file, key, value)?;
        }
        require_positive(file, "limits.tilt_deg", self.limits.tilt_deg)?;
        if self.limits.tilt_deg >= 90.0 {
            return Err(ConfigError::invalid(file, "limits.tilt_deg", "must be below 90 degrees"));
        }
        if !(self.limits.thrust_max_pwm > self.limits.thrust_min_pwm && self.limits.thrust_max_pwm <= 65535.0) {
            return Err(ConfigError::invalid(
                file,
                "limits.thrust_max_pwm",
                "must lie above thrust_min_pwm and at most 65535",
            ));
        }
        require_positive(file, "velocity.cutoff_hz", self.velocity.cutoff_hz)?;
        require_positive(file, "touchdown.height_m", self.touchdown.height_m)?;
        require_positive(file, "touchdown.speed_m_s", self.touchdown.speed_m_s)?;
        require_positive(file, "mrac.q[0]", self.mrac.q[0])?;
        require_positive(file, "mrac.q[1]", self.mrac.q[1])?;
        require_positive(file, "mrac.rbf.epsilon", self.mrac.rbf.epsilon)?;
        if self.mrac.rbf.centres_m.is_empty() || self.mrac.rbf.centres_m.len() + 1 > ipc_types::MAX_ADAPTIVE_WEIGHTS {
            return Err(ConfigError::invalid(
                file,
                "mrac.rbf.centres_m",
                format!("needs 1 to {} centres (one weight is the bias)", ipc_types::MAX_ADAPTIVE_WEIGHTS - 1),
            ));
        }
        require_positive(file, "pose_gate.max_speed_m_s", self.pose_gate.max_speed_m_s)?;
        require_positive(file, "pose_gate.max_gap_s", self.pose_gate.max_gap_s)?;
        require_non_negative(file, "pose_gate.margin_m", self.pose_gate.margin_m)?;
        self.failsafe.check().map_err(|bad| ConfigError::invalid(file, format!("failsafe.{}", bad.key), bad.reason))?;
        let a = nalgebra::Matrix2::from_fn(|i, j| self.mrac.reference_a[i][j]);
        let stable = a.complex_eigenvalues().iter().all(|e| e.re < 0.0);
        if !stable || a.iter().chain(&self.mrac.reference_b).any(|v| !v.is_finite()) {
            return Err(ConfigError::invalid(
                file,
                "mrac.reference_a",
                "the reference model must be finite and stable",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_file_carries_table_4_1() {
        let config = ControllerConfig::thesis();
        assert_eq!(config.altitude.kp, 42692.2);
        assert_eq!(config.lateral.kd, 0.504936570);
        assert_eq!(config.mrac.rbf.centres_m.len(), 6);
        assert_eq!(config.period_s(), 0.005);
    }

    #[test]
    fn bad_values_name_file_and_key() {
        let text = DEFAULT_CONTROLLER_TOML.replace("tilt_deg = 20.0", "tilt_deg = 95.0");
        let config: ControllerConfig = parse_toml(&text, Path::new("c.toml")).unwrap();
        let err = config.validate(Path::new("c.toml")).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("limits.tilt_deg"), "{err}");
        let unstable = DEFAULT_CONTROLLER_TOML.replace("[-5.416, -7.027]", "[5.416, -7.027]");
        let config: ControllerConfig = parse_toml(&unstable, Path::new("c.toml")).unwrap();
        assert!(config.validate(Path::new("c.toml")).unwrap_err().to_string().contains("stable"));
        let late = DEFAULT_CONTROLLER_TOML.replace("pose_timeout_s = 0.1", "pose_timeout_s = 0.01");
        let config: ControllerConfig = parse_toml(&late, Path::new("c.toml")).unwrap();
        let err = config.validate(Path::new("c.toml")).unwrap_err().to_string();
        assert!(err.contains("failsafe.pose_freeze_after_s"), "{err}");
    }

    #[test]
    fn error_signal_is_chosen_by_name_and_defaults_to_the_derivative() {
        let key = "error_signal = \"reference-derivative\"";
        assert!(DEFAULT_CONTROLLER_TOML.contains(key));
        let parse = |text: &str| parse_toml::<ControllerConfig>(text, Path::new("c.toml")).map(|c| c.mrac.error_signal);
        let old = DEFAULT_CONTROLLER_TOML.replace(key, "error_signal = \"second-state\"");
        assert_eq!(parse(&old).unwrap(), ErrorSignal::SecondState);
        assert_eq!(parse(&DEFAULT_CONTROLLER_TOML.replace(key, "")).unwrap(), ErrorSignal::ReferenceDerivative);
        let err = parse(&DEFAULT_CONTROLLER_TOML.replace(key, "error_signal = \"x\"")).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("second-state"), "{err}");
    }

    #[test]
    fn the_reference_model_lands_from_half_a_metre_in_about_five_seconds_and_never_above_the_floor() {
        let config = ControllerConfig::thesis();
        let from_half_metre = config.reference_landing_s(0.5, -0.001).expect("lands");
        // The slow pole of eq 4.33 is -0.88 /s: from 0.5 m to 4 mm takes ln(125) / 0.88 s.
        assert!((4.5..6.0).contains(&from_half_metre), "{from_half_metre} s");
        assert!(config.reference_landing_s(0.03, -0.001).unwrap() < from_half_metre);
        assert_eq!(config.reference_landing_s(0.5, 0.2), None, "aimed above the touchdown height");
    }
}
