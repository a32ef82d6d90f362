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
    std::env::temp_dir().join("vessel-tlc")
}

impl NamespaceLock {
    pub fn acquire(namespace: &str) -> Result<Self> {
        let dir = lock_dir();
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join(format!("{namespace}.lock"));
        // The holder removes the file when it lets go: one that opened it just before
        // holds a lock on a file no longer there, so it checks and tries again.
        for _ in 0..100 {
            let file = open_and_lock(&path, namespace)?;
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

/// Opens the lock file and takes its exclusive lock, or says who holds it.
fn open_and_lock(path: &std::path::Path, namespace: &str) -> Result<File> {
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot open lock file {}", path.display()))?;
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
    Ok(file)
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
    /// sees it gone and makes its own.
    fn drop(&mut self) {
        if same_file(&self._file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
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
