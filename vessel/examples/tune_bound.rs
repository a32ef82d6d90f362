//! How far the tuner's nine bandwidths can take each calm held-out scenario of `vessel
//! tune` when tuned on that scenario itself: an upper bound on what tuning can buy there,
//! not a tuning (the gains see the scenario they are judged on). The price is the
//! verdict's own terms: y_b rms against the default's, with a steep charge for a rudder
//! busier after the start than the default's and for saturation after the start
//! (docs/controller.md C22). The same coarse grid, then Nelder-Mead, as `vessel tune`.
//!
//! `cargo run --release -p vessel --example tune_bound [ITERATIONS [ONLY]]`: ONLY (0, 1, 2
//! or 3 for the three together) runs one of the four searches.

use argmin::core::{CostFunction, Error, Executor, State};
use mnl_tlc::ControllerConfig;
use rayon::prelude::*;
use vessel::tune::{self, Scenario, Score, KNOBS};

/// The sideslip lag's factors on the grid: slower as well as faster than the default's,
/// since the lag is what a mismatched hull's sway limits.
const LAG_SCALES: [f64; 5] = [0.5, 0.75, 1.0, 1.5, 2.0];

/// How many of the grid's best points Nelder-Mead starts from.
const STARTS: usize = 3;

#[derive(Clone)]
struct Bound<'a> {
    base: ControllerConfig,
    scenarios: &'a [Scenario],
    reference: Vec<Score>,
}

impl Bound<'_> {
    fn price(&self, s: &Score, reference: &Score, duration: f64) -> f64 {
        if s.failed {
            return 1e3;
        }
        let busier = tune::rudder_busier(s, reference);
        s.y_b_rms / reference.y_b_rms
            + 10.0 * (busier - 1.0).max(0.0)
            + 20.0 * s.rudder_saturated_after_start_s / duration
    }

    fn scores(&self, controller: &ControllerConfig) -> Vec<Score> {
        self.scenarios
            .par_iter()
            .map(|s| tune::score(controller, s))
            .collect()
    }
}

impl CostFunction for Bound<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        let Some(controller) = tune::controller_at(&self.base, p) else {
            return Ok(1e6);
        };
        let scores = self.scores(&controller);
        let total: f64 = scores
            .iter()
            .zip(&self.reference)
            .zip(self.scenarios)
            .map(|((s, r), sc)| self.price(s, r, sc.duration))
            .sum();
        Ok(total / self.scenarios.len() as f64)
    }
}

/// Nelder-Mead from each of the grid's [`STARTS`] best points (a local search, so from
/// more than one); returns the factors with the lowest price found.
fn search(bound: &Bound, iterations: u64) -> Result<Vec<f64>, Error> {
    let mut grid = Vec::new();
    for k in tune::LOOP_SCALES {
        for lag in LAG_SCALES {
            let p: Vec<f64> = tune::grid_factors(k, lag).iter().map(|f| f.ln()).collect();
            grid.push((bound.cost(&p)?, p));
        }
    }
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = (f64::INFINITY, Vec::new());
    for (_, origin) in grid.into_iter().take(STARTS) {
        let (cost, p) = nelder_mead(bound, origin, iterations)?;
        if cost < best.0 {
            best = (cost, p);
        }
    }
    Ok(best.1.iter().map(|x| x.exp()).collect())
}

/// Nelder-Mead from `origin`, its simplex that point and each knob 1.5x, as `vessel tune`.
fn nelder_mead(bound: &Bound, origin: Vec<f64>, iterations: u64) -> Result<(f64, Vec<f64>), Error> {
    let solver = tune::nelder_mead_from(&origin)?;
    let result = Executor::new(bound.clone(), solver)
        .configure(|state| state.max_iters(iterations))
        .run()?;
    let state = result.state();
    let p = state.get_best_param().cloned().unwrap_or(origin);
    Ok((state.get_best_cost(), p))
}

fn report(label: &str, bound: &Bound, factors: &[f64]) {
    println!("\n{label}: factors {factors:.2?} on {KNOBS:?}");
    for ((s, r), sc) in bound
        .scores(&tune::apply(&bound.base, factors))
        .iter()
        .zip(&bound.reference)
        .zip(bound.scenarios)
    {
        println!(
            "  {:<34} y_b rms {:.4} -> {:.4} m ({:.2}x), rudder after 100 s {:.4} -> {:.4} deg/s (busier {:.2}), saturated after 100 s {:.1} s",
            sc.name,
            r.y_b_rms,
            s.y_b_rms,
            r.y_b_rms / s.y_b_rms,
            r.rudder_rate_rms_after_start_deg_s,
            s.rudder_rate_rms_after_start_deg_s,
            tune::rudder_busier(s, r),
            s.rudder_saturated_after_start_s,
        );
    }
}

fn main() -> Result<(), Error> {
    let iterations = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(150);
    let ramp = tune::default_start_ramp()?;
    let calm: Vec<Scenario> = tune::held_out(2000.0, ramp).into_iter().take(3).collect();
    let base = ControllerConfig::default();
    let mut sets: Vec<(String, Vec<Scenario>)> = calm
        .iter()
        .map(|s| (format!("tuned on '{}' alone", s.name), vec![s.clone()]))
        .collect();
    sets.push(("tuned on the three together".into(), calm.clone()));
    let only: Option<usize> = std::env::args().nth(2).and_then(|a| a.parse().ok());
    for (i, (label, scenarios)) in sets.iter().enumerate() {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let reference = scenarios
            .par_iter()
            .map(|s| tune::score(&base, s))
            .collect();
        let bound = Bound {
            base,
            scenarios,
            reference,
        };
        let factors = search(&bound, iterations)?;
        report(label, &bound, &factors);
    }
    Ok(())
}
