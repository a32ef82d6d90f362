//! The launcher's own view of whether its processes are alive: one small subscriber on
//! each process's output, drained by the supervisor's loop. It is the launcher's and
//! nobody else's, so a recorder that dies (it is a process of its own) leaves the hang
//! detection and the lockstep stall check untouched.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Result;
use iceoryx2::prelude::{ipc, Node};
use runtime::ipc::{create_node, Inlet};
use services::{ActuatorCommand, ProcessId, ReferenceSample, ServiceNames, VesselState};

/// When each process's output was last seen: the reference's samples, the controller's
/// commands, the plant's states.
pub struct Heartbeats {
    started: Instant,
    last_ms: [AtomicU64; 3],
}

impl Default for Heartbeats {
    fn default() -> Self {
        Self {
            started: Instant::now(),
            last_ms: std::array::from_fn(|_| AtomicU64::new(u64::MAX)),
        }
    }
}

impl Heartbeats {
    pub fn beat(&self, process: ProcessId) {
        let now = self.started.elapsed().as_millis() as u64;
        self.last_ms[process.index()].store(now, Ordering::Relaxed);
    }

    /// How long `process` has been silent; None if it never spoke.
    pub fn silent_for(&self, process: ProcessId) -> Option<Duration> {
        let last = self.last_ms[process.index()].load(Ordering::Relaxed);
        if last == u64::MAX {
            return None;
        }
        Some(
            self.started
                .elapsed()
                .saturating_sub(Duration::from_millis(last)),
        )
    }
}

/// The three subscribers. They buffer only a few samples: the watch wants to know that
/// something came, not what (an overflow drops the oldest, and no publisher waits).
pub struct Watch {
    reference: Inlet<ReferenceSample>,
    command: Inlet<ActuatorCommand>,
    state: Inlet<VesselState>,
    pub beats: Heartbeats,
    _node: Node<ipc::Service>,
}

impl Watch {
    pub fn open(names: &ServiceNames) -> Result<Self> {
        let node = create_node(names, "launcher-watch")?;
        Ok(Self {
            reference: Inlet::new(&node, &names.reference())?,
            command: Inlet::new(&node, &names.actuator_command())?,
            state: Inlet::new(&node, &names.vessel_state())?,
            beats: Heartbeats::default(),
            _node: node,
        })
    }

    /// Takes what arrived since the last poll; a process that published beats.
    pub fn poll(&self) {
        let counts = [
            (ProcessId::Reference, self.reference.drain(|_| {})),
            (ProcessId::Controller, self.command.drain(|_| {})),
            (ProcessId::Plant, self.state.drain(|_| {})),
        ];
        for (process, count) in counts {
            match count {
                Ok(n) if n > 0 => self.beats.beat(process),
                Ok(_) => {}
                Err(e) => tracing::warn!("launcher watch: {e}"),
            }
        }
    }
}
