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
use plant_proc::checkpoint::Checkpoint;
use plant_proc::mission::params_from_mission;
use plant_proc::watchdog::{Watchdog, WatchdogConfig};
use plant_proc::{ActuatorInput, PlantState, Vessel};
use reference_proc::mission::trajectory_from_mission;
use reference_proc::Trajectory;
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::shutdown::Shutdown;
use services::{state_flags, ActuatorCommand, Header, Mode, PlantStatus, VesselState};
use tracing::{info, warn};

/// The vessel (simulated CyberShip II) of the process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    services::process::run_process("plant-proc", || {
        run(Cli::parse()).map_err(|e| format!("{e:#}"))
    });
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
    let status = Outlet::<PlantStatus>::new(&node, &names.plant_status())?;
    let commands = Inlet::<ActuatorCommand>::new(&node, &names.actuator_command())?;
    let wake_reference = Wakeup::new(&node, &names.wakeup("reference"))?;
    let wake_controller = Wakeup::new(&node, &names.wakeup("controller"))?;
    let inbox = Inbox::new(&node, &names.wakeup("plant"))?;
    let dt = mission.controller_step();
    let integration_step = mission.plant.integration_step;
    let mut watchdog = Watchdog::new(WatchdogConfig {
        timeout: mission.watchdog_timeout(),
        shaft_ramp_rate: mission.plant.failsafe_shaft_ramp,
    });
    let checkpoint_path = setup.state_dir.join("plant.checkpoint");
    let resumed = Checkpoint::load(&checkpoint_path, setup.clock.epoch_ns);
    if let Some(c) = &resumed {
        vessel.set_state(c.state)?;
        warn!(
            "resuming the vessel from its checkpoint at t = {:.2} s (step {})",
            c.mission_time, c.step
        );
    }
    // Lockstep runs ~10 kHz: a checkpoint every 10 s of mission is plenty there.
    let checkpoint_every: u64 = match mission.mode {
        Mode::Lockstep => 1000,
        Mode::Realtime => 10,
    };
    let resumed_until = resumed.map_or(f64::NEG_INFINITY, |c| c.mission_time + 1.0);
    info!(
        "plant-proc up: namespace {}, {:?}",
        names.namespace(),
        mission.mode
    );

    let publish = |k: u64, t: f64, vessel: &Vessel, watchdog: &Watchdog| -> Result<()> {
        let mut flags = 0;
        if watchdog.in_failsafe() {
            flags |= state_flags::FAILSAFE;
        }
        if t <= resumed_until {
            flags |= state_flags::RESUMED;
        }
        states.publish(vessel.state().to_sample(Header::new(k, t), flags))?;
        wake_reference.notify();
        wake_controller.notify();
        if k.is_multiple_of(10) {
            status.publish(watchdog.status(Header::new(k / 10, t), flags))?;
        }
        if k.is_multiple_of(checkpoint_every) {
            let checkpoint = Checkpoint {
                epoch_ns: setup.clock.epoch_ns,
                step: k,
                mission_time: t,
                state: *vessel.state(),
            };
            if let Err(e) = checkpoint.save(&checkpoint_path) {
                warn!("cannot write checkpoint {}: {e}", checkpoint_path.display());
            }
        }
        Ok(())
    };
    let take_commands = |watchdog: &mut Watchdog, newest_state: u64| -> Result<()> {
        commands.drain(|c| {
            if let Err(why) = watchdog.offer(c, newest_state) {
                warn!("rejected command {}: {why:?}", c.header.sequence);
            }
        })?;
        Ok(())
    };

    match mission.mode {
        Mode::Lockstep => {
            let last_step = mission.steps();
            let mut k = resumed.map_or(0, |c| c.step);
            publish(k, k as f64 * dt, &vessel, &watchdog)?;
            while !shutdown.requested() {
                if !inbox.wait(Duration::from_millis(5)) {
                    // Nobody answered yet: late subscribers get the state as history,
                    // and everyone is woken again.
                    states.refresh();
                    wake_reference.notify();
                    wake_controller.notify();
                }
                take_commands(&mut watchdog, k)?;
                let answered = watchdog.last_command_time();
                let t = k as f64 * dt;
                // In lockstep the answer to state k carries its time stamp.
                if !matches!(answered, Some(a) if a >= t) {
                    continue;
                }
                if k >= last_step {
                    break;
                }
                let input = watchdog.actuate(t, dt);
                vessel.advance(input, dt, integration_step)?;
                k += 1;
                // Mission time from the step index, exactly as `vessel sim` computes it.
                publish(k, k as f64 * dt, &vessel, &watchdog)?;
            }
        }
        Mode::Realtime => {
            let clock = setup.clock;
            let period = 1.0 / mission.plant.rate_hz;
            let now = clock.now();
            if let Some(c) = resumed {
                // The boat coasted while the plant was down; so does the simulation.
                if now > c.mission_time {
                    vessel.advance(
                        ActuatorInput::default(),
                        now - c.mission_time,
                        integration_step,
                    )?;
                }
            }
            let mut k = (now / period).ceil().max(0.0) as u64;
            let mut last_tick: Option<f64> = None;
            // Sequence numbers count published states (so a gap is a lost sample, not a
            // skipped tick); a restarted plant starts again from 0.
            let mut published = 0u64;
            while !shutdown.requested() {
                let t = k as f64 * period;
                if t > mission.duration {
                    break;
                }
                clock.sleep_until(t);
                // Woken far too late (the process was stopped, or starved): skip the
                // missed ticks instead of replaying them with stale time stamps.
                let now = clock.now();
                if now - t > 5.0 * period {
                    k = (now / period).ceil() as u64;
                    continue;
                }
                take_commands(&mut watchdog, published.saturating_sub(1))?;
                let input = watchdog.actuate(t, period);
                if let Some(previous) = last_tick {
                    vessel.advance(input, t - previous, integration_step)?;
                }
                last_tick = Some(t);
                publish(published, t, &vessel, &watchdog)?;
                published += 1;
                k += 1;
            }
        }
    }
    info!(
        "plant-proc stopping: {} commands applied, rejected {} invalid, {} stale, {} from the future; {} failsafe entries",
        watchdog.commands_applied,
        watchdog.rejected_invalid,
        watchdog.rejected_stale,
        watchdog.rejected_future,
        watchdog.failsafe_entries
    );
    Ok(())
}
