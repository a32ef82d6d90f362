//! `controller-proc`: the MNL-TLC controller over iceoryx2.
//!
//! lockstep: answers each (state k, reference k) pair with command k.
//! realtime: a periodic loop with absolute deadlines on the mission clock; it reads the
//! newest state and reference, measures every cycle and reports percentiles at exit.

use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use controller_proc::mission::config_from_mission;
use controller_proc::timing::{figures, LoopTiming};
use controller_proc::{ControllerNode, MnlTlc};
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
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run(Cli::parse()) {
        eprintln!("controller-proc: error: {e:#}");
        std::process::exit(1);
    }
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

/// Newest valid inputs, with counts of what was rejected or lost.
#[derive(Default)]
struct Inputs {
    state: Option<VesselState>,
    reference: Option<ReferenceSample>,
    rejected: u64,
    gaps: u64,
}

impl Inputs {
    fn take(&mut self, ports: &Ports) -> Result<()> {
        ports.states.drain(|s| match s.validate() {
            Ok(()) => {
                if let Some(prev) = self.state {
                    if s.header.sequence > prev.header.sequence + 1 {
                        self.gaps += s.header.sequence - prev.header.sequence - 1;
                    }
                }
                self.state = Some(*s);
            }
            Err(e) => {
                self.rejected += 1;
                warn!("rejected vessel state: {e}");
            }
        })?;
        ports.references.drain(|r| match r.validate() {
            Ok(()) => self.reference = Some(*r),
            Err(e) => {
                self.rejected += 1;
                warn!("rejected reference: {e}");
            }
        })?;
        Ok(())
    }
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
    let mut publish_status = |timing: &LoopTiming, inputs: &Inputs, t: f64, mode: u32| {
        let status = ControllerStatus {
            header: Header::new(status_sequence, t),
            mode,
            _reserved: 0,
            cycles: timing.cycles,
            deadline_misses: timing.deadline_misses,
            stale_inputs: timing.stale_inputs,
            rejected_samples: inputs.rejected,
            sequence_gaps: inputs.gaps,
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
                inputs.take(&ports)?;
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
                if timing.cycles % cli.status_every == 0 {
                    publish_status(
                        &timing,
                        &inputs,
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
            let mut k = ((clock.now() - phase) / period).ceil().max(0.0) as u64;
            while !shutdown.requested() {
                let t = k as f64 * period + phase;
                if t > setup.mission.duration {
                    break;
                }
                let release_ns = clock.monotonic_at(t);
                sleep_until_ns(release_ns);
                let wake_ns = monotonic_ns();
                inputs.take(&ports)?;
                let (Some(state), Some(reference)) = (inputs.state, inputs.reference) else {
                    k += 1;
                    continue;
                };
                let state_age = clock.now() - state.header.mission_time_s;
                if state_age > 2.0 * period {
                    timing.stale_inputs += 1;
                }
                let started = monotonic_ns();
                let out = node_logic.cycle(t, &state, &reference);
                let computed = monotonic_ns();
                ports.commands.publish(out.command)?;
                ports.wake_plant.notify();
                let published = monotonic_ns();
                ports.telemetry.publish(out.telemetry)?;
                let age_ns = (state_age.max(0.0) / clock.time_scale * 1e9) as u64;
                timing.record_cycle(
                    release_ns,
                    wake_ns,
                    computed - started,
                    published,
                    period_ns,
                    Some(age_ns),
                );
                if timing.cycles % cli.status_every == 0 {
                    publish_status(&timing, &inputs, t, out.command.mode)?;
                }
                k += 1;
            }
        }
    }
    publish_status(
        &timing,
        &inputs,
        clock_time(&setup),
        node_logic.mode() as u32,
    )?;
    info!(
        "controller-proc stopping; {} rejected samples, {} sequence gaps\n{}",
        inputs.rejected,
        inputs.gaps,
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
