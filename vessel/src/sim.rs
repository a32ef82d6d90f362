//! The in-process closed loop: reference, controller and vessel in one process, no IPC,
//! deterministic. The same step functions the processes call.

use controller_proc::{ControllerConfig, Measurement, MnlTlc, Reference};
use plant_proc::{ActuatorInput, PlantState, Vessel, VesselParams};
use reference_proc::{Trajectory, TrajectoryConfig};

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
    #[error("duration must be a positive number of seconds, got {0}")]
    BadDuration(f64),
}

/// The vessel's initial state: at rest at the trajectory's start, bow along its course.
pub fn initial_state(trajectory: &Trajectory) -> PlantState {
    let start = trajectory.at(0.0);
    PlantState {
        x: start.position[0],
        y: start.position[1],
        psi: start.course,
        ..Default::default()
    }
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
    let mut controller = MnlTlc::new(config.controller)?;
    let mut vessel = Vessel::new(config.vessel, initial_state(&trajectory))?;
    let dt = config.controller.step;
    let steps = (config.duration / dt).round() as usize;
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        // Mission time from the step index, not by accumulation: lockstep reproduces it.
        let t = k as f64 * dt;
        let point = trajectory.at(t);
        let reference = Reference::from(&point.to_sample(k as u64));
        let state = *vessel.state();
        let measured = Measurement {
            x: state.x,
            y: state.y,
            psi: state.psi,
            u: state.u,
            v: state.v,
            r: state.r,
        };
        let signals = controller.step(&reference, &measured);
        rows.push(TraceRow::new(t, &reference, &state, &signals));
        if k == steps {
            break;
        }
        let input = ActuatorInput {
            shaft_speed: signals.allocation.shaft_speed,
            rudder_angle: signals.allocation.rudder_angle,
        };
        vessel.advance(input, dt, config.plant_step)?;
        if k % 2000 == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    progress(1.0);
    Ok(rows)
}
