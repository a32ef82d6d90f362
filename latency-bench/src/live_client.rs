//! A live viewer for the bench: connects to the launched set's live view (Foxglove's
//! WebSocket protocol, `foxglove.sdk.v1`), subscribes to every channel advertised and
//! counts what it receives, as the Foxglove app with a full layout would.

use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A viewer running on its own thread until stopped.
pub struct Viewer {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<u64>,
}

impl Viewer {
    /// Connects to `ws://127.0.0.1:port` (retrying while the set starts).
    pub fn start(port: u16) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let handle = std::thread::spawn(move || watch(port, &flag));
        Self { stop, handle }
    }

    /// Stops; the number of messages received.
    pub fn finish(self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap_or(0)
    }
}

fn connect(port: u16, stop: &AtomicBool) -> Option<WebSocket<MaybeTlsStream<TcpStream>>> {
    let deadline = Instant::now() + Duration::from_secs(20);
    while !stop.load(Ordering::Relaxed) && Instant::now() < deadline {
        let mut request = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .ok()?;
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().ok()?);
        if let Ok((mut ws, _)) = tungstenite::connect(request) {
            if let MaybeTlsStream::Plain(s) = ws.get_mut() {
                let _ = s.set_read_timeout(Some(Duration::from_millis(200)));
            }
            return Some(ws);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    None
}

/// Subscribes to every channel of each `advertise`; counts message-data frames.
fn watch(port: u16, stop: &AtomicBool) -> u64 {
    let Some(mut ws) = connect(port, stop) else {
        return 0;
    };
    let (mut received, mut next_id) = (0u64, 1u64);
    while !stop.load(Ordering::Relaxed) {
        match ws.read() {
            Ok(Message::Text(text)) => {
                let Ok(op) = serde_json::from_str::<Value>(&text) else {
                    continue;
                };
                let Some(channels) = op["channels"]
                    .as_array()
                    .filter(|_| op["op"] == "advertise")
                else {
                    continue;
                };
                let subscriptions: Vec<Value> = channels
                    .iter()
                    .map(|c| {
                        next_id += 1;
                        json!({"id": next_id, "channelId": c["id"]})
                    })
                    .collect();
                let subscribe = json!({"op": "subscribe", "subscriptions": subscriptions});
                let _ = ws.send(Message::Text(subscribe.to_string().into()));
            }
            Ok(Message::Binary(frame)) if frame.first() == Some(&1) => received += 1,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => break,
        }
    }
    let _ = ws.close(None);
    received
}
