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

/// Largest waypoint coordinate, radius, amplitude or wavelength, m: 100 km, far beyond a
/// model basin and well inside the position the samples carry (1e6 m), so a path that
/// loads is one whose reference the controller can accept.
pub const MAX_EXTENT_M: f64 = 1.0e5;
/// Fastest trajectory, m/s: the samples' speed limit.
pub const MAX_SPEED_M_S: f64 = 20.0;
/// Longest speed ramp from rest, s.
pub const MAX_RAMP_S: f64 = 1.0e5;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ReferenceError {
    #[error("bad path: {0}")]
    BadPath(String),
    #[error("bad path file: {0}")]
    BadPathFile(String),
    #[error("bad trajectory parameter: {0}")]
    BadParameter(String),
}
