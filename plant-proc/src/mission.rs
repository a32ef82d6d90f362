//! The simulated vessel for a mission file's `[plant]` section.

use services::MissionConfig;

use crate::{DampingSet, PlantError, VesselParams};

#[derive(Debug, thiserror::Error)]
pub enum PlantConfigError {
    #[error("cannot read plant parameters {path}: {message}")]
    File { path: String, message: String },
    #[error(transparent)]
    Invalid(#[from] PlantError),
}

/// CyberShip II (or the mission's parameter file) with the mission's mismatch options.
pub fn params_from_mission(mission: &MissionConfig) -> Result<VesselParams, PlantConfigError> {
    let p = &mission.plant;
    let mut params = match &p.params_file {
        Some(file) => {
            let path = mission.resolve(file);
            let text = std::fs::read_to_string(&path).map_err(|e| PlantConfigError::File {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            toml::from_str(&text).map_err(|e| PlantConfigError::File {
                path: path.display().to_string(),
                message: e.to_string(),
            })?
        }
        None => VesselParams::cybership2(if p.damping == "A" {
            DampingSet::A
        } else {
            DampingSet::B
        }),
    };
    params.rigid_body.I_z *= p.iz_scale;
    if p.x_g != 0.0 {
        params.rigid_body.x_g = p.x_g;
    }
    if p.quadratic_rudder {
        params.propeller_rudder.quadratic_rudder_terms = true;
    }
    if p.current_speed > 0.0 {
        params.current.speed = p.current_speed;
        params.current.direction = p.current_direction_deg.to_radians();
    }
    params.validate()?;
    Ok(params)
}
