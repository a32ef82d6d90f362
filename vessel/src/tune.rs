//! Controller tuning (the paper's future work; docs/controller.md C22): a derivative-free
//! search (argmin's Nelder-Mead) over the loops' bandwidths, as factors on the default
//! controller's, minimising the tracking error on a set of training scenarios with a
//! price on rudder activity and saturation; judged on held-out scenarios it never saw.

use std::sync::atomic::{AtomicUsize, Ordering};

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use mnl_tlc::gains::Bandwidth;
use mnl_tlc::ControllerConfig;
use rayon::prelude::*;
use serde::Serialize;
use trajectory::TrajectoryConfig;
use vessel_model::environment::{EnvironmentConfig, SeaState};
use vessel_model::{DampingSet, VesselParams};

use crate::metrics::compute;
use crate::sim::{simulate, SimConfig};
use crate::trace::TraceRow;

/// The bandwidths searched, each as a factor on the default controller's value.
pub const KNOBS: [&str; 9] = [
    "guidance_outer.feedback.omega_n",
    "guidance_inner.feedback.omega_n[0]",
    "steering_outer.feedback.omega_n",
    "steering_inner.feedback.omega_n",
    "sideslip_feedback.lag_omega",
    "lateral_force.omega_b",
    "guidance_inner.nominal.omega_n",
    "steering_outer.nominal.omega_n",
    "steering_inner.nominal.omega_n",
];

/// Where the sideslip lag and omega_B sit in [`KNOBS`].
const LAG_KNOB: usize = 4;
const OMEGA_B_KNOB: usize = 5;

/// No knob moves further than this factor from the default, either way.
pub const MAX_FACTOR: f64 = 20.0;

fn constant(b: Bandwidth) -> f64 {
    b.at(0.0).0
}

/// The controller with `factors` (one per [`KNOBS`]) applied to `base`.
pub fn apply(base: &ControllerConfig, factors: &[f64]) -> ControllerConfig {
    let mut c = *base;
    let k = |i: usize| factors[i];
    let c1 = Bandwidth::Constant;
    let f = &mut c.guidance_outer.feedback.omega_n;
    *f = [c1(constant(f[0]) * k(0)), c1(constant(f[1]) * k(0))];
    let f = &mut c.guidance_inner.feedback.omega_n[0];
    *f = c1(constant(*f) * k(1));
    let f = &mut c.steering_outer.feedback.omega_n;
    *f = c1(constant(*f) * k(2));
    let f = &mut c.steering_inner.feedback.omega_n;
    *f = c1(constant(*f) * k(3));
    c.sideslip_feedback.lag_omega *= k(LAG_KNOB);
    c.lateral_force.omega_b *= k(OMEGA_B_KNOB);
    for w in &mut c.guidance_inner.nominal.omega_n {
        *w *= k(6);
    }
    c.steering_outer.nominal.omega_n *= k(7);
    c.steering_inner.nominal.omega_n *= k(8);
    c
}

/// The controller overlay (TOML, on Table I) that gives `c`'s searched bandwidths.
pub fn overlay(c: &ControllerConfig, note: &str) -> String {
    let w = |b: Bandwidth| constant(b);
    format!(
        "# vessel tune: {note}\n# An overlay on Table I (config/controller/table1.toml); docs/controller.md C22.\n\n\
[guidance_outer.feedback]\nomega_n = [{}, {}]\n\n\
[guidance_inner.nominal]\nomega_n = [{}, {}]\n\n\
[guidance_inner.feedback]\nomega_n = [{}, {}]\n\n\
[steering_outer.nominal]\nomega_n = {}\n\n\
[steering_outer.feedback]\nomega_n = {}\n\n\
[steering_inner.nominal]\nomega_n = {}\n\n\
[steering_inner.feedback]\nomega_n = {}\n\n\
[lateral_force]\nomega_b = {}\n\n\
[sideslip_feedback]\nlag_omega = {}\n",
        w(c.guidance_outer.feedback.omega_n[0]),
        w(c.guidance_outer.feedback.omega_n[1]),
        c.guidance_inner.nominal.omega_n[0],
        c.guidance_inner.nominal.omega_n[1],
        w(c.guidance_inner.feedback.omega_n[0]),
        w(c.guidance_inner.feedback.omega_n[1]),
        c.steering_outer.nominal.omega_n,
        w(c.steering_outer.feedback.omega_n),
        c.steering_inner.nominal.omega_n,
        w(c.steering_inner.feedback.omega_n),
        c.lateral_force.omega_b,
        c.sideslip_feedback.lag_omega,
    )
}

/// [`overlay`] on top of the overlay the search started from (`vessel tune --config`):
/// the base's fields kept (a wave filter, say), the searched bandwidths replaced.
pub fn overlay_on(
    base: Option<&str>,
    c: &ControllerConfig,
    note: &str,
) -> Result<String, Box<dyn std::error::Error>> {
    let knobs = overlay(c, note);
    let Some(base) = base else {
        return Ok(knobs);
    };
    let mut merged: toml::Value = toml::from_str(base)?;
    runtime::resolve::merge(&mut merged, toml::from_str(&knobs)?);
    Ok(format!(
        "# vessel tune: {note}\n# An overlay on Table I (config/controller/table1.toml); docs/controller.md C22.\n# The base overlay's fields, with the searched bandwidths replaced.\n\n{}",
        toml::to_string(&merged)?
    ))
}

/// One scenario the controller is trained or judged on.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub trajectory: TrajectoryConfig,
    pub vessel: VesselParams,
    pub environment: EnvironmentConfig,
    pub duration: f64,
}

impl Scenario {
    fn new(name: &str, trajectory: TrajectoryConfig, duration: f64) -> Self {
        Self {
            name: name.into(),
            trajectory,
            vessel: VesselParams::default(),
            environment: EnvironmentConfig::default(),
            duration,
        }
    }

    /// Started as `vessel sim` and a mission start it: a speed ramp of `ramp` s (C14).
    fn ramped(mut self, ramp: f64) -> Self {
        self.trajectory.ramp_duration = ramp;
        self
    }

    fn in_current(mut self, speed: f64, towards_deg: f64) -> Self {
        self.environment.current.speed = speed;
        self.environment.current.direction = towards_deg.to_radians();
        self
    }
}

/// The training set: calm water on both paths, two currents, a mismatched hull on both
/// paths, a heavy hull (I_z x4) on the circle, and a sea (so that the tuner pays for answering waves with the rudder). The
/// current along the sine slows the hull through the water to 0.09 m/s, where faster loops
/// first ring; the set-A hull's slower sway is what limits the sideslip lag (C22). The
/// sea's weather comes from the north-east: from the east, abeam of the sine, its drift
/// is more than the vessel can hold on one leg (C20), and no gains can buy that back.
pub fn training(duration: f64, start_ramp: f64) -> Vec<Scenario> {
    let (circle, sine) = (TrajectoryConfig::paper_circle, TrajectoryConfig::paper_sine);
    let mut mismatched = Scenario::new("sine, damping set A", sine(), duration);
    mismatched.vessel = VesselParams::cybership2(DampingSet::A);
    let mut mismatched_circle = Scenario::new("circle, damping set A", circle(), duration);
    mismatched_circle.vessel = VesselParams::cybership2(DampingSet::A);
    // The sweep draws I_z up to x6; without yaw inertia in training, gains whose steering
    // loops lose margin as I_z grows went unseen until held out (C22, run 7).
    let mut heavy_circle = Scenario::new("circle, calm, I_z x4", circle(), duration);
    heavy_circle.vessel.rigid_body.I_z *= 4.0;
    let mut sea = Scenario::new(
        "sine, moderate, weather from the north-east, current towards west",
        sine(),
        duration,
    );
    sea.environment = SeaState::Moderate.environment(1);
    sea.environment.wind.from = std::f64::consts::FRAC_PI_4;
    sea.environment.waves.from = std::f64::consts::FRAC_PI_4;
    sea.environment.current.direction = -std::f64::consts::FRAC_PI_2;
    vec![
        Scenario::new("circle, calm", circle(), duration),
        Scenario::new("sine, calm", sine(), duration),
        Scenario::new("circle, 0.03 m/s towards 45 deg", circle(), duration).in_current(0.03, 45.0),
        Scenario::new(
            "sine, 0.04 m/s towards 0 deg (with the path)",
            sine(),
            duration,
        )
        .in_current(0.04, 0.0),
        mismatched,
        mismatched_circle,
        heavy_circle,
        sea,
    ]
    .into_iter()
    .map(|s| s.ramped(start_ramp))
    .collect()
}

/// Held-out scenarios the tuner never sees: other mismatch, other currents, a sea state.
pub fn held_out(duration: f64, start_ramp: f64) -> Vec<Scenario> {
    let (circle, sine) = (TrajectoryConfig::paper_circle, TrajectoryConfig::paper_sine);
    let mut heavy = Scenario::new("circle, calm, I_z x6", circle(), duration);
    heavy.vessel.rigid_body.I_z *= 6.0;
    let mut sine_heavy = Scenario::new("sine, calm, I_z x5", sine(), duration);
    sine_heavy.vessel.rigid_body.I_z *= 5.0;
    let mut off_centre = Scenario::new("circle, calm, set A, x_g 0.046 m", circle(), duration);
    off_centre.vessel = VesselParams::cybership2(DampingSet::A);
    off_centre.vessel.rigid_body.x_g = 0.046;
    let mut sea = Scenario::new("sine, moderate sea state", sine(), duration);
    sea.environment = SeaState::Moderate.environment(7);
    vec![
        heavy,
        sine_heavy,
        off_centre,
        Scenario::new("circle, 0.05 m/s towards 135 deg", circle(), duration)
            .in_current(0.05, 135.0),
        Scenario::new("sine, 0.05 m/s towards 270 deg", sine(), duration).in_current(0.05, 270.0),
        sea,
    ]
    .into_iter()
    .map(|s| s.ramped(start_ramp))
    .collect()
}

/// The default start of the paper's paths (C14): the ramp every scenario flies, so the
/// tuner judges the start the vessel is given, not the step start of a bare path. Before
/// this, every tuning run (C22) trained and judged on the step start.
pub fn default_start_ramp() -> Result<f64, runtime::ConfigError> {
    runtime::MissionConfig::builtin_default().start_ramp(TrajectoryConfig::paper_circle().speed)
}

/// What a controller did on one scenario.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Score {
    pub y_b_rms: f64,
    pub y_b_inf: f64,
    pub x_b_rms: f64,
    /// RMS of the actual rudder's rate over the whole run, deg/s.
    pub rudder_rate_rms_deg_s: f64,
    /// The same after the start (100 s), where the tracking is judged, deg/s.
    pub rudder_rate_rms_after_start_deg_s: f64,
    pub rudder_saturated_after_start_s: f64,
    pub failed: bool,
}

/// The start the sea-keeping figures leave out, s (as `metrics::compute` is told).
const START_S: f64 = 100.0;

/// RMS of the actual rudder's rate over the rows from `from` s on, deg/s.
fn rudder_rate_rms(rows: &[TraceRow], from: f64) -> f64 {
    let rates: Vec<f64> = rows
        .windows(2)
        .filter(|w| w[0].t >= from)
        .map(|w| (w[1].rudder_angle - w[0].rudder_angle) / (w[1].t - w[0].t))
        .collect();
    (rates.iter().map(|r| r * r).sum::<f64>() / rates.len().max(1) as f64)
        .sqrt()
        .to_degrees()
}

pub fn score(controller: &ControllerConfig, s: &Scenario) -> Score {
    let mut config = SimConfig::with(
        &s.name,
        s.trajectory.clone(),
        *controller,
        s.vessel,
        s.duration,
    );
    config.environment = s.environment;
    match simulate(&config, |_| {}) {
        Ok(rows) => {
            let m = compute(&s.name, &rows, START_S);
            Score {
                y_b_rms: m.errors.y_b.rms,
                y_b_inf: m.errors.y_b.inf,
                x_b_rms: m.errors.x_b.rms,
                rudder_rate_rms_deg_s: rudder_rate_rms(&rows, 0.0),
                rudder_rate_rms_after_start_deg_s: rudder_rate_rms(&rows, START_S),
                rudder_saturated_after_start_s: m.actuators.rudder_saturated_after_transient_s,
                failed: m.errors.y_b.inf.is_nan() || m.errors.y_b.inf >= crate::sweep::DIVERGED_M,
            }
        }
        Err(_) => Score {
            y_b_rms: f64::NAN,
            y_b_inf: f64::NAN,
            x_b_rms: f64::NAN,
            rudder_rate_rms_deg_s: f64::NAN,
            rudder_rate_rms_after_start_deg_s: f64::NAN,
            rudder_saturated_after_start_s: f64::NAN,
            failed: true,
        },
    }
}

/// Rudder rate added to both sides of the ratio in the price and the verdict, deg/s, so
/// that a rudder near rest weighs little: after the start in calm water the default's is
/// 0.001 deg/s, and a bare ratio against that would make a few thousandths of a degree
/// per second cost more than a halved error.
const RUDDER_AT_REST_DEG_S: f64 = 0.05;

/// How much busier than the default's the rudder may be after the start before the
/// price climbs steeply: better tracking is not to be bought with rudder activity (C22).
const RUDDER_SLACK: f64 = 1.2;

/// How much busier `s`'s rudder is after the start than `reference`'s, a rudder below
/// [`RUDDER_AT_REST_DEG_S`] counting as at rest.
pub fn rudder_busier(s: &Score, reference: &Score) -> f64 {
    let rest = RUDDER_AT_REST_DEG_S;
    (s.rudder_rate_rms_after_start_deg_s + rest)
        / (reference.rudder_rate_rms_after_start_deg_s + rest)
}

/// The price of one score against the default controller's on the same scenario:
/// cross-track error, a quarter of along-track, rudder activity (a quarter over the run;
/// a quarter after the start, where the start-up no longer outweighs the waves, and
/// five times its excess beyond [`RUDDER_SLACK`]), and saturation (docs/controller.md C22).
pub fn price(s: &Score, reference: &Score, duration: f64) -> f64 {
    if s.failed {
        return 1e3;
    }
    let busier = rudder_busier(s, reference);
    s.y_b_rms / reference.y_b_rms
        + 0.25 * s.x_b_rms / reference.x_b_rms
        + 0.25 * s.rudder_rate_rms_deg_s / reference.rudder_rate_rms_deg_s
        + 0.25 * busier
        + 5.0 * (busier - RUDDER_SLACK).max(0.0)
        + 20.0 * s.rudder_saturated_after_start_s / duration
}

/// The targets for tuned gains, judged on the held-out scenarios (docs/controller.md
/// C22): each line what was asked, each scenario's figure, and how many hold; `scores`
/// pairs the default's score with the tuned one's, scenario by scenario.
pub fn verdict(scenarios: &[Scenario], scores: &[(Score, Score)]) -> Vec<String> {
    let calm = |s: &Scenario| s.environment == EnvironmentConfig::default();
    let busier = |a: &Score, b: &Score| rudder_busier(b, a);
    let pairs = || scenarios.iter().zip(scores);
    let ratio = |a: &Score, b: &Score| a.y_b_rms / b.y_b_rms;
    vec![
        tally(
            "calm water, y_b rms at least 3x lower than the default's",
            pairs()
                .filter(|(s, _)| calm(s))
                .map(|(s, (a, b))| (s, !b.failed && ratio(a, b) >= 3.0, format!("{:.2}x", ratio(a, b)))),
        ),
        tally(
            "rudder rate after the start no higher than the default's (0.05 deg/s added to both)",
            pairs().map(|(s, (a, b))| (s, !b.failed && busier(a, b) <= 1.0, format!("{:.2}x", busier(a, b)))),
        ),
        tally(
            "in a current or a sea, y_b rms at most 0.5 m and the rudder off its stop after the start",
            pairs().filter(|(s, _)| !calm(s)).map(|(s, (_, b))| {
                let holds = !b.failed && b.y_b_rms <= 0.5 && b.rudder_saturated_after_start_s == 0.0;
                let figure = format!("{:.3} m, {:.1} s", b.y_b_rms, b.rudder_saturated_after_start_s);
                (s, holds, figure)
            }),
        ),
    ]
}

/// "target: held of count (scenario figure; ...)".
fn tally<'a>(target: &str, rows: impl Iterator<Item = (&'a Scenario, bool, String)>) -> String {
    let (mut held, mut parts) = (0, Vec::new());
    for (s, holds, figure) in rows {
        held += usize::from(holds);
        parts.push(format!(
            "{} {figure}{}",
            s.name,
            if holds { "" } else { " (no)" }
        ));
    }
    format!("{target}: {held} of {} ({})", parts.len(), parts.join("; "))
}

struct Problem<'a> {
    base: ControllerConfig,
    scenarios: &'a [Scenario],
    reference: Vec<Score>,
    evaluations: AtomicUsize,
    progress: &'a (dyn Fn(usize) + Sync),
}

/// The controller at search point `p` (natural logs of the factors on `base`), or None
/// where a factor is beyond [`MAX_FACTOR`] or the controller does not validate.
pub fn controller_at(base: &ControllerConfig, p: &[f64]) -> Option<ControllerConfig> {
    if p.iter().any(|x| x.abs() > MAX_FACTOR.ln()) {
        return None;
    }
    let factors: Vec<f64> = p.iter().map(|x| x.exp()).collect();
    let controller = apply(base, &factors);
    controller.validate().is_ok().then_some(controller)
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    /// Parameters are natural logs of the factors, so the simplex moves in ratios.
    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        let Some(controller) = controller_at(&self.base, p) else {
            return Ok(1e6);
        };
        let total: f64 = self
            .scenarios
            .par_iter()
            .zip(&self.reference)
            .map(|(s, r)| price(&score(&controller, s), r, s.duration))
            .sum();
        (self.progress)(self.evaluations.fetch_add(1, Ordering::Relaxed) + 1);
        Ok(total / self.scenarios.len() as f64)
    }
}

/// The coarse stage's grid: every loop's bandwidth scaled by one factor (the loops'
/// separation in time kept), the sideslip lag by another (it is held back by the hull's
/// sway, not by the loops: docs/controller.md C22).
pub const LOOP_SCALES: [f64; 5] = [1.0, 1.5, 2.0, 3.0, 4.0];
pub const LAG_SCALES: [f64; 3] = [1.0, 1.5, 2.0];

/// The factors of one grid point: `lag` on the sideslip lag, 1 on omega_B, `k` on the rest.
pub fn grid_factors(k: f64, lag: f64) -> Vec<f64> {
    let mut factors = vec![k; KNOBS.len()];
    factors[LAG_KNOB] = lag;
    factors[OMEGA_B_KNOB] = 1.0;
    factors
}

/// The result of a search.
#[derive(Debug, Clone)]
pub struct Tuned {
    pub factors: Vec<f64>,
    pub controller: ControllerConfig,
    /// Cost of the default controller (1.75 plus its saturation term) and of the tuned one.
    pub initial_cost: f64,
    pub cost: f64,
    /// The coarse grid's best point, where Nelder-Mead started: (loop factor, lag factor, cost).
    pub start: (f64, f64, f64),
    /// Every grid point: (loop factor, lag factor, cost).
    pub grid: Vec<(f64, f64, f64)>,
    pub evaluations: usize,
}

fn ln_all(factors: &[f64]) -> Vec<f64> {
    factors.iter().map(|f| f.ln()).collect()
}

/// The coarse stage: every point of the grid priced, the cheapest first.
fn scan(problem: &Problem) -> Result<Vec<(f64, f64, f64)>, Error> {
    let mut grid = Vec::new();
    for k in LOOP_SCALES {
        for lag in LAG_SCALES {
            grid.push((k, lag, problem.cost(&ln_all(&grid_factors(k, lag)))?));
        }
    }
    Ok(grid)
}

/// The search's Nelder-Mead from `origin` (natural logs of the factors): its simplex that
/// point and each knob 1.5x.
pub fn nelder_mead_from(origin: &[f64]) -> Result<NelderMead<Vec<f64>, f64>, Error> {
    let mut simplex = vec![origin.to_vec()];
    for i in 0..origin.len() {
        let mut v = origin.to_vec();
        v[i] += 1.5f64.ln();
        simplex.push(v);
    }
    NelderMead::new(simplex).with_sd_tolerance(1e-3)
}

/// Searches in two stages: the grid of [`LOOP_SCALES`] x [`LAG_SCALES`], then at most
/// `iterations` Nelder-Mead steps from its best point (the simplex that point and each
/// knob 1.5x).
pub fn tune(
    base: &ControllerConfig,
    scenarios: &[Scenario],
    iterations: u64,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Tuned, Error> {
    let reference: Vec<Score> = scenarios.par_iter().map(|s| score(base, s)).collect();
    let problem = Problem {
        base: *base,
        scenarios,
        reference,
        evaluations: AtomicUsize::new(0),
        progress,
    };
    let initial_cost = problem.cost(&vec![0.0; KNOBS.len()])?;
    let grid = scan(&problem)?;
    let start = grid
        .iter()
        .copied()
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .unwrap_or((1.0, 1.0, initial_cost));
    let origin = ln_all(&grid_factors(start.0, start.1));
    let solver = nelder_mead_from(&origin)?;
    let result = Executor::new(problem, solver)
        .configure(|state| state.max_iters(iterations))
        .run()?;
    let state = result.state();
    let best = state.get_best_param().cloned().unwrap_or(origin);
    let factors: Vec<f64> = best.iter().map(|x| x.exp()).collect();
    Ok(Tuned {
        controller: apply(base, &factors),
        factors,
        initial_cost,
        cost: state.get_best_cost(),
        start,
        grid,
        evaluations: result
            .problem
            .problem
            .as_ref()
            .map_or(0, |p| p.evaluations.load(Ordering::Relaxed)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_puts_its_lag_factor_on_the_lag_and_leaves_omega_b() {
        assert_eq!(KNOBS[LAG_KNOB], "sideslip_feedback.lag_omega");
        assert_eq!(KNOBS[OMEGA_B_KNOB], "lateral_force.omega_b");
        let f = grid_factors(3.0, 1.5);
        let c = apply(&ControllerConfig::default(), &f);
        let d = ControllerConfig::default();
        assert_eq!(
            c.sideslip_feedback.lag_omega,
            d.sideslip_feedback.lag_omega * 1.5
        );
        assert_eq!(c.lateral_force.omega_b, d.lateral_force.omega_b);
        assert_eq!(
            c.steering_outer.nominal.omega_n,
            d.steering_outer.nominal.omega_n * 3.0
        );
    }
}
