//! The continuous Lyapunov equation P A + A^T P = -Q for a 2x2 A, solved at
//! start-up through its Kronecker form (no well-kept crate solves it on
//! nalgebra types; a 4x4 linear solve is all it takes).

use nalgebra::{Matrix2, Matrix4, Vector4};

/// P (symmetric) of P A + A^T P = -Q, or `None` when A has eigenvalues that
/// make the equation singular (`lambda_i + lambda_j = 0`).
pub fn solve_lyapunov(a: &Matrix2<f64>, q: &Matrix2<f64>) -> Option<Matrix2<f64>> {
    // vec(P A + A^T P) = (A^T (x) I + I (x) A^T) vec(P), column-major vec.
    let i = Matrix2::identity();
    let at = a.transpose();
    let k: Matrix4<f64> = at.kronecker(&i) + i.kronecker(&at);
    let rhs = -Vector4::new(q[(0, 0)], q[(1, 0)], q[(0, 1)], q[(1, 1)]);
    let p = k.lu().solve(&rhs)?;
    let p = Matrix2::new(p[0], p[2], p[1], p[3]);
    Some((p + p.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_the_thesis_reference_model_equation() {
        let a = Matrix2::new(0.0, 1.0, -5.416, -7.027);
        let q = Matrix2::new(100.0, 0.0, 0.0, 1.0);
        let p = solve_lyapunov(&a, &q).unwrap();
        assert!((p * a + a.transpose() * p + q).norm() < 1e-10);
        assert!(p.symmetric_eigenvalues().iter().all(|&e| e > 0.0), "{p}");
    }
}
