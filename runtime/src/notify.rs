//! systemd's notify protocol, for units with `Type=notify` and `WatchdogSec=`: READY=1
//! once a process is up, WATCHDOG=1 from its loop at half the watchdog interval, so a
//! hung process is restarted by systemd as the launcher restarts it. Outside systemd
//! (no `NOTIFY_SOCKET`) every call is a no-op.

use std::os::unix::net::{SocketAddr, UnixDatagram};

use crate::clock::monotonic_ns;

/// The connection to systemd's notify socket, if the process runs under one.
#[derive(Debug)]
pub struct Notifier {
    socket: Option<(UnixDatagram, SocketAddr)>,
    /// Keep-alive period (half of `WATCHDOG_USEC`), ns; none without a watchdog.
    keepalive_ns: Option<u64>,
    last_kick_ns: u64,
}

impl Notifier {
    /// From the environment systemd sets: `NOTIFY_SOCKET` (a path, or `@name` in the
    /// abstract namespace) and `WATCHDOG_USEC`.
    pub fn from_env() -> Self {
        let socket = std::env::var("NOTIFY_SOCKET").ok().and_then(|path| {
            let address = match path.strip_prefix('@') {
                Some(name) => {
                    use std::os::linux::net::SocketAddrExt;
                    SocketAddr::from_abstract_name(name.as_bytes()).ok()?
                }
                None => SocketAddr::from_pathname(&path).ok()?,
            };
            Some((UnixDatagram::unbound().ok()?, address))
        });
        let keepalive_ns = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|us| us.parse::<u64>().ok())
            .filter(|&us| us > 0)
            .map(|us| us * 1000 / 2);
        Self {
            socket,
            keepalive_ns,
            last_kick_ns: 0,
        }
    }

    /// One that never sends (tests, in-process runs).
    pub fn disabled() -> Self {
        Self {
            socket: None,
            keepalive_ns: None,
            last_kick_ns: 0,
        }
    }

    fn send(&self, message: &str) {
        if let Some((socket, address)) = &self.socket {
            // A notification that cannot be sent changes nothing for the mission.
            let _ = socket.send_to_addr(message.as_bytes(), address);
        }
    }

    /// The process is up: its ports are open.
    pub fn ready(&self) {
        self.send("READY=1");
    }

    /// From the loop: a keep-alive when half the watchdog interval has passed.
    pub fn kick(&mut self) {
        let Some(period) = self.keepalive_ns else {
            return;
        };
        let now = monotonic_ns();
        if now.saturating_sub(self.last_kick_ns) >= period {
            self.last_kick_ns = now;
            self.send("WATCHDOG=1");
        }
    }

    /// The process is stopping (systemd then does not take its exit for a crash).
    pub fn stopping(&self) {
        self.send("STOPPING=1");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speaks_the_notify_protocol_on_the_socket_it_is_given() {
        let path = std::env::temp_dir().join(format!("notify-{}.sock", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let systemd = UnixDatagram::bind(&path).unwrap();
        let mut notifier = Notifier {
            socket: Some((
                UnixDatagram::unbound().unwrap(),
                SocketAddr::from_pathname(&path).unwrap(),
            )),
            keepalive_ns: Some(1_000_000_000),
            last_kick_ns: 0,
        };
        notifier.ready();
        notifier.kick();
        notifier.kick(); // within the period: not sent
        notifier.stopping();
        let mut buf = [0u8; 64];
        let mut got = Vec::new();
        systemd.set_nonblocking(true).unwrap();
        while let Ok(n) = systemd.recv(&mut buf) {
            got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
        assert_eq!(got, ["READY=1", "WATCHDOG=1", "STOPPING=1"]);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn outside_systemd_nothing_is_sent() {
        let mut n = Notifier::disabled();
        n.ready();
        n.kick();
        n.stopping();
    }
}
