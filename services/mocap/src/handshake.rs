//! The NatNet command-port handshake, as a NatNet SDK client does it with
//! Motive: NAT_CONNECT to the server's command port, SERVERINFO back with the
//! NatNet version the server streams and its camera clock, then a
//! keep-alive every second so a unicast stream goes on. The exchange itself
//! is the `natnet` crate's command client.

use std::net::{Ipv4Addr, SocketAddrV4};
use std::time::{Duration, Instant};

use natnet::net::{CommandClient, HandshakeError, RawCommandClient};
use natnet::Version;

/// How long the server has to answer NAT_CONNECT.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(2);
/// How often a keep-alive goes to the server (the NatNet SDK client's period).
pub const KEEPALIVE_PERIOD: Duration = Duration::from_secs(1);

/// What the server said about its stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Negotiated {
    /// The NatNet version its frames are encoded in.
    pub version: Version,
    /// Its camera clock, ticks per second.
    pub clock_hz: u64,
    /// Its application name and version, e.g. "Motive" 3.1.2.1.
    pub application: String,
    /// Its application version.
    pub server_version: Version,
}

/// Why no stream was negotiated: every message names the address and what
/// to check in Motive.
#[derive(Debug, thiserror::Error)]
pub enum HandshakeFailure {
    /// Nobody answered in time.
    #[error(
        "no NatNet server answered at {server} within {timeout:?}: in Motive, check that streaming is on \
         (Settings > Streaming: Enable), that its Local Interface is this address and its Command Port {port}; \
         where no handshake is possible, pin the version with natnet_version in the profile's [vehicle.mocap]",
        port = server.port()
    )]
    NoAnswer {
        /// The command port asked.
        server: SocketAddrV4,
        /// How long it waited.
        timeout: Duration,
    },
    /// The server answered with something unusable.
    #[error("the NatNet server at {server} answered the handshake, but: {source}")]
    Refused {
        /// The command port asked.
        server: SocketAddrV4,
        /// What went wrong.
        source: HandshakeError,
    },
}

/// A connected client: the socket keep-alives go out on.
#[derive(Debug)]
pub struct Session {
    client: RawCommandClient,
    last_keepalive: Instant,
}

/// How long one NAT_CONNECT waits before it is sent again.
const ATTEMPT: Duration = Duration::from_millis(250);

/// Connects from `interface` to the command port `server`, asking again
/// every [`ATTEMPT`] (a server starting a moment after us, or a lost
/// datagram) until `timeout` has passed.
pub fn connect(
    interface: Ipv4Addr,
    server: SocketAddrV4,
    timeout: Duration,
) -> Result<(Session, Negotiated), HandshakeFailure> {
    let io = |e: std::io::Error| HandshakeFailure::Refused { server, source: HandshakeError::Io(e) };
    let mut client = CommandClient::bind(interface, server).map_err(io)?;
    let deadline = Instant::now() + timeout;
    let info = loop {
        let remaining = deadline.saturating_duration_since(Instant::now());
        if remaining.is_zero() {
            return Err(HandshakeFailure::NoAnswer { server, timeout });
        }
        match client.connect_handshake(remaining.min(ATTEMPT)) {
            Ok(info) => break info,
            // Nobody there yet (a closed port answers with ICMP), or no answer in time: ask again.
            Err(HandshakeError::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::ConnectionRefused
                ) =>
            {
                std::thread::sleep(Duration::from_millis(20).min(remaining));
            }
            Err(source) => return Err(HandshakeFailure::Refused { server, source }),
        }
    };
    let negotiated = Negotiated {
        version: info.protocol_version,
        clock_hz: info.high_res_clock_frequency,
        application: info.application_name,
        server_version: info.server_version,
    };
    Ok((Session { client: client.into_raw(), last_keepalive: Instant::now() }, negotiated))
}

impl Session {
    /// Sends a keep-alive when [`KEEPALIVE_PERIOD`] has passed since the last one.
    pub fn keep_alive(&mut self, now: Instant) {
        if now.duration_since(self.last_keepalive) < KEEPALIVE_PERIOD {
            return;
        }
        self.last_keepalive = now;
        if let Err(e) = self.client.send(&natnet::command::keepalive_datagram()) {
            tracing::warn!(server = %self.client.server(), "NatNet keep-alive not sent: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use natnet::{ConnectionInfo, ServerInfo};
    use std::net::UdpSocket;

    /// A command port that answers one NAT_CONNECT with `info`, then counts keep-alives for `listen_for`.
    fn server_once(info: ServerInfo, listen_for: Duration) -> (SocketAddrV4, std::thread::JoinHandle<usize>) {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let std::net::SocketAddr::V4(addr) = socket.local_addr().unwrap() else { unreachable!() };
        let handle = std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            let (_, from) = socket.recv_from(&mut buf).unwrap();
            socket.send_to(&info.to_datagram().unwrap(), from).unwrap();
            socket.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
            let (mut keepalives, end) = (0, Instant::now() + listen_for);
            while Instant::now() < end {
                if let Ok((n, _)) = socket.recv_from(&mut buf) {
                    keepalives += usize::from(buf[..n] == natnet::command::keepalive_datagram());
                }
            }
            keepalives
        });
        (addr, handle)
    }

    /// SERVERINFO of a Motive 3.1 multicasting `version` on a `clock_hz` clock (its default setup).
    fn motive(version: Version, clock_hz: u64) -> ServerInfo {
        let connection = ConnectionInfo { data_port: 1511, multicast: true, multicast_group: [239, 255, 42, 99] };
        let server_version = Version::new(3, 1, 2, 1);
        ServerInfo {
            application_name: "Motive".into(),
            server_version,
            protocol_version: version,
            high_res_clock_frequency: clock_hz,
            connection,
        }
    }

    #[test]
    fn serverinfo_gives_the_version_and_clock_and_keep_alives_follow() {
        let (addr, server) = server_once(motive(Version::new(4, 0, 0, 0), 10_000_000), Duration::from_millis(400));
        let (mut session, negotiated) = connect(Ipv4Addr::LOCALHOST, addr, HANDSHAKE_TIMEOUT).unwrap();
        assert_eq!(negotiated.version, Version::new(4, 0, 0, 0));
        assert_eq!(negotiated.clock_hz, 10_000_000);
        assert_eq!(negotiated.application, "Motive");
        session.keep_alive(Instant::now());
        session.keep_alive(Instant::now() + KEEPALIVE_PERIOD);
        session.keep_alive(Instant::now() + KEEPALIVE_PERIOD + Duration::from_millis(10));
        assert_eq!(server.join().unwrap(), 1, "one keep-alive per period");
    }

    #[test]
    fn a_server_that_starts_late_is_asked_again() {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let std::net::SocketAddr::V4(addr) = socket.local_addr().unwrap() else { unreachable!() };
        drop(socket);
        let late = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(600));
            let socket = UdpSocket::bind(addr).unwrap();
            let mut buf = [0u8; 2048];
            let (_, from) = socket.recv_from(&mut buf).unwrap();
            socket.send_to(&motive(Version::V4_1, 1).to_datagram().unwrap(), from).unwrap();
        });
        let (_, negotiated) = connect(Ipv4Addr::LOCALHOST, addr, HANDSHAKE_TIMEOUT).unwrap();
        assert_eq!(negotiated.version, Version::V4_1);
        late.join().unwrap();
    }

    #[test]
    fn a_silent_server_is_a_clear_error_naming_the_address() {
        let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
        let std::net::SocketAddr::V4(addr) = silent.local_addr().unwrap() else { unreachable!() };
        let started = Instant::now();
        let err = connect(Ipv4Addr::LOCALHOST, addr, Duration::from_millis(300)).unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(1));
        let text = err.to_string();
        assert!(
            text.contains(&addr.to_string()) && text.contains("Command Port") && text.contains("natnet_version"),
            "{text}"
        );
    }

    #[test]
    fn a_server_streaming_an_unknown_version_is_refused_with_its_answer() {
        let (addr, _server) = server_once(motive(Version::new(9, 9, 0, 0), 1), Duration::ZERO);
        let err = connect(Ipv4Addr::LOCALHOST, addr, HANDSHAKE_TIMEOUT).unwrap_err();
        assert!(matches!(err, HandshakeFailure::Refused { .. }), "{err}");
    }
}
