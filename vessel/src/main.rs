//! `vessel`: the user's front door.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use tracing::{info, warn};

use controller_proc::ControllerConfig;
use plant_proc::{DampingSet, VesselParams};
use reference_proc::TrajectoryConfig;
use vessel::metrics::{self, Metrics};
use vessel::sim::{simulate, SimConfig};
use vessel::{output, scenario, table2};

#[derive(Parser)]
#[command(
    name = "vessel",
    version,
    about = "Trajectory tracking for an under-actuated surface vessel (CyberShip II, MNL-TLC)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run reference, controller and vessel in one process (no IPC), deterministically,
    /// and write trace.csv, metrics.json and plots.
    Sim(SimArgs),
    /// Start the process set (reference, controller, plant, and a recorder) on a mission,
    /// supervise it, and print the tracking metrics of the recording.
    Launch(LaunchArgs),
    /// Judge a recorded run (MCAP) as `vessel sim` judges its own: metrics.json and plots.
    Report(ReportArgs),
    /// Record a running set (started by systemd, say) to MCAP until SIGINT or SIGTERM.
    Record(RecordArgs),
    /// Kill campaign: run a mission in realtime and kill (SIGKILL) or hang (SIGSTOP) its
    /// processes at seeded random moments; report what every fault did.
    Faults(FaultsArgs),
}

#[derive(Args)]
struct FaultsArgs {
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
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// Write the whole campaign (plan, every fault, summary, verdict) as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Recording path (default: out/faults/run.mcap).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
}

#[derive(Args)]
struct RecordArgs {
    /// Mission file of the running set (for its namespace and steady window).
    #[arg(long, value_name = "FILE")]
    mission: Option<PathBuf>,
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// Folder for the recording; the file is named after the mission and the start time.
    #[arg(long, value_name = "DIR", default_value = "out/records")]
    out: PathBuf,
}

#[derive(Args)]
struct LaunchArgs {
    /// Mission file (see config/missions/); without it, the built-in default mission:
    /// the paper's circle, 300 s, lockstep.
    mission: Option<PathBuf>,
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// lockstep or realtime (overrides the mission's).
    #[arg(long, value_name = "MODE", value_parser = ["lockstep", "realtime"])]
    mode: Option<String>,
    /// Mission seconds per wall second in realtime (overrides the mission's).
    #[arg(long, value_name = "X")]
    time_scale: Option<f64>,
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
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
}

#[derive(Args)]
struct ReportArgs {
    /// Recorded run.
    recording: PathBuf,
    /// Output folder (default: the recording's folder).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum ScenarioArg {
    /// The paper's circle: R = 11 m at 0.13 m/s.
    Circle,
    /// The paper's sine: amplitude 12 m, wavelength 74 m, 0.13 m/s along the path.
    Sine,
    /// A straight line northwards at 0.13 m/s.
    Line,
    /// A user path from a TOML file (--path).
    Path,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum DampingArg {
    /// Skjetne, Smogeli, Fossen (2004).
    A,
    /// The widely used variant (default; gives the paper's 11 deg sideslip).
    B,
}

#[derive(Args)]
struct SimArgs {
    /// Trajectory to track.
    #[arg(long, value_enum, default_value_t = ScenarioArg::Circle)]
    scenario: ScenarioArg,
    /// User path file (TOML with a [path] table); implies --scenario path.
    #[arg(long, value_name = "FILE")]
    path: Option<PathBuf>,
    /// Simulated time, s. The slowest loop needs about 2000 s to settle.
    #[arg(long, default_value_t = 2000.0, value_name = "SECONDS")]
    duration: f64,
    /// Factor on the simulated vessel's I_z; the controller keeps its own model.
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    iz_scale: f64,
    /// Damping set of the simulated vessel; the controller keeps its own model.
    #[arg(long, value_enum, default_value_t = DampingArg::B)]
    damping: DampingArg,
    /// CG position x_g of the simulated vessel, m (the paper: 0; measured: 0.046).
    #[arg(long, default_value_t = 0.0, value_name = "METRES")]
    x_g: f64,
    /// Add the |delta| delta lift and delta^2 drag terms to the simulated rudder.
    #[arg(long)]
    quadratic_rudder: bool,
    /// Constant ocean current on the simulated vessel: speed m/s and the direction it
    /// flows towards, deg from north.
    #[arg(long, value_name = "SPEED,DIR_DEG", value_parser = parse_current)]
    current: Option<(f64, f64)>,
    /// Switch off steps 1-5 of the lateral-force generation (beta_nom = 0).
    #[arg(long)]
    no_lateral_force: bool,
    /// Nominal controller alone, feedback off (the tuning study of Figs. 6-7).
    #[arg(long)]
    open_loop: bool,
    /// Controller configuration TOML (default: Table I, config/controller/table1.toml).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Duration of the C2 speed ramp from rest, s (0: full speed from t = 0, as the paper).
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    ramp: f64,
    /// Largest RK4 step of the plant, s; it sub-steps each controller period.
    #[arg(long, default_value_t = 0.01, value_name = "SECONDS")]
    plant_step: f64,
    /// Write every N-th controller step to trace.csv (metrics always use every step).
    #[arg(long, default_value_t = 10, value_name = "N")]
    trace_every: usize,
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

fn parse_current(text: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 2 {
        return Err("expected SPEED,DIR_DEG, e.g. 0.05,90".into());
    }
    let speed: f64 = parts[0]
        .trim()
        .parse()
        .map_err(|_| format!("bad speed `{}`", parts[0]))?;
    let dir: f64 = parts[1]
        .trim()
        .parse()
        .map_err(|_| format!("bad direction `{}`", parts[1]))?;
    if !(speed.is_finite() && speed >= 0.0 && dir.is_finite()) {
        return Err("current speed must be >= 0 m/s and the direction finite".into());
    }
    Ok((speed, dir))
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim(args) => run_sim(args),
        Command::Launch(args) => run_launch(args),
        Command::Report(args) => run_report(args).map(|_| ()),
        Command::Record(args) => run_record(args),
        Command::Faults(args) => run_faults(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn load_controller(args: &SimArgs) -> Result<ControllerConfig> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read controller config {}", path.display()))?;
            ControllerConfig::from_toml(&text).with_context(|| format!("in {}", path.display()))?
        }
        None => ControllerConfig::default(),
    };
    if args.no_lateral_force {
        config.lateral_force.enabled = false;
    }
    if args.open_loop {
        config.feedback_enabled = false;
    }
    Ok(config)
}

fn plant(args: &SimArgs, iz_scale: f64) -> Result<VesselParams> {
    if !(iz_scale.is_finite() && iz_scale > 0.0) {
        bail!("--iz-scale must be a positive number, got {iz_scale}");
    }
    let mut vessel = VesselParams::cybership2(match args.damping {
        DampingArg::A => DampingSet::A,
        DampingArg::B => DampingSet::B,
    });
    vessel.rigid_body.I_z *= iz_scale;
    vessel.rigid_body.x_g = args.x_g;
    vessel.propeller_rudder.quadratic_rudder_terms = args.quadratic_rudder;
    if let Some((speed, dir_deg)) = args.current {
        vessel.current.speed = speed;
        vessel.current.direction = dir_deg.to_radians();
    }
    vessel.validate().context("simulated vessel")?;
    Ok(vessel)
}

fn trajectory(args: &SimArgs, scenario: ScenarioArg) -> Result<TrajectoryConfig> {
    let mut config = match scenario {
        ScenarioArg::Circle => TrajectoryConfig::paper_circle(),
        ScenarioArg::Sine => TrajectoryConfig::paper_sine(),
        ScenarioArg::Line => TrajectoryConfig::line(),
        ScenarioArg::Path => {
            let Some(path) = &args.path else {
                bail!("--scenario path needs --path FILE");
            };
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read path file {}", path.display()))?;
            TrajectoryConfig::from_path_toml(&text)
                .with_context(|| format!("in {}", path.display()))?
        }
    };
    if args.ramp != 0.0 || scenario != ScenarioArg::Path {
        config.ramp_duration = args.ramp;
    }
    Ok(config)
}

fn progress_bar(len: u64, message: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:40}] {pos:>3}/{len} {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(message.to_owned());
    bar
}

fn run_case(
    config: &SimConfig,
    bar: &ProgressBar,
    offset: u64,
) -> Result<(Vec<vessel::trace::TraceRow>, Metrics)> {
    let rows = simulate(config, |fraction| {
        bar.set_position(offset + (fraction * 100.0) as u64)
    })
    .with_context(|| format!("simulating {}", config.scenario))?;
    let window = scenario::steady_window(&config.trajectory, config.duration);
    let metrics = metrics::compute(&config.scenario, &rows, window);
    Ok((rows, metrics))
}

fn write_run(
    dir: &Path,
    args: &SimArgs,
    config: &SimConfig,
    rows: &[vessel::trace::TraceRow],
    metrics: &Metrics,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    output::write_trace(dir, rows, args.trace_every)?;
    output::write_metrics(dir, metrics)?;
    if !args.no_plots {
        let limits = (config.vessel.shaft.limit, config.vessel.rudder.limit);
        for failure in output::write_plots(dir, &config.scenario, rows, limits.0, limits.1) {
            warn!("plot not written: {failure}");
        }
    }
    Ok(())
}

fn print_metrics(m: &Metrics) {
    let e = &m.errors;
    println!("{} ({:.0} s):", m.scenario, m.duration_s);
    println!("  error        inf        rms");
    for (name, n) in [
        ("x_b [m]", e.x_b),
        ("y_b [m]", e.y_b),
        ("psi [rad]", e.psi),
        ("psi_nom [rad]", e.psi_nom),
        ("u [m/s]", e.u),
        ("v [m/s]", e.v),
        ("r [rad/s]", e.r),
    ] {
        println!("  {name:<13}{:<11.4}{:.4}", n.inf, n.rms);
    }
    let a = &m.actuators;
    println!(
        "  steady sideslip {:.2} deg; peak rudder {:.2} deg ({:.2} after {:.0} s); peak shaft {:.2} rad/s; rudder saturated {:.2} s ({:.2} after {:.0} s)",
        m.steady_sideslip_deg,
        a.peak_rudder_deg,
        a.peak_rudder_after_transient_deg,
        a.transient_s,
        a.peak_shaft_speed_rad_s,
        a.rudder_saturated_s,
        a.rudder_saturated_after_transient_s,
        a.transient_s
    );
}

fn run_sim(args: SimArgs) -> Result<()> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            args.duration
        );
    }
    if !(args.plant_step.is_finite() && args.plant_step > 0.0) {
        bail!(
            "--plant-step must be a positive number of seconds, got {}",
            args.plant_step
        );
    }
    if args.table2 {
        return run_table2(&args);
    }
    let scenario = if args.path.is_some() {
        ScenarioArg::Path
    } else {
        args.scenario
    };
    let name = format!("{scenario:?}").to_lowercase();
    let config = SimConfig {
        scenario: name.clone(),
        trajectory: trajectory(&args, scenario)?,
        controller: load_controller(&args)?,
        vessel: plant(&args, args.iz_scale)?,
        duration: args.duration,
        plant_step: args.plant_step,
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let bar = progress_bar(100, &format!("simulating {name}"));
    let started = std::time::Instant::now();
    let (rows, metrics) = run_case(&config, &bar, 0)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    write_run(&dir, &args, &config, &rows, &metrics)?;
    print_metrics(&metrics);
    info!(
        "{:.0} simulated seconds in {:.2} s wall; results in {}",
        args.duration,
        wall,
        dir.display()
    );
    Ok(())
}

fn run_table2(args: &SimArgs) -> Result<()> {
    let controller = load_controller(args)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/table2"));
    let bar = progress_bar(100 * table2::CASES.len() as u64, "Table II");
    let mut results = Vec::new();
    for (i, case) in table2::CASES.iter().enumerate() {
        bar.set_message(case.name.to_owned());
        let mut controller = controller;
        controller.lateral_force.enabled = controller.lateral_force.enabled && case.lateral_force;
        let scenario = if case.sine {
            ScenarioArg::Sine
        } else {
            ScenarioArg::Circle
        };
        let config = SimConfig {
            scenario: case.name.to_owned(),
            trajectory: trajectory(args, scenario)?,
            controller,
            vessel: plant(args, args.iz_scale * case.iz_scale)?,
            duration: args.duration,
            plant_step: args.plant_step,
        };
        let (rows, metrics) = run_case(&config, &bar, 100 * i as u64)?;
        let case_dir = dir.join(case.name.replace([',', ' '], "_").replace("__", "_"));
        write_run(&case_dir, args, &config, &rows, &metrics)?;
        results.push((*case, metrics));
    }
    bar.finish_and_clear();
    let table = table2::build(args.duration, &results);
    let markdown = table2::markdown(&table);
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("table2.md"), &markdown)?;
    std::fs::write(
        dir.join("table2.json"),
        serde_json::to_string_pretty(&table)? + "\n",
    )?;
    println!("{markdown}");
    info!(
        "Table II and every case's trace and plots in {}",
        dir.display()
    );
    Ok(())
}

/// Metrics and plots of a recording, written to `dir`.
fn judge_recording(recording: &Path, dir: &Path, plots: bool) -> Result<Metrics> {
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
    let metrics = metrics::compute(&name, &run.rows, window);
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    output::write_metrics(dir, &metrics)?;
    output::write_trace(dir, &run.rows, 10)?;
    if plots {
        let (shaft, rudder) = (
            services::SHAFT_SPEED_LIMIT_RAD_S,
            services::RUDDER_ANGLE_LIMIT_RAD,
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

fn run_report(args: ReportArgs) -> Result<Metrics> {
    let dir = args
        .out
        .clone()
        .or_else(|| args.recording.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    let metrics = judge_recording(&args.recording, &dir, !args.no_plots)?;
    print_metrics(&metrics);
    info!("metrics and plots in {}", dir.display());
    Ok(metrics)
}

fn run_launch(args: LaunchArgs) -> Result<()> {
    let shutdown = services::shutdown::Shutdown::install().context("installing signal handlers")?;
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: args.mode.as_deref().map(|m| match m {
            "realtime" => services::Mode::Realtime,
            _ => services::Mode::Lockstep,
        }),
        time_scale: args.time_scale,
        duration: None,
        max_restarts: None,
        bin_dir: args.bin_dir.clone(),
        record: args.record.clone(),
        verbose_children: args.verbose,
        faults: Vec::new(),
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

fn run_record(args: RecordArgs) -> Result<()> {
    let shutdown = services::shutdown::Shutdown::install().context("installing signal handlers")?;
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: None,
        time_scale: None,
        duration: None,
        max_restarts: None,
        bin_dir: None,
        record: None,
        verbose_children: false,
        faults: Vec::new(),
    };
    let mission = vessel::launch::load_mission(&options)?;
    let names = services::ServiceNames::new(&mission.namespace)?;
    let info = vessel::recorder::MissionInfo::of(&mission)?;
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let path = args.out.join(format!("{}-{stamp}.mcap", mission.name));
    let recorder = vessel::recorder::Recorder::start(&names, &path, &info)?;
    info!(
        "recording namespace `{}` to {} until SIGINT or SIGTERM",
        mission.namespace,
        path.display()
    );
    while !shutdown.requested() {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let summary = recorder.finish()?;
    for (topic, n) in &summary.messages {
        println!("recorded {n} samples on {topic}");
    }
    Ok(())
}

fn run_faults(args: FaultsArgs) -> Result<()> {
    if !(0.0..=1.0).contains(&args.hang_fraction) {
        bail!(
            "--hang-fraction must be in [0, 1], got {}",
            args.hang_fraction
        );
    }
    if !(args.spacing.is_finite() && args.spacing >= 10.0) {
        bail!(
            "--spacing must be at least 10 s of mission time, got {}",
            args.spacing
        );
    }
    let shutdown = services::shutdown::Shutdown::install().context("installing signal handlers")?;
    let plan = vessel::faults::CampaignPlan {
        faults: args.kills,
        seed: args.seed,
        warmup: args.warmup,
        spacing: args.spacing,
        hang_fraction: args.hang_fraction,
        max_hang_wall_s: 3.0,
    };
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: Some(services::Mode::Realtime),
        time_scale: Some(args.time_scale),
        duration: None,
        max_restarts: None,
        bin_dir: None,
        record: Some(
            args.record
                .clone()
                .unwrap_or_else(|| PathBuf::from("out/faults/run.mcap")),
        ),
        verbose_children: false,
        faults: Vec::new(),
    };
    info!(
        "kill campaign: {} faults, seed {}, {:.0} s of mission at x{} (about {:.0} s wall)",
        plan.faults,
        plan.seed,
        plan.duration(),
        args.time_scale,
        plan.duration() / args.time_scale
    );
    let report = vessel::faults::run_campaign(&options, plan, None, &shutdown)?;
    println!("fault  process          kind           at [s]  down [s]  failsafe [s]  recovery [s]  bound [m]  max |y_b| [m]  x_b then [m]  lost");
    for (i, r) in report.results.iter().enumerate() {
        let kind = match r.kind {
            vessel::launch::FaultKind::Kill => "kill".to_owned(),
            vessel::launch::FaultKind::Stop { wall_s } => {
                format!(
                    "hang {wall_s:.1}s{}",
                    if r.hang_detected { "*" } else { "" }
                )
            }
        };
        let opt = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.3}"));
        println!(
            "{:>5}  {:<16} {:<12} {:>8.1} {:>9.2} {:>13} {:>13} {:>10.3} {:>14.3} {:>13} {:>5}",
            i + 1,
            r.process,
            kind,
            r.injected_at,
            r.downtime_s,
            opt(r.time_to_failsafe_s),
            opt(r.recovery_s),
            r.recovery_bound_m,
            r.max_cross_track_m,
            opt(r.along_track_at_recovery_m),
            r.samples_lost
        );
    }
    println!("(* hang detected by the launcher and ended with a restart)");
    println!(
        "\nno-fault band (vessel sim of the same mission after the warm-up, + 0.1 m): |y_b| <= {:.3} m judges recovery (|x_b| <= {:.3} m for reference), or the boat's own |y_b| in the 5 s before the fault + 0.1 m where that is larger (the bound column); failsafe bound {:.3} s (watchdog timeout + one plant period)",
        report.band.y_b, report.band.x_b, report.failsafe_bound_s
    );
    println!("process          kills  hangs (detected)  recovered  worst down [s]  worst failsafe [s]  worst recovery [s]  worst |y_b| [m]  lost");
    for s in &report.summary {
        println!(
            "{:<16} {:>5}  {:>5} ({:>3})       {:>9}  {:>14.2}  {:>18}  {:>18.2}  {:>15.3}  {:>4}",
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
            s.samples_lost
        );
    }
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
