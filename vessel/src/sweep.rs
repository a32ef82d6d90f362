//! Robustness campaign: seeded draws of model mismatch and weather, each simulated in
//! process (the same nodes as `vessel sim`), in parallel, reduced to a table per path and
//! sea state. The controller keeps Table I's model of CyberShip II in every draw.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use runtime::mission::Scenario;
use runtime::rng::SplitMix64;
use runtime::MissionConfig;
use serde::Serialize;
use vessel_model::environment::SeaState;
use vessel_model::DampingSet;

use crate::metrics::{ErrorMetrics, Norms};
use crate::sim::{simulate_summary, SimConfig, SimError};

/// One draw: what differs from the controller's own model, and the weather.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Draw {
    pub index: usize,
    pub scenario: Scenario,
    pub sea_state: SeaState,
    pub sea_seed: u64,
    /// Factor on the simulated vessel's mass m (+-10 %).
    pub mass_scale: f64,
    /// Factor on I_z, log-uniform in 0.5..6.
    pub iz_scale: f64,
    pub damping: DampingSet,
    /// CG position, m, 0..0.046.
    pub x_g: f64,
    /// Factor on both actuators' bandwidths, log-uniform in 0.5..2.
    pub actuator_bandwidth_scale: f64,
    pub wind_from_deg: f64,
    pub waves_from_deg: f64,
    pub current_towards_deg: f64,
}

/// What one draw did.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub draw: Draw,
    /// Every error of Table II, peak and RMS; NaN where the simulation stopped.
    pub errors: ErrorMetrics,
    pub rudder_saturated_after_start_s: f64,
    /// Time after the start that steerage first held the rudder at its share of its
    /// travel (docs/controller.md C27), s.
    pub steerage_first_after_start_s: f64,
    /// Lost the path (|y_b| beyond [`DIVERGED_M`]) or the simulation stopped.
    pub diverged: bool,
    /// Stretches of the path the vessel cannot turn in the draw's mean current
    /// (docs/controller.md C20); 0: the path is feasible.
    pub infeasible_stretches: usize,
    pub error: Option<String>,
}

impl Outcome {
    /// Cross-track error RMS, m: the campaign's first figure.
    pub fn y_b_rms(&self) -> f64 {
        self.errors.y_b.rms
    }

    /// Cross-track error peak, m.
    pub fn y_b_inf(&self) -> f64 {
        self.errors.y_b.inf
    }
}

/// Cross-track error beyond which a draw counts as divergent, m (the circle's radius).
pub const DIVERGED_M: f64 = 11.0;

/// What a campaign draws from.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub draws: usize,
    pub seed: u64,
    pub duration: f64,
    pub scenarios: Vec<Scenario>,
    pub sea_states: Vec<SeaState>,
    /// A controller overlay on Table I for every draw (`vessel sweep --config`); None:
    /// the default controller.
    pub controller_file: Option<PathBuf>,
}

impl SweepPlan {
    /// The draws, a pure function of the plan: the same seed gives the same campaign.
    pub fn draws(&self) -> Vec<Draw> {
        let mut rng = SplitMix64::new(self.seed);
        let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        (0..self.draws)
            .map(|index| Draw {
                index,
                scenario: self.scenarios[index % self.scenarios.len()],
                sea_state: self.sea_states[(index / self.scenarios.len()) % self.sea_states.len()],
                sea_seed: (uniform(0.0, 1.0) * u32::MAX as f64) as u64,
                mass_scale: uniform(0.9, 1.1),
                iz_scale: uniform(0.5f64.ln(), 6f64.ln()).exp(),
                damping: if uniform(0.0, 1.0) < 0.5 {
                    DampingSet::A
                } else {
                    DampingSet::B
                },
                x_g: uniform(0.0, 0.046),
                actuator_bandwidth_scale: uniform(0.5f64.ln(), 2f64.ln()).exp(),
                wind_from_deg: uniform(0.0, 360.0),
                waves_from_deg: uniform(0.0, 360.0),
                current_towards_deg: uniform(0.0, 360.0),
            })
            .collect()
    }
}

impl Draw {
    /// The mission of this draw: the built-in one with its path, mismatch and weather.
    /// The mass and actuator factors have no mission option; [`Draw::sim_config`] and
    /// the vessel file `vessel sweep` writes for the worst draw carry them.
    pub fn mission(
        &self,
        duration: f64,
        controller_file: Option<&Path>,
    ) -> Result<MissionConfig, runtime::mission::MissionError> {
        MissionConfig::builtin_default().edited(|m| {
            m.name = format!("sweep-draw-{}", self.index);
            m.duration = duration;
            m.controller.config_file = controller_file.map(Path::to_path_buf);
            m.reference.scenario = self.scenario;
            let p = &mut m.plant;
            (p.damping, p.iz_scale, p.x_g) = (self.damping, self.iz_scale, Some(self.x_g));
            let e = &mut m.environment;
            (e.sea_state, e.seed) = (self.sea_state, self.sea_seed);
            if self.sea_state != SeaState::Calm {
                e.wind_from_deg = Some(self.wind_from_deg);
                e.waves_from_deg = Some(self.waves_from_deg);
                e.current_towards_deg = Some(self.current_towards_deg);
            }
        })
    }

    pub fn sim_config(
        &self,
        duration: f64,
        controller_file: Option<&Path>,
    ) -> Result<SimConfig, SimError> {
        let mut config = SimConfig::from_mission(&self.mission(duration, controller_file)?)?;
        config.vessel.rigid_body.m *= self.mass_scale;
        config.vessel.shaft.omega_n *= self.actuator_bandwidth_scale;
        config.vessel.rudder.omega_n *= self.actuator_bandwidth_scale;
        config.vessel.validate()?;
        Ok(config)
    }

    fn run(&self, duration: f64, controller_file: Option<&Path>) -> Outcome {
        let infeasible_stretches = self
            .mission(duration, controller_file)
            .ok()
            .and_then(|m| m.path_feasibility().ok())
            .map_or(0, |s| s.len());
        // Only the metrics are needed: no row is kept but the first and the last.
        let result = self
            .sim_config(duration, controller_file)
            .and_then(|config| simulate_summary(&config, 100.0, u64::MAX, |_| {}));
        match result {
            Ok(summary) => {
                let m = summary.metrics;
                Outcome {
                    draw: *self,
                    errors: m.errors,
                    rudder_saturated_after_start_s: m.actuators.rudder_saturated_after_transient_s,
                    steerage_first_after_start_s: m.actuators.steerage_first_after_transient_s,
                    diverged: m.errors.y_b.inf.is_nan() || m.errors.y_b.inf > DIVERGED_M,
                    infeasible_stretches,
                    error: None,
                }
            }
            Err(e) => Outcome {
                draw: *self,
                errors: ErrorMetrics::none(),
                rudder_saturated_after_start_s: f64::NAN,
                steerage_first_after_start_s: f64::NAN,
                diverged: true,
                infeasible_stretches,
                error: Some(e.to_string()),
            },
        }
    }
}

/// Runs every draw on the threads of `pool`, calling `progress` with the count done.
pub fn run(
    plan: &SweepPlan,
    pool: &rayon::ThreadPool,
    progress: impl Fn(usize) + Sync,
) -> Vec<Outcome> {
    let done = AtomicUsize::new(0);
    pool.install(|| {
        plan.draws()
            .par_iter()
            .map(|d| {
                let outcome = d.run(plan.duration, plan.controller_file.as_deref());
                progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                outcome
            })
            .collect()
    })
}

/// p50, p95 and worst of a set of figures (NaN-free).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    pub p50: f64,
    pub p95: f64,
    pub worst: f64,
}

impl Spread {
    pub fn of(mut values: Vec<f64>) -> Option<Self> {
        values.retain(|v| v.is_finite());
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        // Nearest rank.
        let rank =
            |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
        Some(Self {
            p50: rank(0.5),
            p95: rank(0.95),
            worst: *values.last().expect("not empty"),
        })
    }
}

/// One row of the campaign's table: a path in a sea state.
#[derive(Debug, Clone, Serialize)]
pub struct Group {
    pub scenario: Scenario,
    pub sea_state: SeaState,
    pub draws: usize,
    pub diverged: usize,
    /// Draws whose path the vessel cannot turn in their mean current (C20).
    pub infeasible: usize,
    /// Of the diverged, how many were infeasible.
    pub diverged_infeasible: usize,
    /// y_b rms over the feasible draws only.
    pub y_b_rms_feasible: Option<Spread>,
    pub y_b_rms: Option<Spread>,
    pub y_b_inf: Option<Spread>,
    pub rudder_saturated_after_start_s: Option<Spread>,
    pub steerage_first_after_start_s: Option<Spread>,
    /// Each of Table II's errors over the group's draws.
    pub errors: Vec<ErrorSpread>,
}

/// One of Table II's errors over a group's draws: its RMS and its peak.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorSpread {
    /// As Table II labels it, with its unit.
    pub error: &'static str,
    pub rms: Option<Spread>,
    pub inf: Option<Spread>,
}

fn error_spreads(mine: &[&Outcome]) -> Vec<ErrorSpread> {
    let rows: Vec<_> = mine.iter().map(|o| o.errors.table_ii()).collect();
    let column = |i: usize, norm: fn(&Norms) -> f64| {
        Spread::of(rows.iter().map(|row| norm(&row[i].1)).collect())
    };
    ErrorMetrics::none()
        .table_ii()
        .iter()
        .enumerate()
        .map(|(i, &(error, _))| ErrorSpread {
            error,
            rms: column(i, |n| n.rms),
            inf: column(i, |n| n.inf),
        })
        .collect()
}

pub fn group(outcomes: &[Outcome]) -> Vec<Group> {
    let mut keys: Vec<(Scenario, SeaState)> = outcomes
        .iter()
        .map(|o| (o.draw.scenario, o.draw.sea_state))
        .collect();
    keys.sort_by_key(|(s, e)| (format!("{s:?}"), *e as u8));
    keys.dedup();
    keys.into_iter()
        .map(|(scenario, sea_state)| {
            let mine: Vec<&Outcome> = outcomes
                .iter()
                .filter(|o| o.draw.scenario == scenario && o.draw.sea_state == sea_state)
                .collect();
            let spread = |f: fn(&Outcome) -> f64| Spread::of(mine.iter().map(|o| f(o)).collect());
            Group {
                scenario,
                sea_state,
                draws: mine.len(),
                diverged: mine.iter().filter(|o| o.diverged).count(),
                infeasible: mine.iter().filter(|o| o.infeasible_stretches > 0).count(),
                diverged_infeasible: mine
                    .iter()
                    .filter(|o| o.diverged && o.infeasible_stretches > 0)
                    .count(),
                y_b_rms_feasible: Spread::of(
                    mine.iter()
                        .filter(|o| o.infeasible_stretches == 0)
                        .map(|o| o.y_b_rms())
                        .collect(),
                ),
                y_b_rms: spread(Outcome::y_b_rms),
                y_b_inf: spread(Outcome::y_b_inf),
                rudder_saturated_after_start_s: spread(|o| o.rudder_saturated_after_start_s),
                steerage_first_after_start_s: spread(|o| o.steerage_first_after_start_s),
                errors: error_spreads(&mine),
            }
        })
        .collect()
}

/// The draw with the largest cross-track RMS (a failed one first).
pub fn worst(outcomes: &[Outcome]) -> Option<&Outcome> {
    outcomes.iter().max_by(|a, b| {
        let key = |o: &Outcome| {
            if o.y_b_rms().is_finite() {
                o.y_b_rms()
            } else {
                f64::INFINITY
            }
        };
        key(a).total_cmp(&key(b))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_use_the_nearest_rank() {
        let s = Spread::of((1..=100).map(f64::from).collect()).unwrap();
        assert_eq!((s.p50, s.p95, s.worst), (50.0, 95.0, 100.0));
        assert_eq!(Spread::of(vec![f64::NAN]), None);
    }

    #[test]
    fn a_seed_gives_the_same_draws_within_their_ranges() {
        let plan = SweepPlan {
            draws: 50,
            seed: 4,
            duration: 10.0,
            scenarios: vec![Scenario::Circle, Scenario::Sine],
            sea_states: vec![SeaState::Calm, SeaState::Moderate],
            controller_file: None,
        };
        let a = plan.draws();
        assert_eq!(a, plan.draws());
        assert_ne!(
            a,
            SweepPlan {
                seed: 5,
                ..plan.clone()
            }
            .draws()
        );
        for d in &a {
            assert!((0.9..=1.1).contains(&d.mass_scale) && (0.5..=6.0).contains(&d.iz_scale));
            assert!((0.0..=0.046).contains(&d.x_g));
            assert!((0.5..=2.0).contains(&d.actuator_bandwidth_scale));
        }
        assert!(a.iter().any(|d| d.damping == DampingSet::A));
        assert!(a
            .iter()
            .any(|d| d.sea_state == SeaState::Moderate && d.scenario == Scenario::Sine));
    }
}
