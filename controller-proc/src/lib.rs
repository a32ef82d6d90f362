//! `controller-proc` as a library: the controller node (the MNL-TLC of `mnl-tlc` behind
//! its input checks, degraded mode and warm start) and its ports. The binary is a short
//! wiring of node, ports and a driver of `runtime`.

pub mod inputs;
pub mod node;
pub mod ports;

pub use node::{ControllerNode, CycleOutput, Guarded};

/// What the controller process can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Ipc(#[from] runtime::ipc::IpcError),
    #[error("writing {path}: {source}")]
    TimingFile {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}
