//! `plant-proc` as a library: the plant node (the simulated vessel behind its safety
//! watchdog) and its ports. The vessel itself is `vessel-model`; the binary is a short
//! wiring of node, ports and a driver of `runtime`.

pub mod hil;
pub mod node;
pub mod ports;
pub mod watchdog;

pub use node::{PlantCheckpoint, PlantNode};
