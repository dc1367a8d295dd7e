//! `mocap`: connects to OptiTrack Motive's command port (NAT_CONNECT, and
//! SERVERINFO names the NatNet version and camera clock; keep-alives every
//! second), receives its NatNet frames over UDP (unicast or multicast) from
//! the configured server only, converts Motive's Y-up frame to world ENU,
//! marks untracked bodies, and publishes `<vehicle>/pose` for every vehicle
//! it serves (`--body VEHICLE=ID`, one process for the whole stream: Motive
//! sends every rigid body in each frame, and unicast streams to one client
//! port). A pinned version skips the handshake, for a server that cannot
//! answer one. If `launch` dies (SIGHUP) it serves poses on until the link
//! process has left the bus: the onboard land flies on them.

use std::io::ErrorKind;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::{Duration, Instant};

use crate::bodies::{check_distinct, BodyAssignment};
use crate::handshake::{self, HANDSHAKE_TIMEOUT};
use crate::{decode_frame, socket, BodyObservation};
use anyhow::Context;
use clap::Parser;
use ipc_types::{
    link_alive, monotonic_now_ns, node_with_prefix, open_publisher, BusNode, Pose, ProcessState, SampleHeader,
    StreamPublisher,
};

/// Command line of the `mocap` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// A vehicle and Motive's streaming id of its rigid body, VEHICLE=ID;
    /// repeat it for every vehicle of the stream.
    #[arg(long = "body", value_name = "VEHICLE=ID", default_value = "cf1=1")]
    bodies: Vec<BodyAssignment>,
    /// Local address and port the NatNet data arrives on.
    #[arg(long, default_value = "0.0.0.0:1511")]
    listen: SocketAddr,
    /// Multicast group to join (Motive's default is 239.255.42.99); unicast without it.
    #[arg(long)]
    multicast: Option<Ipv4Addr>,
    /// Local interface for the multicast group.
    #[arg(long, default_value = "0.0.0.0")]
    interface: Ipv4Addr,
    /// Address of the Motive server; datagrams from any other source are ignored.
    #[arg(long, default_value = "127.0.0.1")]
    server: IpAddr,
    /// Motive's command port on the server (Settings > Streaming: Command Port).
    #[arg(long, default_value_t = 1510)]
    command_port: u16,
    /// Pins the NatNet version the server streams (major.minor: 3.0, 3.1,
    /// 4.0, 4.1) and skips the handshake, for a server that cannot answer
    /// one; without it, SERVERINFO says.
    #[arg(long)]
    natnet_version: Option<String>,
    /// Pins the server's camera clock, ticks per second (for the latency);
    /// without it, SERVERINFO's, or 1 GHz with a pinned version.
    #[arg(long)]
    clock_hz: Option<f64>,
    /// A frame captured longer ago than this when it is read (Motive's
    /// latency plus the time since the kernel received it, ms) is dropped
    /// and counted, never published: after a stall the queued frames are
    /// old. The default is the controller's pose timeout.
    #[arg(long, default_value_t = 100.0, value_parser = positive_ms)]
    max_age_ms: f64,
}

/// A `--max-age-ms` value: finite and above 0.
fn positive_ms(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(ms) if ms.is_finite() && ms > 0.0 => Ok(ms),
        _ => Err(format!("{text:?} is not a number of milliseconds above 0")),
    }
}

/// Whether a frame captured at `captured_ns` is older than `max_age_ns` at
/// `now_ns` (ns, CLOCK_MONOTONIC).
fn too_old(captured_ns: u64, now_ns: u64, max_age_ns: u64) -> bool {
    now_ns.saturating_sub(captured_ns) > max_age_ns
}

/// Runs the `mocap` process: its command line from this process's
/// arguments, until SIGINT/SIGTERM.
pub fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::realtime::apply_from_env();
    runtime::shutdown::install();
    let args = Args::parse();
    check_distinct(&args.bodies).map_err(anyhow::Error::msg)?;
    let (version, clock_hz, mut session) = match &args.natnet_version {
        Some(pinned) => (parse_version(pinned)?, args.clock_hz.unwrap_or(1e9), None),
        None => {
            let IpAddr::V4(server) = args.server else {
                anyhow::bail!("--server {}: the NatNet handshake needs an IPv4 address", args.server)
            };
            let command = SocketAddrV4::new(server, args.command_port);
            let (session, negotiated) = handshake::connect(args.interface, command, HANDSHAKE_TIMEOUT)?;
            let clock_hz = args.clock_hz.unwrap_or(negotiated.clock_hz as f64);
            // A line `flightstack launch` puts in its summary.
            println!(
                "SUMMARY: NatNet {} from {} {} at {command}, camera clock {clock_hz} Hz",
                negotiated.version, negotiated.application, negotiated.server_version
            );
            (negotiated.version, clock_hz, Some(session))
        }
    };
    let node = node_with_prefix("mocap", None)?;
    let mut outputs =
        args.bodies.iter().map(|body| VehicleOutput::open(&node, body)).collect::<anyhow::Result<Vec<_>>>()?;
    let socket = socket::open(args.listen, args.multicast, args.interface)
        .with_context(|| format!("open the NatNet socket on {}", args.listen))?;
    let served: Vec<String> = args.bodies.iter().map(|b| format!("{}={}", b.vehicle, b.rigid_body_id)).collect();
    tracing::info!(listen = %args.listen, server = %args.server, bodies = served.join(" "), "receiving NatNet");

    let mut buf = vec![0u8; 65_536];
    let mut window = (Instant::now(), 0u32, 0.0f64);
    let (mut ignored, mut stale) = (0u64, 0u64);
    let max_age_ns = (args.max_age_ms * 1e6) as u64;
    // Its launcher died: the onboard land needs the poses the radio forwards,
    // so mocap serves them until the link has left the bus (looked up once a second).
    let (mut orphan, mut link_gone, mut looked) = (runtime::shutdown::OrphanStop::default(), false, Instant::now());
    while !runtime::shutdown::requested() && !orphan.due(link_gone) {
        if runtime::shutdown::orphaned() && looked.elapsed() >= Duration::from_secs(1) {
            looked = Instant::now();
            link_gone = !link_alive(&node).unwrap_or(false);
        }
        // Every datagram and every receive timeout: a silent server is no hung process.
        for output in &mut outputs {
            output.heartbeat.beat(ProcessState::Running);
        }
        if let Some(session) = session.as_mut() {
            session.keep_alive(Instant::now());
        }
        let socket::Datagram { len, from, arrived_ns } = match socket::receive(&socket, &mut buf) {
            Ok(received) => received,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                continue
            }
            Err(e) => return Err(e).context("receive NatNet datagram"),
        };
        if !socket::from_server(from, args.server) {
            ignored += 1;
            if ignored.is_power_of_two() {
                tracing::warn!(%from, ignored, "ignoring datagrams from a source other than the server");
            }
            continue;
        }
        let frame = match decode_frame(&buf[..len], version, clock_hz) {
            Ok(frame) => frame,
            Err(e) => {
                tracing::warn!(%from, len, "dropped datagram: {e}");
                continue;
            }
        };
        let latency_s = frame.latency_s.unwrap_or(0.0);
        let captured_ns = arrived_ns.saturating_sub((latency_s * 1e9) as u64);
        if too_old(captured_ns, monotonic_now_ns(), max_age_ns) {
            stale += 1;
            if stale.is_power_of_two() {
                tracing::warn!(stale, max_age_ms = args.max_age_ms, "dropped frames captured too long ago (a stall)");
            }
            continue;
        }
        let mut published = 0;
        for output in &mut outputs {
            if let Some(body) = frame.bodies.iter().find(|b| b.id == output.rigid_body_id) {
                published += u32::from(output.publish(body, captured_ns, latency_s));
            }
        }
        if published == 0 {
            continue;
        }
        window.1 += published;
        window.2 = window.2.max(latency_s);
        let elapsed = window.0.elapsed();
        if elapsed >= Duration::from_secs(5) {
            let rate = f64::from(window.1) / elapsed.as_secs_f64();
            tracing::info!(
                poses_per_s = format!("{rate:.1}"),
                max_latency_ms = format!("{:.2}", window.2 * 1e3),
                "poses"
            );
            window = (Instant::now(), 0, 0.0);
        }
    }
    let poses: Vec<String> = outputs.iter().map(|o| format!("{}={}", o.vehicle, o.sequence)).collect();
    tracing::info!(poses = poses.join(" "), ignored, stale, "stopped");
    Ok(())
}

/// What one served vehicle gets: its pose stream, its heartbeat, its count.
struct VehicleOutput {
    vehicle: String,
    rigid_body_id: i32,
    publisher: StreamPublisher<Pose>,
    heartbeat: runtime::HeartbeatSender,
    /// Poses published so far (the next one's sequence number).
    sequence: u64,
}

impl VehicleOutput {
    fn open(node: &BusNode, body: &BodyAssignment) -> anyhow::Result<Self> {
        Ok(Self {
            vehicle: body.vehicle.clone(),
            rigid_body_id: body.rigid_body_id,
            publisher: open_publisher::<Pose>(node, &body.vehicle)?,
            heartbeat: runtime::HeartbeatSender::open(node, &body.vehicle, "mocap")?,
            sequence: 0,
        })
    }

    /// Publishes `body` as this vehicle's pose; whether it went out.
    fn publish(&mut self, body: &BodyObservation, captured_ns: u64, latency_s: f64) -> bool {
        let pose = Pose::new(
            SampleHeader::new(captured_ns, self.sequence),
            body.position_m,
            body.orientation_wxyz,
            body.id,
            body.tracking_valid,
            latency_s as f32,
        );
        if let Err(e) = self.publisher.publish(pose) {
            tracing::warn!(vehicle = self.vehicle, "pose not published: {e}");
            return false;
        }
        self.sequence += 1;
        true
    }
}

/// Parses `major.minor` into a NatNet version the decoder supports.
fn parse_version(text: &str) -> anyhow::Result<natnet::Version> {
    let (major, minor) = text.split_once('.').with_context(|| format!("NatNet version {text:?} is not major.minor"))?;
    let version = natnet::Version::new(major.parse()?, minor.parse()?, 0, 0);
    natnet::Decoder::new(version).with_context(|| format!("NatNet version {text}"))?;
    Ok(version)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_older_than_its_limit_is_too_old_and_one_at_it_is_not() {
        let (now, limit) = (10_000_000_000, 100_000_000);
        assert!(!too_old(now - limit, now, limit));
        assert!(too_old(now - limit - 1, now, limit));
        assert!(!too_old(now + 5, now, limit), "captured after now (clock steps) is fresh");
    }

    #[test]
    fn max_age_must_be_a_positive_number_of_milliseconds() {
        assert_eq!(positive_ms("30"), Ok(30.0));
        for bad in ["0", "-5", "nan", "inf", "soon"] {
            assert!(positive_ms(bad).is_err(), "{bad}");
        }
    }
}
