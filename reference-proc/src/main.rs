//! `reference-proc`: publishes the nominal trajectory over iceoryx2.
//!
//! lockstep: answers each vessel state k with the reference at the same mission time.
//! realtime: publishes at its own rate against the mission clock, half a plant period
//! ahead of each sample's instant.

use anyhow::{Context, Result};
use clap::Parser;
use reference_proc::{ReferenceNode, ReferencePorts};
use runtime::driver::{run_lockstep, run_realtime, Timeline};
use runtime::process::CommonArgs;
use runtime::Mode;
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
    let mut ports = ReferencePorts::open(&setup)?;
    info!(
        "reference-proc up: namespace {}, {:?}",
        setup.names.namespace(),
        mission.mode
    );
    match mission.mode {
        Mode::Lockstep => {
            let (period, last) = (mission.controller_step(), mission.steps());
            run_lockstep(&mut node, &mut ports, period, last, &shutdown)?;
        }
        Mode::Realtime => {
            let timeline = Timeline {
                clock: setup.clock,
                period: 1.0 / mission.reference.rate_hz,
                phase: 0.0,
                duration: mission.duration,
            };
            run_realtime(&mut node, &mut ports, &timeline, &shutdown)?;
        }
    }
    info!("reference-proc stopping");
    Ok(())
}
