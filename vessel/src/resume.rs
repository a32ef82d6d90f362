//! A mission that outlives its launcher. A realtime launch writes its mission clock's
//! epoch beside the processes' checkpoints; a launcher started again after one that died
//! (SIGKILL, a crash, a power cut of the launcher alone) finds it, continues the same
//! mission on the same clock, and the restarted processes resume from their checkpoints
//! instead of refusing them as another mission's. A launch that ends, however it ends,
//! removes the file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use runtime::{MissionConfig, Mode};
use serde::{Deserialize, Serialize};
use services::ServiceNames;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Unfinished {
    mission: String,
    epoch_ns: u64,
    time_scale: f64,
    duration: f64,
}

/// `<state dir>/launch.json` of a namespace.
pub struct ResumeFile {
    dir: PathBuf,
    path: PathBuf,
}

impl ResumeFile {
    pub fn of(names: &ServiceNames) -> Self {
        let dir = runtime::process::default_state_dir(names);
        let path = dir.join("launch.json");
        Self { dir, path }
    }

    /// The epoch of this same mission, if a launcher of it died before its end: the same
    /// name, mode and time scale, and the mission clock now inside its duration.
    pub fn unfinished(&self, mission: &MissionConfig, now_ns: u64) -> Option<u64> {
        let text = std::fs::read_to_string(&self.path).ok()?;
        let found: Unfinished = serde_json::from_str(&text).ok()?;
        let same = found.mission == mission.name
            && mission.mode == Mode::Realtime
            && found.time_scale == mission.time_scale
            && found.duration == mission.duration;
        let elapsed = now_ns.checked_sub(found.epoch_ns)? as f64 * 1e-9 * found.time_scale;
        (same && elapsed < found.duration).then_some(found.epoch_ns)
    }

    /// Written at the start of a realtime launch.
    pub fn write(&self, mission: &MissionConfig, epoch_ns: u64) -> Result<()> {
        runtime::process::create_private_dir(&self.dir).map_err(anyhow::Error::msg)?;
        let record = Unfinished {
            mission: mission.name.clone(),
            epoch_ns,
            time_scale: mission.time_scale,
            duration: mission.duration,
        };
        let text = serde_json::to_string(&record).expect("serialises");
        std::fs::write(&self.path, text)
            .with_context(|| format!("cannot write {}", self.path.display()))
    }

    pub fn remove(&self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_same_unfinished_realtime_mission_resumes() {
        let names = ServiceNames::new(&format!("resume-{}", std::process::id())).unwrap();
        let file = ResumeFile::of(&names);
        let mut mission = MissionConfig::builtin_default();
        mission.mode = Mode::Realtime;
        mission.time_scale = 2.0;
        mission.duration = 100.0;
        let epoch = 1_000_000_000_000;
        file.write(&mission, epoch).unwrap();
        let at = |mission_s: f64| epoch + (mission_s / 2.0 * 1e9) as u64;
        assert_eq!(file.unfinished(&mission, at(50.0)), Some(epoch));
        assert_eq!(file.unfinished(&mission, at(100.5)), None, "over");
        assert_eq!(
            file.unfinished(&mission, epoch - 1),
            None,
            "a clock from before"
        );
        let other = MissionConfig {
            name: "other".into(),
            ..mission.clone()
        };
        assert_eq!(file.unfinished(&other, at(50.0)), None);
        let faster = MissionConfig {
            time_scale: 4.0,
            ..mission.clone()
        };
        assert_eq!(file.unfinished(&faster, at(50.0)), None);
        file.remove();
        assert_eq!(file.unfinished(&mission, at(50.0)), None);
        runtime::process::remove_empty_dir(&file.dir);
    }
}
