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
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .open(&path)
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
        file.set_len(0)?;
        file.rewind()?;
        write!(file, "{}", std::process::id())?;
        file.flush()?;
        Ok(Self { _file: file, path })
    }
}
