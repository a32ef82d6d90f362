//! `reference-proc` as a library: the reference node (the nominal trajectory of
//! `trajectory`, sampled at each tick) and its ports. The binary is a short wiring of
//! node, ports and a driver of `runtime`.

use std::time::Duration;

use runtime::driver::{Node, Ports, Release, Tick};
use runtime::ipc::{create_node, Inbox, Inlet, IpcError, Outlet, Wakeup};
use runtime::process::Setup;
use runtime::Mode;
use services::{reference_flags, Header, ProcessId, ReferenceSample, VesselState};
use trajectory::{Trajectory, TrajectoryPoint};

/// A trajectory point as the contract's sample.
pub fn reference_sample(p: &TrajectoryPoint, sequence: u64) -> ReferenceSample {
    let mut flags = 0;
    if p.ramping {
        flags |= reference_flags::RAMPING;
    }
    if p.path_complete {
        flags |= reference_flags::PATH_COMPLETE;
    }
    ReferenceSample {
        header: Header::new(sequence, p.time),
        x: p.position[0],
        y: p.position[1],
        course: p.course,
        x_dot: p.velocity[0],
        y_dot: p.velocity[1],
        x_ddot: p.acceleration[0],
        y_ddot: p.acceleration[1],
        flags,
        _reserved: 0,
    }
}

/// The reference as a node: the trajectory at each tick.
pub struct ReferenceNode {
    trajectory: Trajectory,
    /// Lockstep: the newest valid state's sequence (the step to answer).
    newest_state: Option<u64>,
}

impl ReferenceNode {
    pub fn new(trajectory: Trajectory) -> Self {
        Self {
            trajectory,
            newest_state: None,
        }
    }

    /// Lockstep: a state from the plant, the step to answer; an invalid one is ignored.
    pub fn offer_state(&mut self, s: &VesselState) {
        if s.validate().is_ok() {
            self.newest_state = Some(s.header.sequence);
        }
    }
}

impl Node for ReferenceNode {
    type Output = ReferenceSample;

    fn lockstep_due(&self) -> Option<u64> {
        self.newest_state
    }

    /// At the tick's mission time exactly (in lockstep the plant's time stamp):
    /// bit-identical to `vessel sim`.
    fn step(&mut self, tick: &Tick) -> ReferenceSample {
        reference_sample(&self.trajectory.at(tick.t), tick.sequence)
    }
}

pub struct ReferencePorts {
    reference: Outlet<ReferenceSample>,
    wake_controller: Wakeup,
    /// Lockstep only: the plant's states and its wake-up.
    states: Option<(Inlet<VesselState>, Inbox)>,
    clock: runtime::MissionClock,
    /// Realtime: how far ahead of its instant each sample goes out, mission s.
    ahead: f64,
}

impl ReferencePorts {
    pub fn open(setup: &Setup) -> Result<Self, IpcError> {
        let (names, mission) = (&setup.names, &setup.mission);
        let node = create_node(names, ProcessId::Reference.binary())?;
        let states = match mission.mode {
            Mode::Lockstep => Some((
                Inlet::new(&node, &names.vessel_state())?,
                Inbox::new(&node, &names.wakeup(ProcessId::Reference))?,
            )),
            Mode::Realtime => None,
        };
        Ok(Self {
            reference: Outlet::new(&node, &names.reference())?,
            wake_controller: Wakeup::new(&node, &names.wakeup(ProcessId::Controller))?,
            states,
            clock: setup.clock,
            // The trajectory is known ahead: each sample goes out half a plant period
            // early, so it is there before the controller's cycle, and the reference
            // never wakes on the plant's tick and delays its state.
            ahead: 0.5 / mission.plant.rate_hz,
        })
    }
}

impl Ports<ReferenceNode> for ReferencePorts {
    type Error = IpcError;

    fn take(&mut self, node: &mut ReferenceNode) -> Result<(), IpcError> {
        if let Some((states, _)) = &self.states {
            states.drain(|s| node.offer_state(s))?;
        }
        Ok(())
    }

    fn publish(
        &mut self,
        _node: &mut ReferenceNode,
        _tick: &Tick,
        sample: &ReferenceSample,
    ) -> Result<(), IpcError> {
        self.reference.publish(*sample)?;
        self.wake_controller.notify();
        Ok(())
    }

    fn wait_event(&mut self, timeout: Duration) -> bool {
        self.states
            .as_ref()
            .is_some_and(|(_, inbox)| inbox.wait(timeout))
    }

    fn refresh(&mut self) {
        self.reference.refresh();
    }

    fn release(
        &mut self,
        _node: &mut ReferenceNode,
        tick: &Tick,
        tick_ns: u64,
    ) -> Result<Release, IpcError> {
        self.clock.sleep_until(tick.t - self.ahead);
        let woke_ns = runtime::clock::monotonic_ns();
        Ok(Release {
            tick_ns,
            woke_ns,
            ..Release::default()
        })
    }
}
