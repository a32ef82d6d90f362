//! The shore link end to end: a realtime set launched with a `[zenoh]` table, recorded
//! from the shore over Zenoh (127.0.0.1, explicit TCP endpoint, user/password), and read
//! by Zenoh's own Python client beside it.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use runtime::shutdown::Shutdown;
use vessel::launch::{launch, LaunchOptions};
use vessel::shore_record::{record, StopWhen};

fn private_file(path: &Path, text: &str) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(path, text).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600)).unwrap();
}

fn free_endpoint() -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/{}", listener.local_addr().unwrap())
}

/// A 20 s circle at 4x, its link on `endpoint` forwarding the defaults (10 Hz states).
fn mission(dir: &Path, namespace: &str, endpoint: &str) -> PathBuf {
    private_file(&dir.join("dictionary"), "skipper:s3cret\n");
    let path = dir.join("mission.toml");
    let text = format!(
        r#"name = "shore"
namespace = "{namespace}"
mode = "realtime"
duration = 20.0
time_scale = 4.0
record = "{}"
[reference]
scenario = "circle"
[controller]
[plant]
[zenoh]
listen = ["{endpoint}"]
credentials = "dictionary"
"#,
        dir.join("vessel.mcap").display()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn connect(endpoint: &str, credentials: &Path) -> zenoh::Session {
    for _ in 0..200 {
        let config = shore_link::session::shore_config(endpoint, Some(credentials)).unwrap();
        if let Ok(session) = shore_link::session::open(config, "shore") {
            return session;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the vessel's link never answered on {endpoint}");
}

/// Zenoh's Python client reads states and sends an order, if installed (.ci/run does).
fn python_client(
    endpoint: &str,
    credentials: &Path,
    namespace: &str,
) -> Option<std::process::Child> {
    if !common::python_has("zenoh") {
        return None;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/check_zenoh.py");
    let child = std::process::Command::new("python3")
        .arg(script)
        .arg(endpoint)
        .arg("--credentials")
        .arg(credentials)
        .args([
            "--namespace",
            namespace,
            "--samples",
            "20",
            "--order",
            "resume",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    Some(child)
}

/// Publish times (mission ns) of `topic` in an MCAP file.
fn publish_times(path: &Path, topic: &str) -> Vec<u64> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.publish_time)
        .collect()
}

/// The first time of each `period` slot, as the link forwards.
fn decimated(times: &[u64], period: f64) -> Vec<u64> {
    let mut last = None;
    let mut kept = Vec::new();
    for &t in times {
        let slot = (t as f64 * 1e-9 / period + 1e-6).floor() as i64;
        if last.is_none_or(|l| slot > l) {
            last = Some(slot);
            kept.push(t);
        }
    }
    kept
}

#[test]
fn the_shore_records_every_forwarded_sample_and_another_language_reads_the_link() {
    let dir = common::TestDir::new("shore");
    let namespace = format!("shore{}", std::process::id());
    let endpoint = free_endpoint();
    let mission_file = mission(&dir, &namespace, &endpoint);
    let credentials = dir.join("shore");
    private_file(&credentials, "skipper:s3cret\n");

    let options = LaunchOptions {
        mission_file: Some(mission_file.clone()),
        ..LaunchOptions::default()
    };
    let set = std::thread::spawn(move || launch(&options, &Shutdown::never()).unwrap());
    let session = connect(&endpoint, &credentials);
    let python = python_client(&endpoint, &credentials, &namespace);
    let mission = runtime::MissionConfig::load(&mission_file).unwrap();
    let names = services::ServiceNames::new(&namespace).unwrap();
    let info = vessel::recorder::MissionInfo::of(&mission).unwrap();
    let planned = vessel::recorder::planned_path(&mission).unwrap();
    let shore_file = dir.join("shore.mcap");
    let when = StopWhen {
        idle: Duration::from_secs(3),
        limit: Some(Duration::from_secs(90)),
        live: None,
    };
    let stop = Shutdown::never();
    let summary = record(&session, &names, &shore_file, &info, &planned, when, &stop).unwrap();
    let outcome = set.join().unwrap();
    assert!(outcome.success, "{}", outcome.reason);
    let link = outcome
        .processes
        .iter()
        .find(|p| p.name == "shore-link")
        .unwrap();
    assert!(link.exit_ok && link.restarts == 0, "{link:?}");

    println!("{summary:#?}");
    assert!(summary.refused.is_empty());
    assert!(
        summary.record.gaps.is_empty(),
        "lost on the link: {:?}",
        summary.record.gaps
    );
    // Exactly the 10 Hz decimation of what the set published (the vessel's own
    // recording holds every state), from the first state the shore got to the end.
    let topic = format!("/{namespace}/vessel_state");
    let shore_times = publish_times(&shore_file, &topic);
    let expected = decimated(&publish_times(&dir.join("vessel.mcap"), &topic), 0.1);
    let first = *shore_times.first().expect("the shore got states");
    let expected: Vec<u64> = expected.into_iter().filter(|&t| t >= first).collect();
    assert!(
        first < 2_000_000_000,
        "the shore was late: first state at {first} ns"
    );
    assert_eq!(
        shore_times, expected,
        "the shore's states are not the decimation"
    );
    for leaf in [
        "reference",
        "actuator_command",
        "controller_telemetry",
        "plant_status",
    ] {
        let n = summary.record.messages.get(&format!("/{namespace}/{leaf}"));
        assert!(n.is_some_and(|&n| n > 10), "{leaf}: {n:?}");
    }
    // Viewers find every field of the shore's recording, and the layout's plots resolve.
    common::check_recording(&shore_file, &namespace, true);
    if let Some(child) = python {
        let out = child.wait_with_output().unwrap();
        let report = String::from_utf8_lossy(&out.stdout);
        println!("python client: {report}");
        assert!(out.status.success(), "{report}");
        assert!(
            report.contains("\"answer\": \"accepted resume\""),
            "{report}"
        );
    }
    let _ = zenoh::Wait::wait(session.close());
}
