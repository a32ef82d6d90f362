//! Another Unix user kept out of a running set: it can neither join it as a process of
//! the set (publish a command, read the state) nor open any of its shared-memory files,
//! the iceoryx2 node counter included. Needs root (CI runs as root) to act as `nobody`;
//! elsewhere it says so and checks nothing.

use std::process::{Command, Stdio};
use std::time::Duration;

fn as_nobody() -> Command {
    let mut c = Command::new("setpriv");
    c.args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"]);
    c
}

#[test]
fn a_second_user_can_neither_join_the_set_nor_open_its_files() {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let setpriv = Command::new("setpriv")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !root || !setpriv {
        println!("not checked: needs root and setpriv to act as another user");
        return;
    }
    let bin = vessel::launch::default_bin_dir().unwrap();
    let namespace = format!("otheruser{}", std::process::id());
    let state = std::env::temp_dir().join(format!("other-user-{namespace}"));
    let mut plant = Command::new(bin.join("plant-proc"))
        .args(["--namespace", &namespace, "--duration", "600"])
        .arg("--state-dir")
        .arg(&state)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let names = services::ServiceNames::new(&namespace).unwrap();
    let files = runtime::ipc::leftover_files(&names);
    let joined = as_nobody()
        .arg(bin.join("controller-proc"))
        .args([
            "--namespace",
            &namespace,
            "--duration",
            "5",
            "--state-dir",
            "/tmp",
        ])
        .output()
        .unwrap();
    let opened: Vec<_> = files
        .iter()
        .filter(|f| {
            as_nobody()
                .arg("cat")
                .arg(f)
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .collect();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(plant.id() as i32, libc::SIGINT) };
    let _ = plant.wait();
    let _ = std::fs::remove_dir_all(&state);
    let err = String::from_utf8_lossy(&joined.stderr);
    assert!(
        !joined.status.success(),
        "another user joined the set: {err}"
    );
    println!(
        "the other user's controller-proc: {}",
        err.lines().last().unwrap_or("")
    );
    assert!(files.len() > 3, "{files:?}");
    assert!(opened.is_empty(), "another user opened {opened:?}");
    println!(
        "{} files of the set, none opened by the other user",
        files.len()
    );
}
