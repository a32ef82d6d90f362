//! The live view: a launched set serves Foxglove's WebSocket protocol; a WebSocket client
//! negotiates `foxglove.sdk.v1`, finds the channels advertised with their schemas,
//! subscribes, and receives the vessel's states and the 3D panel's transforms.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use runtime::shutdown::Shutdown;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};
use vessel::launch::{launch, LaunchOptions};

fn mission(dir: &std::path::Path, namespace: &str) -> std::path::PathBuf {
    let path = dir.join("mission.toml");
    let text = format!(
        "name = \"live\"\nnamespace = \"{namespace}\"\nmode = \"realtime\"\nduration = 15.0\n\
         time_scale = 4.0\nrecord = \"{}\"\n[reference]\nscenario = \"circle\"\n[controller]\n[plant]\n",
        dir.join("run.mcap").display()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn connect(port: u16) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::connect(request).unwrap();
    let protocol = response.headers().get("Sec-WebSocket-Protocol").unwrap();
    assert_eq!(protocol, "foxglove.sdk.v1");
    if let MaybeTlsStream::Plain(stream) = ws.get_mut() {
        stream
            .set_read_timeout(Some(Duration::from_secs(1)))
            .unwrap();
    }
    ws
}

/// The id and schema of `topic` in an `advertise` message.
fn channel_of(advertise: &Value, topic: &str) -> Option<(u64, String)> {
    advertise["channels"].as_array()?.iter().find_map(|c| {
        (c["topic"] == topic).then(|| {
            (
                c["id"].as_u64().unwrap(),
                c["schema"].as_str().unwrap().to_owned(),
            )
        })
    })
}

/// A binary message-data frame: opcode 1, subscription id, log time, payload.
fn message_data(frame: &[u8]) -> Option<(u32, Value)> {
    if frame.len() < 13 || frame[0] != 1 {
        return None;
    }
    let subscription = u32::from_le_bytes(frame[1..5].try_into().unwrap());
    Some((subscription, serde_json::from_slice(&frame[13..]).unwrap()))
}

#[test]
fn a_websocket_client_subscribes_and_receives_the_vessel_live() {
    let dir = std::env::temp_dir().join(format!("vessel-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let namespace = format!("live{}", std::process::id());
    let (tell, port) = std::sync::mpsc::channel();
    let options = LaunchOptions {
        mission_file: Some(mission(&dir, &namespace)),
        live: Some("127.0.0.1:0".into()),
        live_port: Some(tell),
        ..LaunchOptions::default()
    };
    let set = std::thread::spawn(move || launch(&options, &Shutdown::never()).unwrap());
    let port = port
        .recv_timeout(Duration::from_secs(20))
        .expect("the live view listens");
    let mut ws = connect(port);
    let (state_topic, tf_topic) = (
        format!("/{namespace}/vessel_state"),
        format!("/{namespace}/foxglove/tf"),
    );
    let (mut times, mut transforms, mut subscribed) = (Vec::new(), 0, false);
    let deadline = Instant::now() + Duration::from_secs(30);
    while times.len() < 40 && Instant::now() < deadline {
        let Ok(message) = ws.read() else { continue };
        match message {
            Message::Text(text) => {
                let op: Value = serde_json::from_str(&text).unwrap();
                if op["op"] != "advertise" || subscribed {
                    continue;
                }
                let Some((state, schema)) = channel_of(&op, &state_topic) else {
                    continue;
                };
                let (tf, _) = channel_of(&op, &tf_topic).expect("the 3D panel's transforms");
                let schema: Value = serde_json::from_str(&schema).unwrap();
                assert_eq!(schema["properties"]["psi"]["type"], "number", "{schema}");
                let subscribe = json!({"op": "subscribe", "subscriptions": [
                    {"id": 1, "channelId": state}, {"id": 2, "channelId": tf}]});
                ws.send(Message::Text(subscribe.to_string().into()))
                    .unwrap();
                subscribed = true;
            }
            Message::Binary(frame) => match message_data(&frame) {
                Some((1, state)) => {
                    assert!(state["psi"].is_f64() && state["u"].is_f64(), "{state}");
                    times.push(state["header"]["mission_time_s"].as_f64().unwrap());
                }
                Some((2, tf)) => {
                    assert!(tf["child_frame_id"].is_string(), "{tf}");
                    transforms += 1;
                }
                _ => {}
            },
            _ => {}
        }
    }
    let _ = ws.close(None);
    let outcome = set.join().unwrap();
    assert!(outcome.success, "{}", outcome.reason);
    assert!(times.len() >= 40, "{} states received live", times.len());
    assert!(transforms > 0, "no transform received");
    // Decimated to 20 Hz of mission time: never two states within 0.05 s.
    for pair in times.windows(2) {
        assert!(pair[1] - pair[0] >= 0.05 - 1e-6, "{pair:?}");
    }
    assert!(outcome.record.live_messages >= 40);
    std::fs::remove_dir_all(&dir).unwrap();
}
