//! What a vessel computer runs: the shipped systemd units pass `systemd-analyze verify`,
//! and a process speaks systemd's notify protocol (READY=1, WATCHDOG=1, STOPPING=1) on
//! the socket systemd hands it.

use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn units_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/systemd")
}

#[test]
fn shipped_units_pass_systemd_analyze_verify() {
    let Ok(probe) = Command::new("systemd-analyze").arg("--version").output() else {
        println!("systemd-analyze not installed here: not checked");
        return;
    };
    assert!(probe.status.success());
    // Installed, the binaries are in /usr/local/bin; here, the ones just built.
    let bin_dir = vessel::launch::default_bin_dir().unwrap();
    let dir = std::env::temp_dir().join(format!("units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut units = Vec::new();
    for entry in std::fs::read_dir(units_dir()).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let local = text.replace("/usr/local/bin/", &format!("{}/", bin_dir.display()));
        let name = path.file_name().unwrap().to_owned();
        std::fs::write(dir.join(&name), local).unwrap();
        units.push(name);
    }
    assert!(units.len() >= 6, "{units:?}");
    let out = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .args(&units)
        .current_dir(&dir)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stderr);
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(out.status.success() && report.trim().is_empty(), "{report}");
}

#[test]
fn a_process_tells_systemd_it_is_ready_alive_and_stopping() {
    let dir = std::env::temp_dir().join(format!("notify-it-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let socket_path = dir.join("notify.sock");
    let systemd = UnixDatagram::bind(&socket_path).unwrap();
    systemd
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let namespace = format!("notify{}", std::process::id());
    let mut child = Command::new(env!("CARGO_BIN_EXE_vessel"))
        .args(["record", "--namespace", &namespace])
        .arg("--out")
        .arg(&dir)
        .env("NOTIFY_SOCKET", &socket_path)
        .env("WATCHDOG_USEC", "200000")
        .spawn()
        .unwrap();
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut buf = [0u8; 128];
    while Instant::now() < deadline {
        if let Ok(n) = systemd.recv(&mut buf) {
            got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
        let kicks = got.iter().filter(|m| *m == "WATCHDOG=1").count();
        if got.first().is_some_and(|m| m == "READY=1") && kicks >= 3 {
            break;
        }
    }
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    while let Ok(n) = systemd.recv(&mut buf) {
        got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    std::fs::remove_dir_all(&dir).unwrap();
    let names = services::ServiceNames::new(&namespace).unwrap();
    runtime::ipc::remove_namespace_segment(&names);
    assert_eq!(runtime::ipc::leftover_files(&names), Vec::<PathBuf>::new());
    assert!(status.success(), "{status}");
    assert_eq!(got.first().map(String::as_str), Some("READY=1"), "{got:?}");
    assert!(
        got.iter().filter(|m| *m == "WATCHDOG=1").count() >= 3,
        "{got:?}"
    );
    assert_eq!(
        got.last().map(String::as_str),
        Some("STOPPING=1"),
        "{got:?}"
    );
}
