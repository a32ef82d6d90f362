//! The in-process closed loop: reference, controller and vessel in one process, no IPC,
//! deterministic. The same step functions the processes call.

use controller_proc::{ControllerConfig, ControllerNode, MnlTlc};
use plant_proc::{ActuatorInput, PlantState, Vessel, VesselParams};
use reference_proc::{Trajectory, TrajectoryConfig};
use services::{Header, MissionConfig};

use crate::trace::TraceRow;

/// One simulation run.
#[derive(Debug, Clone)]
pub struct SimConfig {
    pub scenario: String,
    pub trajectory: TrajectoryConfig,
    pub controller: ControllerConfig,
    /// The simulated vessel: may differ from the controller's model (mismatch runs).
    pub vessel: VesselParams,
    /// Simulated time, s.
    pub duration: f64,
    /// Largest RK4 step of the plant, s; the plant sub-steps each controller period.
    pub plant_step: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Reference(#[from] reference_proc::ReferenceError),
    #[error(transparent)]
    Controller(#[from] controller_proc::ConfigError),
    #[error("vessel: {0}")]
    Plant(#[from] plant_proc::PlantError),
    #[error(transparent)]
    PlantConfig(#[from] plant_proc::mission::PlantConfigError),
    #[error("duration must be a positive number of seconds, got {0}")]
    BadDuration(f64),
}

impl SimConfig {
    /// The simulation of a mission file: the same configs the processes build from it.
    pub fn from_mission(mission: &MissionConfig) -> Result<Self, SimError> {
        Ok(Self {
            scenario: mission.name.clone(),
            trajectory: reference_proc::mission::trajectory_from_mission(mission)?,
            controller: controller_proc::mission::config_from_mission(mission)?,
            vessel: plant_proc::mission::params_from_mission(mission)?,
            duration: mission.steps() as f64 * mission.controller_step(),
            plant_step: mission.plant.integration_step,
        })
    }
}

/// The vessel's initial state: at rest at the trajectory's start, bow along its course.
pub fn initial_state(trajectory: &Trajectory) -> PlantState {
    let start = trajectory.at(0.0);
    PlantState::at_rest(start.position, start.course)
}

/// Runs the closed loop for `config.duration` and returns one row per controller step.
/// `progress` is called now and then with the fraction done.
pub fn simulate(
    config: &SimConfig,
    mut progress: impl FnMut(f64),
) -> Result<Vec<TraceRow>, SimError> {
    if !(config.duration.is_finite() && config.duration > 0.0) {
        return Err(SimError::BadDuration(config.duration));
    }
    let trajectory = Trajectory::new(&config.trajectory)?;
    let controller = MnlTlc::new(config.controller)?;
    let mut vessel = Vessel::new(config.vessel, initial_state(&trajectory))?;
    let dt = config.controller.step;
    let steps = (config.duration / dt).round() as usize;
    let mut rows = Vec::with_capacity(steps + 1);
    let mut node = ControllerNode::new(controller);
    for k in 0..=steps {
        // Mission time from the step index, not by accumulation: lockstep does the same.
        let t = k as f64 * dt;
        let reference = trajectory.at(t).to_sample(k as u64);
        let state = vessel.state().to_sample(Header::new(k as u64, t), 0);
        let out = node.cycle(t, &state, &reference);
        rows.push(TraceRow::from(&out.telemetry));
        if k == steps {
            break;
        }
        let input = ActuatorInput {
            shaft_speed: out.command.shaft_speed,
            rudder_angle: out.command.rudder_angle,
        };
        vessel.advance(input, dt, config.plant_step)?;
        if k % 2000 == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    progress(1.0);
    Ok(rows)
}
