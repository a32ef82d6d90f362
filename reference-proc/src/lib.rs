//! `reference-proc` as a library: the reference node (the nominal trajectory of
//! `trajectory`, sampled at each tick) and its ports. The binary is a short wiring of
//! node, ports and a driver of `runtime`.

use std::time::Duration;

use runtime::driver::{Node, Ports, Release, Tick};
use runtime::ipc::{create_node, Inbox, Inlet, IpcError, Outlet, Wakeup};
use runtime::process::Setup;
use runtime::Mode;
use services::{
    reference_flags, Header, ProcessId, ReferenceSample, ShoreCommand, ShoreOrder, VesselState,
};
use trajectory::diversion::{Diversion, DiversionKind, DEFAULT_LOITER_RADIUS};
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

/// The reference as a node: the trajectory at each tick, or where the shore diverted
/// it (docs/shore.md).
pub struct ReferenceNode {
    trajectory: Trajectory,
    /// Lockstep: the newest valid state's sequence (the step to answer).
    newest_state: Option<u64>,
    diversion: Option<Diversion>,
    /// An order taken, to start at the next tick.
    ordered: Option<DiversionKind>,
    /// Mission time of the newest tick.
    last_t: f64,
}

impl ReferenceNode {
    pub fn new(trajectory: Trajectory) -> Self {
        Self {
            trajectory,
            newest_state: None,
            diversion: None,
            ordered: None,
            last_t: 0.0,
        }
    }

    /// A shore order: hold and return divert the reference from the next tick on (a
    /// new one from where the last left it); stop and resume are the plant's.
    pub fn offer_shore_order(&mut self, c: &ShoreCommand) {
        let kind = match (c.validate(), c.order()) {
            (Ok(()), Some(ShoreOrder::Hold)) => DiversionKind::Hold,
            (Ok(()), Some(ShoreOrder::ReturnToStart)) => DiversionKind::ReturnToStart,
            _ => return,
        };
        tracing::info!(
            "shore order {kind:?} after mission time {:.2} s",
            self.last_t
        );
        self.ordered = Some(kind);
    }

    fn point_at(&self, t: f64) -> TrajectoryPoint {
        match &self.diversion {
            Some(d) => d.at(t),
            None => self.trajectory.at(t),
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
        if let Some(kind) = self.ordered.take() {
            let from = self.point_at(tick.t);
            let speed = self.trajectory.cruise_speed();
            self.diversion = Some(Diversion::new(kind, &from, speed, DEFAULT_LOITER_RADIUS));
        }
        self.last_t = tick.t;
        reference_sample(&self.point_at(tick.t), tick.sequence)
    }
}

pub struct ReferencePorts {
    reference: Outlet<ReferenceSample>,
    shore: Inlet<ShoreCommand>,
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
            shore: Inlet::new(&node, &names.shore_command())?,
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
        self.shore.drain(|c| node.offer_shore_order(c))?;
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
        node: &mut ReferenceNode,
        tick: &Tick,
        tick_ns: u64,
    ) -> Result<Release, IpcError> {
        self.clock.sleep_until(tick.t - self.ahead);
        let woke_ns = runtime::clock::monotonic_ns();
        self.shore.drain(|c| node.offer_shore_order(c))?;
        Ok(Release {
            tick_ns,
            woke_ns,
            ..Release::default()
        })
    }
}
