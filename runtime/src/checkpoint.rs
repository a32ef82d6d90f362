//! Checkpoints: what a process must not lose when it is killed (the plant's vessel
//! state, the controller's integrators), in one serde format through one helper.
//!
//! A checkpoint is JSON `{"epoch_ns": ..., "mission_time": ..., "data": ...}`, written
//! atomically (temporary file, then rename) so a kill mid-write leaves the previous one.
//! It belongs to one mission, the one with its clock epoch; another mission's, or one
//! that does not parse, is refused with the reason, never applied.

use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Envelope<T> {
    epoch_ns: u64,
    mission_time: f64,
    data: T,
}

/// Why a checkpoint was not used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("no checkpoint at {0}")]
    Missing(PathBuf),
    #[error("checkpoint {path} is unreadable: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("checkpoint {path} belongs to another mission (epoch {found}, this one {expected})")]
    ForeignEpoch {
        path: PathBuf,
        found: u64,
        expected: u64,
    },
    #[error("cannot write checkpoint {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// One process's checkpoint file.
#[derive(Debug, Clone)]
pub struct CheckpointFile {
    path: PathBuf,
    epoch_ns: u64,
}

impl CheckpointFile {
    /// `<dir>/<name>.checkpoint`, for the mission with this clock epoch.
    pub fn new(dir: &Path, name: &str, epoch_ns: u64) -> Self {
        Self {
            path: dir.join(format!("{name}.checkpoint")),
            epoch_ns,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `data` as of `mission_time` atomically.
    pub fn save<T: Serialize>(&self, mission_time: f64, data: &T) -> Result<(), CheckpointError> {
        let envelope = Envelope {
            epoch_ns: self.epoch_ns,
            mission_time,
            data,
        };
        let text = serde_json::to_string(&envelope).expect("checkpoints serialise");
        let tmp = self.path.with_extension("tmp");
        let write = || std::fs::write(&tmp, &text).and_then(|_| std::fs::rename(&tmp, &self.path));
        let result = match write() {
            // A peer that ended removed the folder while it was empty: make it again.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => self
                .path
                .parent()
                .map_or(Ok(()), |dir| {
                    crate::process::create_private_dir(dir).map_err(std::io::Error::other)
                })
                .and_then(|_| write()),
            other => other,
        };
        result.map_err(|source| CheckpointError::Write {
            path: self.path.clone(),
            source,
        })
    }

    /// The checkpoint's mission time and data, if it belongs to this mission.
    pub fn load<T: DeserializeOwned>(&self) -> Result<(f64, T), CheckpointError> {
        let text = std::fs::read_to_string(&self.path)
            .map_err(|_| CheckpointError::Missing(self.path.clone()))?;
        let envelope: Envelope<T> =
            serde_json::from_str(&text).map_err(|e| CheckpointError::Corrupt {
                path: self.path.clone(),
                message: e.to_string(),
            })?;
        if envelope.epoch_ns != self.epoch_ns {
            return Err(CheckpointError::ForeignEpoch {
                path: self.path.clone(),
                found: envelope.epoch_ns,
                expected: self.epoch_ns,
            });
        }
        if !envelope.mission_time.is_finite() {
            return Err(CheckpointError::Corrupt {
                path: self.path.clone(),
                message: "mission time is not finite".into(),
            });
        }
        Ok((envelope.mission_time, envelope.data))
    }

    /// Like [`Self::load`], but a checkpoint that exists and is refused is logged, and
    /// a missing one (a first start) is silent.
    pub fn load_or_warn<T: DeserializeOwned>(&self) -> Option<(f64, T)> {
        match self.load() {
            Ok(found) => Some(found),
            Err(CheckpointError::Missing(_)) => None,
            Err(e) => {
                tracing::warn!("{e}; starting without it");
                None
            }
        }
    }

    /// Removes the file (the end of a mission).
    pub fn remove(&self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Writes one process's checkpoints from a background thread, so that the loop's own
/// thread never does file I/O: a save is a write and a rename, which on a journalling
/// file system also starts the file's writeback; measured in the controller at 1 kHz
/// (a save every 10 ms), that was 40 % of its thread's CPU time (docs/latency.md).
///
/// The loop offers the newest checkpoint; the thread writes the newest it has, so a
/// slow disk loses intermediate checkpoints, never the order. [`CheckpointWriter::stop`]
/// writes what is pending and ends the thread: nothing is written after it returns.
pub struct CheckpointWriter<T: Serialize + Send + 'static> {
    file: CheckpointFile,
    shared: std::sync::Arc<WriterShared<T>>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// The thread could not be started: offers are written at once.
    inline: bool,
}

struct WriterShared<T> {
    slot: std::sync::Mutex<WriterSlot<T>>,
    wake: std::sync::Condvar,
}

struct WriterSlot<T> {
    pending: Option<(f64, T)>,
    stop: bool,
    written: u64,
}

impl<T: Serialize + Send + 'static> CheckpointWriter<T> {
    /// Starts the writer's thread. With `idle` (realtime) it runs under SCHED_IDLE, so
    /// it takes only CPU time the loop does not want; lockstep keeps both CPUs busy and
    /// would starve it there, so it runs at normal priority.
    pub fn new(file: CheckpointFile, idle: bool) -> Self {
        let shared = std::sync::Arc::new(WriterShared {
            slot: std::sync::Mutex::new(WriterSlot {
                pending: None,
                stop: false,
                written: 0,
            }),
            wake: std::sync::Condvar::new(),
        });
        let (inner, target) = (shared.clone(), file.clone());
        let thread = std::thread::Builder::new()
            .name("checkpoint".into())
            .spawn(move || {
                if idle {
                    for refusal in crate::rt::background_thread(None) {
                        tracing::debug!("checkpoint writer: {refusal}");
                    }
                }
                write_until_stopped(&inner, &target);
            })
            .map_err(|e| {
                tracing::warn!("no checkpoint thread ({e}): the loop writes its checkpoints itself")
            })
            .ok();
        Self {
            file,
            shared,
            inline: thread.is_none(),
            thread,
        }
    }

    pub fn file(&self) -> &CheckpointFile {
        &self.file
    }

    /// Hands `data` as of `mission_time` to the writer; false if it was not taken (the
    /// writer busy taking the previous one, or stopped). Never blocks on the disk, unless
    /// the thread could not be started: then it writes the checkpoint itself.
    pub fn offer(&self, mission_time: f64, data: T) -> bool {
        let Ok(mut slot) = self.shared.slot.try_lock() else {
            return false;
        };
        if slot.stop {
            return false;
        }
        if self.inline {
            drop(slot);
            if let Err(e) = self.file.save(mission_time, &data) {
                tracing::warn!("{e}");
            }
            return true;
        }
        slot.pending = Some((mission_time, data));
        drop(slot);
        self.shared.wake.notify_one();
        true
    }

    /// Checkpoints written so far.
    pub fn written(&self) -> u64 {
        self.shared.slot.lock().map_or(0, |s| s.written)
    }

    /// Writes what is pending, then ends the thread; later offers are refused.
    pub fn stop(&mut self) {
        if let Ok(mut slot) = self.shared.slot.lock() {
            slot.stop = true;
        }
        self.shared.wake.notify_one();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl<T: Serialize + Send + 'static> Drop for CheckpointWriter<T> {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The writer's thread: waits for an offer, writes it, until stopped with nothing
/// pending. A failure is logged once until a write succeeds again.
fn write_until_stopped<T: Serialize>(shared: &WriterShared<T>, file: &CheckpointFile) {
    let mut failing = false;
    loop {
        let next = {
            let Ok(mut slot) = shared.slot.lock() else {
                return;
            };
            while slot.pending.is_none() && !slot.stop {
                slot = match shared.wake.wait(slot) {
                    Ok(slot) => slot,
                    Err(_) => return,
                };
            }
            slot.pending.take()
        };
        let Some((t, data)) = next else {
            return;
        };
        match file.save(t, &data) {
            Ok(()) => {
                failing = false;
                if let Ok(mut slot) = shared.slot.lock() {
                    slot.written += 1;
                }
            }
            Err(e) if !failing => {
                failing = true;
                tracing::warn!("{e} (said once until a write succeeds)");
            }
            Err(_) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    struct State {
        x: f64,
        y: f64,
    }

    #[test]
    fn round_trips_exactly_and_refuses_foreign_or_corrupt_files() {
        let dir = std::env::temp_dir().join(format!("ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = CheckpointFile::new(&dir, "plant", 42);
        let state = State {
            x: 1.0 / 3.0,
            y: -2.5e-9,
        };
        file.save(0.07, &state).unwrap();
        let (t, back): (f64, State) = file.load().unwrap();
        assert_eq!((t, back), (0.07, state));
        let other = CheckpointFile::new(&dir, "plant", 43);
        assert!(matches!(
            other.load::<State>(),
            Err(CheckpointError::ForeignEpoch { found: 42, .. })
        ));
        std::fs::write(file.path(), "garbage").unwrap();
        assert!(matches!(
            file.load::<State>(),
            Err(CheckpointError::Corrupt { .. })
        ));
        file.remove();
        assert!(matches!(
            file.load::<State>(),
            Err(CheckpointError::Missing(_))
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_removed_by_a_peer_that_ended_is_made_again() {
        let dir = std::env::temp_dir().join(format!("ckpt-gone-{}", std::process::id()));
        let file = CheckpointFile::new(&dir, "plant", 7);
        let state = State { x: 1.0, y: 2.0 };
        file.save(1.5, &state).unwrap();
        assert_eq!(file.load::<State>().unwrap(), (1.5, state));
        crate::process::remove_checkpoint_of(&dir, services::ProcessId::Plant);
        assert!(!dir.exists(), "the emptied folder goes with the checkpoint");
    }

    #[test]
    fn the_writer_writes_the_newest_offer_and_nothing_after_it_stops() {
        let dir = std::env::temp_dir().join(format!("ckpt-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = CheckpointFile::new(&dir, "controller", 9);
        let mut writer = CheckpointWriter::new(file.clone(), true);
        let mut offered = 0;
        for k in 0..200 {
            let state = State {
                x: k as f64,
                y: 0.0,
            };
            while !writer.offer(k as f64 * 0.01, state) {
                std::thread::yield_now();
            }
            offered += 1;
        }
        writer.stop();
        let (t, last): (f64, State) = file.load().unwrap();
        assert_eq!(
            (t, last.x),
            (199.0 * 0.01, 199.0),
            "the last offer is on disk"
        );
        assert!(writer.written() >= 1 && writer.written() <= offered);
        file.remove();
        assert!(
            !writer.offer(5.0, State { x: 1.0, y: 1.0 }),
            "stopped: refused"
        );
        drop(writer);
        assert!(!file.path().exists(), "nothing written after stop");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
