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
use plant_proc::latency::PlantTiming;
use plant_proc::mission::params_from_mission;
use plant_proc::watchdog::{Watchdog, WatchdogConfig};
use plant_proc::{ActuatorInput, PlantState, Vessel};
use reference_proc::mission::trajectory_from_mission;
use reference_proc::Trajectory;
use services::clock::{monotonic_ns, sleep_until_ns};
use services::ipc::{create_node, Inbox, Inlet, Outlet, Wakeup};
use services::process::CommonArgs;
use services::schedule::{AdaptiveLead, TimeTriggered, WaitHooks};
use services::shutdown::Shutdown;
use services::{state_flags, ActuatorCommand, Header, Mode, PlantStatus, VesselState};
use tracing::{info, warn};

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

/// The plant's wait for the command that answers the state it just published.
struct AnswerWait<'a> {
    commands: &'a Inlet<ActuatorCommand>,
    inbox: &'a Inbox,
    watchdog: &'a mut Watchdog,
    state: u64,
    answered_ns: Option<u64>,
    error: Option<anyhow::Error>,
}

impl WaitHooks for AnswerWait<'_> {
    fn poll(&mut self) -> bool {
        let (state, watchdog) = (self.state, &mut *self.watchdog);
        let mut answered = false;
        let drained = self.commands.drain(|c| match watchdog.offer(c, state) {
            Ok(()) => answered |= c.state_sequence == state,
            Err(why) => warn!("rejected command {}: {why:?}", c.header.sequence),
        });
        if let Err(e) = drained {
            self.error.get_or_insert(e.into());
            return true;
        }
        if answered {
            self.answered_ns.get_or_insert_with(monotonic_ns);
        }
        answered
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        self.inbox.wait(Duration::from_nanos(left));
    }
}

/// Waiting for the tick itself: "arrived" once the clock reads it.
struct TickWait {
    tick_ns: u64,
}

impl WaitHooks for TickWait {
    fn poll(&mut self) -> bool {
        monotonic_ns() >= self.tick_ns
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        sleep_until_ns(deadline_ns);
    }
}

fn main() {
    services::process::run_process("plant-proc", || {
        run(Cli::parse()).map_err(|e| format!("{e:#}"))
    });
}

fn run(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let setup = cli.common.resolve("plant").map_err(anyhow::Error::msg)?;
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
    // Lockstep runs ~10 kHz: a checkpoint every 10 s of mission is plenty there; in
    // realtime, every 0.1 s of mission.
    let checkpoint_every: u64 = match mission.mode {
        Mode::Lockstep => 1000,
        Mode::Realtime => ((0.1 * mission.plant.rate_hz).round() as u64).max(1),
    };
    let resumed_until = resumed.map_or(f64::NEG_INFINITY, |c| c.mission_time + 1.0);
    info!(
        "plant-proc up: namespace {}, {:?}",
        names.namespace(),
        mission.mode
    );

    let lockstep = mission.mode == Mode::Lockstep;
    let state_flags_now = |t: f64, watchdog: &Watchdog| {
        let mut flags = 0;
        if watchdog.in_failsafe() {
            flags |= state_flags::FAILSAFE;
        }
        if t <= resumed_until {
            flags |= state_flags::RESUMED;
        }
        flags
    };
    // On the sensor-to-actuator path: the state and the controller's wake-up only.
    let publish_state = |k: u64, t: f64, vessel: &Vessel, watchdog: &Watchdog| -> Result<()> {
        let flags = state_flags_now(t, watchdog);
        states.publish(vessel.state().to_sample(Header::new(k, t), flags))?;
        wake_controller.notify();
        // In realtime the reference runs on its own clock; only lockstep wakes it.
        if lockstep {
            wake_reference.notify();
        }
        Ok(())
    };
    // Off that path: status and checkpoint.
    let housekeeping = |k: u64,
                        t: f64,
                        vessel: &Vessel,
                        watchdog: &Watchdog,
                        timing: &PlantTiming|
     -> Result<()> {
        if k.is_multiple_of(10) {
            let flags = state_flags_now(t, watchdog);
            let mut report = watchdog.status(Header::new(k / 10, t), flags);
            report.unanswered_states = timing.unanswered;
            report.sensor_to_actuator = timing.sensor_to_actuator_figures();
            status.publish(report)?;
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
    let publish = |k: u64,
                   t: f64,
                   vessel: &Vessel,
                   watchdog: &Watchdog,
                   timing: &PlantTiming|
     -> Result<()> {
        publish_state(k, t, vessel, watchdog)?;
        housekeeping(k, t, vessel, watchdog, timing)
    };
    let take_commands = |watchdog: &mut Watchdog, newest_state: u64| -> Result<()> {
        commands.drain(|c| {
            if let Err(why) = watchdog.offer(c, newest_state) {
                warn!("rejected command {}: {why:?}", c.header.sequence);
            }
        })?;
        Ok(())
    };

    let mut timing = PlantTiming::default();
    match mission.mode {
        Mode::Lockstep => {
            let last_step = mission.steps();
            let mut k = resumed.map_or(0, |c| c.step);
            publish(k, k as f64 * dt, &vessel, &watchdog, &timing)?;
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
                publish(k, k as f64 * dt, &vessel, &watchdog, &timing)?;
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
            let answer_wait = TimeTriggered {
                lead_ns: 0,
                spin_window_ns: mission.wall_budget_ns(mission.plant.answer_spin_us),
            };
            let period_ns = (period / clock.time_scale * 1e9) as u64;
            let mut tick_lead =
                AdaptiveLead::standard(mission.wall_budget_ns(mission.plant.max_tick_lead_us));
            while !shutdown.requested() {
                let t = k as f64 * period;
                if t > mission.duration {
                    break;
                }
                let tick_ns = clock.monotonic_at(t);
                // Wake `tick_lead` early and spin to the tick, so the state goes out on
                // time even though a wake-up here is tens of microseconds late.
                let lead_ns = tick_lead.lead_ns();
                let tick_wait = TimeTriggered {
                    lead_ns,
                    spin_window_ns: lead_ns,
                };
                let tick = tick_wait.wait(tick_ns, tick_ns, &mut TickWait { tick_ns });
                tick_lead.observe_wait(&tick);
                let woke_ns = tick.woke_ns;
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
                let published_ns = monotonic_ns();
                publish_state(published, t, &vessel, &watchdog)?;
                // Hold the answer as soon as it comes: spin briefly, then block on the
                // controller's wake-up, giving up a tenth of a period before the next tick.
                let mut hooks = AnswerWait {
                    commands: &commands,
                    inbox: &inbox,
                    watchdog: &mut watchdog,
                    state: published,
                    answered_ns: None,
                    error: None,
                };
                let out = answer_wait.wait(
                    published_ns,
                    (tick_ns + period_ns).saturating_sub(period_ns / 10),
                    &mut hooks,
                );
                let answered_ns = hooks.answered_ns;
                if let Some(e) = hooks.error {
                    return Err(e);
                }
                housekeeping(published, t, &vessel, &watchdog, &timing)?;
                if t >= cli.timing_warmup {
                    timing.record_tick(
                        tick_ns,
                        woke_ns,
                        published_ns,
                        answered_ns,
                        tick.spin_ns + out.spin_ns,
                        out.done_ns,
                    );
                }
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
    if mission.mode == Mode::Realtime {
        info!("plant timing: {}", timing.summary());
    }
    if let Some(path) = &cli.timing_out {
        let mut dump = timing.dump();
        dump.command_gaps = watchdog.status(Header::new(0, 0.0), 0).sequence_gaps;
        let text = serde_json::to_string(&dump)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
