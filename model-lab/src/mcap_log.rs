//! MCAP recordings as flights: flightstack's (written by the recorder
//! process or by `flightstack sim record --format mcap`, one vehicle or a
//! fleet) and ros2 bags ([`crate::ros2_messages`]), compressed (zstd, lz4)
//! or not.
//!
//! A recording holds one JSON message per bus sample on topics
//! `/<vehicle>/<stream>`. The lab reads two streams of the vehicle asked
//! for (or of the only one): `pose` (motion capture: time, position,
//! attitude) gives the samples, and `vehicle-telemetry` (motor PWM commands,
//! battery voltage) is paired with each pose as the newest telemetry stamped
//! at or before it (the commands the vehicle was holding). A pose without
//! tracking, or whose newest telemetry is older than [`MAX_TELEMETRY_AGE_S`],
//! is left out and counted in the flight's notes; the rest is split into
//! segments at gaps as CSV logs are ([`crate::csv_log`]).
//!
//! Every other vehicle of the recording is a neighbour of the flight
//! ([`crate::neighbours`]): its tracked poses, each with the telemetry held
//! then (or without motor commands when none is, and its thrust is then
//! taken as its weight).

use crate::file_io::FileIoError;
use std::collections::BTreeMap;
use std::path::Path;

use ipc_types::{Pose, Stream, VehicleTelemetry};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::csv_log::{into_flight, unit_quaternion, LogError};
use crate::dataset::{Flight, LogSample};
use crate::neighbours::{NeighbourSample, NeighbourTrack};
use crate::ros2_messages;

/// A pose whose newest telemetry is older than this is left out, s.
pub const MAX_TELEMETRY_AGE_S: f64 = 0.1;

/// The messages of one vehicle the lab uses, in file order, with their indices and topics.
#[derive(Default)]
struct VehicleStreams {
    poses: Vec<(usize, String, Pose)>,
    telemetry: Vec<VehicleTelemetry>,
}

/// A pose read: time (s), position (m) and attitude.
struct PoseReading {
    t_s: f64,
    position: Vector3<f64>,
    attitude: UnitQuaternion<f64>,
}

/// Reads the flight of `vehicle` (or of the recording's only vehicle, when
/// `None`) from a flightstack MCAP recording, with every other vehicle of it
/// as a neighbour.
pub fn read_mcap_log(path: &Path, vehicle: Option<&str>) -> Result<Flight, LogError> {
    let bytes = std::fs::read(path).map_err(FileIoError::read(path))?;
    let mut streams = read_streams(path, &bytes)?;
    let recording_error = |reason: String| LogError::Recording { file: path.to_path_buf(), reason };
    let names = || streams.keys().map(String::as_str).collect::<Vec<_>>().join(", ");
    let name = match vehicle {
        Some(name) if streams.contains_key(name) => name.to_string(),
        Some(name) => return Err(recording_error(format!("has no vehicle `{name}` (it holds {})", names()))),
        None if streams.len() > 1 => {
            return Err(recording_error(format!(
                "holds several vehicles ({}): name the one to read (`--vehicle`); the others are its neighbours",
                names()
            )))
        }
        None => streams.keys().next().cloned().unwrap_or_default(),
    };
    let own = streams.remove(&name).unwrap_or_default();
    if own.telemetry.is_empty() && !own.poses.is_empty() {
        let reason = format!("has poses of {name} but no vehicle-telemetry messages, so no motor commands");
        return Err(recording_error(reason));
    }
    let (mut flight_notes, mut neighbours) = (Vec::new(), Vec::new());
    for (neighbour, others) in streams {
        let (track, note) = neighbour_track(path, &neighbour, others)?;
        flight_notes.extend(note);
        neighbours.push(track);
    }
    let mut flight = own_flight(path, own)?;
    flight.notes.extend(flight_notes);
    flight.neighbours = neighbours;
    Ok(flight)
}

/// The flight of the vehicle read: its tracked poses with the telemetry held then.
fn own_flight(path: &Path, streams: VehicleStreams) -> Result<Flight, LogError> {
    let telemetry = sorted(streams.telemetry);
    let (mut untracked, mut stale) = (0usize, 0usize);
    let mut samples = Vec::with_capacity(streams.poses.len());
    for (index, topic, pose) in &streams.poses {
        if pose.tracking_valid == 0 {
            untracked += 1;
            continue;
        }
        let Some(vehicle) = held(&telemetry, pose) else {
            stale += 1;
            continue;
        };
        let reading = read_pose(path, *index, topic, pose)?;
        samples.push(LogSample {
            t_s: reading.t_s,
            position: reading.position,
            attitude: reading.attitude,
            pwm: vehicle.motor_pwm.map(f64::from),
            vbat: battery_v(vehicle),
        });
    }
    let name = path.display();
    let mut notes = Vec::new();
    if untracked > 0 {
        notes.push(format!("{name}: {untracked} pose(s) without tracking were left out"));
    }
    if stale > 0 {
        notes.push(format!(
            "{name}: {stale} pose(s) with no vehicle telemetry in the {MAX_TELEMETRY_AGE_S} s before them were left out"
        ));
    }
    into_flight(path, samples, notes)
}

/// Neighbour `name`'s track: its tracked poses, each with the motor commands
/// and voltage held then when its telemetry has them; a note when some have not.
fn neighbour_track(
    path: &Path,
    name: &str,
    streams: VehicleStreams,
) -> Result<(NeighbourTrack, Option<String>), LogError> {
    let telemetry = sorted(streams.telemetry);
    let mut samples = Vec::with_capacity(streams.poses.len());
    for (index, topic, pose) in streams.poses.iter().filter(|(_, _, p)| p.tracking_valid != 0) {
        let reading = read_pose(path, *index, topic, pose)?;
        let vehicle = held(&telemetry, pose);
        samples.push(NeighbourSample {
            t_s: reading.t_s,
            position: reading.position,
            attitude: reading.attitude,
            pwm: vehicle.map(|v| v.motor_pwm.map(f64::from)),
            vbat: vehicle.and_then(battery_v),
        });
    }
    let weight_only = samples.iter().filter(|s| s.pwm.is_none()).count();
    let note = (weight_only > 0).then(|| {
        format!(
            "{}: {weight_only} pose(s) of neighbour {name} have no vehicle telemetry in the {MAX_TELEMETRY_AGE_S} s \
             before them: its thrust there is taken as its weight",
            path.display()
        )
    });
    Ok((NeighbourTrack::new(name, samples), note))
}

fn sorted(mut telemetry: Vec<VehicleTelemetry>) -> Vec<VehicleTelemetry> {
    telemetry.sort_by_key(|t| t.header.timestamp_ns);
    telemetry
}

/// The newest of `telemetry` (sorted by time) stamped at or before `pose`,
/// if it is at most [`MAX_TELEMETRY_AGE_S`] older.
fn held<'a>(telemetry: &'a [VehicleTelemetry], pose: &Pose) -> Option<&'a VehicleTelemetry> {
    let stamp = pose.header.timestamp_ns;
    let newest = &telemetry[telemetry.partition_point(|t| t.header.timestamp_ns <= stamp).checked_sub(1)?];
    ((stamp - newest.header.timestamp_ns) as f64 * 1e-9 <= MAX_TELEMETRY_AGE_S).then_some(newest)
}

fn battery_v(telemetry: &VehicleTelemetry) -> Option<f64> {
    let vbat = f64::from(telemetry.battery_v);
    (vbat.is_finite() && vbat > 0.0).then_some(vbat)
}

/// The time, position and attitude of message `index`'s `pose` on `topic`;
/// a non-finite field or a zero quaternion is an error naming the message.
fn read_pose(path: &Path, index: usize, topic: &str, pose: &Pose) -> Result<PoseReading, LogError> {
    let bad = |reason: String| LogError::Message { file: path.to_path_buf(), index, topic: topic.to_string(), reason };
    if let Some(field) = non_finite(pose) {
        return Err(bad(format!("{field} is not finite")));
    }
    let [w, x, y, z] = pose.orientation_wxyz;
    let attitude = unit_quaternion(Quaternion::new(w, x, y, z)).map_err(|r| bad(format!("orientation_wxyz: {r}")))?;
    Ok(PoseReading { t_s: pose.header.timestamp_ns as f64 * 1e-9, position: Vector3::from(pose.position_m), attitude })
}

/// The first non-finite field of `pose`, by name.
fn non_finite(pose: &Pose) -> Option<&'static str> {
    if pose.position_m.iter().any(|v| !v.is_finite()) {
        Some("position_m")
    } else if pose.orientation_wxyz.iter().any(|v| !v.is_finite()) {
        Some("orientation_wxyz")
    } else {
        None
    }
}

/// Every vehicle's poses and telemetry in the recording, by vehicle name.
fn read_streams(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, VehicleStreams>, LogError> {
    let unreadable = |e: mcap::McapError| LogError::Recording {
        file: path.to_path_buf(),
        reason: format!("not a readable MCAP recording: {e}"),
    };
    let mut streams = BTreeMap::new();
    for (index, message) in mcap::MessageStream::new(bytes).map_err(unreadable)?.enumerate() {
        let message = message.map_err(unreadable)?;
        let topic = &message.channel.topic;
        if message.channel.message_encoding == "cdr" {
            read_ros2_message(&mut streams, path, index, &message)?;
            continue;
        }
        let Some((vehicle, suffix)) = topic.strip_prefix('/').and_then(|t| t.rsplit_once('/')) else { continue };
        let bad = |e: serde_json::Error| LogError::Message {
            file: path.to_path_buf(),
            index,
            topic: topic.clone(),
            reason: format!("not a {suffix} sample: {e}"),
        };
        if suffix == Stream::Pose.suffix() {
            let pose = serde_json::from_slice(&message.data).map_err(bad)?;
            of(&mut streams, vehicle).poses.push((index, topic.clone(), pose));
        } else if suffix == Stream::VehicleTelemetry.suffix() {
            of(&mut streams, vehicle).telemetry.push(serde_json::from_slice(&message.data).map_err(bad)?);
        }
    }
    Ok(streams)
}

/// `vehicle`'s streams, new ones empty.
fn of<'a>(streams: &'a mut BTreeMap<String, VehicleStreams>, vehicle: &str) -> &'a mut VehicleStreams {
    streams.entry(vehicle.to_string()).or_default()
}

/// Books a ros2 bag's message: a pose or a Crazyswarm2 log block (see
/// [`crate::ros2_messages`]); other messages are skipped. The vehicle is the
/// topic's first name (`/cf1/pose`: `cf1`).
fn read_ros2_message(
    streams: &mut BTreeMap<String, VehicleStreams>,
    path: &Path,
    index: usize,
    message: &mcap::Message,
) -> Result<(), LogError> {
    let topic = &message.channel.topic;
    let bad = |reason: String| LogError::Message { file: path.to_path_buf(), index, topic: topic.clone(), reason };
    let vehicle = topic.trim_start_matches('/').split('/').next().unwrap_or_default();
    match message.channel.schema.as_ref().map(|s| s.name.as_str()) {
        Some(ros2_messages::POSE_STAMPED) => {
            let pose = ros2_messages::pose_from_cdr(&message.data).map_err(bad)?;
            of(streams, vehicle).poses.push((index, topic.clone(), pose));
        }
        Some(ros2_messages::LOG_DATA_GENERIC) => {
            of(streams, vehicle).telemetry.push(ros2_messages::telemetry_from_cdr(&message.data).map_err(bad)?);
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use ipc_types::SampleHeader;

    use super::*;
    use crate::test_files::TestDir;

    /// Writes `messages` (topic, JSON) into an MCAP file at `path`.
    fn write_mcap(path: &Path, messages: &[(&str, Vec<u8>)]) {
        let mut writer =
            mcap::WriteOptions::new().compression(None).profile("").create(std::io::Cursor::new(Vec::new())).unwrap();
        let schema = writer.add_schema("test", "jsonschema", b"{}").unwrap();
        let mut channels = BTreeMap::new();
        for (i, (topic, data)) in messages.iter().enumerate() {
            let channel = *channels
                .entry(*topic)
                .or_insert_with(|| writer.add_channel(schema, topic, "json", &BTreeMap::new()).unwrap());
            let header =
                mcap::records::MessageHeader { channel_id: channel, sequence: i as u32, log_time: 0, publish_time: 0 };
            writer.write_to_known_channel(&header, data).unwrap();
        }
        writer.finish().unwrap();
        std::fs::write(path, writer.into_inner().into_inner()).unwrap();
    }

    fn pose(ms: u64, z: f64, tracked: bool) -> Vec<u8> {
        let pose =
            Pose::new(SampleHeader::new(ms * 1_000_000, ms), [0.0, 0.0, z], [2.0, 0.0, 0.0, 0.0], 1, tracked, 0.005);
        serde_json::to_vec(&pose).unwrap()
    }

    fn telemetry(ms: u64, pwm: u16) -> Vec<u8> {
        let t = VehicleTelemetry {
            header: SampleHeader::new(ms * 1_000_000, ms),
            battery_v: 3.9,
            motor_pwm: [pwm; 4],
            ..Default::default()
        };
        serde_json::to_vec(&t).unwrap()
    }

    #[test]
    fn poses_pair_with_the_telemetry_held_at_their_time() {
        let dir = TestDir::new("mcap-read");
        let path = dir.path("rec.mcap");
        let messages = [
            ("/cf1/pose", pose(0, 0.10, true)),
            ("/cf1/vehicle-telemetry", telemetry(5, 40000)),
            ("/cf1/pose", pose(10, 0.11, true)),
            ("/cf1/pose/foxglove", b"{}".to_vec()),
            ("/cf1/pose", pose(20, 0.12, false)),
            ("/cf1/vehicle-telemetry", telemetry(25, 41000)),
            ("/cf1/pose", pose(30, 0.13, true)),
            ("/cf1/pose", pose(200, 0.14, true)),
        ];
        write_mcap(&path, &messages);
        let flight = read_mcap_log(&path, None).unwrap();
        let samples: Vec<_> = flight.segments.iter().flat_map(|s| &s.samples).collect();
        assert_eq!(samples.len(), 2, "{flight:?}");
        assert_eq!((samples[0].t_s, samples[0].pwm[0], samples[0].vbat), (0.01, 40000.0, Some(3.9f32 as f64)));
        assert_eq!((samples[1].position.z, samples[1].pwm[3]), (0.13, 41000.0));
        assert_eq!(samples[1].attitude.quaternion().w, 1.0, "normalized");
        assert!(flight.notes.iter().any(|n| n.contains("1 pose(s) without tracking")), "{:?}", flight.notes);
        assert!(flight.notes.iter().any(|n| n.contains("2 pose(s) with no vehicle telemetry")), "{:?}", flight.notes);
    }

    #[test]
    fn a_fleet_recording_reads_the_vehicle_asked_for_with_every_other_as_a_neighbour() {
        let dir = TestDir::new("mcap-fleet");
        let path = dir.path("fleet.mcap");
        let mut messages = Vec::new();
        for ms in (0..100).step_by(10) {
            messages.push(("/cf1/vehicle-telemetry", telemetry(ms, 40000)));
            messages.push(("/cf1/pose", pose(ms, 0.8, true)));
            messages.push(("/cf2/vehicle-telemetry", telemetry(ms, 41000)));
            messages.push(("/cf2/pose", pose(ms, 0.4, true)));
            // cf3 has no telemetry: its thrust will be its weight.
            messages.push(("/cf3/pose", pose(ms, 1.0, ms != 50)));
        }
        write_mcap(&path, &messages);
        let flight = read_mcap_log(&path, Some("cf2")).unwrap();
        assert_eq!(flight.len(), 10);
        assert!(flight.segments[0].samples.iter().all(|s| s.position.z == 0.4 && s.pwm == [41000.0; 4]));
        let names: Vec<&str> = flight.neighbours.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names, ["cf1", "cf3"]);
        let cf1 = flight.neighbours[0].at(0.045).unwrap();
        assert_eq!((cf1.position.z, cf1.pwm, cf1.vbat), (0.8, Some([40000.0; 4]), Some(3.9f32 as f64)));
        assert_eq!(flight.neighbours[1].samples().len(), 9, "the untracked pose left out");
        assert_eq!(flight.neighbours[1].at(0.045).unwrap().pwm, None);
        assert!(
            flight.notes.iter().any(|n| n.contains("9 pose(s) of neighbour cf3") && n.contains("weight")),
            "{:?}",
            flight.notes
        );
        let err = read_mcap_log(&path, Some("cf9")).unwrap_err().to_string();
        assert!(err.contains("fleet.mcap: has no vehicle `cf9` (it holds cf1, cf2, cf3)"), "{err}");
        let err = read_mcap_log(&path, None).unwrap_err().to_string();
        assert!(err.contains("holds several vehicles (cf1, cf2, cf3)") && err.contains("--vehicle"), "{err}");
        let err = read_mcap_log(&path, Some("cf3")).unwrap_err().to_string();
        assert!(err.contains("poses of cf3 but no vehicle-telemetry"), "{err}");
    }

    #[test]
    fn ros2_bags_written_by_the_python_mcap_read_compressed_with_zstd_and_lz4() {
        // model-lab/tests/fixtures/ros2/write_bags.py wrote them from flight.csv
        // with mcap-ros2-support: PoseStamped at every row, a Crazyswarm2 log
        // block (m1..m4, vbat) at every second, ROS time 100 s ahead.
        let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ros2");
        let csv = crate::csv_log::read_csv_log(&fixtures.join("flight.csv"), None).unwrap();
        let rows: Vec<&LogSample> = csv.segments.iter().flat_map(|s| &s.samples).collect();
        for bag in ["flight.zstd.mcap", "flight.lz4.mcap"] {
            let flight = read_mcap_log(&fixtures.join(bag), None).unwrap();
            let samples: Vec<&LogSample> = flight.segments.iter().flat_map(|s| &s.samples).collect();
            assert_eq!(samples.len(), rows.len(), "{bag}: every pose paired with a log block");
            for (i, (got, want)) in samples.iter().zip(&rows).enumerate() {
                assert!((got.t_s - 100.0 - want.t_s).abs() < 1e-6, "{bag} row {i}: t {} vs {}", got.t_s, want.t_s);
                assert!((got.position - want.position).norm() < 1e-12, "{bag} row {i}");
                assert!(got.attitude.angle_to(&want.attitude) < 1e-6, "{bag} row {i}");
                // The log block of row i, or of row i - 1 for odd rows (held).
                assert_eq!(got.pwm, rows[i - i % 2].pwm, "{bag} row {i}");
                let vbat = rows[i - i % 2].vbat.unwrap();
                assert!((got.vbat.unwrap() - vbat).abs() < 1e-6, "{bag} row {i}: vbat");
            }
        }
    }

    #[test]
    fn bad_recordings_name_the_file_and_message() {
        let dir = TestDir::new("mcap-bad");
        let read = |name: &str, messages: &[(&str, Vec<u8>)]| {
            let path = dir.path(name);
            write_mcap(&path, messages);
            read_mcap_log(&path, None).unwrap_err().to_string()
        };
        let err = read("two.mcap", &[("/cf1/pose", pose(0, 0.1, true)), ("/cf2/pose", pose(0, 0.1, true))]);
        assert!(err.contains("two.mcap: holds several vehicles (cf1, cf2)"), "{err}");
        let err =
            read("bad.mcap", &[("/cf1/vehicle-telemetry", telemetry(0, 1)), ("/cf1/pose", b"{\"x\": 1}".to_vec())]);
        assert!(err.contains("bad.mcap: message 1 on `/cf1/pose`: not a pose sample"), "{err}");
        let zero = Pose::new(SampleHeader::new(1, 0), [0.0; 3], [0.0; 4], 1, true, 0.0);
        let err = read(
            "zero.mcap",
            &[("/cf1/vehicle-telemetry", telemetry(0, 1)), ("/cf1/pose", serde_json::to_vec(&zero).unwrap())],
        );
        assert!(err.contains("message 1 on `/cf1/pose`: orientation_wxyz: the quaternion"), "{err}");
        let err = read("no-telemetry.mcap", &[("/cf1/pose", pose(0, 0.1, true))]);
        assert!(err.contains("no vehicle-telemetry messages"), "{err}");
        std::fs::write(dir.path("text.mcap"), "not mcap").unwrap();
        let err = read_mcap_log(&dir.path("text.mcap"), None).unwrap_err().to_string();
        assert!(err.contains("text.mcap: not a readable MCAP recording"), "{err}");
    }
}
