//! Samples of every stream into one MCAP file: one channel per vehicle and
//! stream (`/<vehicle>/<stream>`, JSON messages, `jsonschema` schemas named
//! `flightstack.<Payload>`) plus `/<vehicle>/pose/foxglove` as
//! `foxglove.PoseInFrame`. Chunks are closed and flushed every
//! [`FLUSH_PERIOD`], so a recorder killed without warning leaves a file
//! whose closed chunks read back (without the summary at the end).

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::time::{Duration, Instant};

use anyhow::Context;
use ipc_types::Stream;

use crate::foxglove::{pose_in_frame, pose_in_frame_schema, POSE_IN_FRAME};
use crate::schema::json_schema;
use crate::AnySample;

/// How often the open chunk is closed and written out.
pub const FLUSH_PERIOD: Duration = Duration::from_secs(1);

/// Suffix of the Foxglove pose topic, after `/<vehicle>/pose`.
const FOXGLOVE_SUFFIX: &str = "/foxglove";

/// Writes bus samples into an MCAP file.
pub struct McapRecorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, (u16, u32)>,
    last_flush: Instant,
    messages: u64,
}

impl<W: Write + Seek> McapRecorder<W> {
    /// Starts an MCAP file on `out`.
    pub fn new(out: W) -> anyhow::Result<Self> {
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("flightstack-recorder ", env!("CARGO_PKG_VERSION")))
            .create(out)
            .context("start the MCAP file")?;
        Ok(Self { writer, schemas: HashMap::new(), channels: HashMap::new(), last_flush: Instant::now(), messages: 0 })
    }

    /// Writes `sample` of `vehicle`'s stream, received at `log_time_ns`
    /// (ns, CLOCK_MONOTONIC); its own timestamp becomes the publish time.
    /// Poses are also written as `foxglove.PoseInFrame`.
    pub fn write(&mut self, vehicle: &str, sample: &AnySample, log_time_ns: u64) -> anyhow::Result<()> {
        let stream = sample.stream();
        let topic = format!("/{vehicle}/{}", stream.suffix());
        let schema = AnySample::type_name(stream);
        let publish_time = sample.header().timestamp_ns;
        let data = serde_json::to_vec(&sample.to_json())?;
        self.write_json(&topic, vehicle, stream, schema, || json_schema(stream), &data, log_time_ns, publish_time)?;
        if let AnySample::Pose(pose) = sample {
            let topic = format!("{topic}{FOXGLOVE_SUFFIX}");
            let data = serde_json::to_vec(&pose_in_frame(pose))?;
            self.write_json(
                &topic,
                vehicle,
                stream,
                POSE_IN_FRAME,
                pose_in_frame_schema,
                &data,
                log_time_ns,
                publish_time,
            )?;
        }
        if self.last_flush.elapsed() >= FLUSH_PERIOD {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and flushes it to the file.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.writer.flush().context("flush the MCAP file")?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Messages written so far (Foxglove poses included).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and the footer; the file is complete.
    pub fn finish(mut self) -> anyhow::Result<W> {
        self.writer.finish().context("finish the MCAP file")?;
        Ok(self.writer.into_inner())
    }

    #[allow(clippy::too_many_arguments)] // one message's every field, used by `write` only
    fn write_json(
        &mut self,
        topic: &str,
        vehicle: &str,
        stream: Stream,
        schema_name: &'static str,
        schema: impl FnOnce() -> serde_json::Value,
        data: &[u8],
        log_time: u64,
        publish_time: u64,
    ) -> anyhow::Result<()> {
        let (channel_id, sequence) = match self.channels.get(topic) {
            Some(&channel) => channel,
            None => {
                let schema_id = match self.schemas.get(schema_name) {
                    Some(&id) => id,
                    None => {
                        let bytes = serde_json::to_vec(&schema())?;
                        let id = self.writer.add_schema(schema_name, "jsonschema", &bytes)?;
                        self.schemas.insert(schema_name, id);
                        id
                    }
                };
                let metadata = BTreeMap::from([
                    ("vehicle".to_owned(), vehicle.to_owned()),
                    ("stream".to_owned(), stream.suffix().to_owned()),
                ]);
                (self.writer.add_channel(schema_id, topic, "json", &metadata)?, 0)
            }
        };
        let header = mcap::records::MessageHeader { channel_id, sequence, log_time, publish_time };
        self.writer.write_to_known_channel(&header, data).with_context(|| format!("write {topic}"))?;
        self.channels.insert(topic.to_owned(), (channel_id, sequence.wrapping_add(1)));
        self.messages += 1;
        Ok(())
    }
}

/// The stream a recorded topic `/<vehicle>/<stream>` carries, with its
/// vehicle; `None` for the Foxglove copies and foreign topics.
pub fn topic_stream(topic: &str) -> Option<(&str, Stream)> {
    crate::parse_stream_name(topic.strip_prefix('/')?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{Pose, SampleHeader};

    #[test]
    fn a_recording_reads_back_with_schemas_and_foxglove_poses() {
        let mut rec = McapRecorder::new(std::io::Cursor::new(Vec::new())).unwrap();
        for i in 0..10u64 {
            let pose =
                Pose::new(SampleHeader::new(i * 1000, i), [0.0, 0.0, i as f64], [1.0, 0.0, 0.0, 0.0], 1, true, 0.0);
            rec.write("cf1", &AnySample::Pose(pose), i * 1000 + 5).unwrap();
        }
        let bytes = rec.finish().unwrap().into_inner();
        let mut topics: BTreeMap<String, u32> = BTreeMap::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            let schema = message.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "jsonschema");
            if let Some((vehicle, stream)) = topic_stream(&message.channel.topic) {
                assert_eq!((vehicle, stream), ("cf1", Stream::Pose));
                let AnySample::Pose(pose) = AnySample::from_json(stream, &message.data).unwrap() else { panic!() };
                assert_eq!(pose.header.timestamp_ns, message.publish_time);
            } else {
                assert_eq!(schema.name, POSE_IN_FRAME);
            }
            *topics.entry(message.channel.topic.clone()).or_default() += 1;
        }
        assert_eq!(topics, BTreeMap::from([("/cf1/pose".into(), 10), ("/cf1/pose/foxglove".into(), 10)]));
    }
}
