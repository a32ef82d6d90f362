//! Hardware in the loop through the real launcher: the simulated boat speaks NMEA 0183
//! over UDP loopback and plays the MAVLink board; bridge-proc observes and commands by
//! PWM; the controller tracks on the estimate. Judged on the truth the plant records.

mod common;

use std::path::PathBuf;

use runtime::shutdown::Shutdown;
use vessel::launch::{launch, LaunchOptions};

#[test]
fn the_whole_chain_runs_and_tracks_on_the_estimate() {
    let dir = common::TestDir::new("hil");
    let shipped =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/missions/hil-circle.toml");
    let record = dir.join("run.mcap");
    let namespace = format!("it-hil-{}", std::process::id());
    // Ports of its own, so a HIL mission running on the desk does not meet the test.
    let port = 20_000 + (std::process::id() % 20_000) as u16;
    let text = std::fs::read_to_string(&shipped)
        .unwrap()
        .replace(
            "namespace = \"hil\"",
            &format!(
                "namespace = \"{namespace}\"\nrecord = \"{}\"",
                record.display()
            ),
        )
        .replace("127.0.0.1:10110", &format!("127.0.0.1:{port}"))
        .replace("127.0.0.1:14551", &format!("127.0.0.1:{}", port + 1))
        .replace("duration = 300.0", "duration = 25.0");
    let mission: PathBuf = dir.join("hil.toml");
    std::fs::write(&mission, text).unwrap();
    let options = LaunchOptions {
        mission_file: Some(mission.clone()),
        namespace: None,
        mode: None,
        time_scale: None,
        duration: None,
        max_restarts: None,
        bin_dir: Some(vessel::launch::default_bin_dir().unwrap()),
        record: None,
        verbose_children: false,
        child_logs: None,
        zenoh: None,
        live: None,
        live_port: None,
        faults: Vec::new(),
        timing: None,
    };
    let outcome = launch(&options, &Shutdown::never()).unwrap();
    assert!(outcome.success, "{}", outcome.reason);
    assert!(
        outcome.leftover_files.is_empty(),
        "{:?}",
        outcome.leftover_files
    );

    let run = vessel::report::read(&record).unwrap();
    assert!(run.with_truth, "the plant's truth is in the recording");
    assert!(run.rows.len() > 2000, "{} cycles", run.rows.len());
    let m = vessel::metrics::compute("hil", &run.rows, 10.0);
    let e = vessel::metrics::estimation(&run.rows);
    println!("HIL 25 s: true errors {:?}\nestimate {e:?}", m.errors);
    // rtk: 2 cm fixes; the estimate is better than one fix, and u, v, r are estimated
    // though nothing measures u or v.
    assert!(e.x_m < 0.02 && e.y_m < 0.02, "{e:?}");
    assert!(
        e.u_m_s < 0.005 && e.v_m_s < 0.005 && e.r_rad_s < 0.002,
        "{e:?}"
    );
    assert_eq!(e.dead_reckoning_s, 0.0);
    // The start-up of the circle in 25 s: `vessel sim --sensors rtk` peaks at 0.19 m.
    assert!(m.errors.y_b.inf < 0.35, "{:?}", m.errors.y_b);

    if let Some(report) = common::check_recording(&record, &namespace, false) {
        for topic in ["plant_truth", "sensors/gnss", "sensors/heading"] {
            assert!(report.contains(topic), "{topic} missing: {report}");
        }
    }
}
