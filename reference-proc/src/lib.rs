//! The trajectory planner of `reference-proc`: nominal pose trajectories as pure
//! functions of mission time, with no IPC. The `reference-proc` binary publishes
//! [`Trajectory::at`]; `vessel sim` calls the same function.

pub mod geometry;
pub mod mission;
pub mod quadrature;
pub mod speed_profile;
pub mod trajectory;

pub use trajectory::{Shape, Trajectory, TrajectoryConfig, TrajectoryPoint, Turn};

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ReferenceError {
    #[error("bad path: {0}")]
    BadPath(String),
    #[error("bad path file: {0}")]
    BadPathFile(String),
    #[error("bad trajectory parameter: {0}")]
    BadParameter(String),
}
