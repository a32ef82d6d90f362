//! The drivers, written once. A process is a [`Node`] (its logic: inputs offered, one
//! step at a tick, outputs) and its [`Ports`] (the IPC around it). The lockstep and the
//! realtime driver here, and `vessel sim`'s in-process driver, step the same nodes, so
//! the three cannot drift apart.
//!
//! - **lockstep**: the plant is the clock. A node steps when its inputs are complete for
//!   a step it has not answered ([`Node::lockstep_due`]); waiting, it polls its inputs
//!   for up to 50 us, yielding the CPU between polls, then sleeps on its iceoryx2 wake-up
//!   event and, after 5 ms of silence, offers its newest sample again (a late
//!   subscriber gets it as history) and wakes its peers.
//! - **realtime**: ticks `t = k period + phase` on the mission clock. A restarted
//!   process rejoins at the first tick not yet passed; one woken more than 5 periods
//!   late (stopped, or starved) skips ahead instead of replaying stale ticks. How a
//!   tick is released (sleep, time-triggered spin, wait for a state) is the ports'.

use std::time::Duration;

use services::ProcessId;

use crate::clock::{monotonic_ns, MissionClock};
use crate::ipc::IpcError;
use crate::notify::Notifier;
use crate::process::Setup;
use crate::shutdown::Shutdown;
use crate::{MissionConfig, Mode, Schedule};

/// One step's place on the mission timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Index on the timeline: `t = k * period + phase`.
    pub k: u64,
    /// Mission time, s.
    pub t: f64,
    /// The node's period, s.
    pub period: f64,
    /// Mission time since this process's previous step, s; `None` on its first.
    pub since_last: Option<f64>,
    /// Sequence number of what this step publishes: `k` in lockstep (the peers answer
    /// by it); in realtime the count of steps this process has taken, so a gap is a lost
    /// sample, not a skipped tick (a restart begins again at 0).
    pub sequence: u64,
}

/// A process's logic, free of IPC: inputs are offered to it by its ports (or, in
/// process, by `vessel sim`), and [`Node::step`] turns them into its outputs at a tick.
pub trait Node {
    /// What one step publishes.
    type Output;
    /// The lockstep clock (the plant): it steps first, and the mission ends when its
    /// last state has been answered; every other node ends once it answered the last.
    const CLOCK: bool = false;
    /// Lockstep: the step this node's inputs are complete for, if any.
    fn lockstep_due(&self) -> Option<u64>;
    /// One step at `tick` on the inputs offered so far.
    fn step(&mut self, tick: &Tick) -> Self::Output;
    /// Lockstep: nothing came for a while (a peer may have joined late and missed what
    /// it needs); a node that answers ahead goes back to the step its inputs are at.
    fn lockstep_idle(&mut self) {}
}

/// When a realtime cycle was released and how its wait went, wall ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Release {
    /// CLOCK_MONOTONIC of the tick.
    pub tick_ns: u64,
    /// When the process was awake for it.
    pub woke_ns: u64,
    /// The absolute time its sleep asked for, if it slept.
    pub slept_until_ns: Option<u64>,
    /// Time spent spinning for the tick or its input.
    pub spin_ns: u64,
    /// It ended up blocking on a wake-up event.
    pub blocked: bool,
}

impl Release {
    /// A plain release: sleeps (absolute time) until the tick, then is awake for it.
    /// Ports that need no time-triggered wait (the bridge, the HIL plant) use it.
    pub fn sleep_to(tick_ns: u64) -> Self {
        crate::clock::sleep_until_ns(tick_ns);
        Self {
            tick_ns,
            woke_ns: monotonic_ns(),
            slept_until_ns: Some(tick_ns),
            spin_ns: 0,
            blocked: false,
        }
    }
}

/// What a driver measured around one step, wall ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepTimes {
    pub release: Release,
    /// `step` began and ended.
    pub started_ns: u64,
    pub computed_ns: u64,
    /// The output was published.
    pub published_ns: u64,
}

/// The IPC around a node: its inputs, its outputs, and how it waits.
pub trait Ports<N: Node> {
    /// What a port (or the node's output) can fail with.
    type Error: From<IpcError>;
    /// Drains every input port into the node.
    fn take(&mut self, node: &mut N) -> Result<(), Self::Error>;
    /// Publishes a step's output and wakes whoever waits for it.
    fn publish(&mut self, node: &mut N, tick: &Tick, output: &N::Output)
        -> Result<(), Self::Error>;
    /// Off the critical path, after publishing: status, checkpoints, timing (and, for
    /// the plant, holding the answer to the state it just published).
    fn after_step(
        &mut self,
        _node: &mut N,
        _tick: &Tick,
        _times: &StepTimes,
        _output: &N::Output,
    ) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Lockstep: sleeps until a peer's wake-up event or `timeout`; false on timeout.
    /// (Realtime-only ports, such as a bridge to hardware, keep the default: sleep.)
    fn wait_event(&mut self, timeout: Duration) -> bool {
        std::thread::sleep(timeout);
        false
    }
    /// Lockstep: nobody has answered for a while: offer the newest samples again.
    fn refresh(&mut self) {}
    /// Realtime: waits for the release of `tick` (due at `tick_ns`), taking inputs.
    fn release(&mut self, node: &mut N, tick: &Tick, tick_ns: u64) -> Result<Release, Self::Error>;
    /// Realtime: the process woke too late for `missed` ticks and skipped them.
    fn skipped(&mut self, _missed: u64) {}
    /// The loop has ended: finish background work (a checkpoint being written) so that
    /// nothing is written after this returns.
    fn settle(&mut self) {}
}

/// How long the lockstep driver sleeps on its event before refreshing.
const LOCKSTEP_IDLE: Duration = Duration::from_millis(5);
/// How long a lockstep node polls before it sleeps on its event, ns. A wake-up through
/// the event cost about 12 us on a 2-CPU VM and the set took 50 us a step; polling
/// (with a yield, so three pollers share two CPUs) halved it (docs/latency.md).
const LOCKSTEP_SPIN_NS: u64 = 50_000;
/// A realtime process this many periods late skips ahead.
const SKIP_AHEAD_PERIODS: f64 = 5.0;

/// Lockstep: steps `node` whenever its inputs are complete for a step it has not
/// answered, up to `last_step`; `period` is the mission time of one step.
pub fn run_lockstep<N: Node, P: Ports<N>>(
    node: &mut N,
    ports: &mut P,
    period: f64,
    last_step: u64,
    shutdown: &Shutdown,
    notifier: &mut Notifier,
) -> Result<(), P::Error> {
    let mut answered: Option<u64> = None;
    while !shutdown.requested() {
        notifier.kick();
        ports.take(node)?;
        let due = node.lockstep_due().filter(|&k| answered != Some(k));
        let Some(k) = due else {
            if spin_for_inputs(node, ports, answered)? {
                continue;
            }
            if !ports.wait_event(LOCKSTEP_IDLE) {
                node.lockstep_idle();
                ports.refresh();
            }
            continue;
        };
        if N::CLOCK && k > last_step {
            break;
        }
        let since_last = answered.map(|a| {
            if a + 1 == k {
                period
            } else {
                (k - a) as f64 * period
            }
        });
        // Mission time from the step index, not by accumulation: `vessel sim` does the same.
        let tick = Tick {
            k,
            t: k as f64 * period,
            period,
            since_last,
            sequence: k,
        };
        let started_ns = monotonic_ns();
        let output = node.step(&tick);
        let computed_ns = monotonic_ns();
        ports.publish(node, &tick, &output)?;
        let times = StepTimes {
            release: Release {
                tick_ns: started_ns,
                woke_ns: started_ns,
                ..Release::default()
            },
            started_ns,
            computed_ns,
            published_ns: monotonic_ns(),
        };
        ports.after_step(node, &tick, &times, &output)?;
        answered = Some(k);
        if !N::CLOCK && k >= last_step {
            break;
        }
    }
    Ok(())
}

/// Lockstep: polls the inputs for [`LOCKSTEP_SPIN_NS`] before sleeping on the event;
/// true if they became complete.
fn spin_for_inputs<N: Node, P: Ports<N>>(
    node: &mut N,
    ports: &mut P,
    answered: Option<u64>,
) -> Result<bool, P::Error> {
    let until = monotonic_ns() + LOCKSTEP_SPIN_NS;
    while monotonic_ns() < until {
        std::thread::yield_now();
        ports.take(node)?;
        if node.lockstep_due().is_some_and(|k| answered != Some(k)) {
            return Ok(true);
        }
    }
    Ok(false)
}

/// The realtime timeline of one process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeline {
    pub clock: MissionClock,
    /// Mission s between ticks.
    pub period: f64,
    /// Mission s from each period's start to the tick.
    pub phase: f64,
    /// The last tick is at or before this mission time, s.
    pub duration: f64,
}

impl Timeline {
    /// The realtime timeline of `process` in `mission`: the plant ticks at its rate; the
    /// controller is released on plant ticks (time-triggered) or `phase` of a period
    /// after them (periodic); the reference publishes at its own rate.
    pub fn of(mission: &MissionConfig, clock: MissionClock, process: ProcessId) -> Self {
        let (period, phase) = match process {
            ProcessId::Plant => (1.0 / mission.plant.rate_hz, 0.0),
            ProcessId::Reference => (1.0 / mission.reference.rate_hz, 0.0),
            ProcessId::Controller => {
                let period = mission.controller_step();
                match mission.controller.schedule {
                    Schedule::TimeTriggered => (period, 0.0),
                    Schedule::Periodic => (period, mission.controller.phase * period),
                }
            }
        };
        Self {
            clock,
            period,
            phase,
            duration: mission.duration,
        }
    }

    /// The first tick not yet passed at mission time `now`.
    pub fn first_tick(&self, now: f64) -> u64 {
        ((now - self.phase) / self.period).ceil().max(0.0) as u64
    }

    pub fn time_of(&self, k: u64) -> f64 {
        k as f64 * self.period + self.phase
    }
}

/// Runs `process`'s node in the mission's mode: lockstep, a step per controller period up
/// to the mission's last, or realtime on the process's own [`Timeline`].
pub fn run<N: Node, P: Ports<N>>(
    node: &mut N,
    ports: &mut P,
    setup: &Setup,
    process: ProcessId,
    shutdown: &Shutdown,
) -> Result<(), P::Error> {
    let mission = &setup.mission;
    // Under systemd (`Type=notify`): up now, and alive for as long as the loop turns.
    let mut notifier = Notifier::from_env();
    notifier.ready();
    let result = match mission.mode {
        Mode::Lockstep => {
            let (period, last) = (mission.controller_step(), mission.steps());
            run_lockstep(node, ports, period, last, shutdown, &mut notifier)
        }
        Mode::Realtime => {
            let timeline = Timeline::of(mission, setup.clock, process);
            run_realtime(node, ports, &timeline, shutdown, &mut notifier)
        }
    };
    notifier.stopping();
    ports.settle();
    // A mission run to its end leaves nothing to resume: a process started alone (by
    // systemd, say) takes its checkpoint and the empty folder with it. Stopped by a
    // signal or an error, it keeps them for the next start.
    if result.is_ok() && !shutdown.requested() {
        crate::process::remove_checkpoint_of(&setup.state_dir, process);
    }
    result
}

/// Realtime: steps `node` on every tick of `timeline` until its end or a shutdown.
pub fn run_realtime<N: Node, P: Ports<N>>(
    node: &mut N,
    ports: &mut P,
    timeline: &Timeline,
    shutdown: &Shutdown,
    notifier: &mut Notifier,
) -> Result<(), P::Error> {
    let clock = timeline.clock;
    let mut k = timeline.first_tick(clock.now());
    let mut steps = 0u64;
    let mut last_t: Option<f64> = None;
    while !shutdown.requested() {
        let t = timeline.time_of(k);
        if t > timeline.duration {
            break;
        }
        let tick = Tick {
            k,
            t,
            period: timeline.period,
            since_last: last_t.map(|last| t - last),
            sequence: steps,
        };
        notifier.kick();
        let release = ports.release(node, &tick, clock.monotonic_at(t))?;
        let now = clock.now();
        if now - t > SKIP_AHEAD_PERIODS * timeline.period {
            let next = timeline.first_tick(now);
            ports.skipped(next - k);
            k = next;
            continue;
        }
        let started_ns = monotonic_ns();
        let output = node.step(&tick);
        let computed_ns = monotonic_ns();
        ports.publish(node, &tick, &output)?;
        let times = StepTimes {
            release,
            started_ns,
            computed_ns,
            published_ns: monotonic_ns(),
        };
        ports.after_step(node, &tick, &times, &output)?;
        last_t = Some(t);
        steps += 1;
        k += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node that counts: due for step `offered` once offered, like a reference that
    /// answers states.
    #[derive(Default)]
    struct Echo {
        offered: Option<u64>,
        stepped: Vec<(u64, f64, Option<f64>)>,
    }

    impl Node for Echo {
        type Output = u64;
        fn lockstep_due(&self) -> Option<u64> {
            self.offered
        }
        fn step(&mut self, tick: &Tick) -> u64 {
            self.stepped.push((tick.k, tick.t, tick.since_last));
            tick.sequence
        }
    }

    /// Offers steps 0, 1, 2, ... one per `take`, and records what was published.
    struct Script {
        next: u64,
        published: Vec<u64>,
        waits: u32,
    }

    impl Ports<Echo> for Script {
        type Error = IpcError;
        fn take(&mut self, node: &mut Echo) -> Result<(), IpcError> {
            // Every other call brings nothing new, like a wake-up without data.
            self.waits += 1;
            if self.waits.is_multiple_of(2) {
                node.offered = Some(self.next);
                self.next += 1;
            }
            Ok(())
        }
        fn publish(&mut self, _: &mut Echo, _: &Tick, out: &u64) -> Result<(), IpcError> {
            self.published.push(*out);
            Ok(())
        }
        fn wait_event(&mut self, _: Duration) -> bool {
            true
        }
        fn refresh(&mut self) {}
        fn release(&mut self, _: &mut Echo, _: &Tick, _: u64) -> Result<Release, IpcError> {
            unreachable!("lockstep only")
        }
    }

    #[test]
    fn lockstep_answers_each_step_once_and_stops_after_the_last() {
        let mut node = Echo::default();
        let mut ports = Script {
            next: 0,
            published: vec![],
            waits: 0,
        };
        let mut notifier = Notifier::disabled();
        run_lockstep(
            &mut node,
            &mut ports,
            0.01,
            4,
            &Shutdown::never(),
            &mut notifier,
        )
        .unwrap();
        assert_eq!(ports.published, vec![0, 1, 2, 3, 4]);
        assert_eq!(node.stepped[0], (0, 0.0, None));
        assert_eq!(node.stepped[3], (3, 3.0 * 0.01, Some(0.01)));
    }

    #[test]
    fn the_first_realtime_tick_is_the_first_not_yet_passed() {
        let timeline = Timeline {
            clock: MissionClock {
                epoch_ns: 0,
                time_scale: 1.0,
            },
            period: 0.01,
            phase: 0.0025,
            duration: 1.0,
        };
        assert_eq!(timeline.first_tick(-3.0), 0);
        assert_eq!(timeline.first_tick(0.0025), 0);
        assert_eq!(timeline.first_tick(0.0026), 1);
        assert!((timeline.time_of(2) - 0.0225).abs() < 1e-15);
    }
}
