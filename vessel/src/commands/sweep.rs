//! `vessel sweep`: the robustness campaign over model mismatch and sea states.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use runtime::mission::{parse_enum, Scenario};
use tracing::{info, warn};
use vessel::metrics::ErrorMetrics;
use vessel::sweep::{self, Group, Outcome, SweepPlan};
use vessel::{output, plots};
use vessel_model::environment::SeaState;

use super::{progress_bar, worker_pool};

#[derive(Args)]
pub struct SweepArgs {
    /// Number of draws.
    #[arg(long, default_value_t = 200)]
    draws: usize,
    /// Seed of the draws (mismatch, weather, directions).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Simulated time of each draw, s.
    #[arg(long, default_value_t = 2000.0, value_name = "SECONDS")]
    duration: f64,
    /// Paths, comma-separated: circle, sine, line.
    #[arg(long, value_delimiter = ',', default_value = "circle,sine", value_parser = parse_enum::<Scenario>)]
    scenarios: Vec<Scenario>,
    /// Sea states, comma-separated: calm, moderate, rough.
    #[arg(long, value_delimiter = ',', default_value = "calm,moderate", value_parser = parse_enum::<SeaState>)]
    sea_states: Vec<SeaState>,
    /// Worker threads; default: every core.
    #[arg(long)]
    jobs: Option<usize>,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Controller file for every draw: an overlay on Table I (config/controller/table1.toml),
    /// e.g. what `vessel tune` wrote.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

pub fn run(args: SweepArgs) -> Result<()> {
    if args.draws == 0 || args.scenarios.is_empty() || args.sea_states.is_empty() {
        bail!("a sweep needs at least one draw, one path and one sea state");
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!("--duration must be a positive number of seconds");
    }
    let controller_file = match &args.config {
        Some(file) => {
            let file = std::fs::canonicalize(file)
                .with_context(|| format!("controller file {}", file.display()))?;
            // Read once here, so a bad overlay is one error, not one per draw.
            let text = std::fs::read_to_string(&file)?;
            runtime::resolve::controller_overlay(&text, &file)?;
            Some(file)
        }
        None => None,
    };
    let plan = SweepPlan {
        draws: args.draws,
        seed: args.seed,
        duration: args.duration,
        scenarios: args.scenarios.clone(),
        sea_states: args.sea_states.clone(),
        controller_file,
    };
    let pool = worker_pool(args.jobs)?;
    let jobs = pool.current_num_threads();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let bar = progress_bar(args.draws as u64, &format!("sweep on {jobs} threads"));
    let started = std::time::Instant::now();
    let outcomes = sweep::run(&plan, &pool, |done| bar.set_position(done as u64));
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let groups = sweep::group(&outcomes);
    let table = table(&groups);
    println!("{table}");
    let every_error = every_error_table(&groups);
    write_outputs(
        &args.out,
        &outcomes,
        &groups,
        &(table + "\n" + &every_error),
    )?;
    report_worst(&args, &plan, &outcomes)?;
    info!(
        "{} draws of {:.0} s on {jobs} threads in {wall:.1} s wall ({:.0} simulated s per wall s); results in {}",
        args.draws,
        args.duration,
        args.draws as f64 * args.duration / wall,
        args.out.display()
    );
    Ok(())
}

/// p50 / p95 / worst, or a dash where no draw gave a figure.
fn three(x: Option<sweep::Spread>) -> String {
    x.map_or("-".into(), |x| {
        format!("{:.3} / {:.3} / {:.3}", x.p50, x.p95, x.worst)
    })
}

/// A figure to three significant digits: the errors span five decades (r rms 0.0002
/// rad/s, x_b peak 9 m), and a fixed number of decimals would print the small ones as 0.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The campaign's table, markdown.
pub fn table(groups: &[Group]) -> String {
    let mut s = String::from(
        "| path | sea state | draws | diverged | infeasible (C20; of them diverged) | y_b rms p50 / p95 / worst [m] | same, feasible draws [m] | y_b peak p50 / p95 / worst [m] | rudder saturated after 100 s, p95 / worst [s] | rudder at steerage first's share after 100 s, p95 / worst [s] |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for g in groups {
        let seconds = |x: Option<sweep::Spread>| {
            x.map_or("-".into(), |x| format!("{:.1} / {:.1}", x.p95, x.worst))
        };
        s += &format!(
            "| {:?} | {:?} | {} | {} | {} ({}) | {} | {} | {} | {} | {} |\n",
            g.scenario,
            g.sea_state,
            g.draws,
            g.diverged,
            g.infeasible,
            g.diverged_infeasible,
            three(g.y_b_rms),
            three(g.y_b_rms_feasible),
            three(g.y_b_inf),
            seconds(g.rudder_saturated_after_start_s),
            seconds(g.steerage_first_after_start_s),
        )
        .to_lowercase();
    }
    s
}

/// Each of Table II's errors per path and sea state, RMS and peak: p50 / p95 / worst.
pub fn every_error_table(groups: &[Group]) -> String {
    let Some(first) = groups.first() else {
        return String::new();
    };
    let names: Vec<&str> = first.errors.iter().map(|e| e.error).collect();
    let mut s = format!(
        "Every error of Table II over the draws, p50 / p95 / worst (rms, then peak):\n\n| path | sea state | norm | {} |\n|---|---|---|{}\n",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for g in groups {
        for (norm, peak) in [("rms", false), ("peak", true)] {
            let cells: Vec<String> = g
                .errors
                .iter()
                .map(|e| {
                    (if peak { e.inf } else { e.rms }).map_or("-".into(), |x| {
                        let [a, b, c] = [x.p50, x.p95, x.worst].map(significant);
                        format!("{a} / {b} / {c}")
                    })
                })
                .collect();
            s += &format!(
                "| {} | {} | {norm} | {} |\n",
                format!("{:?}", g.scenario).to_lowercase(),
                g.sea_state,
                cells.join(" | ")
            );
        }
    }
    s
}

fn write_outputs(dir: &Path, outcomes: &[Outcome], groups: &[Group], table: &str) -> Result<()> {
    write_draws(&dir.join("draws.csv"), outcomes)?;
    std::fs::write(dir.join("table.md"), table)?;
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(groups)? + "\n",
    )?;
    draw_histograms(dir, outcomes, groups);
    Ok(())
}

/// One row per draw: what was drawn and what it did.
fn write_draws(path: &Path, outcomes: &[Outcome]) -> Result<()> {
    let mut csv = csv::Writer::from_path(path)?;
    let drawn = [
        "index",
        "scenario",
        "sea_state",
        "sea_seed",
        "mass_scale",
        "iz_scale",
        "damping",
        "x_g",
        "actuator_bandwidth_scale",
        "wind_from_deg",
        "waves_from_deg",
        "current_towards_deg",
    ]
    .map(String::from);
    // The errors' columns in the rows' order, named from Table II's labels: x_b_rms, x_b_inf, ...
    let errors = ErrorMetrics::none()
        .table_ii()
        .into_iter()
        .flat_map(|(label, _)| {
            let name = label.split(' ').next().unwrap_or(label);
            [format!("{name}_rms"), format!("{name}_inf")]
        });
    let outcome = [
        "rudder_saturated_after_start_s",
        "steerage_first_after_start_s",
        "diverged",
        "infeasible_stretches",
        "error",
    ]
    .map(String::from);
    csv.write_record(drawn.into_iter().chain(errors).chain(outcome))?;
    for o in outcomes {
        let d = &o.draw;
        let errors = o
            .errors
            .table_ii()
            .into_iter()
            .flat_map(|(_, n)| [n.rms.to_string(), n.inf.to_string()]);
        let drawn = [
            d.index.to_string(),
            format!("{:?}", d.scenario).to_lowercase(),
            d.sea_state.to_string(),
            d.sea_seed.to_string(),
            d.mass_scale.to_string(),
            d.iz_scale.to_string(),
            format!("{:?}", d.damping),
            d.x_g.to_string(),
            d.actuator_bandwidth_scale.to_string(),
            d.wind_from_deg.to_string(),
            d.waves_from_deg.to_string(),
            d.current_towards_deg.to_string(),
        ];
        let outcome = [
            o.rudder_saturated_after_start_s.to_string(),
            o.steerage_first_after_start_s.to_string(),
            o.diverged.to_string(),
            o.infeasible_stretches.to_string(),
            o.error.clone().unwrap_or_default(),
        ];
        csv.write_record(drawn.into_iter().chain(errors).chain(outcome))?;
    }
    csv.flush()?;
    Ok(())
}

/// The histogram of y_b rms per path and sea state; a plot that cannot be drawn is
/// reported, the numbers are on disk already.
fn draw_histograms(dir: &Path, outcomes: &[Outcome], groups: &[Group]) {
    let histograms: Vec<plots::HistogramGroup> = groups
        .iter()
        .map(|g| plots::HistogramGroup {
            label: format!("{:?}, {:?}: {} draws", g.scenario, g.sea_state, g.draws).to_lowercase(),
            values: outcomes
                .iter()
                .filter(|o| o.draw.scenario == g.scenario && o.draw.sea_state == g.sea_state)
                .map(|o| (o.y_b_rms(), o.infeasible_stretches > 0))
                .collect(),
        })
        .collect();
    let drawn = output::write_whole(&dir.join("y_b_rms.png"), |p| {
        plots::histograms(
            p,
            "cross-track error RMS per draw (dashed: the 0.5 m target; the last bin holds all beyond)",
            "y_b rms [m]",
            &histograms,
            2.0,
            0.5,
            "path infeasible (C20)",
        )
    });
    if let Err(e) = drawn {
        warn!("y_b_rms.png not drawn: {e}");
    }
}

/// Names the worst draw and writes a mission (and vessel file) that reruns it alone.
fn report_worst(args: &SweepArgs, plan: &SweepPlan, outcomes: &[Outcome]) -> Result<()> {
    let Some(worst) = sweep::worst(outcomes) else {
        return Ok(());
    };
    let d = &worst.draw;
    let controller = plan.controller_file.as_deref();
    let config = d.sim_config(args.duration, controller)?;
    let vessel_file = args.out.join("worst-vessel.toml");
    std::fs::write(&vessel_file, toml::to_string_pretty(&config.vessel)?)?;
    let mut mission = d.mission(args.duration, controller)?;
    // The vessel file holds the drawn vessel whole: no factor on top of it.
    mission.plant.params_file = Some(PathBuf::from("worst-vessel.toml"));
    (mission.plant.iz_scale, mission.plant.x_g) = (1.0, None);
    mission.name = "sweep-worst".into();
    let mission_file = args.out.join("worst-mission.toml");
    std::fs::write(&mission_file, toml::to_string_pretty(&mission)?)?;
    println!(
        "worst draw: #{} ({}, {}), y_b rms {:.3} m, peak {:.3} m{}; rerun it alone: vessel sim {}",
        d.index,
        format!("{:?}", d.scenario).to_lowercase(),
        d.sea_state,
        worst.y_b_rms(),
        worst.y_b_inf(),
        worst
            .error
            .as_ref()
            .map_or(String::new(), |e| format!(" ({e})")),
        mission_file.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn figures_keep_three_significant_digits_across_decades() {
        let printed = [0.000207, 0.0535, 1.873, 9.208, 123.4, 0.0].map(significant);
        assert_eq!(printed, ["0.000207", "0.0535", "1.87", "9.21", "123", "0"]);
    }
}
