//! The NatNet data socket: unicast or multicast UDP, and the filter that
//! keeps only the configured server's datagrams. Plain `std` blocking I/O
//! with a receive timeout: one socket read by one loop needs no async runtime.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::time::Duration;

/// How often a blocked receive returns to check for shutdown and send the
/// heartbeat: half its 100 ms period, so a silent server never makes the
/// process look hung.
pub const RECEIVE_TIMEOUT: Duration = Duration::from_millis(50);

/// Binds `listen` (address and port); with `multicast`, joins that IPv4 group
/// on `interface`. Receives time out after [`RECEIVE_TIMEOUT`].
pub fn open(listen: SocketAddr, multicast: Option<Ipv4Addr>, interface: Ipv4Addr) -> std::io::Result<UdpSocket> {
    let socket = UdpSocket::bind(listen)?;
    if let Some(group) = multicast {
        socket.join_multicast_v4(&group, &interface)?;
    }
    socket.set_read_timeout(Some(RECEIVE_TIMEOUT))?;
    Ok(socket)
}

/// Whether a datagram from `from` comes from the configured `server` address
/// (any source port: Motive sends from an ephemeral one).
pub fn from_server(from: SocketAddr, server: IpAddr) -> bool {
    from.ip() == server
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_server_is_heard() {
        let server: IpAddr = "127.0.0.1".parse().unwrap();
        let socket = open("127.0.0.1:0".parse().unwrap(), None, Ipv4Addr::UNSPECIFIED).unwrap();
        let target = socket.local_addr().unwrap();
        UdpSocket::bind("127.0.0.1:0").unwrap().send_to(b"hello", target).unwrap();
        let mut buf = [0u8; 16];
        let (n, from) = socket.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"hello");
        assert!(from_server(from, server));
        assert!(!from_server("127.0.0.2:1511".parse().unwrap(), server));
    }

    #[test]
    fn a_multicast_group_is_joined() {
        let group = Ipv4Addr::new(239, 255, 42, 99);
        let socket = open("0.0.0.0:0".parse().unwrap(), Some(group), Ipv4Addr::UNSPECIFIED).unwrap();
        let port = socket.local_addr().unwrap().port();
        let sender = UdpSocket::bind("0.0.0.0:0").unwrap();
        sender.set_multicast_loop_v4(true).unwrap();
        sender.send_to(b"frame", (group, port)).unwrap();
        let mut buf = [0u8; 16];
        let (n, _) = socket.recv_from(&mut buf).expect("the datagram sent to the group");
        assert_eq!(&buf[..n], b"frame");
    }
}
