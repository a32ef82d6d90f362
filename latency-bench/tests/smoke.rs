//! A short run of the whole bench: every mechanism must deliver its samples and every
//! closed loop must answer. Timings are printed, never asserted (shared machines).

use std::path::PathBuf;
use std::process::Command;

fn bench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_latency-bench"))
}

fn bin_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_BIN_EXE_latency-bench"))
        .parent()
        .unwrap()
        .to_path_buf();
    for name in [
        "plant-proc",
        "controller-proc",
        "reference-proc",
        "vessel",
        "bridge-proc",
    ] {
        assert!(
            dir.join(name).exists(),
            "{} missing: run the workspace's tests (cargo test --workspace), which build it",
            dir.join(name).display()
        );
    }
    dir
}

#[test]
fn every_mechanism_delivers_and_every_closed_loop_answers() {
    let json =
        std::env::temp_dir().join(format!("latency-bench-smoke-{}.json", std::process::id()));
    let png = json.with_extension("png");
    let out = bench()
        .args([
            "--samples",
            "1500",
            "--warmup",
            "100",
            "--rate",
            "2000",
            "--closed-loop",
            "100,1000",
            "--closed-loop-seconds",
            "1",
            "--closed-loop-warmup",
            "0.5",
            "--repeat",
            "2",
            "--nmea-seconds",
            "2",
            "--bin-dir",
        ])
        .arg(bin_dir())
        .arg("--json")
        .arg(&json)
        .arg("--png")
        .arg(&png)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "latency-bench failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = result["rows"].as_array().unwrap();
    let mechanisms = [
        "floor: shared-memory ring",
        "iceoryx2 busy-poll",
        "iceoryx2 WaitSet wake-up",
        "iceoryx2 controller's wait",
        "Unix datagram socket",
        "UDP loopback",
    ];
    for payload in ["VesselState", "ActuatorCommand"] {
        for m in mechanisms {
            let row = rows
                .iter()
                .find(|r| r["mechanism"] == m && r["payload"] == payload)
                .unwrap_or_else(|| panic!("no row for {m} with {payload}"));
            let (sent, lost) = (row["sent"].as_u64().unwrap(), row["lost"].as_u64().unwrap());
            let measured = row["latency"]["count"].as_u64().unwrap();
            assert_eq!(sent, 1600, "{m} {payload}");
            assert!(measured > 0, "{m} with {payload} delivered nothing");
            assert!(measured + lost <= sent - 100, "{m} {payload}: {row}");
        }
    }
    for rate in ["100", "1000"] {
        for kind in [
            "closed loop",
            "controller",
            "clock_nanosleep baseline",
            // The same loop through `vessel launch`, recorder on (what users run).
            "launched: closed loop",
            "launched: controller",
        ] {
            let name = format!("{kind} {rate} Hz");
            let row = rows
                .iter()
                .find(|r| r["mechanism"] == name.as_str())
                .unwrap_or_else(|| panic!("no row for {name}"));
            assert!(
                row["latency"]["count"].as_u64().unwrap() > 0,
                "{name}: {row}"
            );
        }
    }
    // NMEA over UDP through bridge-proc to the state it publishes.
    for name in [
        "bridge-proc at 100 Hz: NMEA sent to state",
        "bridge-proc: fix drained to state",
    ] {
        let row = rows
            .iter()
            .find(|r| r["mechanism"] == name)
            .unwrap_or_else(|| panic!("no row for {name}"));
        assert!(
            row["latency"]["count"].as_u64().unwrap() > 0,
            "{name}: {row}"
        );
    }
    assert!(!result["targets"].as_array().unwrap().is_empty());
    assert_eq!(result["launched"].as_array().unwrap().len(), 2);
    // Each loop's figures pool its two runs.
    for figures in ["controller", "launched"] {
        for l in result[figures].as_array().unwrap() {
            assert_eq!(l["misses_per_run"].as_array().unwrap().len(), 2, "{l}");
        }
    }
    assert_eq!(
        result["leftover_ipc_files"].as_array().unwrap().len(),
        0,
        "{}",
        result["leftover_ipc_files"]
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let _ = std::fs::remove_file(&json);
    let _ = std::fs::remove_file(&png);
}

#[test]
fn bad_options_are_refused_with_a_reason() {
    let out = bench().args(["--rate", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--rate must be in (0, 100000] Hz"), "{err}");
    let out = bench().args(["--cpus", "3"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--cpus needs two CPUs"));
    let out = bench().args(["--closed-loop", "20000"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("(0, 10000] Hz"));
    let out = bench().args(["--fifo", "0"]).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "clap refuses a priority out of 1-99"
    );
}

/// Starts the bench with `args`, sends it SIGTERM a moment after a progress line
/// containing `marker`; its exit status and everything it printed on stderr. A bench
/// that has not ended two minutes after the signal (a stop takes well under a second,
/// a run up to ten minutes here) is killed and fails the test.
fn interrupted_at(args: &str, marker: &str) -> (std::process::ExitStatus, String, u32) {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    // One-way runs kept short: the signal is for what comes after them.
    let quick = "--mechanisms floor --samples 200 --warmup 10 --nmea-seconds 0";
    let mut child = bench()
        .args(quick.split_whitespace().chain(args.split_whitespace()))
        .arg("--bin-dir")
        .arg(bin_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    for line in rx.iter() {
        let at_marker = line.contains(marker);
        seen.push(line);
        if at_marker {
            break;
        }
    }
    // Into the run: its processes are up.
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: kill(2) on our own, unreaped child.
    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    let until = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the bench did not stop after SIGTERM:\n{}", seen.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    reader.join().unwrap();
    seen.extend(rx.try_iter());
    (status, seen.join("\n"), pid)
}

/// The bench failed, said it was interrupted, and left neither its work folder nor a
/// shared-memory file of its namespaces.
fn assert_stopped_cleanly(status: std::process::ExitStatus, pid: u32, stderr: &str) {
    assert!(!status.success(), "{stderr}");
    assert!(stderr.contains("interrupted by a signal"), "{stderr}");
    assert!(
        stderr.contains("iceoryx2 files left behind: none"),
        "{stderr}"
    );
    let work = std::env::temp_dir().join(format!("latency-bench-{pid}"));
    assert!(!work.exists(), "{} left behind", work.display());
    let ours = format!("lb{pid}");
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(&ours))
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
}

/// SIGTERM while the set runs under `vessel launch` (the shore's first run): the bench
/// asks the launcher to stop, says it was interrupted, and leaves nothing behind.
#[test]
fn a_signal_while_the_set_runs_stops_the_bench_and_leaves_nothing() {
    let args = "--closed-loop 0 --shore-link --closed-loop-seconds 60 --repeat 1";
    let (status, stderr, pid) = interrupted_at(args, "with the shore link, the shore watching");
    assert_stopped_cleanly(status, pid, &stderr);
    assert!(
        !stderr.contains("shore stalled"),
        "a run started after the stop: {stderr}"
    );
}

/// SIGTERM while the bench reads a child of its own (the clock_nanosleep baseline): the
/// stop reaches the child, and the bench ends without waiting out the run.
#[test]
fn a_signal_during_the_baseline_reaches_its_child() {
    let args = "--closed-loop 100 --closed-loop-seconds 600 --repeat 1 --no-launched";
    let (status, stderr, pid) = interrupted_at(args, "clock_nanosleep baseline");
    assert_stopped_cleanly(status, pid, &stderr);
    assert!(!stderr.contains("closed loop through"), "{stderr}");
}
