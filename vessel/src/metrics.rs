//! Tracking metrics of a run, as in Table II: for every error its largest magnitude
//! over the whole run (start-up included) and its RMS over the whole run.

use serde::{Deserialize, Serialize};

use crate::trace::TraceRow;

/// ||e||_inf and the RMS ||e||_2 of the paper's Table II.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Norms {
    pub inf: f64,
    pub rms: f64,
}

impl Norms {
    pub fn of(values: impl Iterator<Item = f64>) -> Self {
        let mut norms = NormsSoFar::default();
        values.for_each(|v| norms.push(v));
        norms.norms()
    }
}

/// [`Norms`] of the values pushed so far.
#[derive(Debug, Clone, Copy, Default)]
struct NormsSoFar {
    inf: f64,
    sum: f64,
    n: usize,
}

impl NormsSoFar {
    fn push(&mut self, v: f64) {
        self.inf = self.inf.max(v.abs());
        self.sum += v * v;
        self.n += 1;
    }

    fn norms(&self) -> Norms {
        Norms {
            inf: self.inf,
            rms: if self.n > 0 {
                (self.sum / self.n as f64).sqrt()
            } else {
                0.0
            },
        }
    }
}

/// Errors of Table II. Position errors in the nominal body frame e_b = R(psi_nom)^T
/// (P_sen - P_com); heading, velocity and rate errors against the loop commands, as the
/// paper defines them in (33)-(36). `psi_nom` is the heading error against psi_nom,
/// reported beside it because the paper does not say which one its table uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ErrorMetrics {
    pub x_b: Norms,
    pub y_b: Norms,
    pub psi: Norms,
    pub psi_nom: Norms,
    pub u: Norms,
    pub v: Norms,
    pub r: Norms,
}

impl ErrorMetrics {
    /// Table II's six errors, labelled with their units, in the table's order.
    pub fn table_ii(&self) -> [(&'static str, Norms); 6] {
        [
            ("x_b [m]", self.x_b),
            ("y_b [m]", self.y_b),
            ("psi [rad]", self.psi),
            ("u [m/s]", self.u),
            ("v [m/s]", self.v),
            ("r [rad/s]", self.r),
        ]
    }

    /// Every error NaN: a run that stopped before it had any.
    pub fn none() -> Self {
        let nan = Norms {
            inf: f64::NAN,
            rms: f64::NAN,
        };
        Self {
            x_b: nan,
            y_b: nan,
            psi: nan,
            psi_nom: nan,
            u: nan,
            v: nan,
            r: nan,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ActuatorMetrics {
    pub peak_rudder_deg: f64,
    /// Largest rudder angle after the start-up transient, deg.
    pub peak_rudder_after_transient_deg: f64,
    pub peak_shaft_speed_rad_s: f64,
    /// Time the allocation asked for more rudder than the limit, s.
    pub rudder_saturated_s: f64,
    /// The same, after the start-up transient, s.
    pub rudder_saturated_after_transient_s: f64,
    pub shaft_saturated_s: f64,
    /// Time after the start-up transient that steerage first held the rudder at its
    /// share of its travel, the shaft turned up for the moment (docs/controller.md C27):
    /// the rudder alone had no more to give there, s.
    #[serde(default)]
    pub steerage_first_after_transient_s: f64,
    /// Length of the start-up transient excluded above, s.
    pub transient_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub scenario: String,
    pub duration_s: f64,
    pub errors: ErrorMetrics,
    /// Mean sideslip atan2(v, u) through the water over the last lap or period, deg.
    pub steady_sideslip_deg: f64,
    /// The window the steady sideslip is averaged over, s.
    pub steady_window_s: f64,
    pub actuators: ActuatorMetrics,
    /// With sensors and the observer: the estimate's error against the truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimation: Option<EstimationMetrics>,
}

/// RMS of the estimate's error against the true boat (docs/observer.md), and the time
/// the observer dead-reckoned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct EstimationMetrics {
    pub x_m: f64,
    pub y_m: f64,
    pub psi_rad: f64,
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub r_rad_s: f64,
    pub dead_reckoning_s: f64,
}

/// The estimation figures of rows that carry the truth beside the estimate: the same
/// reduction as [`MetricsSoFar::estimation`], over a slice.
pub fn estimation(rows: &[TraceRow]) -> EstimationMetrics {
    let first = rows.first().map_or(0.0, |r| r.t);
    let last = rows.last().map_or(0.0, |r| r.t);
    let mut metrics = MetricsSoFar::new(first, last, 0.0);
    rows.iter().for_each(|r| metrics.push(r));
    metrics.estimation()
}

/// Start-up transient excluded from the "after transient" actuator figures, s.
pub const TRANSIENT_S: f64 = 100.0;

/// Reduces a trace to metrics. `steady_window_s` is the length of the last lap or
/// period (or any window the caller chooses) for the steady sideslip.
pub fn compute(scenario: &str, rows: &[TraceRow], steady_window_s: f64) -> Metrics {
    let first = rows.first().map_or(0.0, |r| r.t);
    let last = rows.last().map_or(0.0, |r| r.t);
    let mut metrics = MetricsSoFar::new(first, last, steady_window_s);
    rows.iter().for_each(|r| metrics.push(r));
    metrics.metrics(scenario)
}

/// The metrics of a run one row at a time, so that a long run need not keep its rows
/// (`vessel sim` keeps only those it writes). The run's first and last times must be
/// known before: the steady sideslip is the mean over the window that ends at the last.
#[derive(Debug, Clone)]
pub struct MetricsSoFar {
    first: f64,
    last: f64,
    window: f64,
    rows: usize,
    errors: [NormsSoFar; 7],
    steady_sum: f64,
    steady_rows: usize,
    peak_rudder: f64,
    peak_rudder_after: f64,
    peak_shaft: f64,
    rudder_saturated: usize,
    rudder_saturated_after: usize,
    shaft_saturated: usize,
    steerage_first_after: usize,
    estimation: [NormsSoFar; 6],
    dead_reckoning: usize,
}

impl MetricsSoFar {
    pub fn new(first_t: f64, last_t: f64, steady_window_s: f64) -> Self {
        Self {
            first: first_t,
            last: last_t,
            window: steady_window_s.min(last_t - first_t),
            rows: 0,
            errors: Default::default(),
            steady_sum: 0.0,
            steady_rows: 0,
            peak_rudder: 0.0,
            peak_rudder_after: 0.0,
            peak_shaft: 0.0,
            rudder_saturated: 0,
            rudder_saturated_after: 0,
            shaft_saturated: 0,
            steerage_first_after: 0,
            estimation: Default::default(),
            dead_reckoning: 0,
        }
    }

    pub fn push(&mut self, r: &TraceRow) {
        self.rows += 1;
        let errors = [r.e_xb, r.e_yb, r.e_psi, r.e_psi_nom, r.e_u, r.e_v, r.e_r];
        for (norms, e) in self.errors.iter_mut().zip(errors) {
            norms.push(e);
        }
        if r.t >= self.last - self.window {
            self.steady_sum += r.sideslip();
            self.steady_rows += 1;
        }
        let after = r.t >= TRANSIENT_S;
        self.peak_rudder = self.peak_rudder.max(r.rudder_angle.abs());
        if after {
            self.peak_rudder_after = self.peak_rudder_after.max(r.rudder_angle.abs());
        }
        self.peak_shaft = self.peak_shaft.max(r.shaft_speed.abs());
        self.rudder_saturated += usize::from(r.rudder_saturated);
        self.rudder_saturated_after += usize::from(r.rudder_saturated && after);
        self.shaft_saturated += usize::from(r.shaft_saturated);
        self.steerage_first_after += usize::from(r.steerage_first && after);
        let estimation = [
            r.est_err_x,
            r.est_err_y,
            r.est_err_psi,
            r.est_err_u,
            r.est_err_v,
            r.est_err_r,
        ];
        for (norms, e) in self.estimation.iter_mut().zip(estimation) {
            norms.push(e);
        }
        self.dead_reckoning += usize::from(r.dead_reckoning);
    }

    /// The time a row stands for: the run's length over its rows.
    fn row_time(&self) -> f64 {
        match self.rows {
            0 | 1 => 0.0,
            n => (self.last - self.first) / (n - 1) as f64,
        }
    }

    pub fn metrics(&self, scenario: &str) -> Metrics {
        let [x_b, y_b, psi, psi_nom, u, v, r] = self.errors.map(|n| n.norms());
        let dt = self.row_time();
        let steady_sideslip = self.steady_sum / self.steady_rows.max(1) as f64;
        Metrics {
            scenario: scenario.to_owned(),
            duration_s: self.last - self.first,
            errors: ErrorMetrics {
                x_b,
                y_b,
                psi,
                psi_nom,
                u,
                v,
                r,
            },
            steady_sideslip_deg: steady_sideslip.to_degrees(),
            steady_window_s: self.window,
            actuators: ActuatorMetrics {
                peak_rudder_deg: self.peak_rudder.to_degrees(),
                peak_rudder_after_transient_deg: self.peak_rudder_after.to_degrees(),
                peak_shaft_speed_rad_s: self.peak_shaft,
                rudder_saturated_s: self.rudder_saturated as f64 * dt,
                rudder_saturated_after_transient_s: self.rudder_saturated_after as f64 * dt,
                shaft_saturated_s: self.shaft_saturated as f64 * dt,
                steerage_first_after_transient_s: self.steerage_first_after as f64 * dt,
                transient_s: TRANSIENT_S,
            },
            estimation: None,
        }
    }

    /// The estimation figures, for rows that carry the truth beside the estimate.
    pub fn estimation(&self) -> EstimationMetrics {
        let [x, y, psi, u, v, r] = self.estimation.map(|n| n.norms().rms);
        EstimationMetrics {
            x_m: x,
            y_m: y,
            psi_rad: psi,
            u_m_s: u,
            v_m_s: v,
            r_rad_s: r,
            dead_reckoning_s: self.dead_reckoning as f64 * self.row_time(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norms_are_max_abs_and_rms() {
        let n = Norms::of([3.0, -4.0, 0.0, 0.0].into_iter());
        assert_eq!(n.inf, 4.0);
        assert!((n.rms - (25.0f64 / 4.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn steerage_first_is_timed_after_the_transient_only() {
        // 300 s in rows of 1 s: steerage first from 50 to 149 s, and from 250 s on.
        let mut so_far = MetricsSoFar::new(0.0, 299.0, 10.0);
        for k in 0..300 {
            let t = k as f64;
            so_far.push(&TraceRow {
                t,
                steerage_first: (50.0..150.0).contains(&t) || t >= 250.0,
                ..Default::default()
            });
        }
        let a = so_far.metrics("test").actuators;
        // 100..149 and 250..299: 50 rows each, of 1 s.
        assert_eq!(a.steerage_first_after_transient_s, 100.0);
        assert_eq!(a.rudder_saturated_after_transient_s, 0.0);
    }
}
