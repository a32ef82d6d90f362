//! The kill campaign: a realtime mission during which processes are killed (SIGKILL),
//! hung (SIGSTOP), crowded by a CPU hog or restarted onto a spoiled checkpoint at seeded
//! random moments, and what each fault did to the boat.

use serde::Serialize;
use services::sequence::SequenceMonitor;
use services::state_flags;

use anyhow::Result;

use crate::launch::{launch, Fault, FaultKind, InjectedFault, LaunchOptions, LaunchOutcome};
use crate::report::Recording;
use runtime::rng::SplitMix64;
use services::ProcessId;

/// How faults are spread over a mission.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct CampaignPlan {
    pub faults: usize,
    pub seed: u64,
    /// No fault before this mission time, s (start-up transient).
    pub warmup: f64,
    /// Mission time per fault, s; each fault falls at a random point of the middle of
    /// its slot, so the boat has time to recover before the next.
    pub spacing: f64,
    /// Share of faults that are hangs (SIGSTOP) rather than kills.
    pub hang_fraction: f64,
    /// Longest hang, wall s; hangs longer than the launcher's hang timeout end in a
    /// restart, shorter ones in a SIGCONT.
    pub max_hang_wall_s: f64,
    /// Share of faults that are CPU hogs on the controller's CPUs, up to
    /// `max_hog_wall_s` long.
    pub hog_fraction: f64,
    pub max_hog_wall_s: f64,
    /// Share of faults that spoil the controller's checkpoint (half garbage, half another
    /// mission's) and kill it. The plant's checkpoint is the simulated boat itself: one
    /// refused puts the boat back at the start, so it is not spoiled in a campaign.
    pub checkpoint_fraction: f64,
    /// Share of faults that open a publisher of another sample layout on a process's
    /// output service (it must be refused).
    pub foreign_fraction: f64,
    /// Share of faults that kill the recorder.
    pub recorder_fraction: f64,
}

impl CampaignPlan {
    pub fn duration(&self) -> f64 {
        self.warmup + self.faults as f64 * self.spacing + 0.5 * self.spacing
    }

    pub fn schedule(&self) -> Vec<Fault> {
        let mut rng = SplitMix64::new(self.seed);
        (0..self.faults)
            .map(|i| {
                let at = self.warmup + (i as f64 + 0.2 + 0.3 * rng.next_f64()) * self.spacing;
                let mut process = ProcessId::ALL[(rng.next_u64() % 3) as usize];
                let draw = rng.next_f64();
                let hog = self.hang_fraction + self.hog_fraction;
                let kind = if draw < self.hang_fraction {
                    FaultKind::Stop {
                        wall_s: 0.2 + (self.max_hang_wall_s - 0.2) * rng.next_f64(),
                    }
                } else if draw < hog {
                    process = ProcessId::Controller;
                    FaultKind::Hog {
                        wall_s: 0.5 + (self.max_hog_wall_s - 0.5).max(0.0) * rng.next_f64(),
                    }
                } else if draw < hog + self.checkpoint_fraction {
                    process = ProcessId::Controller;
                    FaultKind::Checkpoint {
                        foreign: rng.next_u64().is_multiple_of(2),
                    }
                } else if draw < hog + self.checkpoint_fraction + self.foreign_fraction {
                    FaultKind::ForeignLayout
                } else if draw
                    < hog
                        + self.checkpoint_fraction
                        + self.foreign_fraction
                        + self.recorder_fraction
                {
                    process = ProcessId::Plant;
                    FaultKind::RecorderKill
                } else {
                    FaultKind::Kill
                };
                Fault { at, process, kind }
            })
            .collect()
    }
}

/// What one fault did.
#[derive(Debug, Clone, Serialize)]
pub struct FaultResult {
    pub process: ProcessId,
    pub kind: FaultKind,
    pub injected_at: f64,
    pub hang_detected: bool,
    /// Gap in the process's own output around the fault, s of mission time.
    pub downtime_s: f64,
    /// Controller faults: from the last command before the fault to the first state the
    /// plant flagged failsafe, s of mission time.
    pub time_to_failsafe_s: Option<f64>,
    /// Controller faults that silence it: plant states made while the failsafe was due,
    /// from the last command before the fault plus the bound to the successor's first
    /// command. 0 when the machine held the plant over the whole silence: then there
    /// was no state to flag, and the failsafe went untested (not a problem).
    pub failsafe_due_states: u64,
    /// Controller faults: plant states stamped later than the last command plus the
    /// failsafe bound that still acted on that command. The watchdog's guarantee, judged
    /// on time stamps: a plant stalled by the machine delays its failsafe sample (and
    /// `time_to_failsafe_s` with it) but must never publish one of these.
    pub stale_states: u64,
    /// From the fault until tracking is back within `recovery_bound_m` (cross-track error
    /// inside it, controller tracking, for `HOLD_S`), s of mission time; None if never.
    pub recovery_s: Option<f64>,
    /// Along-track error when tracking was back, m: the schedule lag the outage left,
    /// which Table I's slow position loop (1/500 rad/s) takes minutes to work off.
    pub along_track_at_recovery_m: Option<f64>,
    /// The cross-track bound recovery was judged against: the no-fault band, or, if the
    /// boat was already outside it just before the fault (an earlier fault or a stall of
    /// the machine still decaying), its own error then plus the margin, m.
    pub recovery_bound_m: f64,
    /// Largest |cross-track error| between the fault and the recovery, m.
    pub max_cross_track_m: f64,
    /// Samples missing by sequence number on the other processes' streams (lost in
    /// transport) between the fault and the recovery.
    pub samples_lost: u64,
    /// A recorder fault: samples published while no recorder ran (the recording's own
    /// gap); 0 for the others.
    pub unrecorded: u64,
    /// A foreign-layout fault: the refusal, as the set reports it.
    pub refusal: Option<String>,
}

impl FaultResult {
    /// Back to tracking, and a foreign layout refused.
    pub fn recovered(&self) -> bool {
        let judged = match self.kind {
            FaultKind::ForeignLayout => self.refusal.is_some(),
            // The recording went on after it.
            FaultKind::RecorderKill => self.downtime_s.is_finite(),
            _ => true,
        };
        self.recovery_s.is_some() && judged
    }
}

/// Tracking must stay inside the band this long to count as recovered, s.
pub const HOLD_S: f64 = 5.0;

/// The span before a fault whose cross-track error sets the fault's own bound, s.
pub const PRE_FAULT_S: f64 = 5.0;

/// Error band of a no-fault run: |x_b| and |y_b| bounds. Recovery is judged on the
/// cross-track bound; the along-track one is reported.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Band {
    pub x_b: f64,
    pub y_b: f64,
}

fn gaps_in(samples: impl Iterator<Item = u64>) -> u64 {
    let mut monitor = SequenceMonitor::default();
    for s in samples {
        monitor.observe(s);
    }
    monitor.gaps
}

/// The samples of `samples` (in time order) stamped in `[from, to]`.
fn within<T>(samples: &[T], time: impl Fn(&T) -> f64, from: f64, to: f64) -> &[T] {
    let start = samples.partition_point(|x| time(x) < from);
    let end = samples.partition_point(|x| time(x) <= to);
    &samples[start..end.max(start)]
}

/// How many of `samples` (in time order) are stamped at or before `t`.
fn count_until<T>(samples: &[T], time: impl Fn(&T) -> f64, t: f64) -> usize {
    samples.partition_point(|x| time(x) <= t)
}

/// The gap around `t0` in samples stamped `time` (in time order): the last sample then
/// and the first after.
fn outage_in<T>(samples: &[T], time: impl Fn(&T) -> f64, t0: f64, period: f64) -> (f64, f64) {
    let k = count_until(samples, &time, t0 + 0.5 * period);
    let before = k
        .checked_sub(1)
        .map_or(f64::NEG_INFINITY, |i| time(&samples[i]));
    let after = samples.get(k).map_or(f64::INFINITY, &time);
    (before, after)
}

/// The gap in a process's output around `t0`: its last sample then and its first after.
fn outage(recording: &Recording, process: ProcessId, t0: f64, period: f64) -> (f64, f64) {
    match process {
        ProcessId::Reference => outage_in(&recording.references, |r| r.0, t0, period),
        ProcessId::Controller => outage_in(&recording.commands, |c| c.0, t0, period),
        ProcessId::Plant => outage_in(&recording.states, |s| s.0, t0, period),
    }
}

/// The controller's last command at or before `t0`, s of mission time.
fn last_command_before(recording: &Recording, t0: f64, period: f64) -> f64 {
    outage_in(&recording.commands, |c| c.0, t0, period).0
}

/// From the controller's last command before `t0` to the first state flagged failsafe,
/// before `until`.
fn time_to_failsafe(recording: &Recording, t0: f64, until: f64, period: f64) -> Option<f64> {
    let last_command = last_command_before(recording, t0, period);
    let states = &recording.states;
    states[count_until(states, |s| s.0, last_command)..]
        .iter()
        .take_while(|s| s.0 <= until)
        .find(|s| s.2 & state_flags::FAILSAFE != 0)
        .map(|s| s.0 - last_command)
}

/// The span in which a controller that stopped at `t0` leaves the plant due failsafe:
/// from its last command before `t0` plus `bound`, to the first command after that
/// (stamped before `until`). A state in it can act on no command: the watchdog applies
/// a command from the first tick at or after its stamp. The recorder can meet a
/// restarted publisher a sample or two late; its first recorded command's sequence
/// number (a restart counts from 0) says how many it missed, taken one `period` apart.
fn failsafe_due_span(
    recording: &Recording,
    t0: f64,
    until: f64,
    period: f64,
    bound: f64,
) -> (f64, f64) {
    let commands = &recording.commands;
    let k = count_until(commands, |c| c.0, t0 + 0.5 * period);
    let Some(last) = k.checked_sub(1).map(|i| commands[i]) else {
        return (f64::INFINITY, f64::INFINITY);
    };
    let end = commands.get(k).map_or(until, |next| {
        let missed = if next.1 > last.1 {
            next.1 - last.1 - 1
        } else {
            next.1
        };
        (next.0 - missed as f64 * period).min(until)
    });
    (last.0 + bound + 1e-6, end)
}

/// States the plant made while its failsafe was due ([`failsafe_due_span`]); none when
/// the machine held the plant over the whole silence, and then its failsafe went
/// untested.
fn failsafe_due_states(recording: &Recording, t0: f64, until: f64, period: f64, bound: f64) -> u64 {
    let (from, to) = failsafe_due_span(recording, t0, until, period, bound);
    due_states(recording, from, to).count() as u64
}

fn due_states(recording: &Recording, from: f64, to: f64) -> impl Iterator<Item = &(f64, u64, u32)> {
    let states = &recording.states;
    states[count_until(states, |s| s.0, from)..]
        .iter()
        .take_while(move |s| s.0 < to - 1e-9)
}

/// States due failsafe ([`failsafe_due_span`]) not flagged so: a controller that died
/// or hung left the plant acting on its last command.
fn stale_states(recording: &Recording, t0: f64, until: f64, period: f64, bound: f64) -> u64 {
    let (from, to) = failsafe_due_span(recording, t0, until, period, bound);
    due_states(recording, from, to)
        .filter(|s| s.2 & state_flags::FAILSAFE == 0)
        .count() as u64
}

/// States in [`t0`, `until`] not flagged failsafe for which no command could have been
/// fresh: a controller slowed down (a CPU hog) yet never restarted. A command counts
/// for a state if it answers an earlier state and is stamped within `bound` of it, on
/// either side: a plant catching up after the machine held it computes its states
/// late, and then rightly applies a command stamped after them (seen in the 1000-fault
/// run: state 39992.79 s on command 39992.80 s, which answered 39992.78 s). (After a
/// restart the recorder meets the new publisher a sample or two late, so there the
/// first commands can be missing from the recording and [`stale_states`] judges.)
fn stale_states_running(recording: &Recording, t0: f64, until: f64, bound: f64) -> u64 {
    let fresh_for = |s: &(f64, u64, u32)| {
        within(
            &recording.commands,
            |c| c.0,
            s.0 - bound - 1e-6,
            s.0 + bound + 1e-6,
        )
        .iter()
        .any(|c| c.3 < s.1)
    };
    within(&recording.states, |s| s.0, t0, until)
        .iter()
        .filter(|s| s.2 & state_flags::FAILSAFE == 0)
        .filter(|s| !fresh_for(s))
        .count() as u64
}

/// The first time from `back` on when |y_b| is within `bound` and stays there for
/// [`HOLD_S`] of tracking, before `until`.
fn recovered_at(recording: &Recording, back: f64, until: f64, bound: f64) -> Option<f64> {
    let mut run_start: Option<f64> = None;
    let mut previous_t = f64::NEG_INFINITY;
    for r in within(&recording.rows, |r| r.t, back, until) {
        // Telemetry comes only from tracking cycles: a hole is a degraded spell.
        if r.t - previous_t > 0.5 {
            run_start = None;
        }
        previous_t = r.t;
        if r.e_yb.abs() <= bound {
            let start = *run_start.get_or_insert(r.t);
            if r.t - start >= HOLD_S {
                return Some(start);
            }
        } else {
            run_start = None;
        }
    }
    None
}

/// Samples missing by sequence number in `[t0, end]` on the streams of every process
/// but the faulted one.
fn samples_lost(recording: &Recording, faulted: Option<ProcessId>, t0: f64, end: f64) -> u64 {
    let stream = |p: ProcessId| -> Vec<u64> {
        match p {
            ProcessId::Reference => within(&recording.references, |r| r.0, t0, end)
                .iter()
                .map(|r| r.1)
                .collect(),
            ProcessId::Controller => within(&recording.commands, |c| c.0, t0, end)
                .iter()
                .map(|c| c.1)
                .collect(),
            ProcessId::Plant => within(&recording.states, |s| s.0, t0, end)
                .iter()
                .map(|s| s.1)
                .collect(),
        }
    };
    ProcessId::ALL
        .into_iter()
        .filter(|&p| Some(p) != faulted)
        .map(|p| gaps_in(stream(p).into_iter()))
        .sum()
}

/// Controller faults: plant states that acted on a command older than the failsafe bound.
/// A fault that stops the controller's output is judged from its last command before
/// the fault; one it keeps running through (a hog, a foreign layout refused) from the
/// newest command before each state, up to `until`.
fn controller_stale_states(
    recording: &Recording,
    f: &InjectedFault,
    until: f64,
    judge: &Judging,
) -> u64 {
    let (t0, bound) = (f.injected_at, judge.failsafe_bound_s);
    match f.fault.kind {
        _ if f.fault.process != ProcessId::Controller => 0,
        FaultKind::Hog { .. } | FaultKind::ForeignLayout => {
            stale_states_running(recording, t0, until, bound)
        }
        _ => stale_states(recording, t0, until, judge.period, bound),
    }
}

/// Controller faults that silence it: states made while its failsafe was due.
fn controller_failsafe_due(
    recording: &Recording,
    f: &InjectedFault,
    until: f64,
    judge: &Judging,
) -> u64 {
    if f.fault.process == ProcessId::Controller && f.fault.kind.silences() {
        let (t0, bound) = (f.injected_at, judge.failsafe_bound_s);
        failsafe_due_states(recording, t0, until, judge.period, bound)
    } else {
        0
    }
}

/// What one fault did, from the recording.
/// `next`: when the next fault came; what happens after it is that fault's.
fn analyse_fault(
    recording: &Recording,
    f: &InjectedFault,
    next: Option<f64>,
    judge: &Judging,
) -> FaultResult {
    let Judging {
        band,
        window,
        period,
        failsafe_bound_s: _,
    } = *judge;
    let t0 = f.injected_at;
    let process = f.fault.process;
    let (before, after) = outage(recording, process, t0, period);
    let downtime_s = if before.is_finite() && after.is_finite() {
        after - before
    } else {
        f64::NAN
    };
    let back = if after.is_finite() { after } else { t0 };
    // Back to the no-fault band, or to where the boat was just before the fault when
    // something else had already pushed it out of that band: a fault is judged on what
    // it did, not on what came before it.
    let pre_fault = within(&recording.rows, |r| r.t, t0 - PRE_FAULT_S, t0)
        .iter()
        .map(|r| r.e_yb.abs())
        .fold(0.0f64, f64::max);
    let recovery_bound_m = band.y_b.max(pre_fault + BAND_MARGIN_M);
    let recovered = recovered_at(recording, back, t0 + window, recovery_bound_m);
    // A failsafe or a stale state after the next fault is that fault's, not this one's.
    let until = next.map_or(t0 + window, |n| n.min(t0 + window));
    let end = recovered.unwrap_or(t0 + window);
    let (samples_lost, unrecorded) = losses(recording, f, before, back, end);
    FaultResult {
        process,
        kind: f.fault.kind,
        injected_at: t0,
        hang_detected: f.hang_detected,
        downtime_s,
        time_to_failsafe_s: (process == ProcessId::Controller)
            .then(|| time_to_failsafe(recording, t0, until, period))
            .flatten(),
        failsafe_due_states: controller_failsafe_due(recording, f, until, judge),
        stale_states: controller_stale_states(recording, f, until, judge),
        recovery_s: recovered.map(|t| t - t0),
        recovery_bound_m,
        along_track_at_recovery_m: recovered
            .and_then(|t| {
                recording
                    .rows
                    .get(recording.rows.partition_point(|r| r.t < t))
            })
            .map(|r| r.e_xb),
        max_cross_track_m: within(&recording.rows, |r| r.t, t0, end)
            .iter()
            .map(|r| r.e_yb.abs())
            .fold(0.0, f64::max),
        samples_lost,
        unrecorded,
        refusal: f.refusal.clone(),
    }
}

/// Samples lost between the processes, and samples the recording lacks. A fault on the
/// recorder stops no process: what it did not record while it was down (`before` to
/// `back`) is its own gap, and a loss is one after it came back.
fn losses(
    recording: &Recording,
    f: &InjectedFault,
    before: f64,
    back: f64,
    end: f64,
) -> (u64, u64) {
    if f.fault.kind == FaultKind::RecorderKill {
        let unrecorded = samples_lost(recording, None, before, back);
        (samples_lost(recording, None, back, end), unrecorded)
    } else {
        let lost = samples_lost(recording, Some(f.fault.process), f.injected_at, end);
        (lost, 0)
    }
}

/// What a campaign's faults are judged against.
#[derive(Debug, Clone, Copy)]
pub struct Judging {
    /// The no-fault error band.
    pub band: Band,
    /// Time after a fault within which it must have recovered, s.
    pub window: f64,
    /// The plant's period, s.
    pub period: f64,
    /// Watchdog timeout plus one plant period, s.
    pub failsafe_bound_s: f64,
}

/// Every fault judged from `recording`, whose streams must be in time order
/// ([`Recording::sort_by_time`]): each fault looks up its windows by time.
pub fn analyse(
    recording: &Recording,
    faults: &[InjectedFault],
    judge: &Judging,
) -> Vec<FaultResult> {
    let started = std::time::Instant::now();
    faults
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let next = faults.get(i + 1).map(|n| n.injected_at);
            let result = analyse_fault(recording, f, next, judge);
            // Each fault scans the whole recording: minutes for a 1000-fault run.
            if (i + 1) % 50 == 0 {
                tracing::info!(
                    "judged {} of {} faults ({:.0} s)",
                    i + 1,
                    faults.len(),
                    started.elapsed().as_secs_f64()
                );
            }
            result
        })
        .collect()
}

/// Per-process summary of a campaign.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessSummary {
    pub process: ProcessId,
    pub kills: usize,
    pub hangs: usize,
    /// Hang faults the launcher caught (and ended with a restart).
    pub hangs_detected: usize,
    pub recovered: usize,
    pub worst_downtime_s: f64,
    pub worst_recovery_s: f64,
    pub worst_cross_track_m: f64,
    /// Over the faults that silence the process ([`FaultKind::silences`]).
    pub worst_time_to_failsafe_s: Option<f64>,
    /// Faults that left the process running in whose slot the plant still went to
    /// failsafe, and faults other than a hang in whose slot the launcher still caught
    /// one: the machine held the set up (see the per-fault lines).
    pub failsafes_in_other_slots: usize,
    pub hangs_detected_in_other_slots: usize,
    pub samples_lost: u64,
}

/// The worst time to failsafe of the faults in `results` that silence their process.
fn worst_own_failsafe(results: &[&FaultResult]) -> Option<f64> {
    results
        .iter()
        .filter(|r| r.kind.silences())
        .filter_map(|r| r.time_to_failsafe_s)
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))))
}

/// Faults in `results` of kinds that leave their process running, yet with a failsafe
/// in their slot.
fn failsafes_in_other_slots(results: &[&FaultResult]) -> usize {
    results
        .iter()
        .filter(|r| !r.kind.silences() && r.time_to_failsafe_s.is_some())
        .count()
}

pub fn summarise(results: &[FaultResult]) -> Vec<ProcessSummary> {
    ProcessId::ALL
        .into_iter()
        .map(|process| {
            // A recorder fault is no process's: it has its own line in the kinds table.
            let mine: Vec<&FaultResult> = results
                .iter()
                .filter(|r| r.process == process && r.kind != FaultKind::RecorderKill)
                .collect();
            let worst =
                |f: &dyn Fn(&FaultResult) -> f64| mine.iter().map(|r| f(r)).fold(0.0, f64::max);
            ProcessSummary {
                process,
                kills: mine.iter().filter(|r| r.kind.kills()).count(),
                hangs: mine
                    .iter()
                    .filter(|r| matches!(r.kind, FaultKind::Stop { .. }))
                    .count(),
                hangs_detected: mine
                    .iter()
                    .filter(|r| r.hang_detected && matches!(r.kind, FaultKind::Stop { .. }))
                    .count(),
                recovered: mine.iter().filter(|r| r.recovered()).count(),
                worst_downtime_s: worst(&|r| r.downtime_s),
                worst_recovery_s: worst(&|r| r.recovery_s.unwrap_or(f64::INFINITY)),
                worst_cross_track_m: worst(&|r| r.max_cross_track_m),
                worst_time_to_failsafe_s: worst_own_failsafe(&mine),
                failsafes_in_other_slots: failsafes_in_other_slots(&mine),
                hangs_detected_in_other_slots: mine
                    .iter()
                    .filter(|r| r.hang_detected && !matches!(r.kind, FaultKind::Stop { .. }))
                    .count(),
                samples_lost: mine.iter().map(|r| r.samples_lost).sum(),
            }
        })
        .collect()
}

/// Per-kind summary of a campaign: the table.
#[derive(Debug, Clone, Serialize)]
pub struct KindSummary {
    pub kind: &'static str,
    pub faults: usize,
    pub recovered: usize,
    /// None for a kind that leaves its process running ([`FaultKind::silences`]).
    pub worst_time_to_failsafe_s: Option<f64>,
    /// Faults of a kind that leaves its process running, yet with a failsafe in their
    /// slot: the machine stalled.
    pub failsafes_in_other_slots: usize,
    pub worst_cross_track_m: f64,
    pub worst_recovery_s: f64,
    pub samples_lost: u64,
    /// Samples the recording lacks (recorder faults).
    pub unrecorded: u64,
}

pub fn summarise_kinds(results: &[FaultResult]) -> Vec<KindSummary> {
    let mut kinds: Vec<&'static str> = results.iter().map(|r| r.kind.label()).collect();
    kinds.sort_unstable();
    kinds.dedup();
    kinds
        .into_iter()
        .map(|kind| {
            let mine: Vec<&FaultResult> =
                results.iter().filter(|r| r.kind.label() == kind).collect();
            let worst =
                |f: &dyn Fn(&FaultResult) -> f64| mine.iter().map(|r| f(r)).fold(0.0, f64::max);
            KindSummary {
                kind,
                faults: mine.len(),
                recovered: mine.iter().filter(|r| r.recovered()).count(),
                worst_time_to_failsafe_s: worst_own_failsafe(&mine),
                failsafes_in_other_slots: failsafes_in_other_slots(&mine),
                worst_cross_track_m: worst(&|r| r.max_cross_track_m),
                worst_recovery_s: worst(&|r| r.recovery_s.unwrap_or(f64::INFINITY)),
                samples_lost: mine.iter().map(|r| r.samples_lost).sum(),
                unrecorded: mine.iter().map(|r| r.unrecorded).sum(),
            }
        })
        .collect()
}

/// A whole campaign: the plan, the run, every fault's figures and the verdict.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignReport {
    pub plan: CampaignPlan,
    pub time_scale: f64,
    pub band: Band,
    pub outcome: LaunchOutcome,
    pub results: Vec<FaultResult>,
    pub summary: Vec<ProcessSummary>,
    pub kinds: Vec<KindSummary>,
    pub failsafe_bound_s: f64,
    pub passed: bool,
    pub problems: Vec<String>,
}

/// Runs a mission in realtime with the plan's faults (or `faults`, if given) and judges
/// each one. `options` names the mission and overrides; mode is forced to realtime.
pub fn run_campaign(
    options: &LaunchOptions,
    plan: CampaignPlan,
    faults: Option<Vec<Fault>>,
    shutdown: &runtime::shutdown::Shutdown,
) -> Result<CampaignReport> {
    let options = campaign_options(options, &plan, faults);
    let mission = crate::launch::load_mission(&options)?;
    let band = no_fault_band(&mission, plan.warmup)?;
    let outcome = launch(&options, shutdown)?;
    judge_campaign(&mission, plan, band, options.faults.len(), outcome)
}

/// A campaign's run as its `--json` report kept it: what judging it again needs.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct RecordedCampaign {
    pub plan: CampaignPlan,
    pub outcome: LaunchOutcome,
}

/// Judges a campaign that already ran again, from its report (the plan, the faults as
/// injected, how the set ended) and its recording (`recording`, or the one the report
/// names): the same mission options, today's judging. Nothing is launched.
pub fn judge_again(
    options: &LaunchOptions,
    report: &std::path::Path,
    recording: Option<&std::path::Path>,
) -> Result<CampaignReport> {
    use anyhow::Context;
    let text = std::fs::read_to_string(report)
        .with_context(|| format!("cannot read {}", report.display()))?;
    let mut run: RecordedCampaign = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a `vessel faults --json` report",
            report.display()
        )
    })?;
    if let Some(path) = recording {
        run.outcome.record.path = path.to_owned();
    }
    let options = campaign_options(options, &run.plan, None);
    let mission = crate::launch::load_mission(&options)?;
    let band = no_fault_band(&mission, run.plan.warmup)?;
    judge_campaign(&mission, run.plan, band, options.faults.len(), run.outcome)
}

/// The launch options of a campaign: realtime, long enough for the plan, its faults
/// (the plan's schedule unless given), restarts enough for every fault.
fn campaign_options(
    options: &LaunchOptions,
    plan: &CampaignPlan,
    faults: Option<Vec<Fault>>,
) -> LaunchOptions {
    let mut options = options.clone();
    options.mode = Some(runtime::Mode::Realtime);
    options.duration = Some(options.duration.unwrap_or(0.0).max(plan.duration()));
    options.faults = faults.unwrap_or_else(|| plan.schedule());
    // Every fault may cost a restart; the mission's own limit guards against crash loops.
    let allowed = options.faults.len() as u32 + 5;
    options.max_restarts = Some(options.max_restarts.unwrap_or(allowed).max(allowed));
    options
}

/// The band a fault must return to: the no-fault run's errors after the warm-up.
fn no_fault_band(mission: &runtime::MissionConfig, warmup: f64) -> Result<Band> {
    let sim = crate::sim::SimConfig::from_mission(mission)?;
    let rows = crate::sim::simulate(&sim, |_| {})?;
    let after = rows.iter().filter(|r| r.t >= warmup);
    let (x, y) = after.fold((0.0f64, 0.0f64), |(x, y), r| {
        (x.max(r.e_xb.abs()), y.max(r.e_yb.abs()))
    });
    Ok(Band {
        x_b: x + BAND_MARGIN_M,
        y_b: y + BAND_MARGIN_M,
    })
}

/// Every fault of a finished run judged from its recording, and the verdict.
fn judge_campaign(
    mission: &runtime::MissionConfig,
    plan: CampaignPlan,
    band: Band,
    planned: usize,
    outcome: LaunchOutcome,
) -> Result<CampaignReport> {
    let size = std::fs::metadata(&outcome.record.path).map_or(0, |m| m.len());
    tracing::info!(
        "reading the recording back ({:.1} MB) to judge {} faults",
        size as f64 / 1e6,
        outcome.faults.len()
    );
    let mut recording = crate::report::read(&outcome.record.path)?;
    recording.sort_by_time();
    let period = 1.0 / mission.plant.rate_hz;
    let failsafe_bound_s = mission.watchdog_timeout() + period;
    let judge = Judging {
        band,
        window: plan.spacing,
        period,
        failsafe_bound_s,
    };
    let results = analyse(&recording, &outcome.faults, &judge);
    let summary = summarise(&results);
    let kinds = summarise_kinds(&results);
    let mut problems = Vec::new();
    if !outcome.success {
        problems.push(format!("mission failed: {}", outcome.reason));
    }
    if outcome.faults.len() != planned {
        problems.push(format!(
            "{} of {planned} faults were injected",
            outcome.faults.len(),
        ));
    }
    problems.extend(results.iter().flat_map(problems_of));
    if !outcome.leftover_files.is_empty() {
        problems.push(format!(
            "iceoryx2 files left behind: {:?}",
            outcome.leftover_files
        ));
    }
    Ok(CampaignReport {
        plan,
        time_scale: mission.time_scale,
        band,
        passed: problems.is_empty(),
        problems,
        outcome,
        results,
        summary,
        kinds,
        failsafe_bound_s,
    })
}

/// What is wrong with how one fault went: no recovery, failsafe late or missing, loss.
fn problems_of(r: &FaultResult) -> Vec<String> {
    let mut problems = Vec::new();
    let (process, at) = (r.process, r.injected_at);
    if r.recovery_s.is_none() {
        problems.push(format!(
            "{:?} of {process} at {at:.1} s: no recovery",
            r.kind
        ));
    }
    if r.kind == FaultKind::ForeignLayout && r.refusal.is_none() {
        problems.push(format!(
            "foreign layout on {process}'s service at {at:.1} s: not refused as a layout"
        ));
    }
    if r.stale_states > 0 {
        problems.push(format!(
            "{process} at {at:.1} s: {} plant states acted on a command older than the \
             watchdog bound",
            r.stale_states
        ));
    }
    if r.time_to_failsafe_s.is_none()
        && process == ProcessId::Controller
        && r.kind.kills()
        && r.failsafe_due_states > 0
    {
        problems.push(format!(
            "controller {} at {at:.1} s: no failsafe",
            r.kind.label()
        ));
    }
    if r.samples_lost > 0 {
        problems.push(format!(
            "{process} at {at:.1} s: {} samples lost",
            r.samples_lost
        ));
    }
    problems
}

/// Margin over the no-fault errors that still counts as tracking, m.
pub const BAND_MARGIN_M: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_gives_the_same_campaign() {
        let plan = CampaignPlan {
            faults: 40,
            seed: 7,
            warmup: 100.0,
            spacing: 30.0,
            hang_fraction: 0.2,
            max_hang_wall_s: 3.0,
            hog_fraction: 0.2,
            max_hog_wall_s: 3.0,
            checkpoint_fraction: 0.2,
            foreign_fraction: 0.1,
            recorder_fraction: 0.1,
        };
        let a = plan.schedule();
        let on_controller = |f: &&Fault| f.process == ProcessId::Controller;
        let hogs: Vec<_> = a
            .iter()
            .filter(|f| matches!(f.kind, FaultKind::Hog { .. }))
            .collect();
        let spoils: Vec<_> = a
            .iter()
            .filter(|f| matches!(f.kind, FaultKind::Checkpoint { .. }))
            .collect();
        assert!(!hogs.is_empty() && hogs.iter().all(on_controller));
        assert!(!spoils.is_empty() && spoils.iter().all(on_controller));
        assert!(a.iter().any(|f| f.kind == FaultKind::RecorderKill));
        assert_eq!(a, plan.schedule());
        assert_ne!(a, CampaignPlan { seed: 8, ..plan }.schedule());
        for (i, f) in a.iter().enumerate() {
            let slot = plan.warmup + i as f64 * plan.spacing;
            assert!(f.at >= slot + 0.2 * plan.spacing && f.at <= slot + 0.5 * plan.spacing);
        }
        assert!(a.iter().any(|f| matches!(f.kind, FaultKind::Stop { .. })));
        for p in ProcessId::ALL {
            assert!(
                a.iter().any(|f| f.process == p),
                "every process gets faults"
            );
        }
    }

    /// States numbered from 100; each command answers the newest state stamped at or
    /// before it (99: one before the recording).
    fn recording_of(commands: &[f64], states: &[(f64, bool)]) -> Recording {
        let answering: Vec<(f64, u64)> = commands
            .iter()
            .map(|&t| {
                (
                    t,
                    99 + states.iter().filter(|s| s.0 <= t + 1e-9).count() as u64,
                )
            })
            .collect();
        recording_answering(&answering, states)
    }

    /// Commands as (mission time, state answered).
    fn recording_answering(commands: &[(f64, u64)], states: &[(f64, bool)]) -> Recording {
        let flags = |fs: bool| if fs { state_flags::FAILSAFE } else { 0 };
        recording_with(
            commands
                .iter()
                .enumerate()
                .map(|(i, &(t, answers))| (t, i as u64, 0, answers))
                .collect(),
            states
                .iter()
                .enumerate()
                .map(|(i, &(t, fs))| (t, 100 + i as u64, flags(fs)))
                .collect(),
        )
    }

    fn recording_with(
        commands: Vec<(f64, u64, u32, u64)>,
        states: Vec<(f64, u64, u32)>,
    ) -> Recording {
        Recording {
            rows: Vec::new(),
            states,
            commands,
            references: Vec::new(),
            last_status: None,
            last_plant_status: None,
            truncated: false,
            with_truth: false,
            messages: 0,
            mission: None,
        }
    }

    #[test]
    fn a_controller_that_kept_running_through_its_fault_has_no_stale_state() {
        // Commands and states every 10 ms through a refused foreign layout at 1.0 s.
        let ticks: Vec<f64> = (90..200).map(|k| k as f64 * 0.01).collect();
        let states: Vec<(f64, bool)> = ticks.iter().map(|&t| (t + 0.005, false)).collect();
        let recording = recording_of(&ticks, &states);
        let judge = Judging {
            band: Band { x_b: 1.0, y_b: 1.0 },
            window: 40.0,
            period: 0.01,
            failsafe_bound_s: 0.11,
        };
        let fault = |kind| InjectedFault {
            fault: Fault {
                at: 1.0,
                process: ProcessId::Controller,
                kind,
            },
            injected_at: 1.0,
            hang_detected: false,
            refusal: None,
        };
        let running = fault(FaultKind::ForeignLayout);
        assert_eq!(
            controller_stale_states(&recording, &running, 2.0, &judge),
            0
        );
        // Silent from 1.0 s to 1.2 s: the 9 states between the bound and the first
        // command after (answering the state before it) acted on a stale one, by
        // either rule.
        let gap: Vec<f64> = ticks
            .iter()
            .copied()
            .filter(|&t| !(1.005..1.195).contains(&t))
            .collect();
        let silent = recording_of(&gap, &states);
        let died = fault(FaultKind::Kill);
        assert_eq!(controller_stale_states(&silent, &died, 2.0, &judge), 9);
        assert_eq!(controller_stale_states(&silent, &running, 2.0, &judge), 9);
    }

    /// The machine held the plant from 1.02 s to 1.81 s while the controller was
    /// killed at 1.0 s: no state fell in the silence, so none could be failsafe and
    /// none is stale. Its successor's commands from 1.75 s on (sequence from 0) cover
    /// the plant's first state after; had the recorder missed its first three, their
    /// sequence numbers still say so. The same plant stepping on time through the
    /// silence without failsafe acted on a stale command.
    #[test]
    fn a_plant_held_over_a_controller_silence_is_not_stale() {
        let (t0, until, period, bound) = (1.0, 40.0, 0.01, 0.11);
        let old: Vec<(f64, u64, u32, u64)> = (0..=10)
            .map(|k| (0.9 + 0.01 * k as f64, 90 + k, 1, 200 + k))
            .collect();
        let new = |skip: u64| -> Vec<(f64, u64, u32, u64)> {
            (skip..60)
                .map(|k| (1.75 + 0.01 * k as f64, k, 1, 211 + k.saturating_sub(7)))
                .collect()
        };
        let states_at = |times: &mut dyn Iterator<Item = f64>| -> Vec<(f64, u64, u32)> {
            times
                .enumerate()
                .map(|(i, t)| (t, 200 + i as u64, 0))
                .collect()
        };
        let held = states_at(
            &mut (0..=2)
                .map(|k| 1.0 + 0.01 * k as f64)
                .chain((0..50).map(|k| 1.81 + 0.01 * k as f64)),
        );
        let on_time = states_at(&mut (0..150).map(|k| 1.0 + 0.01 * k as f64));
        let recording =
            |commands, states: &[(f64, u64, u32)]| recording_with(commands, states.to_vec());
        for skip in [0, 3] {
            let commands: Vec<_> = old.iter().copied().chain(new(skip)).collect();
            let held = recording(commands.clone(), &held);
            assert_eq!(stale_states(&held, t0, until, period, bound), 0);
            assert_eq!(failsafe_due_states(&held, t0, until, period, bound), 0);
            let on_time = recording(commands, &on_time);
            // 1.12 s to 1.74 s.
            assert_eq!(stale_states(&on_time, t0, until, period, bound), 63);
            assert_eq!(failsafe_due_states(&on_time, t0, until, period, bound), 63);
        }
    }

    #[test]
    fn a_stalled_plant_is_late_but_not_stale_and_a_plant_acting_on_is_stale() {
        let commands = [0.98, 0.99, 1.00];
        let (t0, period, bound) = (1.0, 0.01, 0.11);
        // Held up by the machine from 1.05 s to 1.16 s: its first state after is failsafe.
        let stalled = recording_of(&commands, &[(1.04, false), (1.05, false), (1.16, true)]);
        let late = time_to_failsafe(&stalled, t0, t0 + 10.0, period).unwrap();
        assert!((late - 0.16).abs() < 1e-9, "{late}");
        assert_eq!(stale_states(&stalled, t0, t0 + 10.0, period, bound), 0);
        // Stepping on time but acting on the old command past the bound.
        let acting: Vec<(f64, bool)> = (1..=14).map(|k| (1.0 + 0.01 * k as f64, k == 14)).collect();
        let acting = recording_of(&commands, &acting);
        assert_eq!(
            stale_states(&acting, t0, t0 + 10.0, period, bound),
            2,
            "1.12 and 1.13 s"
        );
        assert_eq!(
            stale_states(&acting, t0, 1.125, period, bound),
            1,
            "what comes after `until` is the next fault's"
        );
        // Slowed down (a CPU hog) but still commanding within the bound: nothing stale,
        // and no failsafe to time.
        let steady: Vec<f64> = (0..120).map(|k| 0.9 + 0.01 * k as f64).collect();
        let states: Vec<(f64, bool)> = steady.iter().map(|&t| (t + 0.005, false)).collect();
        let slowed = recording_of(&steady, &states);
        assert_eq!(stale_states_running(&slowed, t0, t0 + 10.0, bound), 0);
        assert_eq!(stale_states_running(&acting, t0, t0 + 10.0, bound), 2);
        assert_eq!(time_to_failsafe(&slowed, t0, t0 + 10.0, period), None);
    }

    /// The 1000-fault run's one problem, as recorded: held up together for 0.45 s of
    /// mission time, the plant's first state after is failsafe (39992.78 s); its next
    /// (39992.79 s) applies the controller's first command after, stamped 39992.80 s
    /// and answering 39992.78 s. Not stale; silence past the bound still is.
    #[test]
    fn a_plant_catching_up_may_apply_a_command_stamped_after_its_state() {
        let (t0, bound) = (39959.1, 0.11);
        let mut states: Vec<(f64, bool)> = (0..=10)
            .map(|k| (39992.21 + 0.01 * k as f64, false))
            .collect();
        states.push((39992.78, true));
        states.extend((0..5).map(|k| (39992.79 + 0.01 * k as f64, false)));
        // Before the stall each command answers the state before its instant (99: one
        // before the recording; the last two, 39992.32 and .33 s, the state of .31 s);
        // after it, the controller's first answers the failsafe state.
        let mut commands: Vec<(f64, u64)> = (0..=12)
            .map(|k| (39992.21 + 0.01 * k as f64, 99 + k.min(11)))
            .collect();
        commands.extend((0..5).map(|k| (39992.80 + 0.01 * k as f64, 111 + k)));
        let caught_up = recording_answering(&commands, &states);
        assert_eq!(stale_states_running(&caught_up, t0, t0 + 40.0, bound), 0);
        // The same plant left without commands after 39992.33 s: its unflagged states
        // from 39992.79 s on acted on a stale one.
        let silent = recording_answering(&commands[..13], &states);
        assert_eq!(stale_states_running(&silent, t0, t0 + 40.0, bound), 5);
    }
}
