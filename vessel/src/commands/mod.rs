//! The subcommands of `vessel`, one module each, and what they share.

pub mod capability;
pub mod faults;
pub mod iox2_config;
pub mod launch;
pub mod record;
pub mod report;
pub mod sim;
pub mod sweep;
pub mod tune;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use runtime::mission::{parse_enum, Scenario};
use runtime::MissionConfig;
use vessel::metrics::Metrics;

/// Without a mission and without `--duration`: the paper's runs, 2000 s (the slowest
/// loop needs about that long to settle).
pub const PAPER_DURATION_S: f64 = 2000.0;

/// The mission and its path, as `vessel sim` and `vessel capability` take them.
#[derive(Args)]
pub struct PathArgs {
    /// Mission file; without it, the built-in default mission. Every option below
    /// overrides the mission.
    pub mission: Option<PathBuf>,
    /// Trajectory: circle (R = 11 m at 0.13 m/s), sine (amplitude 12 m, wavelength
    /// 74 m), line, or path (with --path: the figure-eight and the lawnmower survey of
    /// config/paths, or your own).
    #[arg(long, value_parser = parse_enum::<Scenario>, value_name = "NAME")]
    pub scenario: Option<Scenario>,
    /// User path file (TOML with a [path] table); implies --scenario path.
    #[arg(long, value_name = "FILE")]
    pub path: Option<PathBuf>,
    /// Cruise speed along the path, m/s (default: the mission's; the paper's 0.13 m/s).
    #[arg(long, value_name = "M_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Radius of the circle, m (default: the mission's; the paper's 11 m).
    #[arg(long, value_name = "METRES", allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Mission time, s (default: the mission's; without a mission, the paper's 2000 s).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
}

impl PathArgs {
    /// The mission file (or the built-in default), not yet edited.
    pub fn base(&self) -> Result<MissionConfig> {
        Ok(MissionConfig::open(self.mission.as_deref())?)
    }

    /// The path and duration options, as edits on a mission.
    pub fn edit(&self, m: &mut MissionConfig) {
        let duration = self
            .duration
            .or(self.mission.is_none().then_some(PAPER_DURATION_S));
        if let Some(path) = &self.path {
            m.reference.scenario = Scenario::Path;
            m.reference.path_file = Some(from_cwd(path));
        } else if let Some(s) = self.scenario {
            m.reference.scenario = s;
        }
        m.reference.speed = self.speed.or(m.reference.speed);
        m.reference.radius = self.radius.or(m.reference.radius);
        m.duration = duration.unwrap_or(m.duration);
    }
}

/// A path typed on the command line is relative to the working directory, not to the
/// mission file's folder.
pub fn from_cwd(path: &Path) -> PathBuf {
    std::env::current_dir().map_or_else(|_| path.to_owned(), |cwd| cwd.join(path))
}

/// A pool of `jobs` worker threads; default: one a core.
pub fn worker_pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    // rayon reads 0 as "one a core": a user who wrote 0 meant something else.
    if jobs == Some(0) {
        bail!("--jobs must be at least 1 (leave it out for one a core)");
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the worker threads")
}

pub fn progress_bar(len: u64, message: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:40}] {pos:>3}/{len} {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(message.to_owned());
    bar
}

/// The metrics table of a run, as `vessel sim`, `launch` and `report` print it.
pub fn print_metrics(m: &Metrics) {
    let e = &m.errors;
    println!("{} ({:.0} s):", m.scenario, m.duration_s);
    println!("  error          inf        rms");
    for (name, n) in [
        ("x_b [m]", e.x_b),
        ("y_b [m]", e.y_b),
        ("psi [rad]", e.psi),
        ("psi_nom [rad]", e.psi_nom),
        ("u [m/s]", e.u),
        ("v [m/s]", e.v),
        ("r [rad/s]", e.r),
    ] {
        println!("  {name:<14} {:<11.4}{:.4}", n.inf, n.rms);
    }
    let a = &m.actuators;
    println!(
        "  steady sideslip {} deg; peak rudder {:.2} deg ({:.2} after {:.0} s); peak shaft {:.2} rad/s; rudder saturated {:.2} s ({:.2} after {:.0} s)",
        vessel::output::fixed(m.steady_sideslip_deg, 2),
        a.peak_rudder_deg,
        a.peak_rudder_after_transient_deg,
        a.transient_s,
        a.peak_shaft_speed_rad_s,
        a.rudder_saturated_s,
        a.rudder_saturated_after_transient_s,
        a.transient_s
    );
    if a.steerage_first_after_transient_s > 0.0 {
        println!(
            "  rudder held at steerage first's share of its travel, the shaft turned up for the moment: {:.1} s after {:.0} s",
            a.steerage_first_after_transient_s, a.transient_s
        );
    }
    // NaN as well: a run that lost the state entirely.
    if e.y_b.inf.is_nan() || e.y_b.inf > vessel::sweep::DIVERGED_M {
        tracing::warn!(
            "the boat lost the path: |y_b| reached {:.1} m (a sweep counts a draw past {} m \
             as diverged)",
            e.y_b.inf,
            vessel::sweep::DIVERGED_M
        );
    }
    if let Some(e) = &m.estimation {
        println!(
            "  estimate error rms: x {:.4} m, y {:.4} m, psi {:.5} rad, u {:.5} m/s, v {:.5} m/s, r {:.5} rad/s; dead reckoning {:.1} s",
            e.x_m, e.y_m, e.psi_rad, e.u_m_s, e.v_m_s, e.r_rad_s, e.dead_reckoning_s
        );
    }
}
