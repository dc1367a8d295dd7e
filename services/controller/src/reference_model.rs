//! The MRAC reference model (eq 4.33) on height above ground, discretized
//! exactly (zero-order hold on the command) for the loop period, or for any
//! shorter step when a fresh pose triggers one between deadlines.

use nalgebra::{Matrix2, Vector2};

/// x_ref' = A x_ref + B h_cmd, stepped at a fixed period (or over a given step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceModel {
    a: Matrix2<f64>,
    b: Vector2<f64>,
    dt_s: f64,
    a_d: Matrix2<f64>,
    b_d: Vector2<f64>,
    state: Vector2<f64>,
}

impl ReferenceModel {
    /// The model `a`, `b` discretized for period `dt_s`.
    pub fn new(a: Matrix2<f64>, b: Vector2<f64>, dt_s: f64) -> Self {
        let (a_d, b_d) = discretize(&a, &b, dt_s);
        Self { a, b, dt_s, a_d, b_d, state: Vector2::zeros() }
    }

    /// State matrix A.
    pub fn a(&self) -> &Matrix2<f64> {
        &self.a
    }

    /// Input vector B.
    pub fn b(&self) -> &Vector2<f64> {
        &self.b
    }

    /// Advances one period with command `height_cmd_m` and returns the new state.
    pub fn step(&mut self, height_cmd_m: f64) -> Vector2<f64> {
        self.state = self.a_d * self.state + self.b_d * height_cmd_m;
        self.state
    }

    /// Advances the state by `dt_s` (s) with the command held and returns it:
    /// [`ReferenceModel::step`] for the period, the exact discretization for
    /// any other step.
    pub fn step_over(&mut self, height_cmd_m: f64, dt_s: f64) -> Vector2<f64> {
        if dt_s == self.dt_s {
            return self.step(height_cmd_m);
        }
        let (a_d, b_d) = discretize(&self.a, &self.b, dt_s);
        self.state = a_d * self.state + b_d * height_cmd_m;
        self.state
    }

    /// Sets the state: height above ground (m) and the second state (m/s).
    pub fn reset(&mut self, state: Vector2<f64>) {
        self.state = state;
    }

    /// The state.
    pub fn state(&self) -> Vector2<f64> {
        self.state
    }

    /// The reference height's derivative at the current state, m/s:
    /// `A[0] x_ref + B[0] h_cmd`, with `height_cmd_m` (m) the command held over
    /// the step that reached this state. Under the zero-order hold the
    /// derivative jumps by `B[0]` times a command step at the sample instant;
    /// this is its value just before the next command, the one belonging to
    /// the state [`step`](Self::step) returned.
    pub fn height_rate_m_s(&self, height_cmd_m: f64) -> f64 {
        (self.a.row(0) * self.state)[0] + self.b[0] * height_cmd_m
    }

    /// The steady height for a constant command, m, from the model's DC gain.
    pub fn steady_height_m(&self, height_cmd_m: f64) -> f64 {
        self.a.try_inverse().map(|inv| -(inv * self.b)[0] * height_cmd_m).unwrap_or(height_cmd_m)
    }
}

/// `A_d = e^(A dt)`, `B_d = A^-1 (A_d - I) B` (zero-order hold; `B dt` if A is singular).
fn discretize(a: &Matrix2<f64>, b: &Vector2<f64>, dt_s: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let a_d = (a * dt_s).exp();
    let b_d = a.try_inverse().map(|inv| inv * (a_d - Matrix2::identity()) * b).unwrap_or(b * dt_s);
    (a_d, b_d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_model_settles_at_its_dc_gain() {
        let a = Matrix2::new(0.0, 1.0, -5.416, -7.027);
        let mut model = ReferenceModel::new(a, Vector2::new(-0.1145, 6.273), 0.005);
        for _ in 0..4000 {
            model.step(0.05);
        }
        // DC gain: x1 = (6.273 - 7.027 * 0.1145) / 5.416 = 1.0096766 per m of command.
        assert!((model.state()[0] - 0.05 * 1.0096766).abs() < 1e-6, "{}", model.state()[0]);
        assert!((model.steady_height_m(0.05) - model.state()[0]).abs() < 1e-7);
        // Settled, the height stands still though the second state does not.
        assert!(model.height_rate_m_s(0.05).abs() < 1e-8);
        assert!((model.state()[1] - 0.1145 * 0.05).abs() < 1e-8);
    }

    #[test]
    fn uneven_steps_reach_the_same_state_as_whole_periods() {
        let a = Matrix2::new(0.0, 1.0, -5.416, -7.027);
        let b = Vector2::new(-0.1145, 6.273);
        let (mut even, mut uneven) = (ReferenceModel::new(a, b, 0.005), ReferenceModel::new(a, b, 0.005));
        for _ in 0..200 {
            even.step(0.03);
            // A pose 1.7 ms into each period splits it in two.
            uneven.step_over(0.03, 0.0017);
            uneven.step_over(0.03, 0.0033);
        }
        assert!((even.state() - uneven.state()).norm() < 1e-12, "{} vs {}", even.state(), uneven.state());
    }

    #[test]
    fn height_rate_is_the_slope_of_the_stepped_height() {
        let a = Matrix2::new(0.0, 1.0, -5.416, -7.027);
        let dt = 1e-5;
        let mut model = ReferenceModel::new(a, Vector2::new(-0.1145, 6.273), dt);
        model.reset(Vector2::new(0.01, 0.02));
        for _ in 0..1000 {
            let before = model.state()[0];
            let after = model.step(0.03)[0];
            let slope = (after - before) / dt;
            // The end-of-step derivative, one half step of curvature from the mean slope.
            assert!((model.height_rate_m_s(0.03) - slope).abs() < 1e-4, "{slope}");
        }
    }
}
