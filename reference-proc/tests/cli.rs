//! `reference-proc` as a user or a unit file starts it: a bad mission or namespace gets
//! one error line and exit 1, never a panic. (These tests also make cargo build the
//! binary that the process-set tests and latency-bench's smoke run start.)

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_reference-proc"))
        .args(args)
        .output()
        .expect("reference-proc runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_missing_mission_is_one_error_line() {
    let (code, stderr) = run(&["--mission", "/nonexistent/mission.toml"]);
    assert_eq!(code, Some(1), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.contains("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(errors[0].contains("cannot read mission file /nonexistent/mission.toml"));
    assert_eq!(errors[0].matches("No such file").count(), 1, "{stderr}");
}

#[test]
fn a_bad_override_is_refused_before_anything_starts() {
    let (code, stderr) = run(&["--time-scale", "0"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("`time_scale` must be a positive number"),
        "{stderr}"
    );
    let (code, stderr) = run(&["--namespace", "a/b"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("namespace"), "{stderr}");
}
