//! Model reference adaptive control on altitude (thesis ch. 4.2.2, Table 4.2).
//!
//! Matched uncertainty in acceleration units: h'' = (PID and trim) + Theta^T Phi(h)
//! with input vector B = [0, 1]. Adaptive law, discretized at the loop rate:
//! Theta += dt Gamma Phi e^T P B with e = [h - h_ref, h' - v_ref] and P from
//! P A_ref + A_ref^T P = -Q. Output u = -Theta^T Phi (m/s^2), which the
//! position controller converts to PWM. The speed reference v_ref is the
//! reference height's derivative A_ref[0] x_ref + B_ref[0] h_cmd (eq 4.33's
//! B_ref[0] is not zero, so that is not the second state x_ref[1]), or, with
//! `mrac.error_signal = "second-state"`, x_ref[1] itself.
//!
//! The normalized law (`mrac.adaptation = "normalized"`, the default file's)
//! divides that step by Phi^T Phi (never below 1: every set has a bias), so the
//! adaptive loop's gain is Gamma itself at every height; the thesis's
//! gradient law does not, and near the floor the RBF set's Phi^T Phi of about
//! 2 doubles it (docs/robust-control.md).
//!
//! Robustness: box projection. After each update every weight is clamped to
//! ±`weight_limit`, and an update that would push a weight further out at the
//! bound is dropped, so the weights stay bounded whatever noise or unmatched
//! dynamics the error carries.

use nalgebra::{Matrix2, Vector2};

use crate::config::{AdaptationLaw, ErrorSignal, MracConfig};
use crate::lyapunov::solve_lyapunov;
use crate::reference_model::ReferenceModel;
use crate::regressors::Regressors;

/// Most weights any regressor set has (`ipc_types::MAX_ADAPTIVE_WEIGHTS`).
const MAX_WEIGHTS: usize = ipc_types::MAX_ADAPTIVE_WEIGHTS;

/// The adaptive altitude loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Mrac {
    regressors: Regressors,
    reference: ReferenceModel,
    error_signal: ErrorSignal,
    law: AdaptationLaw,
    p_b: Vector2<f64>,
    gamma: f64,
    weight_limit: f64,
    weights: [f64; MAX_WEIGHTS],
    phi: [f64; MAX_WEIGHTS],
    output: f64,
}

/// What one MRAC update produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracOutput {
    /// Adaptive acceleration command u = -Theta^T Phi, m/s^2.
    pub acceleration: f64,
    /// Reference model state: height above ground (m) and its second state.
    pub reference: Vector2<f64>,
    /// Tracking error: height minus reference height (m), measured minus
    /// reference speed (m/s, the speed reference chosen by `mrac.error_signal`).
    pub error: Vector2<f64>,
}

impl Mrac {
    /// The MRAC of `config` with `regressors`, stepped every `dt_s` seconds
    /// (and over shorter steps between, see [`Mrac::update`]).
    ///
    /// # Panics
    /// If the reference model is not stable (controller files are validated for that).
    pub fn new(config: &MracConfig, regressors: Regressors, dt_s: f64) -> Self {
        let a = Matrix2::from_fn(|i, j| config.reference_a[i][j]);
        let b = Vector2::from(config.reference_b);
        let q = Matrix2::new(config.q[0], 0.0, 0.0, config.q[1]);
        let p = solve_lyapunov(&a, &q).expect("a stable reference model has a Lyapunov solution");
        Self {
            regressors,
            reference: ReferenceModel::new(a, b, dt_s),
            error_signal: config.error_signal,
            law: config.adaptation,
            p_b: p * Vector2::new(0.0, 1.0),
            gamma: config.adaptation_rate,
            weight_limit: config.weight_limit,
            weights: [0.0; MAX_WEIGHTS],
            phi: [0.0; MAX_WEIGHTS],
            output: 0.0,
        }
    }

    /// One update at height `height_m` above ground with vertical speed
    /// `speed_m_s` and command `height_cmd_m`, over `dt_s` (s, at most the
    /// period given to [`Mrac::new`]). With `adapt`
    /// false the weights stay as they are (a stale or untracked pose: the
    /// error is not to be believed); the reference model steps on.
    pub fn update(&mut self, height_m: f64, speed_m_s: f64, height_cmd_m: f64, dt_s: f64, adapt: bool) -> MracOutput {
        let n = self.regressors.len();
        self.regressors.evaluate(height_m, &mut self.phi[..n]);
        let reference = self.reference.step_over(height_cmd_m, dt_s);
        let speed_reference = match self.error_signal {
            ErrorSignal::ReferenceDerivative => self.reference.height_rate_m_s(height_cmd_m),
            ErrorSignal::SecondState => reference[1],
        };
        let error = Vector2::new(height_m - reference[0], speed_m_s - speed_reference);
        let normalization = match self.law {
            AdaptationLaw::Normalized => self.phi[..n].iter().map(|p| p * p).sum::<f64>(),
            AdaptationLaw::Gradient => 1.0,
        };
        let gain = if adapt { self.gamma * error.dot(&self.p_b) * dt_s / normalization } else { 0.0 };
        for (w, phi) in self.weights[..n].iter_mut().zip(&self.phi[..n]) {
            let step = gain * phi;
            let outward = (*w >= self.weight_limit && step > 0.0) || (*w <= -self.weight_limit && step < 0.0);
            if !outward {
                *w = (*w + step).clamp(-self.weight_limit, self.weight_limit);
            }
        }
        let estimate: f64 = self.weights[..n].iter().zip(&self.phi[..n]).map(|(w, p)| w * p).sum();
        self.output = -estimate;
        MracOutput { acceleration: self.output, reference, error }
    }

    /// Zeroes the weights and starts the reference model at the measured
    /// height (m) and speed (m/s).
    pub fn reset(&mut self, height_m: f64, speed_m_s: f64) {
        self.weights = [0.0; MAX_WEIGHTS];
        self.output = 0.0;
        self.restart_reference(height_m, speed_m_s);
    }

    /// Starts the reference model at the measured height (m) and speed (m/s),
    /// keeping the weights (the thesis's behaviour at each take-off).
    pub fn restart_reference(&mut self, height_m: f64, speed_m_s: f64) {
        self.reference.reset(Vector2::new(height_m, speed_m_s));
    }

    /// The weights in use.
    pub fn weights(&self) -> &[f64] {
        &self.weights[..self.regressors.len()]
    }

    /// The reference model.
    pub fn reference(&self) -> &ReferenceModel {
        &self.reference
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ControllerConfig;

    #[test]
    fn a_vehicle_above_its_reference_lowers_the_adaptive_thrust() {
        let config = ControllerConfig::thesis();
        let mut mrac = Mrac::new(&config.mrac, Regressors::Linear, 0.005);
        mrac.reset(0.05, 0.0);
        let mut out = mrac.update(0.05, 0.0, 0.0, 0.005, true);
        for _ in 0..200 {
            // Pushed up by an unmodelled lift: held 5 cm above a ground command.
            out = mrac.update(0.05, 0.0, 0.0, 0.005, true);
        }
        assert!(out.error[0] > 0.0 && out.acceleration < 0.0, "{out:?}");
        let weights = mrac.weights().to_vec();
        for _ in 0..200 {
            mrac.update(0.05, 0.0, 0.0, 0.005, false);
        }
        assert_eq!(mrac.weights(), &weights[..], "frozen");
        mrac.reset(0.0, 0.0);
        assert!(mrac.weights().iter().all(|&w| w == 0.0));
    }

    #[test]
    fn projection_keeps_the_weights_bounded() {
        let config = ControllerConfig::thesis();
        let mut mrac = Mrac::new(&config.mrac, Regressors::rbf(&config.mrac.rbf), 0.005);
        for _ in 0..200_000 {
            mrac.update(1.0, 0.0, 0.0, 0.005, true);
        }
        assert!(mrac.weights().iter().all(|w| w.abs() <= config.mrac.weight_limit));
        assert!(mrac.weights().iter().any(|w| (w.abs() - config.mrac.weight_limit).abs() < 1e-12));
    }

    /// The thrust correction (m/s^2) after one update from zero weights at 4
    /// cm, 1 cm above a settled reference, with `law` and `regressors`.
    fn first_correction(law: AdaptationLaw, regressors: Regressors) -> f64 {
        let mut config = ControllerConfig::thesis().mrac;
        config.adaptation = law;
        let mut mrac = Mrac::new(&config, regressors, 0.005);
        mrac.reset(0.03, 0.0);
        mrac.update(0.04, 0.0, 0.03, 0.005, true).acceleration
    }

    #[test]
    fn the_normalized_law_gives_every_regressor_set_the_same_loop_gain() {
        let rbf = Regressors::rbf(&ControllerConfig::thesis().mrac.rbf);
        let linear = first_correction(AdaptationLaw::Normalized, Regressors::Linear);
        assert!(linear < 0.0, "above the reference: less thrust ({linear})");
        let normalized_rbf = first_correction(AdaptationLaw::Normalized, rbf.clone());
        assert!((normalized_rbf - linear).abs() < 1e-12, "{normalized_rbf} against {linear}");
        // The thesis's gradient law: the RBF set's Phi^T Phi at 4 cm is 1.97
        // (1 + 0.931^2 + 0.320^2 + ...), the linear set's 1.0016.
        let ratio = first_correction(AdaptationLaw::Gradient, rbf)
            / first_correction(AdaptationLaw::Gradient, Regressors::Linear);
        assert!((ratio - 1.966).abs() < 0.01, "{ratio}");
    }

    /// Flies a vehicle exactly along the reference height (and its
    /// derivative) through a take-off step of `step_m` with `signal`; returns
    /// every tick's output and the final weights.
    fn fly_the_reference(signal: ErrorSignal, step_m: f64) -> (Vec<MracOutput>, Vec<f64>) {
        let mut config = ControllerConfig::thesis().mrac;
        config.error_signal = signal;
        let mut mrac = Mrac::new(&config, Regressors::Linear, 0.005);
        mrac.reset(0.0, 0.0);
        let outputs = (0..2000)
            .map(|_| {
                let mut next = *mrac.reference();
                let height = next.step(step_m)[0];
                mrac.update(height, next.height_rate_m_s(step_m), step_m, 0.005, true)
            })
            .collect();
        (outputs, mrac.weights().to_vec())
    }

    #[test]
    fn the_speed_reference_is_the_reference_heights_derivative() {
        assert_eq!(ControllerConfig::thesis().mrac.error_signal, ErrorSignal::ReferenceDerivative);
        let step = 0.03;
        let (derivative, derivative_weights) = fly_the_reference(ErrorSignal::ReferenceDerivative, step);
        let (second_state, second_state_weights) = fly_the_reference(ErrorSignal::SecondState, step);
        for (new, old) in derivative.iter().zip(&second_state) {
            assert_eq!(new.reference, old.reference);
            // A vehicle on its reference has no error with the derivative ...
            assert!(new.error.norm() < 1e-12, "{new:?}");
            // ... but the derivative is B[0] h_cmd = -0.1145 * step away from
            // the second state, at the step and ever after (settled: the
            // second state stays at 3.4 mm/s while the height stands still).
            assert_eq!(old.error[0], 0.0);
            assert!((old.error[1] - -0.1145 * step).abs() < 1e-12, "{old:?}");
        }
        assert!(derivative_weights.iter().all(|&w| w == 0.0));
        // The old law learns that phantom speed error (the vehicle seems too
        // slow): a bias pushing up, off the reference.
        assert!(second_state.last().is_some_and(|out| out.acceleration > 0.01), "{second_state_weights:?}");
    }
}
