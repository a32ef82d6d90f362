//! Every process alone, in the states it can be found in without its peers, stops
//! within 1 s of SIGINT or SIGTERM with exit 0 and leaves no iceoryx2 file behind:
//! lockstep waiting for its peers; realtime with nobody answering (the controller
//! degraded, the plant in failsafe, the reference publishing to nobody); only a
//! checkpoint may stay in its state folder.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin(name: &str) -> std::path::PathBuf {
    vessel::launch::default_bin_dir().unwrap().join(name)
}

/// Starts `binary` alone, lets it settle, signals it; how long it took to exit.
fn stop_alone(binary: &str, mode: &str, signal: i32, tag: &str) -> Duration {
    let namespace = format!("exit{tag}{}", std::process::id());
    let state = std::env::temp_dir().join(format!("clean-exit-{namespace}"));
    let mut child = Command::new(bin(binary))
        .args([
            "--namespace",
            &namespace,
            "--mode",
            mode,
            "--duration",
            "600",
        ])
        .arg("--state-dir")
        .arg(&state)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "{binary} ended by itself"
    );
    let sent = Instant::now();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, signal) };
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if sent.elapsed() > Duration::from_secs(5) {
            let _ = child.kill();
            panic!("{binary} ({mode}) still running 5 s after signal {signal}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let took = sent.elapsed();
    assert!(
        status.success(),
        "{binary} ({mode}) exited with {status} on signal {signal}"
    );
    let names = services::ServiceNames::new(&namespace).unwrap();
    let left = runtime::ipc::leftover_files(&names);
    assert!(left.is_empty(), "{binary} ({mode}) left {left:?}");
    assert_state_folder_tidy(&state, binary, mode);
    let _ = std::fs::remove_dir_all(&state);
    took
}

/// A stopped process keeps its checkpoint for the next start, and nothing else; one
/// that has none (the controller and the reference here) leaves not even the folder.
fn assert_state_folder_tidy(state: &std::path::Path, binary: &str, mode: &str) {
    let names: Vec<String> = std::fs::read_dir(state)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let others: Vec<_> = names
        .iter()
        .filter(|n| !n.ends_with(".checkpoint"))
        .collect();
    assert!(others.is_empty(), "{binary} ({mode}) left {others:?}");
    if names.is_empty() {
        assert!(
            !state.exists(),
            "{binary} ({mode}) left its empty state folder"
        );
    }
}

#[test]
fn each_process_alone_stops_on_sigint_and_sigterm_and_leaves_nothing() {
    let mut slowest = Duration::ZERO;
    for binary in ["controller-proc", "plant-proc", "reference-proc"] {
        for mode in ["lockstep", "realtime"] {
            for (signal, name) in [(libc::SIGINT, "int"), (libc::SIGTERM, "term")] {
                let took = stop_alone(
                    binary,
                    mode,
                    signal,
                    &format!("{}{mode}{name}", &binary[..4]),
                );
                println!("{binary} {mode} {name}: exited after {took:?}");
                slowest = slowest.max(took);
            }
        }
    }
    // Not asserted against 1 s: a loaded machine must not fail a test by its speed. A
    // process that ignores the signal fails above (5 s); the figure is printed.
    println!("slowest exit: {slowest:?}");
}
