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
}
