//! `mocap`: connects to OptiTrack Motive's command port (NAT_CONNECT, and
//! SERVERINFO names the NatNet version and camera clock; keep-alives every
//! second), receives its NatNet frames over UDP (unicast or multicast) from
//! the configured server only, converts Motive's Y-up frame to world ENU,
//! marks untracked bodies, and publishes `<vehicle>/pose`. A pinned version
//! skips the handshake, for a server that cannot answer one.

use std::io::ErrorKind;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use ipc_types::{monotonic_now_ns, node_with_prefix, open_publisher, Pose, ProcessState, SampleHeader};
use mocap::handshake::{self, HANDSHAKE_TIMEOUT};
use mocap::{decode_frame, socket};

/// Command line of the `mocap` process.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    vehicle: runtime::VehicleArg,
    /// Motive's streaming id of the vehicle's rigid body.
    #[arg(long, default_value_t = 1)]
    rigid_body_id: i32,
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
}

fn main() -> anyhow::Result<()> {
    runtime::init_logging();
    runtime::shutdown::install();
    let args = Args::parse();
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
    let publisher = open_publisher::<Pose>(&node, &args.vehicle.name)?;
    let mut heartbeat = runtime::HeartbeatSender::open(&node, &args.vehicle.name, "mocap")?;
    let socket = socket::open(args.listen, args.multicast, args.interface)
        .with_context(|| format!("open the NatNet socket on {}", args.listen))?;
    tracing::info!(listen = %args.listen, server = %args.server, rigid_body = args.rigid_body_id, "receiving NatNet");

    let mut buf = vec![0u8; 65_536];
    let mut sequence = 0u64;
    let mut window = (Instant::now(), 0u32, 0.0f64);
    let mut ignored = 0u64;
    while !runtime::shutdown::requested() {
        // Every datagram and every receive timeout: a silent server is no hung process.
        heartbeat.beat(ProcessState::Running);
        if let Some(session) = session.as_mut() {
            session.keep_alive(Instant::now());
        }
        let (len, from) = match socket.recv_from(&mut buf) {
            Ok(received) => received,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                continue
            }
            Err(e) => return Err(e).context("receive NatNet datagram"),
        };
        let received_ns = monotonic_now_ns();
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
        let Some(body) = frame.bodies.iter().find(|b| b.id == args.rigid_body_id) else { continue };
        let latency_s = frame.latency_s.unwrap_or(0.0);
        let captured_ns = received_ns.saturating_sub((latency_s * 1e9) as u64);
        let pose = Pose::new(
            SampleHeader::new(captured_ns, sequence),
            body.position_m,
            body.orientation_wxyz,
            body.id,
            body.tracking_valid,
            latency_s as f32,
        );
        if let Err(e) = publisher.publish(pose) {
            tracing::warn!("pose not published: {e}");
            continue;
        }
        sequence += 1;
        window.1 += 1;
        window.2 = window.2.max(latency_s);
        let elapsed = window.0.elapsed();
        if elapsed >= Duration::from_secs(5) {
            let rate = f64::from(window.1) / elapsed.as_secs_f64();
            tracing::info!(rate_hz = format!("{rate:.1}"), max_latency_ms = format!("{:.2}", window.2 * 1e3), "poses");
            window = (Instant::now(), 0, 0.0);
        }
    }
    tracing::info!(poses = sequence, ignored, "stopped");
    Ok(())
}

/// Parses `major.minor` into a NatNet version the decoder supports.
fn parse_version(text: &str) -> anyhow::Result<natnet::Version> {
    let (major, minor) = text.split_once('.').with_context(|| format!("NatNet version {text:?} is not major.minor"))?;
    let version = natnet::Version::new(major.parse()?, minor.parse()?, 0, 0);
    natnet::Decoder::new(version).with_context(|| format!("NatNet version {text}"))?;
    Ok(version)
}
