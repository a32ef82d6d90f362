//! The `vessel` command line as a user meets it: plain logs when stderr is not a
//! terminal, one error line for a value that cannot be run, the paper's spellings.

use std::process::Command;

fn vessel(args: &[&str]) -> (bool, String, String) {
    // Each call its own folder: the tests run at once, and one must not remove another's.
    static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out_dir = std::env::temp_dir().join(format!("vessel-cli-{}-{call}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_vessel"))
        .args(args)
        .args(["--no-plots", "--out"])
        .arg(&out_dir)
        .env_remove("NO_COLOR")
        .output()
        .expect("vessel runs");
    let _ = std::fs::remove_dir_all(&out_dir);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn logs_are_plain_when_stderr_is_not_a_terminal() {
    let (ok, stdout, stderr) = vessel(&["sim", "--duration", "5", "--damping", "A"]);
    assert!(ok, "{stderr}");
    assert!(!stderr.contains('\u{1b}'), "ANSI codes in {stderr:?}");
    assert!(stdout.contains("psi_nom [rad] "), "{stdout}");
}

#[test]
fn values_that_cannot_run_get_one_error_line() {
    for (args, needle) in [
        (
            &["sim", "--duration", "-5"][..],
            "`duration` must be a positive number",
        ),
        (&["sim", "--damping", "C"][..], "expected one of `A`"),
        (
            &["sim", "--duration", "1e12"][..],
            "the limit is 1000000000 s",
        ),
        (&["sim", "--iz-scale", "0"][..], "`plant.iz_scale`"),
    ] {
        let (ok, _, stderr) = vessel(args);
        assert!(!ok, "{args:?} ran");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        let errors = stderr.lines().filter(|l| l.starts_with("error")).count();
        assert_eq!(errors, 1, "{args:?}: {stderr}");
    }
}

#[test]
fn tune_refuses_a_bad_base_in_one_line_and_leaves_nothing_behind() {
    for (base, needle) in [
        (
            "no/such/overlay.toml",
            "controller file no/such/overlay.toml",
        ),
        ("Cargo.toml", "unknown field `"),
    ] {
        let out_dir = std::env::temp_dir().join(format!("vessel-tune-{}", std::process::id()));
        let out = Command::new(env!("CARGO_BIN_EXE_vessel"))
            .args(["tune", "--config", base, "--out"])
            .arg(out_dir.join("tuned.toml"))
            .output()
            .expect("vessel runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{base}: tuned");
        assert!(stderr.contains(needle), "{base}: {stderr}");
        assert_eq!(stderr.lines().filter(|l| l.starts_with("error")).count(), 1);
        assert!(
            !out_dir.exists(),
            "{base}: {} left behind",
            out_dir.display()
        );
    }
}
