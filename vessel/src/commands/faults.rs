//! `vessel faults`: the kill campaign and its report.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use tracing::info;

#[derive(Args)]
pub struct FaultsArgs {
    /// Mission file; without it, the built-in default mission (run in realtime).
    mission: Option<PathBuf>,
    /// Number of faults.
    #[arg(long, default_value_t = 10)]
    kills: usize,
    /// Seed of the fault schedule: the same seed gives the same campaign.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Mission seconds per wall second. Outages last wall time (restart back-off,
    /// process start-up, the hang timeout), so a larger scale makes each one longer in
    /// mission time.
    #[arg(long, default_value_t = 5.0)]
    time_scale: f64,
    /// Mission time per fault, s: the boat's time to recover before the next one.
    #[arg(long, default_value_t = 40.0)]
    spacing: f64,
    /// No fault before this mission time, s.
    #[arg(long, default_value_t = 100.0)]
    warmup: f64,
    /// Share of faults that are hangs (SIGSTOP for up to 3 s wall) instead of kills.
    #[arg(long, default_value_t = 0.2)]
    hang_fraction: f64,
    /// Share of faults that are CPU hogs on the controller's CPUs (a busy thread for up
    /// to 3 s wall).
    #[arg(long, default_value_t = 0.1)]
    hog_fraction: f64,
    /// Share of faults that spoil the controller's checkpoint (garbage or another
    /// mission's) and kill it; the restart must refuse the file.
    #[arg(long, default_value_t = 0.1)]
    checkpoint_fraction: f64,
    /// Share of faults that open a publisher of another sample layout on a process's
    /// output service; it must be refused, the service and the layout named.
    #[arg(long, default_value_t = 0.05)]
    foreign_fraction: f64,
    /// Share of faults that kill the recorder (a process of its own); the recording so
    /// far must stay readable and a restarted recorder record the rest.
    #[arg(long, default_value_t = 0.05)]
    recorder_fraction: f64,
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// Write the whole campaign (plan, every fault, summary, verdict) as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Recording path (default: out/faults/run.mcap).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Judge a campaign that already ran again, from its `--json` report (its plan and
    /// the faults as injected) and its recording (`--record`, or the one the report
    /// names), with today's judging; nothing is launched. The mission options must be
    /// those of the run.
    #[arg(long, value_name = "REPORT")]
    judge_again: Option<PathBuf>,
}

/// The options' bounds, each refusal naming its limit.
fn check(args: &FaultsArgs) -> Result<()> {
    let shares = args.hang_fraction
        + args.hog_fraction
        + args.checkpoint_fraction
        + args.foreign_fraction
        + args.recorder_fraction;
    for (flag, share) in [
        ("--hang-fraction", args.hang_fraction),
        ("--hog-fraction", args.hog_fraction),
        ("--checkpoint-fraction", args.checkpoint_fraction),
        ("--foreign-fraction", args.foreign_fraction),
        ("--recorder-fraction", args.recorder_fraction),
    ] {
        if !(0.0..=1.0).contains(&share) {
            bail!("{flag} must be in [0, 1], got {share}");
        }
    }
    if shares > 1.0 {
        bail!(
            "the hang, hog, checkpoint, foreign and recorder fractions add up to {shares}; at most 1"
        );
    }
    if !(1..=100_000).contains(&args.kills) {
        bail!("--kills must be in 1..=100000, got {}", args.kills);
    }
    if !(args.spacing.is_finite() && args.spacing >= 10.0) {
        bail!(
            "--spacing must be at least 10 s of mission time, got {}",
            args.spacing
        );
    }
    Ok(())
}

pub fn run(args: FaultsArgs) -> Result<()> {
    check(&args)?;
    // Before the campaign, not after hours of it.
    if let Some(dir) = args.json.as_deref().and_then(Path::parent) {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {} for --json", dir.display()))?;
        }
    }
    let shutdown = runtime::shutdown::Shutdown::install().context("installing signal handlers")?;
    let plan = vessel::faults::CampaignPlan {
        faults: args.kills,
        seed: args.seed,
        warmup: args.warmup,
        spacing: args.spacing,
        hang_fraction: args.hang_fraction,
        max_hang_wall_s: 3.0,
        hog_fraction: args.hog_fraction,
        max_hog_wall_s: 3.0,
        checkpoint_fraction: args.checkpoint_fraction,
        foreign_fraction: args.foreign_fraction,
        recorder_fraction: args.recorder_fraction,
    };
    let options = launch_options(&args);
    let report = match &args.judge_again {
        Some(report) => vessel::faults::judge_again(&options, report, args.record.as_deref())?,
        None => {
            info!(
                "kill campaign: {} faults, seed {}, {:.0} s of mission at x{} (about {:.0} s wall)",
                plan.faults,
                plan.seed,
                plan.duration(),
                args.time_scale,
                plan.duration() / args.time_scale
            );
            vessel::faults::run_campaign(&options, plan, None, &shutdown)?
        }
    };
    print_faults(&report);
    print_summary(&report);
    print_kinds(&report);
    println!(
        "iceoryx2 files left behind after the set stopped: {}",
        report.outcome.leftover_files.len()
    );
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if report.passed {
        println!("verdict: PASS, every fault recovered, nothing leaked");
        Ok(())
    } else {
        for p in &report.problems {
            println!("problem: {p}");
        }
        bail!("kill campaign failed: {} problems", report.problems.len())
    }
}

/// The campaign's launch: realtime, the mission and namespace given, the recording.
fn launch_options(args: &FaultsArgs) -> vessel::launch::LaunchOptions {
    vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: Some(runtime::Mode::Realtime),
        time_scale: Some(args.time_scale),
        record: Some(
            args.record
                .clone()
                .unwrap_or_else(|| PathBuf::from("out/faults/run.mcap")),
        ),
        ..Default::default()
    }
}

/// One line per fault.
fn print_faults(report: &vessel::faults::CampaignReport) {
    println!("fault  process          kind           at [s]  down [s]  failsafe [s]  stale  recovery [s]  bound [m]  max |y_b| [m]  x_b then [m]  lost  unrecorded");
    for (i, r) in report.results.iter().enumerate() {
        let kind = match r.kind {
            vessel::launch::FaultKind::Stop { wall_s } => {
                format!(
                    "hang {wall_s:.1}s{}",
                    if r.hang_detected { "*" } else { "" }
                )
            }
            vessel::launch::FaultKind::Hog { wall_s } => format!("hog {wall_s:.1}s"),
            vessel::launch::FaultKind::Checkpoint { foreign: true } => "ckpt foreign".into(),
            vessel::launch::FaultKind::Checkpoint { foreign: false } => "ckpt corrupt".into(),
            vessel::launch::FaultKind::Kill => "kill".into(),
            vessel::launch::FaultKind::ForeignLayout if r.refusal.is_some() => {
                "layout refused".into()
            }
            vessel::launch::FaultKind::ForeignLayout => "layout LET IN".into(),
            vessel::launch::FaultKind::RecorderKill => "kill".into(),
        };
        let target = match r.kind {
            vessel::launch::FaultKind::RecorderKill => "recorder".to_owned(),
            _ => r.process.to_string(),
        };
        let opt = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3}"));
        let silenced = r.process == services::ProcessId::Controller && r.kind.silences();
        let failsafe = match r.time_to_failsafe_s {
            None if silenced && r.failsafe_due_states == 0 => "held".to_owned(),
            v => opt(v),
        };
        println!(
            "{:>5}  {:<16} {:<12} {:>8.1} {:>9.2} {:>13} {:>6} {:>13} {:>10.3} {:>14.3} {:>13} {:>5} {:>11}",
            i + 1,
            target,
            kind,
            r.injected_at,
            r.downtime_s,
            failsafe,
            r.stale_states,
            opt(r.recovery_s),
            r.recovery_bound_m,
            r.max_cross_track_m,
            opt(r.along_track_at_recovery_m),
            r.samples_lost,
            r.unrecorded
        );
    }
    println!("(* hang detected by the launcher and ended with a restart; a recorder's down time is the recording's gap, unrecorded the samples in it)");
    println!(
        "\nno-fault band (vessel sim of the same mission after the warm-up, + 0.1 m): |y_b| <= {:.3} m judges recovery (|x_b| <= {:.3} m for reference), or the boat's own |y_b| in the 5 s before the fault + 0.1 m where that is larger (the bound column); failsafe bound {:.3} s (watchdog timeout + one plant period; stale: plant states stamped beyond it that still acted on the lost controller's command, which must be 0; a failsafe later than the bound with none stale is the plant itself held up by the machine; held: the machine held the plant over the whole silence, so no state was due failsafe)",
        report.band.y_b, report.band.x_b, report.failsafe_bound_s
    );
}

/// The no-fault band and one line per process.
fn print_summary(report: &vessel::faults::CampaignReport) {
    println!("process          kills  hangs (detected)  recovered  worst down [s]  worst failsafe [s]  worst recovery [s]  worst |y_b| [m]  lost  stalls: failsafes, hangs");
    for s in &report.summary {
        println!(
            "{:<16} {:>5}  {:>5} ({:>3})       {:>9}  {:>14.2}  {:>18}  {:>18.2}  {:>15.3}  {:>4}  {:>17}, {:>5}",
            s.process,
            s.kills,
            s.hangs,
            s.hangs_detected,
            s.recovered,
            s.worst_downtime_s,
            s.worst_time_to_failsafe_s
                .map_or("-".to_owned(), |v| format!("{v:.3}")),
            s.worst_recovery_s,
            s.worst_cross_track_m,
            s.samples_lost,
            s.failsafes_in_other_slots,
            s.hangs_detected_in_other_slots
        );
    }
    println!("(worst failsafe: of the faults that stop the process; hangs detected: of the hang faults; stalls: failsafes in the slot of a fault that left its process running, and hangs caught in the slot of a fault that was no hang: the machine held the set up)");
}

/// One line per kind of fault: the table of the README.
fn print_kinds(report: &vessel::faults::CampaignReport) {
    println!("\nkind                 faults  recovered  worst failsafe [s] (bound {:.3})  worst |y_b| [m]  worst recovery [s]  lost  unrecorded", report.failsafe_bound_s);
    for k in &report.kinds {
        let failsafe = match (k.worst_time_to_failsafe_s, k.failsafes_in_other_slots) {
            (Some(v), _) => format!("{v:.3}"),
            (None, 0) => "-".to_owned(),
            (None, n) => format!("- ({n} in a stall)"),
        };
        println!(
            "{:<20} {:>6}  {:>9}  {:>32}  {:>15.3}  {:>18.2}  {:>4}  {:>10}",
            k.kind,
            k.faults,
            k.recovered,
            failsafe,
            k.worst_cross_track_m,
            k.worst_recovery_s,
            k.samples_lost,
            k.unrecorded
        );
    }
}
