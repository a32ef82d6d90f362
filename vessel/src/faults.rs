//! The kill campaign: a realtime mission during which processes are killed (SIGKILL) or
//! hung (SIGSTOP) at seeded random moments, and what each fault did to the boat.

use serde::Serialize;
use services::sequence::SequenceMonitor;
use services::state_flags;

use anyhow::Result;

use crate::launch::{
    launch, Fault, FaultKind, InjectedFault, LaunchOptions, LaunchOutcome, PROCESSES,
};
use crate::report::Recording;

/// splitmix64: a small, well-mixed generator, so a seed gives the same campaign anywhere.
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// How faults are spread over a mission.
#[derive(Debug, Clone, Copy, Serialize)]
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
                let process = (rng.next_u64() % PROCESSES.len() as u64) as usize;
                let kind = if rng.next_f64() < self.hang_fraction {
                    FaultKind::Stop {
                        wall_s: 0.2 + (self.max_hang_wall_s - 0.2) * rng.next_f64(),
                    }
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
    pub process: String,
    pub kind: FaultKind,
    pub injected_at: f64,
    pub hang_detected: bool,
    /// Gap in the process's own output around the fault, s of mission time.
    pub downtime_s: f64,
    /// Controller faults: from the last command before the fault to the first state the
    /// plant flagged failsafe, s of mission time.
    pub time_to_failsafe_s: Option<f64>,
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

pub fn analyse(
    recording: &Recording,
    faults: &[InjectedFault],
    band: Band,
    window: f64,
    period: f64,
) -> Vec<FaultResult> {
    faults
        .iter()
        .map(|f| {
            let t0 = f.injected_at;
            let times: Vec<f64> = match f.fault.process {
                0 => recording.references.iter().map(|r| r.0).collect(),
                1 => recording.commands.iter().map(|c| c.0).collect(),
                _ => recording.states.iter().map(|s| s.0).collect(),
            };
            let before = times
                .iter()
                .copied()
                .filter(|&t| t <= t0 + 0.5 * period)
                .fold(f64::NEG_INFINITY, f64::max);
            let after = times
                .iter()
                .copied()
                .filter(|&t| t > before)
                .fold(f64::INFINITY, f64::min);
            let downtime_s = if before.is_finite() && after.is_finite() {
                after - before
            } else {
                f64::NAN
            };
            let back = if after.is_finite() { after } else { t0 };

            let time_to_failsafe_s = (f.fault.process == 1)
                .then(|| {
                    let last_command = recording
                        .commands
                        .iter()
                        .filter(|c| c.0 <= t0 + 0.5 * period)
                        .map(|c| c.0)
                        .fold(f64::NEG_INFINITY, f64::max);
                    recording
                        .states
                        .iter()
                        .find(|s| s.0 > last_command && s.2 & state_flags::FAILSAFE != 0)
                        .map(|s| s.0 - last_command)
                })
                .flatten();

            // Recovery: the first time after the process is back when the errors are in
            // the band and stay there for HOLD_S.
            let rows: Vec<_> = recording
                .rows
                .iter()
                .filter(|r| r.t >= back && r.t <= t0 + window)
                .collect();
            // Back to the no-fault band, or to where the boat was just before the fault
            // when something else had already pushed it out of that band: a fault is
            // judged on what it did, not on what came before it.
            let pre_fault = recording
                .rows
                .iter()
                .filter(|r| r.t >= t0 - PRE_FAULT_S && r.t <= t0)
                .map(|r| r.e_yb.abs())
                .fold(0.0f64, f64::max);
            let recovery_bound_m = band.y_b.max(pre_fault + BAND_MARGIN_M);
            let inside = |r: &&crate::trace::TraceRow| r.e_yb.abs() <= recovery_bound_m;
            let mut recovered_at = None;
            let mut run_start: Option<f64> = None;
            let mut previous_t = f64::NEG_INFINITY;
            for r in &rows {
                // Telemetry comes only from tracking cycles: a hole is a degraded spell.
                if r.t - previous_t > 0.5 {
                    run_start = None;
                }
                previous_t = r.t;
                if inside(r) {
                    let start = *run_start.get_or_insert(r.t);
                    if r.t - start >= HOLD_S {
                        recovered_at = Some(start);
                        break;
                    }
                } else {
                    run_start = None;
                }
            }
            let end = recovered_at.unwrap_or(t0 + window);
            let along_track_at_recovery_m = recovered_at
                .and_then(|t| recording.rows.iter().find(|r| r.t >= t))
                .map(|r| r.e_xb);
            let max_cross_track_m = recording
                .rows
                .iter()
                .filter(|r| r.t >= t0 && r.t <= end)
                .map(|r| r.e_yb.abs())
                .fold(0.0, f64::max);
            let in_window = |t: f64| t >= t0 && t <= end;
            let mut samples_lost = 0;
            if f.fault.process != 0 {
                samples_lost += gaps_in(
                    recording
                        .references
                        .iter()
                        .filter(|r| in_window(r.0))
                        .map(|r| r.1),
                );
            }
            if f.fault.process != 1 {
                samples_lost += gaps_in(
                    recording
                        .commands
                        .iter()
                        .filter(|c| in_window(c.0))
                        .map(|c| c.1),
                );
            }
            if f.fault.process != 2 {
                samples_lost += gaps_in(
                    recording
                        .states
                        .iter()
                        .filter(|s| in_window(s.0))
                        .map(|s| s.1),
                );
            }
            FaultResult {
                process: f.process.clone(),
                kind: f.fault.kind,
                injected_at: t0,
                hang_detected: f.hang_detected,
                downtime_s,
                time_to_failsafe_s,
                recovery_s: recovered_at.map(|t| t - t0),
                recovery_bound_m,
                along_track_at_recovery_m,
                max_cross_track_m,
                samples_lost,
            }
        })
        .collect()
}

/// Per-process summary of a campaign.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessSummary {
    pub process: String,
    pub kills: usize,
    pub hangs: usize,
    pub hangs_detected: usize,
    pub recovered: usize,
    pub worst_downtime_s: f64,
    pub worst_recovery_s: f64,
    pub worst_cross_track_m: f64,
    pub worst_time_to_failsafe_s: Option<f64>,
    pub samples_lost: u64,
}

pub fn summarise(results: &[FaultResult]) -> Vec<ProcessSummary> {
    PROCESSES
        .iter()
        .map(|name| {
            let mine: Vec<&FaultResult> = results.iter().filter(|r| r.process == *name).collect();
            let worst =
                |f: &dyn Fn(&FaultResult) -> f64| mine.iter().map(|r| f(r)).fold(0.0, f64::max);
            ProcessSummary {
                process: name.to_string(),
                kills: mine.iter().filter(|r| r.kind == FaultKind::Kill).count(),
                hangs: mine
                    .iter()
                    .filter(|r| matches!(r.kind, FaultKind::Stop { .. }))
                    .count(),
                hangs_detected: mine.iter().filter(|r| r.hang_detected).count(),
                recovered: mine.iter().filter(|r| r.recovery_s.is_some()).count(),
                worst_downtime_s: worst(&|r| r.downtime_s),
                worst_recovery_s: worst(&|r| r.recovery_s.unwrap_or(f64::INFINITY)),
                worst_cross_track_m: worst(&|r| r.max_cross_track_m),
                worst_time_to_failsafe_s: mine
                    .iter()
                    .filter_map(|r| r.time_to_failsafe_s)
                    .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b)))),
                samples_lost: mine.iter().map(|r| r.samples_lost).sum(),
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
    shutdown: &services::shutdown::Shutdown,
) -> Result<CampaignReport> {
    let mut options = options.clone();
    options.mode = Some(services::Mode::Realtime);
    options.duration = Some(options.duration.unwrap_or(0.0).max(plan.duration()));
    options.faults = faults.unwrap_or_else(|| plan.schedule());
    // Every fault may cost a restart; the mission's own limit guards against crash loops.
    let allowed = options.faults.len() as u32 + 5;
    options.max_restarts = Some(options.max_restarts.unwrap_or(allowed).max(allowed));
    let mission = crate::launch::load_mission(&options)?;

    // The band a fault must return to: the no-fault run's errors after the warm-up.
    let sim = crate::sim::SimConfig::from_mission(&mission)?;
    let rows = crate::sim::simulate(&sim, |_| {})?;
    let after = rows.iter().filter(|r| r.t >= plan.warmup);
    let (x, y) = after.fold((0.0f64, 0.0f64), |(x, y), r| {
        (x.max(r.e_xb.abs()), y.max(r.e_yb.abs()))
    });
    let band = Band {
        x_b: x + BAND_MARGIN_M,
        y_b: y + BAND_MARGIN_M,
    };

    let outcome = launch(&options, shutdown)?;
    let recording = crate::report::read(&outcome.record.path)?;
    let period = 1.0 / mission.plant.rate_hz;
    let results = analyse(&recording, &outcome.faults, band, plan.spacing, period);
    let summary = summarise(&results);
    let failsafe_bound_s = mission.watchdog_timeout() + period;
    let mut problems = Vec::new();
    if !outcome.success {
        problems.push(format!("mission failed: {}", outcome.reason));
    }
    if outcome.faults.len() != options.faults.len() {
        problems.push(format!(
            "{} of {} faults were injected",
            outcome.faults.len(),
            options.faults.len()
        ));
    }
    for r in &results {
        if r.recovery_s.is_none() {
            problems.push(format!(
                "{:?} of {} at {:.1} s: no recovery",
                r.kind, r.process, r.injected_at
            ));
        }
        if let Some(t) = r.time_to_failsafe_s {
            if t > failsafe_bound_s + 1e-6 {
                problems.push(format!(
                    "{} at {:.1} s: failsafe after {t:.3} s",
                    r.process, r.injected_at
                ));
            }
        } else if r.process == PROCESSES[1] && r.kind == FaultKind::Kill {
            problems.push(format!(
                "controller kill at {:.1} s: no failsafe",
                r.injected_at
            ));
        }
        if r.samples_lost > 0 {
            problems.push(format!(
                "{} at {:.1} s: {} samples lost",
                r.process, r.injected_at, r.samples_lost
            ));
        }
    }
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
        failsafe_bound_s,
    })
}

/// Margin over the no-fault errors that still counts as tracking, m.
pub const BAND_MARGIN_M: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_gives_the_same_campaign() {
        let plan = CampaignPlan {
            faults: 20,
            seed: 7,
            warmup: 100.0,
            spacing: 30.0,
            hang_fraction: 0.2,
            max_hang_wall_s: 3.0,
        };
        let a = plan.schedule();
        assert_eq!(a, plan.schedule());
        assert_ne!(a, CampaignPlan { seed: 8, ..plan }.schedule());
        for (i, f) in a.iter().enumerate() {
            let slot = plan.warmup + i as f64 * plan.spacing;
            assert!(f.at >= slot + 0.2 * plan.spacing && f.at <= slot + 0.5 * plan.spacing);
        }
        assert!(a.iter().any(|f| matches!(f.kind, FaultKind::Stop { .. })));
        for p in 0..3 {
            assert!(
                a.iter().any(|f| f.process == p),
                "every process gets faults"
            );
        }
    }
}
