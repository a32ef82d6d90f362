//! The launcher itself killed (SIGKILL) mid-mission: its processes notice (each gets
//! SIGTERM from the kernel, PR_SET_PDEATHSIG) and stop cleanly, none is orphaned, the
//! recording so far stays readable, and a new launch of the same mission continues it
//! on the same clock from the checkpoints, the boat where it was. Afterwards nothing of
//! the namespace is left.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn launch(namespace: &str, record: &Path, log: &Path) -> Child {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    Command::new(vessel::launch::default_bin_dir().unwrap().join("vessel"))
        .arg("launch")
        .arg(root.join("config/missions/circle-realtime.toml"))
        .args([
            "--namespace",
            namespace,
            "--time-scale",
            "5",
            "--duration",
            "60",
        ])
        .args(["--no-plots", "--record"])
        .arg(record)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap()
}

/// Pids of processes whose command line names `namespace`.
fn set_members(namespace: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
        let zombie = std::fs::read_to_string(entry.path().join("stat")).is_ok_and(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|r| r.trim_start().starts_with('Z'))
        });
        if !zombie && String::from_utf8_lossy(&cmdline).contains(namespace) {
            pids.push(pid);
        }
    }
    pids
}

#[test]
fn a_killed_launcher_takes_its_set_down_and_a_new_launch_resumes_the_mission() {
    let namespace = format!("it-lk-{}", std::process::id());
    let dir: PathBuf = std::env::temp_dir().join("vessel-tests").join(&namespace);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (first, second) = (dir.join("first.mcap"), dir.join("second.mcap"));

    let mut launcher = launch(&namespace, &first, &dir.join("first.log"));
    std::thread::sleep(Duration::from_secs(5));
    assert!(
        launcher.try_wait().unwrap().is_none(),
        "the mission ended by itself"
    );
    launcher.kill().unwrap();
    launcher.wait().unwrap();
    let killed = Instant::now();
    while !set_members(&namespace).is_empty() && killed.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let orphans = set_members(&namespace);
    println!("set down {:?} after the launcher's kill", killed.elapsed());
    assert!(orphans.is_empty(), "orphaned processes: {orphans:?}");

    let so_far = vessel::report::read(&first).expect("the recording so far is readable");
    let left_at = so_far.rows.last().expect("rows recorded").t;
    println!(
        "first launch recorded up to {left_at:.1} s (truncated: {})",
        so_far.truncated
    );
    // The recorder is a process of its own: its launcher's death sent it SIGTERM, like
    // the set's, and it closed the file.
    assert!(!so_far.truncated && left_at > 10.0);

    let mut again = launch(&namespace, &second, &dir.join("second.log"));
    let status = again.wait().unwrap();
    let log = std::fs::read_to_string(dir.join("second.log")).unwrap();
    assert!(status.success(), "{log}");
    assert!(log.contains("resuming it from the checkpoints"), "{log}");
    let resumed = vessel::report::read(&second).unwrap();
    let start = &resumed.rows[0];
    println!(
        "second launch from {:.1} s: x_b {:.3} m, y_b {:.3} m",
        start.t, start.e_xb, start.e_yb
    );
    // On the same clock, later than where the first left off, and the boat where it was
    // left (coasting since), not back at the start.
    let (left, began) = (so_far.rows.last().unwrap(), &so_far.rows[0]);
    let distance = |a: &vessel::trace::TraceRow| (a.x - start.x).hypot(a.y - start.y);
    let coasted = distance(left);
    println!(
        "resumed {coasted:.3} m from where it was left {:.1} s before, {:.3} m from the start",
        start.t - left.t,
        distance(began)
    );
    assert!(start.t > left_at, "{} <= {left_at}", start.t);
    assert!(
        coasted <= 0.2 * (start.t - left.t),
        "the boat jumped {coasted} m"
    );
    assert!(coasted < distance(began), "the boat went back to the start");
    let first_state = resumed.states[0];
    assert!(
        first_state.2 & services::state_flags::RESUMED != 0,
        "the plant resumed its checkpoint"
    );
    let names = services::ServiceNames::new(&namespace).unwrap();
    assert!(runtime::ipc::leftover_files(&names).is_empty());
    assert!(!runtime::process::default_state_dir(&names).exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
