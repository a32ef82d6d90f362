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
        let (mut inf, mut sum, mut n) = (0.0f64, 0.0, 0usize);
        for v in values {
            inf = inf.max(v.abs());
            sum += v * v;
            n += 1;
        }
        Self {
            inf,
            rms: if n > 0 { (sum / n as f64).sqrt() } else { 0.0 },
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
    /// Length of the start-up transient excluded above, s.
    pub transient_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub scenario: String,
    pub duration_s: f64,
    pub errors: ErrorMetrics,
    /// Mean sideslip atan2(v, u) over the last lap or period, deg.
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

/// The estimation figures of rows that carry the truth beside the estimate.
pub fn estimation(rows: &[TraceRow]) -> EstimationMetrics {
    let rms = |f: fn(&TraceRow) -> f64| Norms::of(rows.iter().map(f)).rms;
    let dt = match rows {
        [a, b, ..] => b.t - a.t,
        _ => 0.0,
    };
    EstimationMetrics {
        x_m: rms(|r| r.est_err_x),
        y_m: rms(|r| r.est_err_y),
        psi_rad: rms(|r| r.est_err_psi),
        u_m_s: rms(|r| r.est_err_u),
        v_m_s: rms(|r| r.est_err_v),
        r_rad_s: rms(|r| r.est_err_r),
        dead_reckoning_s: rows.iter().filter(|r| r.dead_reckoning).count() as f64 * dt,
    }
}

/// Start-up transient excluded from the "after transient" actuator figures, s.
pub const TRANSIENT_S: f64 = 100.0;

/// Reduces a trace to metrics. `steady_window_s` is the length of the last lap or
/// period (or any window the caller chooses) for the steady sideslip.
pub fn compute(scenario: &str, rows: &[TraceRow], steady_window_s: f64) -> Metrics {
    let duration = rows.last().map_or(0.0, |r| r.t) - rows.first().map_or(0.0, |r| r.t);
    let dt = if rows.len() > 1 {
        duration / (rows.len() - 1) as f64
    } else {
        0.0
    };
    let errors = ErrorMetrics {
        x_b: Norms::of(rows.iter().map(|r| r.e_xb)),
        y_b: Norms::of(rows.iter().map(|r| r.e_yb)),
        psi: Norms::of(rows.iter().map(|r| r.e_psi)),
        psi_nom: Norms::of(rows.iter().map(|r| r.e_psi_nom)),
        u: Norms::of(rows.iter().map(|r| r.e_u)),
        v: Norms::of(rows.iter().map(|r| r.e_v)),
        r: Norms::of(rows.iter().map(|r| r.e_r)),
    };
    let t_end = rows.last().map_or(0.0, |r| r.t);
    let window = steady_window_s.min(duration);
    let steady: Vec<f64> = rows
        .iter()
        .filter(|r| r.t >= t_end - window)
        .map(|r| r.sideslip())
        .collect();
    let steady_sideslip = steady.iter().sum::<f64>() / steady.len().max(1) as f64;
    let after = |r: &&TraceRow| r.t >= TRANSIENT_S;
    let actuators = ActuatorMetrics {
        peak_rudder_deg: rows
            .iter()
            .map(|r| r.rudder_angle.abs())
            .fold(0.0, f64::max)
            .to_degrees(),
        peak_rudder_after_transient_deg: rows
            .iter()
            .filter(after)
            .map(|r| r.rudder_angle.abs())
            .fold(0.0, f64::max)
            .to_degrees(),
        peak_shaft_speed_rad_s: rows.iter().map(|r| r.shaft_speed.abs()).fold(0.0, f64::max),
        rudder_saturated_s: rows.iter().filter(|r| r.rudder_saturated).count() as f64 * dt,
        rudder_saturated_after_transient_s: rows
            .iter()
            .filter(after)
            .filter(|r| r.rudder_saturated)
            .count() as f64
            * dt,
        shaft_saturated_s: rows.iter().filter(|r| r.shaft_saturated).count() as f64 * dt,
        transient_s: TRANSIENT_S,
    };
    Metrics {
        scenario: scenario.to_owned(),
        duration_s: duration,
        errors,
        steady_sideslip_deg: steady_sideslip.to_degrees(),
        steady_window_s: window,
        actuators,
        estimation: None,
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
}
