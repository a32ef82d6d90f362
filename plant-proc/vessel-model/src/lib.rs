//! CyberShip II in 3 DOF with its propeller, rudder and actuator dynamics: the paper's
//! equations (1)-(16) as plain Rust, with no IPC. `plant-proc` integrates it as the
//! simulated vessel; the controller evaluates the same force functions with its own
//! parameters for its inversions, so each equation lives here once. The numbers and
//! every correction to the printed equations are in `docs/model.md`.

pub mod actuator;
pub mod environment;
pub mod model;
pub mod params;
pub mod rng;
pub mod sensors;
pub mod steady_turn;
pub mod vessel;

pub use params::{DampingSet, VesselParams};
pub use vessel::{ActuatorInput, PlantState, Vessel};

use thiserror::Error;

/// CyberShip II's shaft speed saturation, rad/s.
pub const SHAFT_SPEED_LIMIT_RAD_S: f64 = 16.0;
/// CyberShip II's rudder angle saturation, rad (30 deg).
pub const RUDDER_ANGLE_LIMIT_RAD: f64 = 30.0 * std::f64::consts::PI / 180.0;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error("command field `{0}` is not finite; command rejected")]
    NonFiniteCommand(&'static str),
    #[error("integration step {0} s is not a positive finite number")]
    BadStep(f64),
    #[error("vessel state is not finite")]
    NonFiniteState,
    #[error("vessel parameter `{0}` {1}")]
    BadParameter(&'static str, &'static str),
    #[error("`{0}` {1}")]
    BadEnvironment(&'static str, &'static str),
    #[error(
        "`{name}` = {value} {unit} at model scale is {full_scale:.0} {unit} at full scale \
         (Froude's law, docs/model.md M12), beyond {limit} {unit}: {why}"
    )]
    BeyondNature {
        name: &'static str,
        value: f64,
        full_scale: f64,
        limit: f64,
        unit: &'static str,
        why: &'static str,
    },
    #[error("steady-turn solve did not converge: {0}")]
    NoSteadyTurn(String),
}
