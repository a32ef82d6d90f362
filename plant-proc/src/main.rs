//! `plant-proc`: the simulated CyberShip II over iceoryx2; on a real vessel, the bridge
//! to the actuators.
//!
//! lockstep: the plant is the clock. It publishes state k, waits for the command that
//! answers state k, applies it for one controller period and publishes state k + 1.
//! realtime: it advances the vessel on its own ticks of the mission clock, applying the
//! newest valid command.

use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use plant_proc::mission::params_from_mission;
use plant_proc::{ActuatorInput, PlantState, Vessel};
use reference_proc::mission::trajectory_from_mission;
use reference_proc::Trajectory;
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::shutdown::Shutdown;
use services::{ActuatorCommand, Header, Mode, VesselState};
use tracing::{info, warn};

/// The vessel (simulated CyberShip II) of the process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run(Cli::parse()) {
        eprintln!("plant-proc: error: {e:#}");
        std::process::exit(1);
    }
}

fn input_of(command: &ActuatorCommand) -> ActuatorInput {
    ActuatorInput {
        shaft_speed: command.shaft_speed,
        rudder_angle: command.rudder_angle,
    }
}

fn run(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let setup = cli.common.resolve().map_err(anyhow::Error::msg)?;
    let mission = &setup.mission;
    let params = params_from_mission(mission).context("plant configuration")?;
    let trajectory = Trajectory::new(&trajectory_from_mission(mission)?)?;
    let start = trajectory.at(0.0);
    let mut vessel = Vessel::new(params, PlantState::at_rest(start.position, start.course))?;
    let names = &setup.names;
    let node = create_node(names, "plant-proc")?;
    let states = Outlet::<VesselState>::new(&node, &names.vessel_state())?;
    let commands = Inlet::<ActuatorCommand>::new(&node, &names.actuator_command())?;
    let wake_reference = Wakeup::new(&node, &names.wakeup("reference"))?;
    let wake_controller = Wakeup::new(&node, &names.wakeup("controller"))?;
    let inbox = Inbox::new(&node, &names.wakeup("plant"))?;
    let dt = mission.controller_step();
    let integration_step = mission.plant.integration_step;
    let mut rejected = 0u64;
    info!(
        "plant-proc up: namespace {}, {:?}",
        names.namespace(),
        mission.mode
    );

    let publish = |k: u64, t: f64, vessel: &Vessel| -> Result<()> {
        states.publish(vessel.state().to_sample(Header::new(k, t), 0))?;
        wake_reference.notify();
        wake_controller.notify();
        Ok(())
    };

    match mission.mode {
        Mode::Lockstep => {
            let last_step = mission.steps();
            let mut k = 0u64;
            publish(k, 0.0, &vessel)?;
            'mission: while !shutdown.requested() {
                if !inbox.wait(Duration::from_millis(5)) {
                    // Nobody answered yet: late subscribers get the state as history,
                    // and everyone is woken again.
                    states.refresh();
                    wake_reference.notify();
                    wake_controller.notify();
                }
                let mut answer: Option<ActuatorCommand> = None;
                commands.drain(|c| match c.validate() {
                    Ok(()) if c.state_sequence == k => answer = Some(*c),
                    Ok(()) => {}
                    Err(e) => {
                        rejected += 1;
                        warn!("rejected command: {e}");
                    }
                })?;
                let Some(command) = answer else { continue };
                if k >= last_step {
                    break 'mission;
                }
                vessel.advance(input_of(&command), dt, integration_step)?;
                k += 1;
                // Mission time from the step index, exactly as `vessel sim` computes it.
                publish(k, k as f64 * dt, &vessel)?;
            }
        }
        Mode::Realtime => {
            let clock = setup.clock;
            let period = 1.0 / mission.plant.rate_hz;
            let mut k = (clock.now() / period).ceil().max(0.0) as u64;
            let mut input = ActuatorInput::default();
            let mut last_applied: Option<u64> = None;
            while !shutdown.requested() {
                let t = k as f64 * period;
                if t > mission.duration {
                    break;
                }
                clock.sleep_until(t);
                commands.drain(|c| match c.validate() {
                    Ok(()) if last_applied.is_none_or(|s| c.header.sequence > s) => {
                        input = input_of(c);
                        last_applied = Some(c.header.sequence);
                    }
                    Ok(()) => {}
                    Err(e) => {
                        rejected += 1;
                        warn!("rejected command: {e}");
                    }
                })?;
                if k > 0 {
                    vessel.advance(input, period, integration_step)?;
                }
                publish(k, t, &vessel)?;
                k += 1;
            }
        }
    }
    info!("plant-proc stopping; {rejected} commands rejected");
    Ok(())
}
