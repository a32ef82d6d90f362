//! `controller-proc`: the MNL-TLC controller over iceoryx2.
//!
//! lockstep: answers each (state k, reference k) pair with command k.
//! realtime: a cycle per plant tick on the mission clock (time-triggered or periodic);
//! every cycle measured against its deadline, the figures reported at exit.

use anyhow::{Context, Result};
use clap::Parser;
use controller_proc::ports::ControllerPorts;
use controller_proc::ControllerNode;
use mnl_tlc::{IntegratorState, MnlTlc};
use runtime::driver;
use runtime::process::CommonArgs;
use runtime::Mode;
use services::ProcessId;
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
    runtime::process::run_process(ProcessId::Controller, || run(Cli::parse()));
}

fn run(cli: Cli) -> Result<()> {
    let (setup, shutdown) = cli.common.start(ProcessId::Controller)?;
    let mission = &setup.mission;
    let controller = MnlTlc::new(
        mission
            .controller_config()
            .context("controller configuration")?,
    )?;
    let mut node = ControllerNode::new(controller, mission.stale_after())
        .with_reference_coast(mission.reference_coast());
    if mission.mode == Mode::Lockstep {
        node = node.in_lockstep();
    }
    let mut ports = ControllerPorts::open(&setup, cli.status_every, cli.timing_warmup)?;
    info!(
        "controller-proc up: namespace {}, {:?}, {} Hz",
        setup.names.namespace(),
        mission.mode,
        mission.controller.rate_hz
    );
    if mission.mode == Mode::Realtime {
        if let Some((_, integrators)) = ports.checkpoint.file().load_or_warn::<IntegratorState>() {
            warn!("warm start: integrators from the checkpoint, filters from the measured state");
            node.warm_start_from(integrators);
        }
        let c = &mission.controller;
        info!(
            "schedule: {:?}, lead up to {} us, spin up to {} us past the tick",
            c.schedule, c.max_wake_lead_us, c.spin_past_due_us
        );
    }
    driver::run(
        &mut node,
        &mut ports,
        &setup,
        ProcessId::Controller,
        &shutdown,
    )?;
    ports.finish(&node, cli.timing_out.as_deref())?;
    Ok(())
}
