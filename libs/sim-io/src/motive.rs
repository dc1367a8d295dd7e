//! The simulated Motive's command port. Motive 3.x answers a client's
//! NAT_CONNECT with SERVERINFO (its name and version, the NatNet version it
//! streams, its camera clock and how it streams data) and sends unicast
//! frames only to a client that connected and keeps sending keep-alives.
//! Every simulated flight serves its motion capture this way, so `mocap`'s
//! handshake is flown every time. The replies are the `natnet` crate's
//! SERVERINFO encoding; the wire is plain non-blocking UDP, polled by the
//! loop that sends the frames (no thread, no runtime).

use std::io::ErrorKind;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use natnet::{ConnectionInfo, MessageHeader, ServerInfo, Version, NAT_CONNECT, NAT_KEEPALIVE};

use crate::natnet_encode::NatNetEncoder;
use sim_plant::sensors::MocapSample;

/// The NatNet version the simulated Motive streams (Motive 3.x streams 4.1).
pub const STREAM_VERSION: Version = Version::V4_1;
/// The simulated Motive's camera clock, ticks per second (not 1 GHz, so a
/// consumer that ignored SERVERINFO's clock would get its latency wrong).
pub const CLOCK_HZ: u64 = 10_000_000;
/// A unicast client silent this long (no connect, no keep-alive) gets no
/// more frames. Motive's own limit is not documented; the NatNet SDK client
/// sends a keep-alive every second, so ten missed ones end it.
pub const CLIENT_TIMEOUT: Duration = Duration::from_secs(10);
/// The name SERVERINFO carries.
pub const APPLICATION_NAME: &str = "Motive (flightstack simulation)";
/// The Motive version SERVERINFO carries.
pub const MOTIVE_VERSION: Version = Version::new(3, 1, 0, 0);

/// The command port of one simulated Motive.
#[derive(Debug)]
pub struct CommandServer {
    socket: UdpSocket,
    reply: Vec<u8>,
    last_heard: Option<Instant>,
}

impl CommandServer {
    /// Binds the command port at `addr`; SERVERINFO will say the data goes
    /// to port `data_port`, multicast to `multicast` when given.
    pub fn bind(addr: SocketAddr, data_port: u16, multicast: Option<Ipv4Addr>) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        let info = ServerInfo {
            application_name: APPLICATION_NAME.into(),
            server_version: MOTIVE_VERSION,
            protocol_version: STREAM_VERSION,
            high_res_clock_frequency: CLOCK_HZ,
            connection: ConnectionInfo {
                data_port,
                multicast: multicast.is_some(),
                multicast_group: multicast.unwrap_or(Ipv4Addr::UNSPECIFIED).octets(),
            },
        };
        let reply = info.to_datagram().map_err(|e| std::io::Error::new(ErrorKind::InvalidInput, e.to_string()))?;
        Ok(Self { socket, reply, last_heard: None })
    }

    /// Where it listens.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Answers every request waiting at `now`: SERVERINFO to a connect, and
    /// a keep-alive counts as hearing from the client; anything else is
    /// ignored. Whether a client was heard within [`CLIENT_TIMEOUT`].
    pub fn poll(&mut self, now: Instant) -> bool {
        let mut buf = [0u8; 1024];
        loop {
            match self.socket.recv_from(&mut buf) {
                Ok((n, from)) => match MessageHeader::parse(&buf[..n]).map(|h| h.message_id) {
                    Ok(NAT_CONNECT) => {
                        self.last_heard = Some(now);
                        if let Err(e) = self.socket.send_to(&self.reply, from) {
                            tracing::warn!(%from, "SERVERINFO not sent: {e}");
                        }
                        tracing::info!(%from, "NatNet client connected");
                    }
                    Ok(NAT_KEEPALIVE) => self.last_heard = Some(now),
                    _ => {}
                },
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) => {
                    tracing::warn!("NatNet command port: {e}");
                    break;
                }
            }
        }
        self.last_heard.is_some_and(|at| now.duration_since(at) <= CLIENT_TIMEOUT)
    }
}

/// A simulated Motive: its frames to `target` and, when it has one, its
/// command port. With a command port and a unicast target, frames go out
/// only while a client is connected, as Motive's do.
#[derive(Debug)]
pub struct MotiveStream {
    socket: UdpSocket,
    target: SocketAddr,
    encoder: NatNetEncoder,
    command: Option<CommandServer>,
}

impl MotiveStream {
    /// The frames `encoder` builds, sent from `bind` to `target` (a unicast
    /// address, or a multicast group and port); the command port at
    /// `command` when given.
    pub fn open(
        bind: SocketAddr,
        target: SocketAddr,
        command: Option<SocketAddr>,
        encoder: NatNetEncoder,
    ) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(bind)?;
        let multicast = match target.ip() {
            std::net::IpAddr::V4(group) if group.is_multicast() => Some(group),
            _ => None,
        };
        let command = command.map(|addr| CommandServer::bind(addr, target.port(), multicast)).transpose()?;
        Ok(Self { socket, target, encoder, command })
    }

    /// Answers the command port, then sends the frame of the one body's
    /// `sample` leaving at `transmit_ns` (ns, CLOCK_MONOTONIC) if it goes out
    /// (no freeze, and a connected client where one is needed); whether it was sent.
    pub fn send(&mut self, sample: &MocapSample, transmit_ns: u64) -> bool {
        self.send_frame(&[Some(*sample)], transmit_ns)
    }

    /// [`Self::send`] of one frame holding the bodies' `samples` (in the
    /// encoder's body order, `None` for a body not captured now).
    pub fn send_frame(&mut self, samples: &[Option<MocapSample>], transmit_ns: u64) -> bool {
        let multicast = self.target.ip().is_multicast();
        let connected = self.command.as_mut().is_none_or(|c| c.poll(Instant::now()));
        let Some(datagram) = self.encoder.frame(samples, transmit_ns) else { return false };
        if !(connected || multicast) {
            return false;
        }
        match self.socket.send_to(&datagram, self.target) {
            Ok(_) => true,
            Err(e) => {
                tracing::warn!(target = %self.target, "NatNet frame not sent: {e}");
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use natnet::net::CommandClient;

    #[test]
    fn a_natnet_client_handshakes_and_its_keep_alives_keep_it_connected() {
        let mut server = CommandServer::bind("127.0.0.1:0".parse().unwrap(), 1511, None).unwrap();
        let SocketAddr::V4(addr) = server.local_addr().unwrap() else { panic!("IPv4") };
        assert!(!server.poll(Instant::now()), "nobody connected yet");
        let client = std::thread::spawn(move || {
            let mut client = CommandClient::bind(Ipv4Addr::LOCALHOST, addr).unwrap();
            client.connect_handshake(Duration::from_secs(2))
        });
        let start = Instant::now();
        let mut connected = false;
        while !client.is_finished() {
            connected |= server.poll(Instant::now());
            std::thread::sleep(Duration::from_millis(1));
            assert!(start.elapsed() < Duration::from_secs(3), "no handshake");
        }
        let info = client.join().unwrap().expect("SERVERINFO");
        assert!(connected);
        assert_eq!(info.protocol_version, STREAM_VERSION);
        assert_eq!(info.high_res_clock_frequency, CLOCK_HZ);
        assert_eq!(info.connection.data_port, 1511);
        assert!(!info.connection.multicast);
        assert!(server.poll(start + CLIENT_TIMEOUT), "heard within the timeout");
        assert!(!server.poll(start + 2 * CLIENT_TIMEOUT), "silent too long");
        // A keep-alive, as the client sends every second, connects it again.
        let later = start + 3 * CLIENT_TIMEOUT;
        let keeper = UdpSocket::bind("127.0.0.1:0").unwrap();
        keeper.send_to(&natnet::command::keepalive_datagram(), addr).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        assert!(server.poll(later), "a keep-alive keeps the client");
        assert!(!server.poll(later + CLIENT_TIMEOUT + Duration::from_secs(1)));
    }
}
