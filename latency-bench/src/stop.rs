//! Ctrl-C and SIGTERM: the bench stops the run under way (its children asked to stop,
//! as `vessel launch` asks its processes), removes what it made, and exits with an error
//! that says so. A bench killed outright (SIGKILL) cannot; the next one removes what a
//! dead bench left (`sweep_dead`).

use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use runtime::shutdown::Shutdown;

static STOP: OnceLock<Shutdown> = OnceLock::new();

/// The run was stopped by a signal.
#[derive(Debug, thiserror::Error)]
#[error("interrupted by a signal; the run under way was stopped and its files removed")]
pub struct Interrupted;

/// Children the bench is blocked on (reading their result), signalled when a stop comes,
/// and whether the watcher has passed the stop on already.
static WAITED_ON: Mutex<(Vec<u32>, bool)> = Mutex::new((Vec::new(), false));

/// Registers SIGINT and SIGTERM (a second one of the same kind ends the bench at once),
/// and a thread that passes a stop on to the children the bench is blocked on.
pub fn install() -> std::io::Result<()> {
    if STOP.get().is_none() {
        let _ = STOP.set(Shutdown::install()?);
        std::thread::Builder::new()
            .name("stop-watcher".into())
            .spawn(|| {
                while !requested() {
                    std::thread::sleep(Duration::from_millis(50));
                }
                let mut waited_on = WAITED_ON.lock().unwrap_or_else(|e| e.into_inner());
                for &pid in &waited_on.0 {
                    // SAFETY: kill(2) on a child still registered, so not yet reaped:
                    // its pid cannot have been reused.
                    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
                }
                waited_on.1 = true;
            })?;
    }
    Ok(())
}

/// A child the bench blocks on; a stop signals it until this is dropped. Drop it before
/// reaping the child (`wait`), so a pid is never signalled after it could be reused.
pub struct WaitedOn(u32);

impl WaitedOn {
    pub fn new(child: &std::process::Child) -> Self {
        let pid = child.id();
        let mut waited_on = WAITED_ON.lock().unwrap_or_else(|e| e.into_inner());
        waited_on.0.push(pid);
        // The watcher passed the stop on before this child was registered.
        if waited_on.1 {
            // SAFETY: kill(2) on our own child, not yet reaped.
            unsafe { libc::kill(pid as i32, libc::SIGTERM) };
        }
        Self(pid)
    }
}

impl Drop for WaitedOn {
    fn drop(&mut self) {
        let mut waited_on = WAITED_ON.lock().unwrap_or_else(|e| e.into_inner());
        waited_on.0.retain(|&p| p != self.0);
    }
}

pub fn requested() -> bool {
    STOP.get().is_some_and(Shutdown::requested)
}

/// Err(Interrupted) once a stop was asked for: called between runs.
pub fn check() -> Result<(), Interrupted> {
    match requested() {
        true => Err(Interrupted),
        false => Ok(()),
    }
}

/// Removes the work folders (`prefix` + pid) in `dir` of benches no longer running.
pub fn sweep_dead(dir: &std::path::Path, prefix: &str) -> Vec<std::path::PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|p| p.parse::<i32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() as i32 && !alive(pid) {
            let path = entry.path();
            let gone = match path.is_dir() {
                true => std::fs::remove_dir_all(&path),
                false => std::fs::remove_file(&path),
            };
            if gone.is_ok() {
                removed.push(path);
            }
        }
    }
    removed
}

/// Whether a process `pid` exists (kill(2) with signal 0: ESRCH means none).
fn alive(pid: i32) -> bool {
    // SAFETY: signal 0 sends nothing; it only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dead_benchs_folder_goes_and_a_live_ones_stays() {
        let dir = std::env::temp_dir().join(format!("stop-sweep-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // pid 1 is always alive; a pid past the kernel's limit never is.
        let live = dir.join("latency-bench-1");
        let dead = dir.join("latency-bench-2147483646");
        let other = dir.join("something-else-2147483646");
        for d in [&live, &dead, &other] {
            std::fs::create_dir_all(d).unwrap();
        }
        let removed = sweep_dead(&dir, "latency-bench-");
        assert_eq!(removed, vec![dead.clone()]);
        assert!(live.exists() && other.exists() && !dead.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn no_stop_is_asked_before_a_signal() {
        assert!(check().is_ok());
    }
}
