//! The runtime every process of the set shares, written once: the mission file (the one
//! configuration model) and its resolution into the libraries' configurations, iceoryx2
//! ports, the mission clock, the time-triggered wait, realtime options, checkpoints,
//! shutdown and the process `main`.
//!
//! The samples themselves are the contract (`services`); the math is in the pure
//! libraries (`vessel-model`, `mnl-tlc`, `trajectory`). See `docs/architecture.md`.

pub mod capability;
pub mod checkpoint;
pub mod clock;
pub mod driver;
pub mod estimation;
pub mod feasibility;
pub mod histogram;
pub mod ipc;
pub mod loop_timing;
pub mod mission;
pub mod mission_bridge;
pub mod mission_zenoh;
pub mod notify;
pub mod plant_timing;
pub mod process;
pub mod resolve;
pub mod rng;
pub mod rt;
pub mod schedule;
pub mod shutdown;

pub use clock::MissionClock;
pub use mission::{MissionConfig, MissionError, Mode, Schedule};
pub use resolve::ConfigError;
