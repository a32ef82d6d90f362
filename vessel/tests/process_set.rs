//! End-to-end tests of the real process set: the three binaries launched and supervised
//! by the real launcher, talking over iceoryx2.

mod common;

use std::path::PathBuf;

use runtime::shutdown::Shutdown;
use vessel::launch::{launch, LaunchOptions, LaunchOutcome};
use vessel::sim::{simulate, SimConfig};

fn bin_dir() -> PathBuf {
    let dir = vessel::launch::default_bin_dir().unwrap();
    for name in services::ProcessId::ALL.map(|p| p.binary()) {
        assert!(
            dir.join(name).exists(),
            "{} missing: run the workspace's tests (cargo test --workspace), which build it",
            dir.join(name).display()
        );
    }
    dir
}

/// The test's folder (removed when it passes), its mission file and its recording.
fn write_mission(tag: &str, body: &str) -> (common::TestDir, PathBuf, PathBuf) {
    let dir = common::TestDir::new(tag);
    let mission = dir.join("mission.toml");
    let record = dir.join("run.mcap");
    let namespace = format!("it-{tag}-{}", std::process::id());
    std::fs::write(
        &mission,
        format!(
            "name = \"{tag}\"\nnamespace = \"{namespace}\"\nrecord = \"{}\"\n{body}",
            record.display()
        ),
    )
    .unwrap();
    (dir, mission, record)
}

/// The process-set tests each start a whole set; on a 2-core machine two at once starve
/// each other's realtime loops, so they take turns.
static ONE_SET_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_SET_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn run(mission: &std::path::Path) -> LaunchOutcome {
    let options = LaunchOptions {
        mission_file: Some(mission.to_owned()),
        namespace: None,
        mode: None,
        time_scale: None,
        duration: None,
        max_restarts: None,
        bin_dir: Some(bin_dir()),
        record: None,
        verbose_children: false,
        child_logs: None,
        zenoh: None,
        live: None,
        live_port: None,
        faults: Vec::new(),
        timing: None,
    };
    launch(&options, &Shutdown::never()).unwrap()
}

/// Launches the mission of `body` in lockstep and checks the recording's rows against
/// `vessel sim` on the same mission, bit for bit; returns the recording and the mission.
fn recorded_as_simulated(
    tag: &str,
    body: &str,
) -> (
    vessel::report::Recording,
    runtime::MissionConfig,
    common::TestDir,
    PathBuf,
) {
    let (dir, mission_path, record) = write_mission(tag, body);
    let outcome = run(&mission_path);
    assert!(outcome.success, "{}", outcome.reason);
    let recorded = vessel::report::read(&record).unwrap();
    let mission = runtime::MissionConfig::load(&mission_path).unwrap();
    let simulated = simulate(&SimConfig::from_mission(&mission).unwrap(), |_| {}).unwrap();
    assert_eq!(recorded.rows.len(), simulated.len());
    for (i, (a, b)) in recorded.rows.iter().zip(&simulated).enumerate() {
        assert_eq!(a, b, "row {i} differs");
    }
    (recorded, mission, dir, record)
}

/// The MCAP authors' own Python reader and `jsonschema` read the recording, and the
/// shipped layout's plot paths resolve in it.
fn independent_reader_accepts(record: &std::path::Path, namespace: &str) {
    let Some(report) = common::check_recording(record, namespace, true) else {
        return;
    };
    for topic in [
        "vessel_state",
        "controller_telemetry",
        "foxglove/tf",
        "foxglove/scene",
    ] {
        assert!(report.contains(topic), "{topic} missing: {report}");
    }
}

#[test]
fn lockstep_reproduces_vessel_sim_bit_for_bit() {
    let _turn = serial();
    let (_dir, mission_path, record) = write_mission(
        "lockstep",
        "mode = \"lockstep\"\nduration = 40.0\n[reference]\nscenario = \"circle\"\n[controller]\n[plant]\n",
    );
    let outcome = run(&mission_path);
    assert!(outcome.success, "{}", outcome.reason);
    assert!(
        outcome.leftover_files.is_empty(),
        "left behind: {:?}",
        outcome.leftover_files
    );
    let recorded = vessel::report::read(&record).unwrap();
    assert!(!recorded.truncated);

    let mission = runtime::MissionConfig::load(&mission_path).unwrap();
    let simulated = simulate(&SimConfig::from_mission(&mission).unwrap(), |_| {}).unwrap();
    assert_eq!(
        recorded.rows.len(),
        simulated.len(),
        "one row per controller step"
    );
    for (i, (a, b)) in recorded.rows.iter().zip(&simulated).enumerate() {
        // serde_json writes the shortest representation that round-trips, so equality
        // here is equality of the bits the processes computed.
        assert_eq!(a, b, "row {i} differs");
        assert_eq!(a.x.to_bits(), b.x.to_bits());
        assert_eq!(a.rudder_angle_cmd.to_bits(), b.rudder_angle_cmd.to_bits());
    }
    // Compact: at most 60 KB per simulated second at the default rates.
    let bytes = std::fs::metadata(&record).unwrap().len() as f64;
    assert!(
        bytes / 40.0 <= 60e3,
        "{:.0} B per simulated second",
        bytes / 40.0
    );
    let mission = runtime::MissionConfig::load(&mission_path).unwrap();
    independent_reader_accepts(&record, &mission.namespace);
}

/// With simulated sensors the plant process runs the observer and the controller reads
/// the estimate: still the same bits as `vessel sim --sensors`, truth and estimate both.
#[test]
fn lockstep_with_sensors_reproduces_vessel_sim_bit_for_bit() {
    let _turn = serial();
    let (recorded, ..) = recorded_as_simulated(
        "lockstep-rtk",
        "mode = \"lockstep\"\nduration = 20.0\n[reference]\nscenario = \"sine\"\n[controller]\n[plant]\nsensors = \"rtk\"\nsensor_seed = 4\n",
    );
    assert!(recorded.with_truth);
    assert!(
        recorded.rows.iter().any(|r| r.est_err_x != 0.0),
        "an estimate, not the truth"
    );
}

/// In a sea state the simulated plant publishes the water and air it simulates, and the
/// recording's rows carry them as `vessel sim`'s do: the same bits, the true current and
/// the wind and wave force included, so the report's velocity through the water and
/// sideslip are `vessel sim`'s.
#[test]
fn lockstep_in_a_sea_state_records_the_environment_vessel_sim_sees() {
    let _turn = serial();
    let (recorded, mission, _dir, record) = recorded_as_simulated(
        "lockstep-sea",
        "mode = \"lockstep\"\nduration = 20.0\n[reference]\nscenario = \"sine\"\n[environment]\nsea_state = \"moderate\"\n",
    );
    let last = recorded.rows.last().unwrap();
    assert!(
        last.true_current_east != 0.0 && last.env_y != 0.0,
        "{last:?}"
    );
    if let Some(report) = common::check_recording(&record, &mission.namespace, true) {
        assert!(report.contains("environment_truth"), "{report}");
    }
}

#[test]
fn realtime_at_high_time_scale_tracks_the_circle() {
    let _turn = serial();
    let (_dir, mission_path, record) = write_mission(
        "realtime",
        "mode = \"realtime\"\nduration = 150.0\ntime_scale = 10.0\n[reference]\nscenario = \"circle\"\n[controller]\n[plant]\n",
    );
    // While it runs, a second launch on the same namespace must refuse.
    let second_dir = common::TestDir::new("realtime-second");
    let path = mission_path.clone();
    let first = std::thread::spawn(move || run(&path));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let second = launch(
        &LaunchOptions {
            mission_file: Some(mission_path.clone()),
            namespace: None,
            mode: None,
            time_scale: None,
            duration: None,
            max_restarts: None,
            bin_dir: Some(bin_dir()),
            record: Some(second_dir.join("run.mcap")),
            verbose_children: false,
            child_logs: None,
            zenoh: None,
            live: None,
            live_port: None,
            faults: Vec::new(),
            timing: None,
        },
        &Shutdown::never(),
    );
    let err = second
        .expect_err("a second set on the same namespace must be refused")
        .to_string();
    assert!(err.contains("in use by a live process set"), "{err}");

    let outcome = first.join().unwrap();
    assert!(outcome.success, "{}", outcome.reason);
    let recorded = vessel::report::read(&record).unwrap();
    let metrics = vessel::metrics::compute("realtime", &recorded.rows, 50.0);
    println!("realtime x10, 150 s: {:?}", metrics.errors);
    // The paper's bounds for the circle; realtime adds at most a period of delay.
    assert!(metrics.errors.y_b.inf <= 0.45, "{:?}", metrics.errors.y_b);
    assert!(metrics.errors.x_b.inf <= 1.1, "{:?}", metrics.errors.x_b);
    // 150 s at 100 Hz is 15 000 cycles; a few may be degraded (no telemetry) under load.
    assert!(
        recorded.rows.len() > 14_000,
        "{} controller cycles recorded",
        recorded.rows.len()
    );
}

#[test]
fn bad_input_gives_one_clear_error_line() {
    let vessel = env!("CARGO_BIN_EXE_vessel");
    let dir = common::TestDir::new("badinput");
    let cases = [
        ("missing.toml", None, "cannot read mission file"),
        ("unknown.toml", Some("name = \"x\"\nduration = 10.0\nspeed = 3\n[reference]\n[controller]\n[plant]\n"), "unknown field `speed`"),
        ("range.toml", Some("name = \"x\"\nduration = 10.0\n[reference]\n[controller]\nrate_hz = -5.0\n[plant]\n"), "controller.rate_hz"),
        ("syntax.toml", Some("name = \"x\"\nduration = \n"), "line"),
    ];
    for (file, body, expected) in cases {
        let path = dir.join(file);
        if let Some(body) = body {
            std::fs::write(&path, body).unwrap();
        }
        let out = std::process::Command::new(vessel)
            .args([
                "launch",
                path.to_str().unwrap(),
                "--namespace",
                &format!("bad-{}", std::process::id()),
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert!(!out.status.success(), "{file}: must fail");
        assert_eq!(errors.len(), 1, "{file}: {stderr}");
        assert!(errors[0].contains(expected), "{file}: {}", errors[0]);
    }
}
