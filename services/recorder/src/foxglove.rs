//! Poses as `foxglove.PoseInFrame` (JSON encoding), so Foxglove's 3D panel
//! shows the vehicle in the `world` frame.

use ipc_types::Pose;
use serde_json::{json, Value};

/// The schema name Foxglove recognizes.
pub const POSE_IN_FRAME: &str = "foxglove.PoseInFrame";

/// Frame id of the world ENU frame.
pub const WORLD_FRAME: &str = "world";

/// The JSON schema of `foxglove.PoseInFrame`.
pub fn pose_in_frame_schema() -> Value {
    let number = json!({ "type": "number" });
    let vector = |keys: &[&str]| {
        let properties: serde_json::Map<String, Value> = keys.iter().map(|k| (k.to_string(), number.clone())).collect();
        json!({ "type": "object", "properties": properties })
    };
    json!({
        "title": POSE_IN_FRAME,
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } }
            },
            "frame_id": { "type": "string" },
            "pose": {
                "type": "object",
                "properties": { "position": vector(&["x", "y", "z"]), "orientation": vector(&["x", "y", "z", "w"]) }
            }
        }
    })
}

/// `pose` as a `foxglove.PoseInFrame` message in the world frame.
pub fn pose_in_frame(pose: &Pose) -> Value {
    let t = pose.header.timestamp_ns;
    let [x, y, z] = pose.position_m;
    let [qw, qx, qy, qz] = pose.orientation_wxyz;
    json!({
        "timestamp": { "sec": t / 1_000_000_000, "nsec": t % 1_000_000_000 },
        "frame_id": WORLD_FRAME,
        "pose": { "position": { "x": x, "y": y, "z": z }, "orientation": { "x": qx, "y": qy, "z": qz, "w": qw } }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::SampleHeader;

    #[test]
    fn a_pose_becomes_a_pose_in_frame() {
        let pose = Pose::new(SampleHeader::new(3_000_000_007, 0), [1.0, 2.0, 3.0], [0.5, 0.5, 0.5, 0.5], 1, true, 0.0);
        let m = pose_in_frame(&pose);
        assert_eq!(m["timestamp"]["sec"], 3);
        assert_eq!(m["timestamp"]["nsec"], 7);
        assert_eq!(m["pose"]["position"]["z"], 3.0);
        assert_eq!(m["pose"]["orientation"]["w"], 0.5);
        assert_eq!(m["frame_id"], "world");
    }
}
