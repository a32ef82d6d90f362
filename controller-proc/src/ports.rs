//! The controller's IPC: states and references in, commands, telemetry and status out,
//! the plant's wake-up, how a realtime cycle is released (time-triggered or periodic),
//! its loop timing, and the integrators' checkpoint.

use std::time::Duration;

use runtime::checkpoint::CheckpointWriter;
use runtime::clock::{monotonic_ns, sleep_until_ns, MissionClock};
use runtime::driver::{Ports, Release, StepTimes, Tick};
use runtime::ipc::{create_node, Inbox, Inlet, IpcError, Outlet, Wakeup};
use runtime::loop_timing::{figures, CycleTimes, LoopTiming};
use runtime::process::Setup;
use runtime::schedule::{AdaptiveLead, Relax, TimeTriggered, WaitHooks};
use runtime::{Mode, Schedule};
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, Header, ProcessId, ReferenceSample,
    VesselState,
};
use tracing::{info, warn};

use crate::node::{ControllerNode, Guarded};

pub struct ControllerPorts {
    states: Inlet<VesselState>,
    references: Inlet<ReferenceSample>,
    commands: Outlet<ActuatorCommand>,
    telemetry: Outlet<ControllerTelemetry>,
    status: Outlet<ControllerStatus>,
    wake_plant: Wakeup,
    inbox: Inbox,
    mode: Mode,
    clock: MissionClock,
    schedule: Schedule,
    lead: AdaptiveLead,
    spin_past_due_ns: u64,
    relax: Relax,
    period_ns: u64,
    /// A state stamped within this of the tick is the tick's, mission s.
    tick_tolerance: f64,
    /// The reference process's period, mission s.
    reference_period: f64,
    stale_after: f64,
    /// The node's coasting count after the last cycle, and whether it was coasting.
    coasted: (u64, bool),
    /// When this cycle's tracking command went out (its turnaround's end).
    command_sent_ns: Option<u64>,
    /// Age of the state at the release, mission s.
    state_age: Option<f64>,
    pub checkpoint: CheckpointWriter<mnl_tlc::IntegratorState>,
    status_every: u64,
    status_sequence: u64,
    timing_warmup: f64,
    warmed_up: bool,
    pub timing: LoopTiming,
}

/// Drains both input streams into the node; rejected samples are logged (and counted
/// by the node).
fn take_inputs(
    states: &Inlet<VesselState>,
    references: &Inlet<ReferenceSample>,
    node: &mut ControllerNode,
) -> Result<(), IpcError> {
    take_references(references, node)?;
    states.drain_held(|s| offer_state(node, s))?;
    Ok(())
}

fn take_references(
    references: &Inlet<ReferenceSample>,
    node: &mut ControllerNode,
) -> Result<(), IpcError> {
    references.drain(|r| {
        if let Err(e) = node.offer_reference(r) {
            warn!("rejected reference: {e}");
        }
    })?;
    Ok(())
}

fn offer_state(node: &mut ControllerNode, s: &VesselState) {
    if let Err(e) = node.offer_state(s) {
        warn!("rejected vessel state: {e}");
    }
}

/// The time-triggered wait's view of the ports: the due state is the plant's tick at
/// `due_time` (mission s); the plant's wake-up event ends a block.
///
/// A receive that finds nothing costs about as much as one that finds a sample
/// (docs/latency.md, "The receive that finds nothing"), so the spin polls the states
/// alone and stops at the due one: the references are taken once before the spin,
/// and again once the state is in only if a newer reference is due by then.
struct StateWait<'a> {
    ports: &'a ControllerPorts,
    node: &'a mut ControllerNode,
    due_time: f64,
    error: Option<IpcError>,
}

impl StateWait<'_> {
    fn take_references(&mut self) {
        if let Err(e) = take_references(&self.ports.references, self.node) {
            self.error.get_or_insert(e);
        }
    }

    /// The reference process has published one newer than the node holds, by its
    /// rate on the mission clock (or the node holds none).
    fn reference_due(&self) -> bool {
        let tolerance = self.ports.tick_tolerance;
        self.node.inputs.reference.is_none_or(|r| {
            self.due_time - r.header.mission_time_s >= self.ports.reference_period - tolerance
        })
    }
}

impl WaitHooks for StateWait<'_> {
    fn before_spin(&mut self) {
        self.ports.commands.loan_ahead();
        self.take_references();
    }
    fn poll(&mut self) -> bool {
        let due = self.due_time - self.ports.tick_tolerance;
        let node = &mut *self.node;
        let taken = self.ports.states.drain_held_until(|s| {
            offer_state(node, s);
            s.header.mission_time_s >= due
        });
        if let Err(e) = taken {
            self.error.get_or_insert(e);
            return true;
        }
        let arrived = node
            .inputs
            .state
            .is_some_and(|s| s.header.mission_time_s >= due);
        if arrived && self.reference_due() {
            self.take_references();
        }
        arrived || self.error.is_some()
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        self.ports.inbox.wait(Duration::from_nanos(left));
    }
}

impl ControllerPorts {
    pub fn open(setup: &Setup, status_every: u64, timing_warmup: f64) -> Result<Self, IpcError> {
        let (names, mission) = (&setup.names, &setup.mission);
        let node = create_node(names, ProcessId::Controller.binary())?;
        let period = mission.controller_step();
        Ok(Self {
            states: Inlet::new(&node, &names.vessel_state())?,
            references: Inlet::new(&node, &names.reference())?,
            commands: Outlet::new(&node, &names.actuator_command())?,
            telemetry: Outlet::new(&node, &names.controller_telemetry())?,
            status: Outlet::new(&node, &names.controller_status())?,
            wake_plant: Wakeup::new(&node, &names.wakeup(ProcessId::Plant))?,
            inbox: Inbox::new(&node, &names.wakeup(ProcessId::Controller))?,
            mode: mission.mode,
            clock: setup.clock,
            schedule: mission.controller.schedule,
            lead: AdaptiveLead::standard(
                mission.wall_budget_ns(mission.controller.max_wake_lead_us),
            ),
            spin_past_due_ns: mission.wall_budget_ns(mission.controller.spin_past_due_us),
            relax: setup.spin_relax(ProcessId::Plant),
            period_ns: (period / setup.clock.time_scale * 1e9) as u64,
            tick_tolerance: 0.5 / mission.plant.rate_hz,
            reference_period: 1.0 / mission.reference.rate_hz,
            stale_after: mission.stale_after(),
            coasted: (0, false),
            command_sent_ns: None,
            state_age: None,
            checkpoint: setup.checkpoint_writer(ProcessId::Controller),
            status_every: status_every.max(1),
            status_sequence: 0,
            timing_warmup,
            warmed_up: timing_warmup <= 0.0,
            timing: LoopTiming::default(),
        })
    }

    /// Publishes a `ControllerStatus` as of mission time `t`.
    pub fn publish_status(
        &mut self,
        node: &ControllerNode,
        t: f64,
        mode: u32,
    ) -> Result<(), IpcError> {
        let (timing, inputs) = (&self.timing, &node.inputs);
        let status = ControllerStatus {
            header: Header::new(self.status_sequence, t),
            mode,
            _reserved: 0,
            cycles: timing.cycles,
            deadline_misses: timing.deadline_misses,
            stale_inputs: timing.stale_inputs,
            rejected_samples: inputs.rejected,
            sequence_gaps: inputs.gaps(),
            duplicates: inputs.duplicates(),
            publisher_restarts: inputs.restarts(),
            degraded_cycles: node.degraded_cycles,
            blocked_waits: timing.blocked_waits,
            spin_ns_total: timing.spin_ns_total,
            running_ns: timing.running_ns(),
            wakeup_lateness: figures(&timing.lateness),
            compute_time: figures(&timing.compute),
            state_age: figures(&timing.state_age),
            spin_time: figures(&timing.spin),
            publish_offset: figures(&timing.publish_offset),
        };
        self.status_sequence += 1;
        self.status.publish(status)
    }

    /// A time-triggered release: sleep until `lead` before the plant's tick, spin for
    /// the state, block on the plant's wake-up if it is later; a quarter period on,
    /// compute with what there is (degraded if old): a later command would miss the
    /// plant's next tick anyway, and a wake-up from the block can itself be late.
    fn time_triggered(
        &mut self,
        node: &mut ControllerNode,
        tick: &Tick,
        release_ns: u64,
    ) -> Result<Release, IpcError> {
        let lead_ns = self.lead.lead_ns();
        let wait = TimeTriggered {
            lead_ns,
            spin_window_ns: lead_ns + self.spin_past_due_ns,
            relax: self.relax,
        };
        let give_up = release_ns + self.period_ns / 4;
        let mut hooks = StateWait {
            ports: self,
            node,
            due_time: tick.t,
            error: None,
        };
        let out = wait.wait(release_ns, give_up, &mut hooks);
        if let Some(e) = hooks.error {
            return Err(e);
        }
        self.lead.observe_wait(&out);
        Ok(Release {
            tick_ns: release_ns,
            woke_ns: out.woke_ns,
            slept_until_ns: out.slept.then_some(out.wake_scheduled_ns),
            spin_ns: out.spin_ns,
            blocked: out.blocked,
        })
    }

    /// Says when the reference is lost and coasted, and when it is back; a coasted
    /// cycle counts as run on a stale input.
    fn note_coasting(&mut self, node: &ControllerNode) {
        let (before, was) = self.coasted;
        let now = node.coasting_cycles > before;
        if now {
            self.timing.stale_inputs += 1;
        }
        match (was, now) {
            (false, true) => warn!(
                "reference lost (older than {} s): tracking it coasted on its constant turn",
                self.stale_after
            ),
            (true, false) => info!(
                "reference back: {} cycles coasted so far",
                node.coasting_cycles
            ),
            _ => {}
        }
        self.coasted = (node.coasting_cycles, now);
    }

    /// What the controller logs when it stops; the last status; the timing file.
    pub fn finish(
        &mut self,
        node: &ControllerNode,
        timing_out: Option<&std::path::Path>,
    ) -> Result<(), crate::Error> {
        let t = match self.mode {
            Mode::Lockstep => node.inputs.state.map_or(0.0, |s| s.header.mission_time_s),
            Mode::Realtime => self.clock.now().max(0.0),
        };
        self.publish_status(node, t, node.mode() as u32)?;
        let inputs = &node.inputs;
        info!(
            "controller-proc stopping; {} rejected samples, {} sequence gaps, {} duplicates, {} publisher restarts, {} degraded cycles, {} coasted\n{}",
            inputs.rejected,
            inputs.gaps(),
            inputs.duplicates(),
            inputs.restarts(),
            node.degraded_cycles,
            node.coasting_cycles,
            self.timing.summary()
        );
        if let Some(path) = timing_out {
            let mut dump = self.timing.dump();
            dump.input_gaps = inputs.gaps();
            let text = serde_json::to_string(&dump).expect("timing figures serialise");
            std::fs::write(path, text).map_err(|source| crate::Error::TimingFile {
                path: path.to_owned(),
                source,
            })?;
        }
        Ok(())
    }
}

impl Ports<ControllerNode> for ControllerPorts {
    type Error = IpcError;

    fn take(&mut self, node: &mut ControllerNode) -> Result<(), IpcError> {
        take_inputs(&self.states, &self.references, node)
    }

    /// The command first (the plant waits for it), then the telemetry.
    fn publish(
        &mut self,
        node: &mut ControllerNode,
        _tick: &Tick,
        out: &Guarded,
    ) -> Result<(), IpcError> {
        match out {
            Guarded::Tracking(out) => {
                self.commands.publish(out.command)?;
                self.command_sent_ns = Some(monotonic_ns());
                self.states.release_held();
                self.note_coasting(node);
                self.wake_plant.notify();
                self.telemetry.publish(out.telemetry)?;
            }
            Guarded::Degraded(command) => {
                if node.degraded_cycles % 100 == 1 {
                    let stale = self.stale_after;
                    let invalid = node.invalid_outputs;
                    warn!(
                        "degraded: state or reference missing or older than {stale} s, \
                         or the controller's output invalid ({invalid} cycles so far)"
                    );
                }
                self.commands.publish(*command)?;
                self.states.release_held();
                self.wake_plant.notify();
            }
        }
        Ok(())
    }

    fn after_step(
        &mut self,
        node: &mut ControllerNode,
        tick: &Tick,
        times: &StepTimes,
        out: &Guarded,
    ) -> Result<(), IpcError> {
        let realtime = self.mode == Mode::Realtime;
        let r = &times.release;
        self.timing.record(&CycleTimes {
            release_ns: r.tick_ns,
            woke_ns: r.woke_ns,
            slept_until_ns: r.slept_until_ns,
            spin_ns: r.spin_ns,
            blocked: r.blocked,
            compute_ns: times.computed_ns - times.started_ns,
            publish_ns: times.published_ns,
            period_ns: if realtime { self.period_ns } else { u64::MAX },
            state_age_ns: self
                .state_age
                .map(|a| (a.max(0.0) / self.clock.time_scale * 1e9) as u64),
            command_sent_ns: self.command_sent_ns.take(),
            started_ns: times.started_ns,
        });
        if self.timing.cycles.is_multiple_of(self.status_every) {
            let mode = match out {
                Guarded::Tracking(o) => o.command.mode,
                Guarded::Degraded(c) => c.mode,
            };
            self.publish_status(node, tick.t, mode)?;
            // Lockstep runs are batch runs: nothing to resume.
            if realtime && matches!(out, Guarded::Tracking(_)) {
                self.checkpoint.offer(tick.t, node.integrators());
            }
        }
        Ok(())
    }

    fn wait_event(&mut self, timeout: Duration) -> bool {
        self.inbox.wait(timeout)
    }

    fn refresh(&mut self) {
        self.commands.refresh();
        self.telemetry.refresh();
    }

    fn release(
        &mut self,
        node: &mut ControllerNode,
        tick: &Tick,
        release_ns: u64,
    ) -> Result<Release, IpcError> {
        if !self.warmed_up && tick.t >= self.timing_warmup {
            self.timing = LoopTiming::default();
            self.warmed_up = true;
        }
        let release = match self.schedule {
            Schedule::TimeTriggered => self.time_triggered(node, tick, release_ns)?,
            Schedule::Periodic => {
                sleep_until_ns(release_ns);
                let woke_ns = monotonic_ns();
                take_inputs(&self.states, &self.references, node)?;
                Release {
                    tick_ns: release_ns,
                    woke_ns,
                    slept_until_ns: Some(release_ns),
                    ..Release::default()
                }
            }
        };
        let age = node
            .inputs
            .state
            .map(|s| self.clock.now() - s.header.mission_time_s);
        if age.is_none_or(|a| a > self.stale_after) {
            self.timing.stale_inputs += 1;
        }
        self.state_age = age;
        Ok(release)
    }

    fn skipped(&mut self, _missed: u64) {
        self.timing.deadline_misses += 1;
    }

    fn settle(&mut self) {
        self.checkpoint.stop();
    }
}
