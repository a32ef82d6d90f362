//! `reference-proc`: publishes the nominal trajectory over iceoryx2.
//!
//! lockstep: answers each vessel state k with the reference at the same mission time.
//! realtime: publishes at its own rate against the mission clock, half a plant period
//! ahead of each sample's instant.

use anyhow::{Context, Result};
use clap::Parser;
use reference_proc::{ReferenceNode, ReferencePorts};
use runtime::driver;
use runtime::process::CommonArgs;
use services::ProcessId;
use tracing::info;
use trajectory::Trajectory;

/// The trajectory planner of the vessel's process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    runtime::process::run_process(ProcessId::Reference, || run(Cli::parse()));
}

fn run(cli: Cli) -> Result<()> {
    let (setup, shutdown) = cli.common.start(ProcessId::Reference)?;
    let mission = &setup.mission;
    let config = mission
        .trajectory_config()
        .context("reference configuration")?;
    let mut node = ReferenceNode::new(Trajectory::new(&config)?);
    mission
        .warn_if_infeasible()
        .context("path feasibility check")?;
    let mut ports = ReferencePorts::open(&setup)?;
    info!(
        "reference-proc up: namespace {}, {:?}",
        setup.names.namespace(),
        mission.mode
    );
    driver::run(
        &mut node,
        &mut ports,
        &setup,
        ProcessId::Reference,
        &shutdown,
    )?;
    info!("reference-proc stopping");
    Ok(())
}
