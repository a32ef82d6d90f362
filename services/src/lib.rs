//! The contract between the vessel's processes: the fixed-layout samples they exchange,
//! the service names they meet under, and the checks every receiver applies.
//!
//! Nothing here does control or physics; nothing here opens IPC ports either. Both
//! sides of every service depend on this crate, so a change here changes the contract.

pub mod clock;
pub mod error;
pub mod histogram;
pub mod ipc;
pub mod mission;
pub mod process;
pub mod rt;
pub mod samples;
pub mod schedule;
pub mod sequence;
pub mod service_names;
pub mod shutdown;

pub use clock::MissionClock;
pub use error::{NamespaceError, ValidationError};
pub use mission::{MissionConfig, MissionError, Mode, Schedule};
pub use samples::*;
pub use service_names::ServiceNames;
