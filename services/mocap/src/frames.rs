//! Motive's frame (Y up, right-handed) to the bus frame (world ENU): the one
//! conversion, x_enu = x_motive, y_enu = -z_motive, z_enu = y_motive.

/// Position, m, Motive frame to world ENU.
pub fn position_to_enu(p: [f32; 3]) -> [f64; 3] {
    [f64::from(p[0]), -f64::from(p[2]), f64::from(p[1])]
}

/// Orientation x, y, z, w (body to Motive frame) to w, x, y, z (body to
/// world ENU), normalized; `None` when it is not a usable rotation (zero
/// length or non-finite).
pub fn orientation_to_enu(q: [f32; 4]) -> Option<[f64; 4]> {
    let [x, y, z, w] = q.map(f64::from);
    let rotated = [w, x, -z, y];
    let norm = rotated.iter().map(|v| v * v).sum::<f64>().sqrt();
    (norm.is_finite() && norm > 1e-6).then(|| rotated.map(|v| v / norm))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_is_up_and_north_is_minus_z() {
        assert_eq!(position_to_enu([1.0, 2.0, 3.0]), [1.0, -3.0, 2.0]);
    }

    #[test]
    fn a_yaw_about_motive_y_is_a_yaw_about_enu_z() {
        let half = 0.25f32; // rotation by 0.5 rad about Motive's up axis
        let q = orientation_to_enu([0.0, half.sin(), 0.0, half.cos()]).unwrap();
        let yaw = (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
        assert!((yaw - 0.5).abs() < 1e-6, "{yaw}");
        assert_eq!(orientation_to_enu([0.0; 4]), None);
        assert_eq!(orientation_to_enu([f32::NAN, 0.0, 0.0, 1.0]), None);
    }
}
