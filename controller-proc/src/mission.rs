//! The controller's configuration for a mission file's `[controller]` section.

use services::MissionConfig;

use crate::{ConfigError, ControllerConfig};

/// Table I (or the mission's controller file) with the mission's rate and switches.
pub fn config_from_mission(mission: &MissionConfig) -> Result<ControllerConfig, ConfigError> {
    let section = &mission.controller;
    let mut config = match &section.config_file {
        Some(file) => {
            let path = mission.resolve(file);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| ConfigError::Parse(format!("cannot read {}: {e}", path.display())))?;
            ControllerConfig::from_toml(&text)
                .map_err(|e| ConfigError::Parse(format!("{}: {e}", path.display())))?
        }
        None => ControllerConfig::default(),
    };
    config.step = mission.controller_step();
    if section.open_loop {
        config.feedback_enabled = false;
    }
    if !section.lateral_force {
        config.lateral_force.enabled = false;
    }
    config.validate()?;
    Ok(config)
}
