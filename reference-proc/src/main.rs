//! `reference-proc`: publishes the nominal trajectory over iceoryx2.
//!
//! lockstep: answers each vessel state k with the reference at the same mission time.
//! realtime: publishes at its own rate against the mission clock.

use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use reference_proc::mission::trajectory_from_mission;
use reference_proc::Trajectory;
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::shutdown::Shutdown;
use services::{Mode, ReferenceSample, VesselState};
use tracing::info;

/// The trajectory planner of the vessel's process set.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    services::process::run_process("reference-proc", || {
        run(Cli::parse()).map_err(|e| format!("{e:#}"))
    });
}

fn run(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let setup = cli
        .common
        .resolve("reference")
        .map_err(anyhow::Error::msg)?;
    let trajectory = Trajectory::new(&trajectory_from_mission(&setup.mission)?)
        .context("building the trajectory")?;
    let names = &setup.names;
    let node = create_node(names, "reference-proc")?;
    let reference = Outlet::<ReferenceSample>::new(&node, &names.reference())?;
    let wake_controller = Wakeup::new(&node, &names.wakeup("controller"))?;
    info!(
        "reference-proc up: namespace {}, {:?}",
        names.namespace(),
        setup.mission.mode
    );
    match setup.mission.mode {
        Mode::Lockstep => {
            let states = Inlet::<VesselState>::new(&node, &names.vessel_state())?;
            let inbox = Inbox::new(&node, &names.wakeup("reference"))?;
            let last_step = setup.mission.steps();
            let mut answered: Option<u64> = None;
            while !shutdown.requested() {
                if !inbox.wait(Duration::from_millis(5)) {
                    reference.refresh();
                }
                let mut newest: Option<VesselState> = None;
                states.drain(|s| {
                    if s.validate().is_ok() {
                        newest = Some(*s);
                    }
                })?;
                let Some(state) = newest else { continue };
                let k = state.header.sequence;
                if answered == Some(k) {
                    continue;
                }
                // The same mission time the plant stamped: bit-identical to `vessel sim`.
                let sample = trajectory.at(state.header.mission_time_s).to_sample(k);
                reference.publish(sample)?;
                wake_controller.notify();
                answered = Some(k);
                if k >= last_step {
                    break;
                }
            }
        }
        Mode::Realtime => {
            let clock = setup.clock;
            let period = 1.0 / setup.mission.reference.rate_hz;
            // The trajectory is known ahead: each sample goes out half a plant period
            // early, so it is there before the controller's cycle, and the reference
            // never wakes on the plant's tick and delays its state.
            let ahead = 0.5 / setup.mission.plant.rate_hz;
            // Rejoin the timeline: the first tick not yet passed.
            let mut k = (clock.now() / period).ceil().max(0.0) as u64;
            // Sequence numbers count published samples; a restart starts again from 0.
            let mut published = 0u64;
            while !shutdown.requested() {
                let t = k as f64 * period;
                if t > setup.mission.duration {
                    break;
                }
                clock.sleep_until(t - ahead);
                // Woken far too late (the process was stopped, or starved): skip the
                // missed ticks instead of replaying them with stale time stamps.
                let now = clock.now();
                if now - t > 5.0 * period {
                    k = (now / period).ceil() as u64;
                    continue;
                }
                reference.publish(trajectory.at(t).to_sample(published))?;
                published += 1;
                wake_controller.notify();
                k += 1;
            }
        }
    }
    info!("reference-proc stopping");
    Ok(())
}
