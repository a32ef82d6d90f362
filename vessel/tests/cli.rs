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
    assert!(!stderr.contains("lost the path"), "{stderr}");
}

/// A run that loses the boat says so, not only in the table's numbers: a yaw inertia a
/// hundred times the hull's cannot follow the circle's turn.
#[test]
fn a_run_that_loses_the_boat_says_so() {
    let args = ["sim", "--duration", "300", "--iz-scale", "100"];
    let (ok, _, stderr) = vessel(&args);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("the boat lost the path"), "{stderr}");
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
        (&["sim", "--x-g", "0.5"][..], "`rigid_body.x_g`"),
        (&["sim", "--waves", "5,1,0"][..], "steeper than water waves"),
        (
            &["capability", "--sea-state", "calm"][..],
            "calm has nothing to scale",
        ),
        (
            &["capability", "--jobs", "0"][..],
            "--jobs must be at least 1",
        ),
    ] {
        let (ok, _, stderr) = vessel(args);
        assert!(!ok, "{args:?} ran");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        // Said once: a cause is not repeated by the error chain.
        assert_eq!(stderr.matches(needle).count(), 1, "{args:?}: {stderr}");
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

/// metrics.json carries the path check's verdict (docs/controller.md C20): the
/// lawnmower's six short turns each named with the rudder they would need, the paper's
/// circle none.
#[test]
fn metrics_json_names_the_stretches_a_path_asks_too_much_of() {
    let run = |extra: &[&str]| {
        let out_dir = std::env::temp_dir().join(format!(
            "vessel-feasible-{}-{}",
            std::process::id(),
            extra.len()
        ));
        let status = Command::new(env!("CARGO_BIN_EXE_vessel"))
            .arg("sim")
            .args(extra)
            .args(["--no-plots", "--out"])
            .arg(&out_dir)
            .output()
            .expect("vessel runs");
        assert!(status.status.success(), "{extra:?}");
        let text = std::fs::read_to_string(out_dir.join("metrics.json")).unwrap();
        let _ = std::fs::remove_dir_all(&out_dir);
        let metrics: serde_json::Value = serde_json::from_str(&text).unwrap();
        metrics["path_infeasible"].as_array().unwrap().clone()
    };
    let lawnmower = run(&[
        "--path",
        "../config/paths/lawnmower.toml",
        "--duration",
        "1200",
    ]);
    assert_eq!(lawnmower.len(), 6, "{lawnmower:?}");
    for stretch in &lawnmower {
        let rudder = stretch["rudder_angle_rad"].as_f64().unwrap().abs();
        assert!(rudder > 30f64.to_radians(), "{stretch}");
        assert!(stretch["to_s"].as_f64() >= stretch["from_s"].as_f64());
    }
    assert!(run(&["--duration", "600"]).is_empty());
}

/// `vessel capability` with a mission that has weather measures each part against the
/// limit from its own direction and checks all of it at once: 0.05 m/s across the
/// circle is within what the circle takes (about 0.051 m/s, C31), and 0.03 m/s more
/// of it is not.
#[test]
fn capability_measures_the_mission_s_own_weather_against_the_limits() {
    let dir = std::env::temp_dir().join(format!("vessel-capability-own-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |speed: f64| {
        let mission = dir.join(format!("m{speed}.toml"));
        let text = format!(
            "name = \"own\"\nduration = 600.0\n[environment]\ncurrent_speed = {speed}\n\
             current_towards_deg = 135\n"
        );
        std::fs::write(&mission, text).unwrap();
        let args = [mission.to_str().unwrap(), "--directions", "4"];
        let (ok, stdout, stderr) = vessel(&[&["capability"][..], &args].concat());
        assert!(ok, "{stderr}");
        stdout
    };
    let within = run(0.05);
    assert!(
        within.contains("current towards 135 deg, 0.0500"),
        "{within}"
    );
    assert!(within.contains("the path is feasible"), "{within}");
    let share = |text: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.contains("current towards 135"))
            .unwrap();
        let (before, _) = line.split_once(" % of the").unwrap();
        before.rsplit(' ').next().unwrap().parse().unwrap()
    };
    assert!((90.0..100.0).contains(&share(&within)), "{within}");
    let beyond = run(0.08);
    assert!(share(&beyond) > 100.0, "{beyond}");
    assert!(beyond.contains("the path is infeasible in"), "{beyond}");
    let calm = vessel(&["capability", "--directions", "4", "--duration", "300"]).1;
    assert!(!calm.contains("own weather"), "{calm}");
    let _ = std::fs::remove_dir_all(&dir);
}
