//! The trajectory for a mission file's `[reference]` section.

use services::mission::Scenario;
use services::MissionConfig;

use crate::{ReferenceError, TrajectoryConfig};

pub fn trajectory_from_mission(
    mission: &MissionConfig,
) -> Result<TrajectoryConfig, ReferenceError> {
    let r = &mission.reference;
    let mut config = match r.scenario {
        Scenario::Circle => TrajectoryConfig::paper_circle(),
        Scenario::Sine => TrajectoryConfig::paper_sine(),
        Scenario::Line => TrajectoryConfig::line(),
        Scenario::Path => {
            let file = r.path_file.as_ref().ok_or_else(|| {
                ReferenceError::BadPathFile("scenario \"path\" needs reference.path_file".into())
            })?;
            let path = mission.resolve(file);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                ReferenceError::BadPathFile(format!("cannot read {}: {e}", path.display()))
            })?;
            TrajectoryConfig::from_path_toml(&text)
                .map_err(|e| ReferenceError::BadPathFile(format!("{}: {e}", path.display())))?
        }
    };
    if r.ramp_duration > 0.0 {
        config.ramp_duration = r.ramp_duration;
    }
    crate::Trajectory::new(&config)?;
    Ok(config)
}
