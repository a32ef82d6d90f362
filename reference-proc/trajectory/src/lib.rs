//! Nominal trajectories for the vessel to track: C2 paths parameterised by arc length
//! (line, circle, sine, rounded waypoint paths) under a speed profile that starts from
//! rest, as pure functions of mission time. No IPC, no CLI: `reference-proc` publishes
//! [`Trajectory::at`], `vessel sim` calls the same function.

pub mod diversion;
pub mod geometry;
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
