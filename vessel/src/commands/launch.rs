//! `vessel launch`: the process set on a mission, supervised, recorded and judged.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use runtime::mission::parse_enum;
use runtime::Mode;
use tracing::{info, warn};

use super::print_metrics;
use super::report::judge_recording;

#[derive(Args)]
pub struct LaunchArgs {
    /// Mission file (see config/missions/); without it, the built-in default mission:
    /// the paper's circle, 300 s, lockstep.
    mission: Option<PathBuf>,
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// lockstep or realtime (overrides the mission's).
    #[arg(long, value_name = "MODE", value_parser = parse_enum::<Mode>)]
    mode: Option<Mode>,
    /// Mission seconds per wall second in realtime (overrides the mission's).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    time_scale: Option<f64>,
    /// Mission length, s of mission time (overrides the mission's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Recording path (default: out/<mission>/run.mcap).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Folder for metrics.json and plots (default: the recording's folder).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Folder of the process binaries (default: beside `vessel`).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Show the processes' info logs, not only their warnings.
    #[arg(long)]
    verbose: bool,
    /// Append each process's log to DIR/<binary>.log instead of this terminal.
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
    /// Have the controller and the plant write their loop timing (full histograms) to
    /// DIR/controller-timing.json and DIR/plant-timing.json at exit.
    #[arg(long, value_name = "DIR")]
    timing_dir: Option<PathBuf>,
    /// Run the shore link (docs/shore.md) listening on this Zenoh endpoint, e.g.
    /// tcp/0.0.0.0:7447 (overrides the mission's [zenoh] listen; adds the link if the
    /// mission has no [zenoh] table).
    #[arg(long, value_name = "ENDPOINT", value_parser = zenoh_endpoint)]
    zenoh: Option<String>,
    /// Serve the live view (Foxglove's WebSocket protocol) on ADDR (default
    /// 127.0.0.1:8765; 0.0.0.0:8765 for a laptop on the boat's network): open
    /// ws://<host>:8765 in the Foxglove app.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = vessel::live::DEFAULT_LIVE_ADDR, value_parser = live_addr)]
    live: Option<String>,
    /// With --timing-dir: leave the first S seconds of mission time out of the timing.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    timing_warmup: f64,
}

fn live_addr(text: &str) -> Result<String, String> {
    vessel::live::parse_addr(text).map(|_| text.to_owned())
}

fn zenoh_endpoint(text: &str) -> Result<String, String> {
    runtime::mission_zenoh::check_endpoint(text).map(|_| text.to_owned())
}

pub fn run(args: LaunchArgs) -> Result<()> {
    let shutdown = runtime::shutdown::Shutdown::install().context("installing signal handlers")?;
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: args.mode,
        time_scale: args.time_scale,
        duration: args.duration,
        max_restarts: None,
        bin_dir: args.bin_dir.clone(),
        record: args.record.clone(),
        verbose_children: args.verbose,
        child_logs: args.log_dir.clone(),
        zenoh: args.zenoh.clone(),
        live: args.live.clone(),
        live_port: None,
        faults: Vec::new(),
        timing: args
            .timing_dir
            .clone()
            .map(|dir| vessel::launch::TimingOut {
                dir,
                warmup_s: args.timing_warmup,
            }),
    };
    let outcome = vessel::launch::launch(&options, &shutdown)?;
    let record = outcome.record.path.clone();
    let dir = args
        .out
        .clone()
        .or_else(|| record.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    println!(
        "mission `{}` in namespace `{}`: {} after {:.1} s wall",
        outcome.mission, outcome.namespace, outcome.reason, outcome.wall_s
    );
    for p in &outcome.processes {
        println!(
            "  {:<16} restarts {}  finished cleanly: {}  CPU {:.2} s ({:.1} % of a core)",
            p.name, p.restarts, p.exit_ok, p.cpu_s, p.cpu_percent
        );
    }
    let launcher = outcome.launcher_cpu_s;
    println!(
        "  {:<16} CPU {launcher:.2} s ({:.1} % of a core)",
        "launcher",
        100.0 * launcher / outcome.wall_s.max(1e-9)
    );
    if outcome.record.lives > 1 {
        let unrecorded: u64 = outcome.record.unrecorded.values().sum();
        println!(
            "  the recording was written by {} recorder lives, joined; {unrecorded} samples were published while none ran",
            outcome.record.lives
        );
    }
    for (topic, n) in &outcome.record.messages {
        let gaps = outcome.record.gaps.get(topic).copied().unwrap_or(0);
        println!("  recorded {n:>8} samples on {topic} ({gaps} missing by sequence)");
    }
    if !outcome.leftover_files.is_empty() {
        warn!("iceoryx2 files left behind: {:?}", outcome.leftover_files);
    }
    match judge_recording(&record, &dir, !args.no_plots) {
        Ok(metrics) => print_metrics(&metrics),
        Err(e) => warn!("no metrics: {e:#}"),
    }
    info!(
        "recording {}, metrics and plots in {}",
        record.display(),
        dir.display()
    );
    if !outcome.success {
        bail!("mission failed: {}", outcome.reason);
    }
    Ok(())
}
