//! Sockets: a Unix datagram socket and UDP on loopback, blocking receive.

use std::os::unix::net::UnixDatagram;
use std::time::Duration;

use anyhow::{Context, Result};
use latency_bench::payload::Payload;
use latency_bench::tracker::Tracker;
use runtime::clock::monotonic_ns;

use super::{handshake, RunSpec, Window};

/// The Unix datagram socket's receiver.
pub fn receive_uds<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
    let _ = std::fs::remove_file(&spec.uds);
    let socket =
        UnixDatagram::bind(&spec.uds).with_context(|| format!("binding {}", spec.uds.display()))?;
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let start = handshake(0)?;
    let end = spec.end_ns(start);
    receive_datagrams::<P>(tracker, start, end, |buf| socket.recv(buf))?;
    let _ = std::fs::remove_file(&spec.uds);
    Ok(Window::new(start, end))
}

/// The UDP receiver.
pub fn receive_udp<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
    let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let start = handshake(socket.local_addr()?.port())?;
    let end = spec.end_ns(start);
    receive_datagrams::<P>(tracker, start, end, |buf| socket.recv(buf))?;
    Ok(Window::new(start, end))
}

/// A socket's blocking receive loop (`recv` times out every 100 ms, so the end is seen).
fn receive_datagrams<P: Payload>(
    tracker: &mut Tracker,
    start: u64,
    end: u64,
    mut recv: impl FnMut(&mut [u8]) -> std::io::Result<usize>,
) -> Result<()> {
    let mut buf = vec![0u8; 2 * std::mem::size_of::<P>()];
    while !tracker.complete() && monotonic_ns() < end {
        match recv(&mut buf) {
            Ok(n) => {
                let now = monotonic_ns();
                if let Some(p) = P::from_bytes(&buf[..n]) {
                    let (seq, sent) = p.stamp(start);
                    tracker.on_sample(seq, now.saturating_sub(sent));
                }
            }
            Err(e) if is_timeout(&e) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    )
}
