//! The binary's own errors, one line each: a mission without a `[bridge]`, a link that
//! is not there. (Its integration test also makes `cargo test` build the binary the
//! launcher and the HIL test start.)

use std::process::Command;

fn bridge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bridge-proc"))
}

fn mission(tag: &str, body: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("bridge-cli-{tag}-{}.toml", std::process::id()));
    let text = format!(
        "name = \"b\"\nnamespace = \"bcli{tag}{}\"\nmode = \"realtime\"\nduration = 1.0\n[reference]\n[controller]\n[plant]\n{body}",
        std::process::id()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn error_line(path: &std::path::Path) -> String {
    let out = bridge().arg("--mission").arg(path).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let _ = std::fs::remove_file(path);
    err.lines()
        .filter(|l| l.contains("error"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_mission_without_a_bridge_table_is_refused_in_one_line() {
    let err = error_line(&mission("none", ""));
    assert!(
        err.starts_with("bridge-proc: error:") && err.contains("no [bridge] table"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn a_serial_port_that_is_not_there_is_named() {
    let body = "[bridge]\norigin_lat_deg = 63.4\norigin_lon_deg = 10.4\nnmea_udp = \"\"\nnmea_serial = \"/dev/no-such-gnss\"\n";
    let err = error_line(&mission("serial", body));
    assert!(err.contains("NMEA serial /dev/no-such-gnss"), "{err}");
}
