//! `bridge-proc`: the boat's sensors and autopilot board in the plant's place
//! (docs/bridge.md). Needs a `[bridge]` table in the mission, and realtime.

use anyhow::{bail, Context, Result};
use bridge_proc::node::BridgeNode;
use bridge_proc::ports::BridgePorts;
use clap::Parser;
use plant_proc::watchdog::WatchdogConfig;
use runtime::driver;
use runtime::estimation::Estimation;
use runtime::process::CommonArgs;
use services::ProcessId;
use tracing::info;

/// The bridge to a real boat's sensors and actuators.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    runtime::process::run_process("bridge-proc", || run(Cli::parse()));
}

fn run(cli: Cli) -> Result<()> {
    let (setup, shutdown) = cli.common.start(ProcessId::Plant)?;
    let mission = &setup.mission;
    let Some(bridge) = &mission.bridge else {
        bail!("mission {} has no [bridge] table: nothing to bridge to (see config/missions/boat.toml)", mission.source.display());
    };
    let profile = bridge
        .sensor_model
        .profile()
        .context("bridge.sensor_model")?;
    // A real boat's position is not known at start: the observer waits for a fix.
    let estimation = Estimation::new(mission.observer_model()?, profile, None);
    let params = mission.vessel_params().context("vessel parameters")?;
    let board_timeout = bridge.mavlink.as_ref().map(|_| bridge.board_timeout_s);
    let mut node = BridgeNode::new(
        estimation,
        WatchdogConfig::of(mission),
        (params.shaft, params.rudder),
        (bridge.rudder, bridge.throttle),
        board_timeout,
    );
    let mut ports = BridgePorts::open(&setup, bridge)?;
    info!("bridge-proc up: namespace {}", setup.names.namespace());
    driver::run(&mut node, &mut ports, &setup, ProcessId::Plant, &shutdown)?;
    ports.finish(&node);
    Ok(())
}
