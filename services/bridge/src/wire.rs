//! A sample on Zenoh: key expression `flightstack/<vehicle>/<stream>`, the
//! payload's repr(C) bytes ([`recorder::AnySample::to_bytes`]) and an
//! encoding naming its type, `application/octet-stream;flightstack.Pose`, as
//! docs/file-formats.md ("Zenoh bridge") describes; a test here holds that
//! page and tests/zenoh/subscribe_poses.py to the code.

use ipc_types::Stream;
use recorder::AnySample;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;

use crate::Route;

/// The first chunk of every key expression the bridge uses.
pub const KEY_PREFIX: &str = "flightstack";

/// The key expression of `route`, e.g. `flightstack/cf1/pose`.
pub fn key_expr(route: &Route) -> String {
    format!("{KEY_PREFIX}/{route}")
}

/// The encoding of `stream`'s samples: raw bytes, the schema naming the
/// payload type, e.g. `application/octet-stream;flightstack.Pose`.
pub fn encoding(stream: Stream) -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(AnySample::type_name(stream))
}

/// What Zenoh does with a sample its link cannot take now: events are
/// commands, lossless on the bus, so they wait; state streams drop it, a
/// newer one follows.
pub fn congestion_control(stream: Stream) -> CongestionControl {
    if stream == Stream::Events {
        CongestionControl::Block
    } else {
        CongestionControl::Drop
    }
}

#[cfg(test)]
mod tests {
    use std::mem::offset_of;
    use std::path::Path;

    use ipc_types::Pose;

    use super::*;

    fn repo_file(path: &str) -> String {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path);
        std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
    }

    #[test]
    fn keys_and_encodings_name_the_vehicle_stream_and_type() {
        let route = Route::parse("cf1/controller-telemetry").unwrap();
        assert_eq!(key_expr(&route), "flightstack/cf1/controller-telemetry");
        assert_eq!(encoding(Stream::Pose).to_string(), "application/octet-stream;flightstack.Pose");
        assert_eq!(congestion_control(Stream::Events), CongestionControl::Block);
        assert_eq!(congestion_control(Stream::Pose), CongestionControl::Drop);
    }

    /// The layout docs/file-formats.md gives: every stream's size and
    /// `struct` format, and the pose's fields at the compiler's offsets.
    #[test]
    fn the_documented_layout_is_the_payloads() {
        let mut rows: Vec<String> = Stream::all()
            .iter()
            .map(|&stream| {
                let (name, size) = (AnySample::type_name(stream), AnySample::size_of(stream));
                format!("| `{}` | `{name}` | {size} | `{}` |", stream.suffix(), AnySample::struct_format(stream))
            })
            .collect();
        let pose_fields = [
            (offset_of!(Pose, header.timestamp_ns), "header.timestamp_ns", "u64 `Q`"),
            (offset_of!(Pose, header.sequence), "header.sequence", "u64 `Q`"),
            (offset_of!(Pose, position_m), "position_m", "3 × f64 `3d`"),
            (offset_of!(Pose, orientation_wxyz), "orientation_wxyz", "4 × f64 `4d`"),
            (offset_of!(Pose, latency_s), "latency_s", "f32 `f`"),
            (offset_of!(Pose, rigid_body_id), "rigid_body_id", "i32 `i`"),
            (offset_of!(Pose, tracking_valid), "tracking_valid", "u8 `B`"),
        ];
        rows.extend(pose_fields.map(|(offset, field, kind)| format!("| {offset} | `{field}` | {kind} |")));
        let padding = size_of::<Pose>() - offset_of!(Pose, tracking_valid) - 1;
        rows.push(format!("| {} | padding | {padding} bytes `{padding}x` |", offset_of!(Pose, tracking_valid) + 1));
        let doc = repo_file("docs/file-formats.md");
        let missing: Vec<&str> = rows.iter().map(String::as_str).filter(|row| !doc.contains(row)).collect();
        assert!(missing.is_empty(), "docs/file-formats.md lacks the rows\n{}", missing.join("\n"));
        let script = repo_file("tests/zenoh/subscribe_poses.py");
        let format = format!("\"{}\"", AnySample::struct_format(Stream::Pose));
        assert!(script.contains(&format), "tests/zenoh/subscribe_poses.py does not decode poses as {format}");
    }
}
