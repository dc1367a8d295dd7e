//! `udp://host:port`: a crazyflie-link connection speaking the UDP driver
//! protocol of the Python cflib (`cflib/crtp/udpdriver.py`, v2.0), so the
//! radio process can fly a firmware SITL (CrazySim and the like) or
//! `sim-crazyflie` exactly as over a Crazyradio. crazyflie-link 0.5 has no
//! UDP link, hence this one.
//!
//! The wire: one CRTP packet per datagram, the header byte then the payload,
//! no checksum; the Crazyflie side answers to the address the datagrams come
//! from. As CrazySim's cflib does, the link greets with one `0xF3` byte and
//! says goodbye with `0xF4` (both are ignored as unknown link-port packets
//! elsewhere). With no datagram for the timeout (default 1 s, like
//! crazyflie-link's radio) the connection closes.

use std::net::SocketAddr;
use std::time::Duration;

use async_trait::async_trait;
use crazyflie_link::{ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};
use tokio::net::UdpSocket;

use crate::link_status::LinkStatus;

/// The first datagram of a connection (CrazySim: "add this client").
pub const HELLO: u8 = 0xF3;
/// The last datagram of a connection (CrazySim: "remove this client").
pub const GOODBYE: u8 = 0xF4;
/// The largest datagram: a CRTP header and a 31-byte payload (with slack).
pub const MAX_DATAGRAM: usize = 64;

/// Errors opening a `udp://` link.
#[derive(Debug, thiserror::Error)]
pub enum UdpLinkError {
    /// The URI is not `udp://host:port`.
    #[error("{uri:?}: expected udp://<host>:<port> (e.g. udp://127.0.0.1:19850)")]
    BadUri {
        /// The URI given.
        uri: String,
    },
    /// The host did not resolve or the socket could not be made.
    #[error("{uri}: {source}")]
    Io {
        /// The URI given.
        uri: String,
        /// The socket error.
        source: std::io::Error,
    },
}

/// A `udp://` connection to a Crazyflie (or its SITL).
#[derive(Debug)]
pub struct UdpLink {
    socket: UdpSocket,
    status: LinkStatus,
    timeout: Duration,
    /// When the last datagram came (the open counts as one): the silence
    /// deadline outlives each `recv_packet` call, which crazyflie-lib's
    /// dispatcher cancels every 200 ms.
    last_heard: std::sync::Mutex<tokio::time::Instant>,
}

/// The `host:port` of a `udp://host:port[/...]` URI.
pub fn udp_target(uri: &str) -> Option<&str> {
    let rest = uri.strip_prefix("udp://")?;
    let target = rest.split(['/', '?']).next()?;
    target.rsplit_once(':').filter(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok()).map(|_| target)
}

impl UdpLink {
    /// Opens `uri` (`udp://host:port`) and greets the other side; the
    /// connection closes after `timeout` without a datagram.
    pub async fn open(uri: &str, timeout: Duration) -> Result<Self, UdpLinkError> {
        let target = udp_target(uri).ok_or_else(|| UdpLinkError::BadUri { uri: uri.to_owned() })?;
        let io = |source| UdpLinkError::Io { uri: uri.to_owned(), source };
        let addr: SocketAddr = tokio::net::lookup_host(target)
            .await
            .map_err(io)?
            .next()
            .ok_or_else(|| io(std::io::Error::new(std::io::ErrorKind::NotFound, "host did not resolve")))?;
        let local: SocketAddr =
            if addr.is_ipv4() { ([0, 0, 0, 0], 0).into() } else { (std::net::Ipv6Addr::UNSPECIFIED, 0).into() };
        let socket = UdpSocket::bind(local).await.map_err(io)?;
        socket.connect(addr).await.map_err(io)?;
        socket.send(&[HELLO]).await.map_err(io)?;
        let last_heard = std::sync::Mutex::new(tokio::time::Instant::now());
        Ok(Self { socket, status: LinkStatus::open(), timeout, last_heard })
    }

    fn fail(&self, reason: String) -> crazyflie_link::Error {
        self.status.close(&reason);
        crazyflie_link::Error::Timeout
    }
}

#[async_trait]
impl ConnectionTrait for UdpLink {
    async fn wait_close(&self) -> String {
        self.status.wait_closed().await
    }

    async fn close(&self) {
        if self.status.closed_reason().is_none() {
            let _ = self.socket.send(&[GOODBYE]).await;
        }
        self.status.close("closed by the client");
    }

    async fn status(&self) -> ConnectionStatus {
        self.status.status()
    }

    async fn wait_disconnect(&self) {
        self.status.wait_closed().await;
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        if self.status.closed_reason().is_some() {
            return Err(crazyflie_link::Error::Timeout);
        }
        match self.socket.send(&Vec::from(packet)).await {
            Ok(_) => Ok(()),
            Err(e) => Err(self.fail(format!("udp send: {e}"))),
        }
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let mut buf = [0u8; MAX_DATAGRAM];
        let last_heard = || *self.last_heard.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            let deadline = last_heard() + self.timeout;
            tokio::select! {
                received = tokio::time::timeout_at(deadline, self.socket.recv(&mut buf)) => match received {
                    Err(_) => return Err(self.fail(format!("connection timeout (no datagram for {:?})", self.timeout))),
                    // ECONNREFUSED: nothing listens on the other side.
                    Ok(Err(e)) => return Err(self.fail(format!("udp receive: {e}"))),
                    Ok(Ok(n)) => {
                        *self.last_heard.lock().unwrap_or_else(|e| e.into_inner()) = tokio::time::Instant::now();
                        if n > 0 {
                            return Ok(Packet::from(buf[..n].to_vec()));
                        }
                    }
                },
                _ = self.status.wait_closed() => return Err(crazyflie_link::Error::Timeout),
            }
        }
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_udp_uri_names_host_and_port() {
        assert_eq!(udp_target("udp://127.0.0.1:19850"), Some("127.0.0.1:19850"));
        assert_eq!(udp_target("udp://localhost:19850/"), Some("localhost:19850"));
        for bad in ["udp://127.0.0.1", "udp://:19850", "udp://host:port", "radio://0/80/2M"] {
            assert_eq!(udp_target(bad), None, "{bad}");
        }
    }

    #[tokio::test]
    async fn packets_travel_as_header_and_payload_and_the_link_greets_first() {
        let server = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        server.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let uri = format!("udp://{}", server.local_addr().unwrap());
        let link = UdpLink::open(&uri, Duration::from_secs(1)).await.unwrap();
        let mut buf = [0u8; MAX_DATAGRAM];
        let (n, client) = server.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], [HELLO]);

        link.send_packet(Packet::new(3, 0, vec![1, 2, 3])).await.unwrap();
        let (n, _) = server.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], [0x30, 1, 2, 3], "header: port 3 in the high nibble, channel 0 in the low bits");

        server.send_to(&[0x51, 9, 8], client).unwrap();
        let packet = link.recv_packet().await.unwrap();
        assert_eq!((packet.get_port(), packet.get_channel(), packet.get_data().as_slice()), (5, 1, &[9u8, 8][..]));

        link.close().await;
        let (n, _) = server.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], [GOODBYE]);
        assert!(link.send_packet(Packet::new(3, 0, vec![])).await.is_err());
    }

    #[tokio::test]
    async fn silence_closes_the_connection_though_each_receive_is_cut_short() {
        let server = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let uri = format!("udp://{}", server.local_addr().unwrap());
        let link = UdpLink::open(&uri, Duration::from_millis(500)).await.unwrap();
        // As crazyflie-lib's dispatcher does: each receive waits 200 ms at most.
        let started = tokio::time::Instant::now();
        let closed = loop {
            if let Ok(result) = tokio::time::timeout(Duration::from_millis(200), link.recv_packet()).await {
                break result;
            }
            assert!(started.elapsed() < Duration::from_secs(3), "the silence never closed the link");
        };
        assert!(closed.is_err());
        assert!(started.elapsed() >= Duration::from_millis(500), "{:?}", started.elapsed());
        assert!(link.wait_close().await.contains("timeout"));
    }
}
