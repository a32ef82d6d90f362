//! The vessel of `plant-proc`: CyberShip II in 3 DOF with its propeller and rudder, as
//! plain Rust with no IPC. The `plant-proc` binary wires it to iceoryx2; `vessel sim`
//! calls the same [`Vessel::step`].

pub mod actuator;
pub mod checkpoint;
pub mod latency;
pub mod mission;
pub mod model;
pub mod params;
pub mod steady_turn;
pub mod vessel;
pub mod watchdog;

pub use params::{DampingSet, VesselParams};
pub use vessel::{ActuatorInput, PlantState, Vessel};

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlantError {
    #[error("command field `{0}` is not finite; command rejected")]
    NonFiniteCommand(&'static str),
    #[error("integration step {0} s is not a positive finite number")]
    BadStep(f64),
    #[error("vessel state is not finite")]
    NonFiniteState,
    #[error("vessel parameter `{0}` {1}")]
    BadParameter(&'static str, &'static str),
    #[error("steady-turn solve did not converge: {0}")]
    NoSteadyTurn(String),
}
