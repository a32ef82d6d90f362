//! One live process set per namespace: the launcher holds an exclusive `flock` on a
//! file named after the namespace. The kernel releases it when the launcher dies, so a
//! crashed launcher never blocks the next one.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::os::unix::io::AsRawFd;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};

pub struct NamespaceLock {
    _file: File,
    pub path: PathBuf,
}

fn lock_dir() -> PathBuf {
    runtime::process::shared_temp_dir()
}

impl NamespaceLock {
    pub fn acquire(namespace: &str) -> Result<Self> {
        let dir = lock_dir();
        let path = dir.join(format!("{namespace}.lock"));
        // The holder removes the file when it lets go: one that opened it just before
        // holds a lock on a file no longer there, so it checks and tries again. The
        // folder goes too once empty, so it is made again on every try.
        for _ in 0..100 {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let Some(file) = open_and_lock(&path, namespace)? else {
                continue;
            };
            if same_file(&file, &path) {
                return Self::claim(file, path);
            }
        }
        bail!(
            "cannot take the lock file {}: it keeps being replaced",
            path.display()
        )
    }

    fn claim(mut file: File, path: PathBuf) -> Result<Self> {
        file.set_len(0)?;
        file.rewind()?;
        write!(file, "{}", std::process::id())?;
        file.flush()?;
        Ok(Self { _file: file, path })
    }
}

/// Opens the lock file and takes its exclusive lock, or says who holds it; None when
/// its folder was removed meanwhile.
fn open_and_lock(path: &std::path::Path, namespace: &str) -> Result<Option<File>> {
    let opened = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .open(path);
    let mut file = match opened {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        other => other.with_context(|| format!("cannot open lock file {}", path.display()))?,
    };
    // SAFETY: flock on a descriptor we own.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if rc != 0 {
        let mut holder = String::new();
        let _ = file.read_to_string(&mut holder);
        bail!(
            "namespace `{namespace}` is in use by a live process set (launcher pid {}); stop it or choose another with --namespace",
            holder.trim()
        );
    }
    Ok(Some(file))
}

/// The locked descriptor is still the file at `path` (it was not removed meanwhile).
fn same_file(file: &File, path: &std::path::Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

impl Drop for NamespaceLock {
    /// Leaves no file behind: removed while still locked, so a launcher waiting on it
    /// sees it gone and makes its own; then the folder, if that was the last thing in it.
    fn drop(&mut self) {
        if same_file(&self._file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
        let _ = std::fs::remove_dir(lock_dir());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_and_the_file_goes_with_the_first() {
        let namespace = format!("lock-test-{}", std::process::id());
        let first = NamespaceLock::acquire(&namespace).unwrap();
        let err = NamespaceLock::acquire(&namespace)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("in use"), "{err}");
        let path = first.path.clone();
        assert!(path.exists());
        drop(first);
        assert!(!path.exists(), "the lock file is left behind");
        let again = NamespaceLock::acquire(&namespace).unwrap();
        drop(again);
    }
}
