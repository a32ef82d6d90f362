//! `vessel report`: judges a recorded run (MCAP) as `vessel sim` judges its own.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use tracing::{info, warn};
use vessel::metrics::{self, Metrics};
use vessel::output;

use super::print_metrics;

#[derive(Args)]
pub struct ReportArgs {
    /// Recorded run.
    recording: PathBuf,
    /// Output folder (default: the recording's folder).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
}

/// Metrics and plots of a recording, written to `dir`.
pub fn judge_recording(recording: &Path, dir: &Path, plots: bool) -> Result<Metrics> {
    let run = vessel::report::read(recording)?;
    if run.truncated {
        warn!(
            "{} ends without its footer (the recorder was stopped abruptly); judged on the {} messages before the cut",
            recording.display(),
            run.messages
        );
    }
    let (name, window) = match &run.mission {
        Some(m) => (m.name.clone(), m.steady_window_s),
        None => {
            let span = run.rows.last().map_or(0.0, |r| r.t);
            ("recording".to_owned(), 0.1 * span)
        }
    };
    let mut metrics = metrics::compute(&name, &run.rows, window);
    if run.with_truth {
        metrics.estimation = Some(metrics::estimation(&run.rows));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    output::write_metrics(dir, &metrics)?;
    output::write_trace(dir, &run.rows, 10)?;
    if plots {
        let (shaft, rudder) = (
            vessel_model::SHAFT_SPEED_LIMIT_RAD_S,
            vessel_model::RUDDER_ANGLE_LIMIT_RAD,
        );
        for failure in output::write_plots(dir, &name, &run.rows, shaft, rudder) {
            warn!("plot not written: {failure}");
        }
    }
    if let Some(status) = run.last_status {
        println!(
            "controller: {} cycles, {} deadline misses, {} stale inputs, {} rejected samples, {} sequence gaps",
            status.cycles, status.deadline_misses, status.stale_inputs, status.rejected_samples, status.sequence_gaps
        );
        if status.running_ns > 0 {
            println!(
                "  time-triggered wait: {} blocked waits, {:.2} % of a core spinning",
                status.blocked_waits,
                100.0 * status.spin_ns_total as f64 / status.running_ns as f64
            );
        }
        println!("  loop timing (us)         p50      p99    p99.9      max");
        for (name, f) in [
            ("wake-up lateness", status.wakeup_lateness),
            ("spin time", status.spin_time),
            ("compute time", status.compute_time),
            ("state age at use", status.state_age),
            ("publish after release", status.publish_offset),
        ] {
            let us = |ns: u64| ns as f64 / 1e3;
            println!(
                "  {name:<22}{:>8.1} {:>8.1} {:>8.1} {:>8.1}",
                us(f.p50_ns),
                us(f.p99_ns),
                us(f.p999_ns),
                us(f.max_ns)
            );
        }
    }
    if let Some(plant) = run.last_plant_status {
        let f = plant.sensor_to_actuator;
        if f.max_ns > 0 {
            println!(
                "plant: sensor to actuator p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; {} states unanswered by the next tick",
                f.p50_ns as f64 / 1e3,
                f.p99_ns as f64 / 1e3,
                f.p999_ns as f64 / 1e3,
                f.max_ns as f64 / 1e3,
                plant.unanswered_states
            );
        }
    }
    Ok(metrics)
}

pub fn run(args: ReportArgs) -> Result<()> {
    let dir = args
        .out
        .clone()
        .or_else(|| args.recording.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    let metrics = judge_recording(&args.recording, &dir, !args.no_plots)?;
    print_metrics(&metrics);
    info!("metrics and plots in {}", dir.display());
    Ok(())
}
