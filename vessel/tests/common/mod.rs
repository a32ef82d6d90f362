//! What several end-to-end tests share.

use std::path::{Path, PathBuf};

/// A test's own folder, `vessel-tests/<tag>-<pid>` in the system's temp folder: removed
/// when the test passes, kept (and named on stderr) when it fails, for a look at what the
/// run left there.
pub struct TestDir(PathBuf);

impl TestDir {
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir()
            .join("vessel-tests")
            .join(format!("{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept for inspection: {}", self.0.display());
            return;
        }
        let _ = std::fs::remove_dir_all(&self.0);
        // The shared parent goes too once the last test's folder is gone.
        if let Some(parent) = self.0.parent() {
            let _ = std::fs::remove_dir(parent);
        }
    }
}

/// Python 3 can import `modules` (.ci/run installs tools/requirements.txt; a newcomer's
/// machine may not have them, and is told so).
pub fn python_has(modules: &str) -> bool {
    let probe = std::process::Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output();
    let ok = probe.is_ok_and(|o| o.status.success());
    if !ok {
        // `.ci/run` installs them: under CI a missing one is a broken install step, not
        // a check to skip.
        assert!(
            std::env::var_os("CI").is_none(),
            "{modules} missing under CI: tools/requirements.txt was not installed"
        );
        println!("not checked ({modules} missing): pip install -r tools/requirements.txt");
    }
    ok
}

/// The MCAP authors' own Python reader and `jsonschema` read `record`: chunk indexes,
/// zstd chunks, every channel's schema fields, every message valid; with `layout`, every
/// plot path of the shipped Foxglove layout resolves. The report, or None when the
/// Python packages are missing (.ci/run installs them; a newcomer's machine may not).
pub fn check_recording(record: &Path, namespace: &str, layout: bool) -> Option<String> {
    if !python_has("mcap, mcap_ros2, jsonschema") {
        return None;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut command = std::process::Command::new("python3");
    command
        .arg(root.join("tools/check_recording.py"))
        .arg(record)
        .args(["--namespace", namespace]);
    if layout {
        command
            .arg("--layout")
            .arg(root.join("deploy/foxglove/layout.json"));
    }
    let out = command.output().unwrap();
    let report = String::from_utf8_lossy(&out.stdout).into_owned();
    println!("{report}");
    assert!(
        out.status.success(),
        "{report}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(report)
}
