//! The plant's IPC: states and status out, commands in (to the watchdog), the wake-ups,
//! how it hits its realtime ticks, and holding each answer as soon as it comes.

use std::time::Duration;

use runtime::checkpoint::{CheckpointFile, CheckpointWriter};
use runtime::clock::{monotonic_ns, sleep_until_ns};
use runtime::driver::{Ports, Release, StepTimes, Tick};
use runtime::ipc::{create_node, Inbox, Inlet, IpcError, IpcNode, Outlet, Wakeup};
use runtime::plant_timing::{PlantTiming, TickTimes};
use runtime::process::Setup;
use runtime::schedule::{AdaptiveLead, TimeTriggered, WaitHooks};
use runtime::Mode;
use services::{
    ActuatorCommand, EnvironmentTruth, GnssSample, Header, HeadingSample, PlantStatus, ProcessId,
    ShoreCommand, VesselState,
};
use tracing::warn;
use vessel_model::ModelError;

use crate::node::{PlantNode, PlantOutput};
use crate::watchdog::Rejection;

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("vessel: {0}")]
    Model(ModelError),
    #[error("hardware in the loop: {0}")]
    Hil(String),
}

// By hand, not `#[from]`: the message already holds the cause, and as a source it would
// be printed twice in an error chain.
impl From<ModelError> for PlantError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// With simulated sensors: the boat itself and what its sensors reported, for the
/// recording (the controller reads only the estimate).
struct SensorOutlets {
    truth: Outlet<VesselState>,
    gnss: Outlet<GnssSample>,
    heading: Outlet<HeadingSample>,
}

impl SensorOutlets {
    fn publish(&self, out: &PlantOutput) -> Result<(), IpcError> {
        if let Some(truth) = out.truth {
            self.truth.publish(truth)?;
        }
        for fix in &out.gnss {
            self.gnss.publish(*fix)?;
        }
        for h in &out.heading {
            self.heading.publish(*h)?;
        }
        Ok(())
    }
}

pub struct PlantPorts {
    states: Outlet<VesselState>,
    sensors: Option<SensorOutlets>,
    /// Off the sensor-to-actuator path, for the recording; none in calm water.
    environment: Option<Outlet<EnvironmentTruth>>,
    status: Outlet<PlantStatus>,
    commands: Inlet<ActuatorCommand>,
    shore: Inlet<ShoreCommand>,
    wake_reference: Wakeup,
    wake_controller: Wakeup,
    inbox: Inbox,
    lockstep: bool,
    checkpoint: CheckpointWriter<crate::node::PlantCheckpoint>,
    checkpoint_every: u64,
    /// Realtime: spin to each tick from an adaptive lead, then hold the answer.
    tick_lead: AdaptiveLead,
    answer_wait: TimeTriggered,
    /// Wall ns to wait for the answer before calling the controller's wake-up; 0: call
    /// it with the state.
    wake_controller_after_ns: u64,
    /// The state is out and the controller's wake-up not yet called.
    wake_pending: bool,
    rejections: RejectionLog,
    period_ns: u64,
    timing_warmup: f64,
    pub timing: PlantTiming,
    /// Status publications so far.
    reports: u64,
}

/// The outlet of the simulated water and air, for the recording: none in calm water.
pub(crate) fn environment_outlet(
    node: &IpcNode,
    setup: &Setup,
) -> Result<Option<Outlet<EnvironmentTruth>>, IpcError> {
    // A mission whose environment does not resolve never gets here (main refuses it).
    let calm = setup
        .mission
        .environment_config()
        .is_ok_and(|c| c.is_calm());
    match calm {
        true => Ok(None),
        false => Ok(Some(Outlet::new(node, &setup.names.environment_truth())?)),
    }
}

/// Status every this many states.
const STATUS_EVERY: u64 = 10;

impl PlantPorts {
    pub fn open(setup: &Setup, timing_warmup: f64) -> Result<Self, IpcError> {
        let (names, mission) = (&setup.names, &setup.mission);
        let node = create_node(names, ProcessId::Plant.binary())?;
        // Lockstep runs ~10 kHz: a checkpoint every 10 s of mission is plenty there; in
        // realtime, every 0.1 s of mission.
        let checkpoint_every = match mission.mode {
            Mode::Lockstep => 1000,
            Mode::Realtime => ((0.1 * mission.plant.rate_hz).round() as u64).max(1),
        };
        let period = 1.0 / mission.plant.rate_hz;
        let sensors = match mission.sensor_profile() {
            Some(_) => Some(SensorOutlets {
                truth: Outlet::new(&node, &names.plant_truth())?,
                gnss: Outlet::new(&node, &names.gnss())?,
                heading: Outlet::new(&node, &names.heading())?,
            }),
            None => None,
        };
        let environment = environment_outlet(&node, setup)?;
        Ok(Self {
            states: Outlet::new(&node, &names.vessel_state())?,
            sensors,
            environment,
            status: Outlet::new(&node, &names.plant_status())?,
            commands: Inlet::new(&node, &names.actuator_command())?,
            shore: Inlet::new(&node, &names.shore_command())?,
            wake_reference: Wakeup::new(&node, &names.wakeup(ProcessId::Reference))?,
            wake_controller: Wakeup::new(&node, &names.wakeup(ProcessId::Controller))?,
            inbox: Inbox::new(&node, &names.wakeup(ProcessId::Plant))?,
            lockstep: mission.mode == Mode::Lockstep,
            checkpoint: setup.checkpoint_writer(ProcessId::Plant),
            checkpoint_every,
            tick_lead: AdaptiveLead::standard(
                mission.wall_budget_ns(mission.plant.max_tick_lead_us),
            ),
            answer_wait: TimeTriggered {
                lead_ns: 0,
                spin_window_ns: mission.wall_budget_ns(mission.plant.answer_spin_us),
                relax: setup.spin_relax(ProcessId::Controller),
            },
            wake_controller_after_ns: mission
                .wall_budget_ns(mission.plant.wake_controller_after_us),
            wake_pending: false,
            rejections: RejectionLog::default(),
            period_ns: (period / setup.clock.time_scale * 1e9) as u64,
            timing_warmup,
            timing: PlantTiming::default(),
            reports: 0,
        })
    }

    pub fn checkpoint_file(&self) -> &CheckpointFile {
        self.checkpoint.file()
    }

    /// Off the sensor-to-actuator path, every tick: the shore's orders, the status and
    /// the checkpoint.
    fn housekeeping(&mut self, node: &mut PlantNode, tick: &Tick) -> Result<(), IpcError> {
        take_shore_orders(&self.shore, &mut node.watchdog)?;
        if tick.sequence.is_multiple_of(STATUS_EVERY) {
            let mut report = node.status(Header::new(self.reports, tick.t), tick.t);
            report.unanswered_states = self.timing.unanswered;
            report.sensor_to_actuator = self.timing.sensor_to_actuator_figures();
            self.status.publish(report)?;
            self.reports += 1;
        }
        // Written by the checkpoint's own thread; one the writer was not ready for is
        // superseded by the next.
        if tick.sequence.is_multiple_of(self.checkpoint_every) {
            self.checkpoint.offer(tick.t, node.checkpoint());
        }
        Ok(())
    }
}

/// Hands the shore's orders (docs/shore.md) to the watchdog, each logged; an invalid
/// one is refused.
pub fn take_shore_orders(
    orders: &Inlet<ShoreCommand>,
    watchdog: &mut crate::watchdog::Watchdog,
) -> Result<(), IpcError> {
    orders.drain(|c| match (c.validate(), c.order()) {
        (Ok(()), Some(order)) => {
            tracing::info!(
                "shore order `{}` at mission time {:.2} s",
                order.word(),
                c.header.mission_time_s
            );
            watchdog.shore_order(order);
        }
        (Err(why), _) => warn!("refused a shore order: {why}"),
        (Ok(()), None) => warn!("refused a shore order {}", c.order),
    })?;
    Ok(())
}

/// Logs refused commands without flooding the log: the first of a run of refusals, a
/// reminder every `REMIND_EVERY`, and the run's length and reasons once a command is
/// applied again. A restarted plant, say, refuses the commands its predecessor's
/// controller sent ahead of the state it resumed from (Future), a line each before.
/// Every refusal is counted in `PlantStatus` all the same.
#[derive(Debug, Clone, Default)]
pub struct RejectionLog {
    in_a_row: u64,
    /// Invalid, stale, future, ahead, in this run.
    by_reason: [u64; 4],
}

impl RejectionLog {
    const REMIND_EVERY: u64 = 1000;

    pub fn rejected(&mut self, sequence: u64, why: &Rejection) {
        let reason = match why {
            Rejection::Invalid(_) => 0,
            Rejection::Stale => 1,
            Rejection::Future => 2,
            Rejection::Ahead => 3,
        };
        self.by_reason[reason] += 1;
        self.in_a_row += 1;
        if self.in_a_row == 1 {
            warn!("rejected command {sequence}: {why:?} (the refusals that follow it are counted, and reported when a command is applied again)");
        } else if self.in_a_row.is_multiple_of(Self::REMIND_EVERY) {
            warn!(
                "{} commands rejected in a row, the last {sequence}: {why:?}",
                self.in_a_row
            );
        }
    }

    pub fn applied(&mut self, sequence: u64) {
        if self.in_a_row > 1 {
            let [invalid, stale, future, ahead] = self.by_reason;
            warn!(
                "{} commands rejected in a row before command {sequence} was applied (invalid {invalid}, stale {stale}, answering no published state {future}, stamped too far ahead {ahead})",
                self.in_a_row
            );
        }
        *self = Self::default();
    }
}

/// Takes the command stream into the watchdog; true if the answer to the newest state
/// is among what came. The wait for that answer stops at it (`until_answer`), so the
/// empty receive that would end the drain is not on the sensor-to-actuator path; a
/// command behind it is taken on the next call. The newest command is handed back to
/// the controller after the answer wait (`release_held`), off that path too.
fn take_commands(
    commands: &Inlet<ActuatorCommand>,
    node: &mut PlantNode,
    log: &mut RejectionLog,
    until_answer: bool,
) -> Result<bool, IpcError> {
    let newest = node.newest_state();
    let mut answered = false;
    commands.drain_held_until(|c| {
        match node.offer_command(c) {
            Ok(()) => {
                log.applied(c.header.sequence);
                answered |= c.state_sequence == newest;
            }
            Err(why) => log.rejected(c.header.sequence, &why),
        }
        until_answer && answered
    })?;
    Ok(answered)
}

/// The plant's wait for the command that answers the state it just published.
struct AnswerWait<'a> {
    commands: &'a Inlet<ActuatorCommand>,
    inbox: &'a Inbox,
    node: &'a mut PlantNode,
    rejections: &'a mut RejectionLog,
    answered_ns: Option<u64>,
    error: Option<IpcError>,
}

impl WaitHooks for AnswerWait<'_> {
    fn poll(&mut self) -> bool {
        match take_commands(self.commands, self.node, self.rejections, true) {
            Ok(true) => {
                self.answered_ns.get_or_insert_with(monotonic_ns);
                true
            }
            Ok(false) => false,
            Err(e) => {
                self.error.get_or_insert(e);
                true
            }
        }
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        self.inbox.wait(Duration::from_nanos(left));
    }
}

/// Waiting for the tick itself: "arrived" once the clock reads it; the state's sample
/// is loaned once awake.
struct TickWait<'a> {
    tick_ns: u64,
    states: &'a Outlet<VesselState>,
}

impl WaitHooks for TickWait<'_> {
    fn before_spin(&mut self) {
        self.states.loan_ahead();
    }
    fn poll(&mut self) -> bool {
        monotonic_ns() >= self.tick_ns
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        sleep_until_ns(deadline_ns);
    }
}

impl Ports<PlantNode> for PlantPorts {
    type Error = PlantError;

    fn take(&mut self, node: &mut PlantNode) -> Result<(), PlantError> {
        take_commands(&self.commands, node, &mut self.rejections, false)?;
        Ok(())
    }

    /// On the sensor-to-actuator path: the state and the controller's wake-up only.
    fn publish(
        &mut self,
        _node: &mut PlantNode,
        _tick: &Tick,
        out: &Result<PlantOutput, ModelError>,
    ) -> Result<(), PlantError> {
        let out = out.as_ref().map_err(|e| e.clone())?;
        self.states.publish(out.state)?;
        self.wake_pending = !self.lockstep && self.wake_controller_after_ns > 0;
        if !self.wake_pending {
            self.wake_controller.notify();
        }
        // In realtime the reference runs on its own clock; only lockstep wakes it.
        if self.lockstep {
            self.wake_reference.notify();
        }
        Ok(())
    }

    fn after_step(
        &mut self,
        node: &mut PlantNode,
        tick: &Tick,
        times: &StepTimes,
        out: &Result<PlantOutput, ModelError>,
    ) -> Result<(), PlantError> {
        if let Ok(out) = out {
            if let Some(sensors) = &self.sensors {
                sensors.publish(out)?;
            }
            if let (Some(outlet), Some(e)) = (&self.environment, out.environment) {
                outlet.publish(e)?;
            }
        }
        if self.lockstep {
            return Ok(self.housekeeping(node, tick)?);
        }
        // Hold the answer as soon as it comes: spin briefly, then block on the
        // controller's wake-up, giving up a tenth of a period before the next tick.
        let tick_ns = times.release.tick_ns;
        let mut hooks = AnswerWait {
            commands: &self.commands,
            inbox: &self.inbox,
            node,
            rejections: &mut self.rejections,
            answered_ns: None,
            error: None,
        };
        let give_up = (tick_ns + self.period_ns).saturating_sub(self.period_ns / 10);
        // Measured in one run, states taking turns (1 kHz, 3 x 5000 each): waiting
        // first took sensor to actuator p50 from 5.2-6.9 to 5.0-6.6 us and p99 from
        // 16-25 to 15-20 us (docs/latency.md, "The controller's wake-up call").
        let (mut answered_early, mut early_spin_ns) = (None, 0);
        if std::mem::take(&mut self.wake_pending) {
            let until = times.computed_ns + self.wake_controller_after_ns;
            let early = TimeTriggered {
                spin_window_ns: self.wake_controller_after_ns,
                ..self.answer_wait
            }
            .wait(times.computed_ns, until.min(give_up), &mut hooks);
            match early.arrived {
                true => answered_early = Some(early),
                false => {
                    early_spin_ns = early.spin_ns;
                    self.wake_controller.notify();
                }
            }
        }
        let out = match answered_early {
            Some(early) => early,
            None => self
                .answer_wait
                .wait(times.computed_ns, give_up, &mut hooks),
        };
        let answered_ns = hooks.answered_ns;
        self.commands.release_held();
        if let Some(e) = hooks.error {
            return Err(e.into());
        }
        self.housekeeping(node, tick)?;
        if tick.t >= self.timing_warmup {
            self.timing.record_tick(&TickTimes {
                tick_ns,
                woke_ns: times.release.woke_ns,
                published_ns: times.computed_ns,
                handed_ns: times.published_ns,
                answered_ns,
                spin_ns: times.release.spin_ns + early_spin_ns + out.spin_ns,
                done_ns: out.done_ns,
            });
        }
        Ok(())
    }

    fn wait_event(&mut self, timeout: Duration) -> bool {
        self.inbox.wait(timeout)
    }

    /// Nobody answered yet: late subscribers get the state as history, and everyone is
    /// woken again.
    fn refresh(&mut self) {
        self.states.refresh();
        self.wake_reference.notify();
        self.wake_controller.notify();
    }

    fn settle(&mut self) {
        self.checkpoint.stop();
    }

    /// Wakes `tick_lead` early and spins to the tick, so the state goes out on time
    /// even though a wake-up here is tens of microseconds late; then takes the commands.
    fn release(
        &mut self,
        node: &mut PlantNode,
        _tick: &Tick,
        tick_ns: u64,
    ) -> Result<Release, PlantError> {
        let lead_ns = self.tick_lead.lead_ns();
        // Nothing produces the tick, but the controller is the one that may need this CPU.
        let wait = TimeTriggered {
            lead_ns,
            spin_window_ns: lead_ns,
            relax: self.answer_wait.relax,
        };
        let mut hooks = TickWait {
            tick_ns,
            states: &self.states,
        };
        let out = wait.wait(tick_ns, tick_ns, &mut hooks);
        self.tick_lead.observe_wait(&out);
        take_commands(&self.commands, node, &mut self.rejections, false)?;
        Ok(Release {
            tick_ns,
            woke_ns: out.woke_ns,
            slept_until_ns: out.slept.then_some(out.wake_scheduled_ns),
            spin_ns: out.spin_ns,
            blocked: false,
        })
    }
}

impl PlantPorts {
    /// What the plant logs when it stops, and the timing file if asked for.
    pub fn finish(
        &self,
        node: &PlantNode,
        timing_out: Option<&std::path::Path>,
    ) -> std::io::Result<()> {
        let w = &node.watchdog;
        tracing::info!(
            "plant-proc stopping: {} commands applied, {} superseded before their tick, rejected {} invalid, {} stale, {} from the future; {} failsafe entries",
            w.commands_applied,
            w.superseded,
            w.rejected_invalid,
            w.rejected_stale,
            w.rejected_future,
            w.failsafe_entries
        );
        if !self.lockstep {
            tracing::info!("plant timing: {}", self.timing.summary());
        }
        if let Some(path) = timing_out {
            let mut dump = self.timing.dump();
            dump.command_gaps = w.status(Header::new(0, 0.0), 0).sequence_gaps;
            let text = serde_json::to_string(&dump).expect("timing figures serialise");
            std::fs::write(path, text)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod rejection_log_tests {
    use super::*;

    #[test]
    fn a_run_of_refusals_is_counted_by_reason_and_ends_with_an_applied_command() {
        let mut log = RejectionLog::default();
        for (sequence, why) in [
            (7, Rejection::Future),
            (8, Rejection::Future),
            (9, Rejection::Ahead),
        ] {
            log.rejected(sequence, &why);
        }
        assert_eq!((log.in_a_row, log.by_reason), (3, [0, 0, 2, 1]));
        log.applied(10);
        assert_eq!((log.in_a_row, log.by_reason), (0, [0; 4]));
        log.rejected(11, &Rejection::Stale);
        assert_eq!((log.in_a_row, log.by_reason), (1, [0, 1, 0, 0]));
    }
}
