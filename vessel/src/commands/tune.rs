//! `vessel tune`: search the controller's bandwidths, write an overlay, judge it on
//! held-out scenarios against the default controller.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use mnl_tlc::ControllerConfig;
use rayon::prelude::*;
use tracing::info;
use vessel::tune::{self, Scenario, Score, KNOBS};

use super::progress_bar;

#[derive(Args)]
pub struct TuneArgs {
    /// Where to write the tuned controller overlay (TOML on Table I).
    #[arg(long, default_value = "out/tune/tuned.toml")]
    out: PathBuf,
    /// Nelder-Mead iterations at most.
    #[arg(long, default_value_t = 120)]
    iterations: u64,
    /// Simulated time of each training scenario, s.
    #[arg(long, default_value_t = 600.0, value_name = "SECONDS")]
    train_duration: f64,
    /// Simulated time of each held-out scenario, s.
    #[arg(long, default_value_t = 2000.0, value_name = "SECONDS")]
    test_duration: f64,
    /// Controller to start the search from: an overlay on Table I
    /// (config/controller/table1.toml), e.g. with the wave filter on. Its other fields are
    /// kept in the tuned overlay; the held-out table still compares with Table I.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

/// The base controller and its overlay's text: Table I without `--config`.
fn base_controller(file: Option<&PathBuf>) -> Result<(ControllerConfig, Option<String>)> {
    let Some(file) = file else {
        return Ok((ControllerConfig::default(), None));
    };
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("controller file {}", file.display()))?;
    let base = runtime::resolve::controller_overlay(&text, file)?;
    Ok((base, Some(text)))
}

pub fn run(args: TuneArgs) -> Result<()> {
    if args.iterations == 0 || !(args.train_duration > 0.0 && args.test_duration > 0.0) {
        bail!("--iterations and both durations must be positive");
    }
    let (base, base_text) = base_controller(args.config.as_ref())?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let start_ramp = tune::default_start_ramp().context("the default start (C14)")?;
    let training = tune::training(args.train_duration, start_ramp);
    // The default, the grid, then one to two points per iteration (a shrink one per knob).
    let grid_points = (tune::LOOP_SCALES.len() * tune::LAG_SCALES.len()) as u64;
    let bar = progress_bar(
        1 + grid_points + 2 * args.iterations + KNOBS.len() as u64 + 1,
        "tuning (evaluations)",
    );
    let started = std::time::Instant::now();
    let tuned = tune::tune(&base, &training, args.iterations, &|n| {
        bar.set_position(n as u64)
    })
    .map_err(|e| anyhow::anyhow!("the search failed: {e}"))?;
    bar.finish_and_clear();
    info!(
        "{} evaluations in {:.0} s: training cost {:.3} (the controller it started from) -> {:.3}",
        tuned.evaluations,
        started.elapsed().as_secs_f64(),
        tuned.initial_cost,
        tuned.cost
    );
    println!("  coarse grid (every loop x k, the sideslip lag x l): training cost");
    for (k, lag, cost) in &tuned.grid {
        println!("    k {k:<4} l {lag:<4} {cost:.3}");
    }
    let (k, lag, cost) = tuned.start;
    println!("  Nelder-Mead from k {k}, l {lag} (cost {cost:.3}); found:");
    for (knob, f) in KNOBS.iter().zip(&tuned.factors) {
        println!("  {knob:<38} x{f:.3}");
    }
    let started_from = args
        .config
        .as_ref()
        .map_or("Table I".to_owned(), |f| f.display().to_string());
    let note = format!(
        "{started_from} x factors found by a grid, then {} Nelder-Mead iterations from k {k}, l {lag}, on {} training scenarios of {:.0} s; training cost {:.3} -> {:.3}",
        args.iterations,
        training.len(),
        args.train_duration,
        tuned.initial_cost,
        tuned.cost
    );
    let text = tune::overlay_on(base_text.as_deref(), &tuned.controller, &note)
        .map_err(|e| anyhow::anyhow!("cannot write the tuned overlay: {e}"))?;
    std::fs::write(&args.out, text)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let report = judge(
        &ControllerConfig::default(),
        &tuned.controller,
        &tune::held_out(args.test_duration, start_ramp),
    );
    println!("{report}");
    let report_file = args.out.with_extension("md");
    std::fs::write(&report_file, &report)?;
    info!(
        "tuned overlay in {}; held-out report in {}; run it: vessel sim --config {}",
        args.out.display(),
        report_file.display(),
        args.out.display()
    );
    Ok(())
}

/// The held-out table: default against tuned on each scenario.
fn judge(base: &ControllerConfig, tuned: &ControllerConfig, scenarios: &[Scenario]) -> String {
    let scores: Vec<(Score, Score)> = scenarios
        .par_iter()
        .map(|s| (tune::score(base, s), tune::score(tuned, s)))
        .collect();
    let mut table = String::from(
        "| held-out scenario | y_b rms [m], default -> tuned | ratio | y_b peak [m] | rudder rate rms [deg/s] | the same after 100 s | rudder saturated after 100 s [s] |\n|---|---|---|---|---|---|---|\n",
    );
    for (s, (a, b)) in scenarios.iter().zip(&scores) {
        let fail = |x: &Score| if x.failed { " (lost)" } else { "" };
        table += &format!(
            "| {} | {:.3} -> {:.3}{} | {:.2}x | {:.3} -> {:.3} | {:.3} -> {:.3} | {:.3} -> {:.3} | {:.1} -> {:.1} |\n",
            s.name,
            a.y_b_rms,
            b.y_b_rms,
            fail(b),
            a.y_b_rms / b.y_b_rms,
            a.y_b_inf,
            b.y_b_inf,
            a.rudder_rate_rms_deg_s,
            b.rudder_rate_rms_deg_s,
            a.rudder_rate_rms_after_start_deg_s,
            b.rudder_rate_rms_after_start_deg_s,
            a.rudder_saturated_after_start_s,
            b.rudder_saturated_after_start_s
        );
    }
    table += "\nAgainst the issue's targets (docs/controller.md C22):\n\n";
    for line in tune::verdict(scenarios, &scores) {
        table += &format!("- {line}\n");
    }
    table
}
