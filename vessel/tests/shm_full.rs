//! /dev/shm full at start: `vessel launch` refuses in one clear line and creates nothing
//! (no shared memory, no iceoryx2 file, no recording, no checkpoint folder). Needs root
//! and util-linux's `unshare` (CI runs as root): the launch runs in a private mount
//! namespace with a 256 KiB tmpfs on /dev/shm, the machine's own untouched.

use std::process::Command;

#[test]
fn a_full_dev_shm_is_refused_before_anything_is_created() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        println!("not checked: a mount namespace needs root");
        return;
    }
    if Command::new("unshare").arg("--version").output().is_err() {
        println!("not checked: util-linux's unshare is missing");
        return;
    }
    let vessel = vessel::launch::default_bin_dir().unwrap().join("vessel");
    let namespace = format!("it-shm-{}", std::process::id());
    let record = std::env::temp_dir().join(format!("{namespace}.mcap"));
    let script = format!(
        "mount -t tmpfs -o size=256k tmpfs /dev/shm || exit 99; \
         {} launch --namespace {namespace} --duration 5 --no-plots --record {}; \
         echo rc=$?; ls -A /dev/shm",
        vessel.display(),
        record.display()
    );
    let out = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c", &script])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    println!("{stdout}\n{stderr}");
    if out.status.code() == Some(99) {
        println!("not checked: this machine refuses a tmpfs mount here");
        return;
    }
    assert!(stdout.contains("rc=1"), "{stdout}");
    assert!(
        stderr.contains("/dev/shm has") && stderr.contains("nothing was started"),
        "{stderr}"
    );
    let error_lines = stderr.lines().filter(|l| l.starts_with("error")).count();
    assert_eq!(error_lines, 1, "{stderr}");
    let after = stdout.split("rc=1").nth(1).unwrap_or_default();
    assert!(after.trim().is_empty(), "left in /dev/shm: {after}");
    assert!(!record.exists(), "a recording was created");
    let names = services::ServiceNames::new(&namespace).unwrap();
    assert!(runtime::ipc::leftover_files(&names).is_empty());
    assert!(!runtime::process::default_state_dir(&names).exists());
}
