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
use controller_proc::timing::{figures, LoopTiming};
use controller_proc::{ControllerNode, IntegratorState, MnlTlc};
use services::clock::{monotonic_ns, sleep_until_ns};
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::shutdown::Shutdown;
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, Header, Mode, ReferenceSample,
    VesselState,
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

fn run(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let setup = cli.common.resolve().map_err(anyhow::Error::msg)?;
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
                wakeup_lateness: figures(&timing.lateness),
                compute_time: figures(&timing.compute),
                state_age: figures(&timing.state_age),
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
                timing.record_cycle(
                    started,
                    started,
                    computed - started,
                    monotonic_ns(),
                    u64::MAX,
                    None,
                );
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
            let phase = setup.mission.controller.phase * period;
            let stale_after = setup.mission.stale_after();
            let checkpoint_path = setup.state_dir.join("controller.checkpoint");
            if let Some(integrators) = load_checkpoint(&checkpoint_path, clock.epoch_ns) {
                warn!(
                    "warm start: integrators from the checkpoint, filters from the measured state"
                );
                node_logic.warm_start_from(integrators);
            }
            let mut k = ((clock.now() - phase) / period).ceil().max(0.0) as u64;
            while !shutdown.requested() {
                let t = k as f64 * period + phase;
                if t > setup.mission.duration {
                    break;
                }
                let release_ns = clock.monotonic_at(t);
                sleep_until_ns(release_ns);
                let wake_ns = monotonic_ns();
                // Woken far too late (stopped, or starved): skip the missed cycles.
                let now = clock.now();
                if now - t > 5.0 * period {
                    timing.deadline_misses += 1;
                    k = ((now - phase) / period).ceil() as u64;
                    continue;
                }
                take(&mut inputs, &ports)?;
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
                timing.record_cycle(
                    release_ns,
                    wake_ns,
                    computed - started,
                    published,
                    period_ns,
                    age_ns,
                );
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
