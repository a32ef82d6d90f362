//! `plant-proc`: the simulated CyberShip II over iceoryx2; on a real vessel, the bridge
//! to the actuators. It owns the actuators through the safety watchdog.
//!
//! lockstep: the plant is the clock. It publishes state k, waits for the command that
//! answers state k, applies it for one controller period and publishes state k + 1.
//! realtime: it advances the vessel on its own ticks of the mission clock, applying the
//! newest valid command.

use anyhow::{Context, Result};
use clap::Parser;
use plant_proc::hil::HilPorts;
use plant_proc::node::{Instruments, PlantCheckpoint, PlantNode};
use plant_proc::ports::PlantPorts;
use plant_proc::watchdog::WatchdogConfig;
use runtime::driver;
use runtime::estimation::Estimation;
use runtime::process::CommonArgs;
use runtime::{MissionConfig, Mode};
use services::ProcessId;
use tracing::{info, warn};
use vessel_model::sensors::Sensors;
use vessel_model::PlantState;

/// The vessel (simulated CyberShip II) of the process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    /// At exit, write the realtime timing (sensor to actuator, tick lateness, answer
    /// spin; full histograms) to this JSON file.
    #[arg(long, value_name = "FILE")]
    timing_out: Option<std::path::PathBuf>,
    /// Realtime: leave the first S seconds of mission time out of the timing figures.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    timing_warmup: f64,
}

fn main() {
    runtime::process::run_process(ProcessId::Plant, || run(Cli::parse()));
}

/// The mission's simulated sensors and the observer on them, started where the boat is.
fn instruments(mission: &MissionConfig, start: &PlantState) -> Result<Option<Instruments>> {
    let Some(profile) = mission.sensor_profile() else {
        return Ok(None);
    };
    let model = mission.observer_model().context("observer model")?;
    let s = start;
    let known = ([s.x, s.y, s.psi, s.u, s.v, s.r], 0.0);
    // In hardware in the loop the bridge observes, from the NMEA this plant sends.
    let estimation =
        (!mission.plant.hil).then(|| Estimation::new(model, profile.clone(), Some(known)));
    let sensors = Sensors::new(profile, mission.plant.sensor_seed);
    Ok(Some(Instruments::new(sensors, estimation)))
}

fn run(cli: Cli) -> Result<()> {
    let (setup, shutdown) = cli.common.start(ProcessId::Plant)?;
    let mission = &setup.mission;
    let (position, course) = mission.start_pose()?;
    let start = PlantState::at_rest(position, course);
    let mut watchdog = WatchdogConfig::of(mission);
    if mission.plant.hil {
        watchdog.timeout = plant_proc::hil::BOARD_OVERRIDE_TIMEOUT_S;
    }
    let mut node = PlantNode::new(
        mission.vessel_params().context("plant configuration")?,
        mission.environment_config().context("environment")?,
        start,
        watchdog,
        mission.plant.integration_step,
    )?;
    if let Some(instruments) = instruments(mission, &start)? {
        node = node.with_instruments(instruments);
    }
    if let (true, Some(bridge)) = (mission.plant.hil, &mission.bridge) {
        let mut ports = HilPorts::open(&setup, bridge)?;
        info!(
            "plant-proc up in hardware in the loop: namespace {}",
            setup.names.namespace()
        );
        driver::run(&mut node, &mut ports, &setup, ProcessId::Plant, &shutdown)?;
        ports.finish(&node);
        return Ok(());
    }
    let mut ports = PlantPorts::open(&setup, cli.timing_warmup)?;
    let resumed = ports.checkpoint_file().load_or_warn::<PlantCheckpoint>();
    if let Some((t, checkpoint)) = &resumed {
        node.resume(*t, checkpoint)?;
        warn!(
            "resuming the vessel from its checkpoint at t = {t:.2} s (step {})",
            checkpoint.step
        );
    }
    if let (Mode::Realtime, Some((t, _))) = (mission.mode, resumed) {
        // The boat coasted while the plant was down; so does the simulation.
        node.coast(setup.clock.now() - t)?;
    }
    let namespace = setup.names.namespace();
    info!("plant-proc up: namespace {namespace}, {:?}", mission.mode);
    driver::run(&mut node, &mut ports, &setup, ProcessId::Plant, &shutdown)?;
    let timing_out = cli.timing_out.as_deref();
    ports
        .finish(&node, timing_out)
        .context("writing the timing file")
}
