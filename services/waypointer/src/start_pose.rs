//! Where a mission starts: the mean of the first tracked poses of the
//! resting vehicle. One motion-capture sample is off by its noise (a few
//! tenths of a millimetre in the simulator), and the mission's ground height
//! comes from it: every commanded height, and where a landing aims, would
//! carry that error for the whole flight.

use crate::StartPose;

/// Poses averaged before the mission starts (0.5 s at Motive's 120 Hz).
pub const START_POSES: usize = 60;

/// The running mean of the resting vehicle's poses.
#[derive(Debug, Clone, Copy, Default)]
pub struct StartPoseEstimate {
    count: usize,
    position_sum_m: [f64; 3],
    /// Sum of the headings as unit vectors (cos, sin), so ±π averages to π.
    heading_sum: [f64; 2],
}

impl StartPoseEstimate {
    /// Adds one tracked pose: `position_m` world ENU, m; `yaw_rad` about world z.
    pub fn add(&mut self, position_m: [f64; 3], yaw_rad: f64) {
        self.count += 1;
        for (sum, p) in self.position_sum_m.iter_mut().zip(position_m) {
            *sum += p;
        }
        self.heading_sum[0] += yaw_rad.cos();
        self.heading_sum[1] += yaw_rad.sin();
    }

    /// How many poses went in.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The mean pose as the mission's start, `None` before the first pose.
    pub fn estimate(&self) -> Option<StartPose> {
        if self.count == 0 {
            return None;
        }
        let [x_m, y_m, ground_z_m] = self.position_sum_m.map(|s| s / self.count as f64);
        Some(StartPose { x_m, y_m, yaw_rad: self.heading_sum[1].atan2(self.heading_sum[0]), ground_z_m })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_is_the_mean_pose_and_headings_average_across_pi() {
        let mut start = StartPoseEstimate::default();
        assert!(start.estimate().is_none());
        start.add([1.0, 2.0, 0.0150], 3.1);
        start.add([1.2, 2.2, 0.0152], -3.1);
        let pose = start.estimate().unwrap();
        assert_eq!(start.count(), 2);
        assert!((pose.x_m - 1.1).abs() < 1e-12 && (pose.y_m - 2.1).abs() < 1e-12);
        assert!((pose.ground_z_m - 0.0151).abs() < 1e-12);
        assert!((pose.yaw_rad.abs() - std::f64::consts::PI).abs() < 1e-9, "{}", pose.yaw_rad);
    }
}
