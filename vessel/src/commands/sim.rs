//! `vessel sim`: the in-process closed loop on a mission (the built-in default when none
//! is given), every option an override on it; `--table2` runs the paper's cases.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use runtime::mission::{parse_enum, EnvironmentSection, Scenario};
use runtime::MissionConfig;
use tracing::{info, warn};
use vessel::metrics::Metrics;
use vessel::sim::{simulate_summary, SimConfig};
use vessel::trace::TraceRow;
use vessel::{output, scenario, table2};
use vessel_model::environment::SeaState;
use vessel_model::sensors::SensorSet;
use vessel_model::DampingSet;

use super::{from_cwd, print_metrics, progress_bar, PathArgs};

#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub target: PathArgs,
    /// Factor on the simulated vessel's I_z; the controller keeps its own model.
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    iz_scale: Option<f64>,
    /// Damping set of the simulated vessel, A or B; the controller keeps its own model.
    #[arg(long, value_parser = parse_enum::<DampingSet>, value_name = "SET")]
    damping: Option<DampingSet>,
    /// CG position x_g of the simulated vessel, m (the paper: 0; measured: 0.046).
    #[arg(long, value_name = "METRES", allow_negative_numbers = true)]
    x_g: Option<f64>,
    /// Add the |delta| delta lift and delta^2 drag terms to the simulated rudder.
    #[arg(long)]
    quadratic_rudder: bool,
    /// Constant ocean current on the simulated vessel: speed m/s and the direction it
    /// flows towards, deg from north. Model scale, at most 1.195 m/s (10 m/s at full
    /// scale).
    #[arg(long, value_name = "SPEED,DIR_DEG", value_parser = parse_current)]
    current: Option<(f64, f64)>,
    /// Named sea state on the simulated vessel: calm, moderate (full scale: current
    /// 0.5 m/s, wind 10 m/s, H_s 1.5 m) or rough (1 m/s, 15 m/s, 3 m), Froude-scaled to
    /// the model; --current, --wind and --waves then replace its parts.
    #[arg(long, value_parser = parse_enum::<SeaState>, value_name = "NAME")]
    sea_state: Option<SeaState>,
    /// Mean wind on the simulated vessel, m/s, and the direction it blows from, deg.
    /// Model scale, at most 11.95 m/s (100 m/s at full scale).
    #[arg(long, value_name = "SPEED,FROM_DEG", value_parser = parse_wind)]
    wind: Option<(f64, f64)>,
    /// Waves on the simulated vessel: significant height m, peak period s, and the
    /// direction they come from, deg (JONSWAP, long-crested). Model scale, H_s at most
    /// 0.2857 m (20 m at full scale), no steeper than breaking.
    #[arg(long, value_name = "HS,TP,FROM_DEG", value_parser = parse_waves)]
    waves: Option<(f64, f64, f64)>,
    /// What the controller reads: truth (the exact state), or the sensors of lab, rtk or
    /// gnss through the observer (docs/observer.md).
    #[arg(long, value_parser = parse_enum::<SensorSet>, value_name = "NAME")]
    sensors: Option<SensorSet>,
    /// A GNSS dropout: no fix from FROM to TO s of mission time (repeatable).
    #[arg(long, value_name = "FROM,TO", value_parser = parse_dropout)]
    gnss_dropout: Vec<[f64; 2]>,
    /// Seed of the gusts, wave phases and current wandering.
    #[arg(long, value_name = "N")]
    sea_seed: Option<u64>,
    /// Switch off steps 1-5 of the lateral-force generation (beta_nom = 0).
    #[arg(long)]
    no_lateral_force: bool,
    /// Type-II kinematics loops: loops 1 and 3 with a double integral (docs/controller.md
    /// C21).
    #[arg(long)]
    type2: bool,
    /// Nominal controller alone, feedback off (the tuning study of Figs. 6-7).
    #[arg(long)]
    open_loop: bool,
    /// Controller file: an overlay on Table I (config/controller/table1.toml).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Duration of the C2 speed ramp from rest, s; default: the shortest the vessel can
    /// follow with half its thrust (docs/controller.md C14); 0: full speed from t = 0.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    ramp: Option<f64>,
    /// Largest RK4 step of the plant, s; it sub-steps each controller period.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    plant_step: Option<f64>,
    /// Write every N-th controller step to trace.csv (metrics always use every step).
    #[arg(long, default_value_t = 10, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    trace_every: u64,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
    /// Run the paper's Table II cases and print ours beside the paper's.
    #[arg(long)]
    table2: bool,
    /// Output folder (default: out/<scenario>, or out/table2).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// `N` comma-separated finite numbers, the first `non_negative` of them >= 0.
fn parse_numbers<const N: usize>(
    text: &str,
    names: [&str; N],
    non_negative: usize,
) -> Result<[f64; N], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("expected {}", names.join(",")));
    }
    let mut out = [0.0; N];
    for (i, (part, name)) in parts.iter().zip(names).enumerate() {
        let value: f64 = part.parse().map_err(|_| format!("bad {name} `{part}`"))?;
        if !value.is_finite() || (i < non_negative && value < 0.0) {
            return Err(format!(
                "{name} must be a finite number{}",
                if i < non_negative { " >= 0" } else { "" }
            ));
        }
        out[i] = value;
    }
    Ok(out)
}

fn parse_dropout(text: &str) -> Result<[f64; 2], String> {
    let [from, to] = parse_numbers(text, ["FROM", "TO"], 2)?;
    if to < from {
        return Err("a dropout must end after it starts".into());
    }
    Ok([from, to])
}

fn parse_current(text: &str) -> Result<(f64, f64), String> {
    parse_numbers(text, ["SPEED", "DIR_DEG"], 1).map(|[s, d]| (s, d))
}

fn parse_wind(text: &str) -> Result<(f64, f64), String> {
    parse_numbers(text, ["SPEED", "FROM_DEG"], 1).map(|[s, d]| (s, d))
}

fn parse_waves(text: &str) -> Result<(f64, f64, f64), String> {
    parse_numbers(text, ["HS", "TP", "FROM_DEG"], 2).map(|[h, t, d]| (h, t, d))
}

impl SimArgs {
    /// The mission with every option of the command line applied.
    pub fn mission(&self) -> Result<MissionConfig> {
        let mission = self.target.base()?.edited(|m| {
            self.target.edit(m);
            let (r, c, p) = (&mut m.reference, &mut m.controller, &mut m.plant);
            r.ramp_duration = self.ramp.or(r.ramp_duration);
            c.lateral_force &= !self.no_lateral_force;
            c.open_loop |= self.open_loop;
            c.type2 |= self.type2;
            if let Some(file) = &self.config {
                c.config_file = Some(from_cwd(file));
            }
            p.iz_scale = self.iz_scale.unwrap_or(p.iz_scale);
            p.damping = self.damping.unwrap_or(p.damping);
            p.x_g = self.x_g.or(p.x_g);
            p.quadratic_rudder |= self.quadratic_rudder;
            p.integration_step = self.plant_step.unwrap_or(p.integration_step);
            self.edit_environment(&mut m.environment);
            p.sensors = self.sensors.unwrap_or(p.sensors);
            p.gnss_dropouts.extend(self.gnss_dropout.iter().copied());
        })?;
        Ok(mission)
    }

    /// The environment options, as edits on the mission's `[environment]`.
    fn edit_environment(&self, e: &mut EnvironmentSection) {
        e.sea_state = self.sea_state.unwrap_or(e.sea_state);
        e.seed = self.sea_seed.unwrap_or(e.seed);
        if let Some((speed, towards)) = self.current {
            (e.current_speed, e.current_towards_deg) = (Some(speed), Some(towards));
            // Asked for by hand: a constant current, unless the mission says otherwise.
            e.current_speed_sigma = e.current_speed_sigma.or(Some(0.0));
            e.current_direction_sigma_deg = e.current_direction_sigma_deg.or(Some(0.0));
        }
        if let Some((speed, from)) = self.wind {
            (e.wind_speed, e.wind_from_deg) = (Some(speed), Some(from));
        }
        if let Some((height, period, from)) = self.waves {
            e.wave_height = Some(height);
            e.wave_period = Some(period);
            e.waves_from_deg = Some(from);
        }
    }

    fn name(&self, mission: &MissionConfig) -> String {
        match (&self.target.mission, self.target.path.is_some()) {
            (Some(_), _) => mission.name.clone(),
            (None, true) => "path".into(),
            (None, false) => format!("{:?}", mission.reference.scenario).to_lowercase(),
        }
    }
}

pub fn run(args: SimArgs) -> Result<()> {
    let mission = args.mission()?;
    if args.table2 {
        return run_table2(&args, &mission);
    }
    let name = args.name(&mission);
    let infeasible = mission.warn_if_infeasible()?;
    let mut config = SimConfig::from_mission(&mission)?;
    config.scenario = name.clone();
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let bar = progress_bar(100, &format!("simulating {name}"));
    let started = std::time::Instant::now();
    let (rows, metrics) = run_case(&config, args.trace_every, &bar, 0)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    write_run(&dir, &args, &config, &rows, &metrics, Some(&infeasible))?;
    print_metrics(&metrics);
    info!(
        "{:.0} simulated seconds in {wall:.2} s wall; results in {}",
        config.duration,
        dir.display()
    );
    Ok(())
}

fn run_case(
    config: &SimConfig,
    keep_every: u64,
    bar: &indicatif::ProgressBar,
    offset: u64,
) -> Result<(Vec<TraceRow>, Metrics)> {
    let window = scenario::steady_window(&config.trajectory, config.duration);
    let summary = simulate_summary(config, window, keep_every, |fraction| {
        bar.set_position(offset + (fraction * 100.0) as u64)
    })
    .with_context(|| format!("simulating {}", config.scenario))?;
    Ok((summary.rows, summary.metrics))
}

fn write_run(
    dir: &Path,
    args: &SimArgs,
    config: &SimConfig,
    rows: &[TraceRow],
    metrics: &Metrics,
    infeasible: Option<&[runtime::feasibility::Infeasible]>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    output::write_trace(dir, rows, 1)?; // already every trace_every-th
    match infeasible {
        Some(stretches) => output::write_metrics_of_path(dir, metrics, stretches)?,
        None => output::write_metrics(dir, metrics)?,
    }
    if !args.no_plots {
        let limits = (config.vessel.shaft.limit, config.vessel.rudder.limit);
        for failure in output::write_plots(dir, &config.scenario, rows, limits.0, limits.1) {
            warn!("plot not written: {failure}");
        }
    }
    Ok(())
}

/// The paper's cases on the mission: scenario, plant I_z and lateral-force switch per
/// case, everything else as the command line says. Both starts, the default one from
/// rest and the paper's step (full speed at t = 0), unless `--ramp` chose one.
fn run_table2(args: &SimArgs, mission: &MissionConfig) -> Result<()> {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/table2"));
    let starts: Vec<(&str, Option<f64>)> = match args.ramp {
        Some(ramp) => vec![("start", Some(ramp))],
        None => vec![("default-start", None), ("step-start", Some(0.0))],
    };
    let mut markdown = String::new();
    for (name, ramp) in starts {
        let mission = mission
            .clone()
            .edited(|m| m.reference.ramp_duration = ramp)?;
        let ramp_s = mission.trajectory_config()?.ramp_duration;
        let title = match ramp_s {
            r if r > 0.0 => format!("Start from rest: C2 speed ramp of {r:.1} s"),
            _ => "Step start: the reference at full speed from t = 0".to_owned(),
        };
        let text = table2_for(args, &mission, &dir.join(name))?;
        markdown.push_str(&format!("## {title}\n\n{text}\n"));
    }
    std::fs::write(dir.join("table2.md"), &markdown)?;
    println!("{markdown}");
    info!(
        "Table II and every case's trace and plots in {}",
        dir.display()
    );
    Ok(())
}

/// Every case of Table II on `mission`, written under `dir`; the table as markdown.
fn table2_for(args: &SimArgs, mission: &MissionConfig, dir: &Path) -> Result<String> {
    let bar = progress_bar(100 * table2::CASES.len() as u64, "Table II");
    let mut results = Vec::new();
    for (i, case) in table2::CASES.iter().enumerate() {
        bar.set_message(case.name.to_owned());
        let case_mission = mission.clone().edited(|m| {
            m.reference.scenario = if case.sine {
                Scenario::Sine
            } else {
                Scenario::Circle
            };
            m.plant.iz_scale *= case.iz_scale;
            m.controller.lateral_force &= case.lateral_force;
        })?;
        let mut config = SimConfig::from_mission(&case_mission)?;
        config.scenario = case.name.to_owned();
        let (rows, metrics) = run_case(&config, args.trace_every, &bar, 100 * i as u64)?;
        let case_dir = dir.join(case.name.replace([',', ' '], "_").replace("__", "_"));
        write_run(&case_dir, args, &config, &rows, &metrics, None)?;
        results.push((*case, metrics));
    }
    bar.finish_and_clear();
    let table = table2::build(mission.duration, &results);
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(
        dir.join("table2.json"),
        serde_json::to_string_pretty(&table)? + "\n",
    )?;
    let markdown = table2::markdown(&table);
    std::fs::write(dir.join("table2.md"), &markdown)?;
    Ok(markdown)
}
