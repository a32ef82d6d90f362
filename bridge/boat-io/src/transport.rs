//! Byte links that never block the loop: UDP (listening, or sending to a fixed peer) and
//! a serial port, each drained of what is waiting at every tick.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::Duration;

use runtime::mission_bridge::Endpoint;

/// At most this many datagrams or serial reads per drain, so a flood cannot hold the
/// loop; the rest waits for the next tick.
const MAX_READS_PER_DRAIN: usize = 256;

pub enum ByteLink {
    Udp {
        socket: UdpSocket,
        /// Where sends go: the fixed peer (udpout), or whoever sent last (udpin).
        peer: Option<SocketAddr>,
        follow_sender: bool,
    },
    Serial(Box<dyn serialport::SerialPort>),
}

impl std::fmt::Debug for ByteLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Udp { socket, peer, .. } => {
                write!(f, "udp {:?} -> {peer:?}", socket.local_addr())
            }
            Self::Serial(p) => write!(f, "serial {:?}", p.name()),
        }
    }
}

fn resolve(addr: &str) -> io::Result<SocketAddr> {
    addr.to_socket_addrs()?.next().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::NotFound,
            format!("{addr} resolves to nothing"),
        )
    })
}

impl ByteLink {
    pub fn open(endpoint: &Endpoint) -> io::Result<Self> {
        match endpoint {
            Endpoint::UdpIn(addr) => Self::udp(addr, None),
            Endpoint::UdpOut(addr) => Self::udp("0.0.0.0:0", Some(resolve(addr)?)),
            Endpoint::Serial { path, baud } => Self::serial(path, *baud),
        }
    }

    /// A UDP socket bound to `bind`, sending to `peer` (or to whoever sends, if none).
    pub fn udp(bind: &str, peer: Option<SocketAddr>) -> io::Result<Self> {
        let socket = UdpSocket::bind(resolve(bind)?)?;
        socket.set_nonblocking(true)?;
        Ok(Self::Udp {
            socket,
            follow_sender: peer.is_none(),
            peer,
        })
    }

    pub fn serial(path: &str, baud: u32) -> io::Result<Self> {
        let port = serialport::new(path, baud)
            .timeout(Duration::ZERO)
            .open()
            .map_err(io::Error::other)?;
        Ok(Self::Serial(port))
    }

    pub fn local_addr(&self) -> Option<SocketAddr> {
        match self {
            Self::Udp { socket, .. } => socket.local_addr().ok(),
            Self::Serial(_) => None,
        }
    }

    /// Hands every datagram (or chunk of serial bytes) waiting to `each`; how many.
    pub fn drain(&mut self, mut each: impl FnMut(&[u8])) -> io::Result<usize> {
        let mut buf = [0u8; 2048];
        let mut count = 0;
        while count < MAX_READS_PER_DRAIN {
            let n = match self {
                Self::Udp {
                    socket,
                    peer,
                    follow_sender,
                } => match socket.recv_from(&mut buf) {
                    Ok((n, from)) => {
                        if *follow_sender {
                            *peer = Some(from);
                        }
                        n
                    }
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    // A previous send to a closed port comes back as refused: not ours.
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => continue,
                    Err(e) => return Err(e),
                },
                Self::Serial(port) => match port.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => n,
                    Err(e)
                        if matches!(
                            e.kind(),
                            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                        ) =>
                    {
                        break
                    }
                    Err(e) => return Err(e),
                },
            };
            each(&buf[..n]);
            count += 1;
        }
        Ok(count)
    }

    /// Sends `bytes` (one datagram); with no peer yet, nothing is sent.
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<bool> {
        match self {
            Self::Udp { socket, peer, .. } => match peer {
                Some(p) => match socket.send_to(bytes, *p) {
                    Ok(_) => Ok(true),
                    // The peer is not listening (yet): the datagram is gone, as UDP's are.
                    Err(e)
                        if matches!(
                            e.kind(),
                            io::ErrorKind::ConnectionRefused | io::ErrorKind::WouldBlock
                        ) =>
                    {
                        Ok(false)
                    }
                    Err(e) => Err(e),
                },
                None => Ok(false),
            },
            Self::Serial(port) => port.write_all(bytes).map(|()| true),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_listener_answers_whoever_sent_last() {
        let mut listener = ByteLink::udp("127.0.0.1:0", None).unwrap();
        let addr = listener.local_addr().unwrap();
        let mut sender = ByteLink::udp("127.0.0.1:0", Some(addr)).unwrap();
        assert!(!listener.send(b"nobody yet").unwrap());
        assert!(sender.send(b"hello").unwrap());
        let mut got = Vec::new();
        for _ in 0..100 {
            listener.drain(|b| got.push(b.to_vec())).unwrap();
            if !got.is_empty() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(got, [b"hello".to_vec()]);
        assert!(listener.send(b"back").unwrap());
    }

    #[test]
    fn a_serial_port_that_is_not_there_is_an_error_not_a_panic() {
        let e = ByteLink::serial("/dev/no-such-tty", 4800).unwrap_err();
        assert!(!e.to_string().is_empty());
    }
}
