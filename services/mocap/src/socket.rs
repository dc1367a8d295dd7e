//! The NatNet data socket: unicast or multicast UDP, each datagram with the
//! time the kernel received it (SO_TIMESTAMPNS), and the filter that keeps
//! only the configured server's datagrams. Plain blocking I/O with a receive
//! timeout: one socket read by one loop needs no async runtime. `nix` reads
//! the timestamp's control message (std's UdpSocket has no recvmsg).

use std::io::IoSliceMut;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4, SocketAddrV6, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::Duration;

use nix::sys::socket::{recvmsg, setsockopt, sockopt, ControlMessageOwned, MsgFlags, SockaddrStorage};
use nix::sys::time::TimeSpec;
use nix::time::{clock_gettime, ClockId};

/// How often a blocked receive returns to check for shutdown and send the
/// heartbeat: half its 100 ms period, so a silent server never makes the
/// process look hung.
pub const RECEIVE_TIMEOUT: Duration = Duration::from_millis(50);

/// Binds `listen` (address and port); with `multicast`, joins that IPv4 group
/// on `interface`. Receives time out after [`RECEIVE_TIMEOUT`]; the kernel
/// stamps every datagram it receives.
pub fn open(listen: SocketAddr, multicast: Option<Ipv4Addr>, interface: Ipv4Addr) -> std::io::Result<UdpSocket> {
    let socket = UdpSocket::bind(listen)?;
    if let Some(group) = multicast {
        socket.join_multicast_v4(&group, &interface)?;
    }
    socket.set_read_timeout(Some(RECEIVE_TIMEOUT))?;
    setsockopt(&socket, sockopt::ReceiveTimestampns, &true)?;
    Ok(socket)
}

/// One received datagram: its length in the buffer, its source, and when it
/// arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Datagram {
    /// Bytes written into the buffer.
    pub len: usize,
    /// The sender's address and port.
    pub from: SocketAddr,
    /// When the kernel received it, ns on CLOCK_MONOTONIC (the bus clock);
    /// when it was read if the kernel gave no timestamp.
    pub arrived_ns: u64,
}

/// Receives one datagram into `buf` (blocking up to [`RECEIVE_TIMEOUT`]: then
/// an error of kind `WouldBlock`). The kernel's timestamp is on
/// CLOCK_REALTIME: its age on that clock, read right after, is taken off
/// CLOCK_MONOTONIC's now, so a step of the wall clock between the arrival
/// and the read is the only error (a step back makes the age look smaller:
/// below 0 it counts as 0, and queued frames would pass as fresh).
pub fn receive(socket: &UdpSocket, buf: &mut [u8]) -> std::io::Result<Datagram> {
    let mut control = nix::cmsg_space!(TimeSpec);
    let mut iov = [IoSliceMut::new(buf)];
    let message = recvmsg::<SockaddrStorage>(socket.as_raw_fd(), &mut iov, Some(&mut control), MsgFlags::empty())?;
    let (now_ns, wall_ns) = (ipc_types::monotonic_now_ns(), timespec_ns(clock_gettime(ClockId::CLOCK_REALTIME)?));
    // A truncated control message (no room for the stamp) counts as none: the read time.
    let stamped_ns = message.cmsgs().ok().and_then(|mut messages| {
        messages.find_map(|c| match c {
            ControlMessageOwned::ScmTimestampns(at) => Some(timespec_ns(at)),
            _ => None,
        })
    });
    let age_ns = stamped_ns.map_or(0, |at| wall_ns.saturating_sub(at));
    let from = message.address.and_then(socket_addr).ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidData, "a datagram without an IP source address")
    })?;
    Ok(Datagram { len: message.bytes, from, arrived_ns: now_ns.saturating_sub(age_ns) })
}

/// A timespec as ns (0 for one before 1970).
fn timespec_ns(at: TimeSpec) -> u64 {
    u64::try_from(at.tv_sec()).unwrap_or(0).saturating_mul(1_000_000_000).saturating_add(at.tv_nsec() as u64)
}

/// The IP address and port of a received datagram's source.
fn socket_addr(from: SockaddrStorage) -> Option<SocketAddr> {
    if let Some(v4) = from.as_sockaddr_in() {
        return Some(SocketAddr::V4(SocketAddrV4::from(*v4)));
    }
    from.as_sockaddr_in6().map(|v6| SocketAddr::V6(SocketAddrV6::from(*v6)))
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
        let datagram = receive(&socket, &mut buf).unwrap();
        assert_eq!(&buf[..datagram.len], b"hello");
        assert!(from_server(datagram.from, server));
        assert!(!from_server("127.0.0.2:1511".parse().unwrap(), server));
    }

    #[test]
    fn a_datagram_read_late_carries_the_time_it_arrived() {
        let socket = open("127.0.0.1:0".parse().unwrap(), None, Ipv4Addr::UNSPECIFIED).unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        // The kernel turns receive stamping on lazily (a deferred static key)
        // once the first socket asks; a datagram that arrives before is
        // stamped when read (seen once in a full test run). A process that
        // runs for seconds never sees it; a loaded machine's kworker may take a while.
        std::thread::sleep(Duration::from_millis(300));
        let sent_ns = ipc_types::monotonic_now_ns();
        sender.send_to(b"frame", socket.local_addr().unwrap()).unwrap();
        std::thread::sleep(Duration::from_millis(200));
        let mut buf = [0u8; 16];
        let datagram = receive(&socket, &mut buf).unwrap();
        let read_ns = ipc_types::monotonic_now_ns();
        assert_eq!(datagram.from, sender.local_addr().unwrap());
        // Read 200 ms or more after it came: the stamp is the arrival, not the read.
        assert!(datagram.arrived_ns >= sent_ns, "arrived before it was sent");
        assert!(
            read_ns - datagram.arrived_ns >= 190_000_000,
            "stamped {} ms before the read",
            (read_ns - datagram.arrived_ns) / 1_000_000
        );
    }

    #[test]
    fn a_receive_with_nothing_sent_times_out() {
        let socket = open("127.0.0.1:0".parse().unwrap(), None, Ipv4Addr::UNSPECIFIED).unwrap();
        let error = receive(&socket, &mut [0u8; 16]).unwrap_err();
        assert_eq!(error.kind(), std::io::ErrorKind::WouldBlock, "{error}");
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
