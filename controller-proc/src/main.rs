//! `controller-proc`: the MNL-TLC controller over iceoryx2.
//!
//! lockstep: answers each (state k, reference k) pair with command k.
//! realtime: a periodic loop with absolute deadlines on the mission clock; it reads the
//! newest state and reference, measures every cycle and reports percentiles at exit.

use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use controller_proc::inputs::Inputs;
use controller_proc::mission::config_from_mission;
use controller_proc::node::Guarded;
use controller_proc::timing::{figures, CycleTimes, LoopTiming};
use controller_proc::{ControllerNode, IntegratorState, MnlTlc};
use services::clock::{monotonic_ns, sleep_until_ns};
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::schedule::{AdaptiveLead, TimeTriggered, WaitHooks};
use services::shutdown::Shutdown;
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, Header, Mode, ReferenceSample,
    Schedule, VesselState,
};
use tracing::{info, warn};

/// The trajectory-tracking controller of the vessel's process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    /// Publish a ControllerStatus every N cycles.
    #[arg(long, default_value_t = 10, value_name = "N")]
    status_every: u64,
    /// At exit, write the loop timing (counters and full histograms) to this JSON file.
    #[arg(long, value_name = "FILE")]
    timing_out: Option<std::path::PathBuf>,
    /// Realtime: start the timing figures afresh at this mission time, s (leaves the
    /// start-up out of them).
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    timing_warmup: f64,
}

fn main() {
    services::process::run_process("controller-proc", || {
        run(Cli::parse()).map_err(|e| format!("{e:#}"))
    });
}

/// The ports of the controller.
struct Ports {
    states: Inlet<VesselState>,
    references: Inlet<ReferenceSample>,
    commands: Outlet<ActuatorCommand>,
    telemetry: Outlet<ControllerTelemetry>,
    status: Outlet<ControllerStatus>,
    wake_plant: Wakeup,
    inbox: Inbox,
}

/// Drains both input streams into `inputs`.
fn take(inputs: &mut Inputs, ports: &Ports) -> Result<()> {
    ports.states.drain(|s| {
        if let Err(e) = inputs.offer_state(s) {
            warn!("rejected vessel state: {e}");
        }
    })?;
    ports.references.drain(|r| {
        if let Err(e) = inputs.offer_reference(r) {
            warn!("rejected reference: {e}");
        }
    })?;
    Ok(())
}

/// The time-triggered wait's view of the ports: the due state is the plant's tick at
/// `due_time` (mission s); the plant's wake-up event ends a block.
struct StateWait<'a> {
    ports: &'a Ports,
    inputs: &'a mut Inputs,
    due_time: f64,
    tolerance: f64,
    error: Option<anyhow::Error>,
}

impl WaitHooks for StateWait<'_> {
    fn poll(&mut self) -> bool {
        if let Err(e) = take(self.inputs, self.ports) {
            self.error.get_or_insert(e);
            return true;
        }
        self.inputs
            .state
            .is_some_and(|s| s.header.mission_time_s >= self.due_time - self.tolerance)
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        self.ports.inbox.wait(Duration::from_nanos(left));
    }
}

fn run(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let setup = cli
        .common
        .resolve("controller")
        .map_err(anyhow::Error::msg)?;
    let config = config_from_mission(&setup.mission).context("controller configuration")?;
    let mut node_logic = ControllerNode::new(MnlTlc::new(config)?);
    let names = &setup.names;
    let node = create_node(names, "controller-proc")?;
    let ports = Ports {
        states: Inlet::new(&node, &names.vessel_state())?,
        references: Inlet::new(&node, &names.reference())?,
        commands: Outlet::new(&node, &names.actuator_command())?,
        telemetry: Outlet::new(&node, &names.controller_telemetry())?,
        status: Outlet::new(&node, &names.controller_status())?,
        wake_plant: Wakeup::new(&node, &names.wakeup("plant"))?,
        inbox: Inbox::new(&node, &names.wakeup("controller"))?,
    };
    info!(
        "controller-proc up: namespace {}, {:?}, {} Hz",
        names.namespace(),
        setup.mission.mode,
        setup.mission.controller.rate_hz
    );
    let mut inputs = Inputs::default();
    let mut timing = LoopTiming::default();
    let mut status_sequence = 0u64;
    let mut publish_status =
        |timing: &LoopTiming, inputs: &Inputs, degraded: u64, t: f64, mode: u32| {
            let status = ControllerStatus {
                header: Header::new(status_sequence, t),
                mode,
                _reserved: 0,
                cycles: timing.cycles,
                deadline_misses: timing.deadline_misses,
                stale_inputs: timing.stale_inputs,
                rejected_samples: inputs.rejected,
                sequence_gaps: inputs.gaps(),
                duplicates: inputs.duplicates(),
                publisher_restarts: inputs.restarts(),
                degraded_cycles: degraded,
                blocked_waits: timing.blocked_waits,
                spin_ns_total: timing.spin_ns_total,
                running_ns: timing.running_ns(),
                wakeup_lateness: figures(&timing.lateness),
                compute_time: figures(&timing.compute),
                state_age: figures(&timing.state_age),
                spin_time: figures(&timing.spin),
                publish_offset: figures(&timing.publish_offset),
            };
            status_sequence += 1;
            ports.status.publish(status)
        };

    match setup.mission.mode {
        Mode::Lockstep => {
            let last_step = setup.mission.steps();
            let mut answered: Option<u64> = None;
            while !shutdown.requested() {
                if !ports.inbox.wait(Duration::from_millis(5)) {
                    ports.commands.refresh();
                    ports.telemetry.refresh();
                }
                take(&mut inputs, &ports)?;
                let (Some(state), Some(reference)) = (inputs.state, inputs.reference) else {
                    continue;
                };
                let k = state.header.sequence;
                if reference.header.sequence != k || answered == Some(k) {
                    continue;
                }
                let started = monotonic_ns();
                let out = node_logic.cycle(state.header.mission_time_s, &state, &reference);
                let computed = monotonic_ns();
                ports.telemetry.publish(out.telemetry)?;
                ports.commands.publish(out.command)?;
                ports.wake_plant.notify();
                timing.record(&CycleTimes {
                    release_ns: started,
                    woke_ns: started,
                    compute_ns: computed - started,
                    publish_ns: monotonic_ns(),
                    period_ns: u64::MAX,
                    ..CycleTimes::default()
                });
                answered = Some(k);
                if timing.cycles.is_multiple_of(cli.status_every) {
                    publish_status(
                        &timing,
                        &inputs,
                        0,
                        state.header.mission_time_s,
                        out.command.mode,
                    )?;
                }
                if k >= last_step {
                    break;
                }
            }
        }
        Mode::Realtime => {
            let clock = setup.clock;
            let period = setup.mission.controller_step();
            let period_ns = (period / clock.time_scale * 1e9) as u64;
            let schedule = setup.mission.controller.schedule;
            // Time-triggered cycles are released on plant ticks; periodic ones `phase` after.
            let phase = match schedule {
                Schedule::TimeTriggered => 0.0,
                Schedule::Periodic => setup.mission.controller.phase * period,
            };
            let mission = &setup.mission;
            let mut lead =
                AdaptiveLead::standard(mission.wall_budget_ns(mission.controller.max_wake_lead_us));
            let spin_past_due = mission.wall_budget_ns(mission.controller.spin_past_due_us);
            let tick_tolerance = 0.5 / setup.mission.plant.rate_hz;
            let stale_after = setup.mission.stale_after();
            let checkpoint_path = setup.state_dir.join("controller.checkpoint");
            if let Some(integrators) = load_checkpoint(&checkpoint_path, clock.epoch_ns) {
                warn!(
                    "warm start: integrators from the checkpoint, filters from the measured state"
                );
                node_logic.warm_start_from(integrators);
            }
            info!(
                "schedule: {schedule:?}, lead up to {} us, spin up to {} us past the tick",
                mission.controller.max_wake_lead_us, mission.controller.spin_past_due_us
            );
            let mut k = ((clock.now() - phase) / period).ceil().max(0.0) as u64;
            let mut warmed_up = cli.timing_warmup <= 0.0;
            while !shutdown.requested() {
                let t = k as f64 * period + phase;
                if t > setup.mission.duration {
                    break;
                }
                if !warmed_up && t >= cli.timing_warmup {
                    timing = LoopTiming::default();
                    warmed_up = true;
                }
                let release_ns = clock.monotonic_at(t);
                let (woke_ns, slept_until_ns, spin_ns, blocked) = match schedule {
                    Schedule::TimeTriggered => {
                        let mut hooks = StateWait {
                            ports: &ports,
                            inputs: &mut inputs,
                            due_time: t,
                            tolerance: tick_tolerance,
                            error: None,
                        };
                        let lead_ns = lead.lead_ns();
                        let wait = TimeTriggered {
                            lead_ns,
                            spin_window_ns: lead_ns + spin_past_due,
                        };
                        // A quarter period on, compute with what there is (degraded if
                        // old): a later command would miss the plant's next tick anyway,
                        // and a wake-up from the blocked wait can itself be late.
                        let out = wait.wait(release_ns, release_ns + period_ns / 4, &mut hooks);
                        if let Some(e) = hooks.error {
                            return Err(e);
                        }
                        lead.observe_wait(&out);
                        let slept = out.slept.then_some(out.wake_scheduled_ns);
                        (out.woke_ns, slept, out.spin_ns, out.blocked)
                    }
                    Schedule::Periodic => {
                        sleep_until_ns(release_ns);
                        let woke = monotonic_ns();
                        take(&mut inputs, &ports)?;
                        (woke, Some(release_ns), 0, false)
                    }
                };
                // Woken far too late (stopped, or starved): skip the missed cycles.
                let now = clock.now();
                if now - t > 5.0 * period {
                    timing.deadline_misses += 1;
                    k = ((now - phase) / period).ceil() as u64;
                    continue;
                }
                let state_age = inputs.state.map(|s| clock.now() - s.header.mission_time_s);
                if state_age.is_none_or(|a| a > stale_after) {
                    timing.stale_inputs += 1;
                }
                let started = monotonic_ns();
                let guarded = node_logic.cycle_guarded(
                    t,
                    inputs.state.as_ref(),
                    inputs.reference.as_ref(),
                    stale_after,
                    period,
                );
                let computed = monotonic_ns();
                let command = match guarded {
                    Guarded::Tracking(out) => {
                        ports.commands.publish(out.command)?;
                        ports.wake_plant.notify();
                        ports.telemetry.publish(out.telemetry)?;
                        out.command
                    }
                    Guarded::Degraded(command) => {
                        if node_logic.degraded_cycles % 100 == 1 {
                            warn!("degraded: state or reference missing or older than {stale_after} s");
                        }
                        ports.commands.publish(command)?;
                        ports.wake_plant.notify();
                        command
                    }
                };
                let published = monotonic_ns();
                let age_ns = state_age.map(|a| (a.max(0.0) / clock.time_scale * 1e9) as u64);
                timing.record(&CycleTimes {
                    release_ns,
                    woke_ns,
                    slept_until_ns,
                    spin_ns,
                    blocked,
                    compute_ns: computed - started,
                    publish_ns: published,
                    period_ns,
                    state_age_ns: age_ns,
                });
                if timing.cycles.is_multiple_of(cli.status_every) {
                    publish_status(
                        &timing,
                        &inputs,
                        node_logic.degraded_cycles,
                        t,
                        command.mode,
                    )?;
                    if matches!(guarded, Guarded::Tracking(_)) {
                        save_checkpoint(&checkpoint_path, clock.epoch_ns, node_logic.integrators());
                    }
                }
                k += 1;
            }
        }
    }
    let degraded = node_logic.degraded_cycles;
    publish_status(
        &timing,
        &inputs,
        degraded,
        clock_time(&setup),
        node_logic.mode() as u32,
    )?;
    info!(
        "controller-proc stopping; {} rejected samples, {} sequence gaps, {} duplicates, {} publisher restarts, {degraded} degraded cycles\n{}",
        inputs.rejected,
        inputs.gaps(),
        inputs.duplicates(),
        inputs.restarts(),
        timing.summary()
    );
    if let Some(path) = &cli.timing_out {
        let mut dump = timing.dump();
        dump.input_gaps = inputs.gaps();
        let text = serde_json::to_string(&dump)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn clock_time(setup: &services::process::Setup) -> f64 {
    match setup.mission.mode {
        Mode::Lockstep => setup.mission.duration,
        Mode::Realtime => setup.clock.now().max(0.0),
    }
}

/// The integrators survive a restart in this file, keyed by the mission's epoch.
fn save_checkpoint(path: &std::path::Path, epoch_ns: u64, integrators: IntegratorState) {
    let tmp = path.with_extension("tmp");
    let text = format!("{epoch_ns} {}\n", integrators.to_text());
    if let Err(e) = std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, path)) {
        warn!("cannot write checkpoint {}: {e}", path.display());
    }
}

fn load_checkpoint(path: &std::path::Path, epoch_ns: u64) -> Option<IntegratorState> {
    let text = std::fs::read_to_string(path).ok()?;
    let (epoch, rest) = text.trim().split_once(' ')?;
    (epoch.parse::<u64>().ok()? == epoch_ns).then(|| IntegratorState::from_text(rest))?
}
