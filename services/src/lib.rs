//! The contract between the vessel's processes: the fixed-layout samples they exchange,
//! the service names they meet under, and the checks every receiver applies.
//!
//! Nothing here does control or physics, and nothing here opens IPC ports (that is
//! `runtime`). Both sides of every service depend on this crate, so a change here
//! changes the contract.

pub mod error;
pub mod process_id;
pub mod samples;
pub mod sensor_samples;
pub mod sequence;
pub mod service_names;
pub mod shore_command;

pub use error::{NamespaceError, ValidationError};
pub use process_id::ProcessId;
pub use samples::*;
pub use sensor_samples::{GnssSample, HeadingSample, SpeedLogSample};
pub use service_names::ServiceNames;
pub use shore_command::{ShoreCommand, ShoreOrder};
