//! Time-varying PI gains (47)-(48) from a damping ratio and a bandwidth schedule.

use serde::{Deserialize, Serialize};

/// A loop's closed-loop bandwidth w_n(t), rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Bandwidth {
    /// Constant w_n, as in Table I.
    Constant(f64),
    /// w_n moving from `from` to `to` over `duration` s with a smoothstep, e.g. a gentle
    /// loop at start-up that tightens once the transient is over.
    Ramp { from: f64, to: f64, duration: f64 },
}

impl Bandwidth {
    /// w_n(t) and dw_n/dt.
    pub fn at(&self, t: f64) -> (f64, f64) {
        match *self {
            Bandwidth::Constant(w) => (w, 0.0),
            Bandwidth::Ramp { from, to, duration } => {
                if t <= 0.0 || duration <= 0.0 || t >= duration {
                    return (if t >= duration { to } else { from }, 0.0);
                }
                let q = t / duration;
                let h = q * q * (3.0 - 2.0 * q);
                let dh = 6.0 * q * (1.0 - q) / duration;
                (from + (to - from) * h, (to - from) * dh)
            }
        }
    }

    pub fn is_valid(&self) -> bool {
        match *self {
            Bandwidth::Constant(w) => w.is_finite() && w > 0.0,
            Bandwidth::Ramp { from, to, duration } => {
                from.is_finite()
                    && from > 0.0
                    && to.is_finite()
                    && to > 0.0
                    && duration.is_finite()
                    && duration >= 0.0
            }
        }
    }

    /// The largest w_n it takes.
    pub fn peak(&self) -> f64 {
        match *self {
            Bandwidth::Constant(w) => w,
            Bandwidth::Ramp { from, to, .. } => from.max(to),
        }
    }
}

/// Proportional and integral coefficients of one PI channel:
/// a_1 = 2 zeta w_n (47), a_2 = w_n^2 - wdot_n / w_n (48).
pub fn pi_coefficients(zeta: f64, omega_n: f64, omega_n_dot: f64) -> (f64, f64) {
    (
        2.0 * zeta * omega_n,
        omega_n * omega_n - omega_n_dot / omega_n,
    )
}

/// Coefficients of a Type-II channel (docs/controller.md C21), the PI law plus a double
/// integral, u = -a_1 e - a_2 int e - a_3 int int e, whose error dynamics
/// s^3 + a_1 s^2 + a_2 s + a_3 have the PI pair of (47)-(48) and a real pole at -w_n:
/// (s + w_n)(s^2 + 2 zeta w_n s + w_n^2). A bandwidth schedule is taken frozen in time.
pub fn type2_coefficients(zeta: f64, omega_n: f64) -> (f64, f64, f64) {
    let w = omega_n;
    (
        (1.0 + 2.0 * zeta) * w,
        (1.0 + 2.0 * zeta) * w * w,
        w * w * w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_bandwidth_gives_the_textbook_pi() {
        let (a1, a2) = pi_coefficients(0.9, 1.0 / 3.0, 0.0);
        assert!((a1 - 0.6).abs() < 1e-15 && (a2 - 1.0 / 9.0).abs() < 1e-15);
    }

    #[test]
    fn ramp_is_smooth_and_ends_where_asked() {
        let b = Bandwidth::Ramp {
            from: 0.1,
            to: 0.3,
            duration: 10.0,
        };
        assert_eq!(b.at(0.0), (0.1, 0.0));
        assert_eq!(b.at(10.0), (0.3, 0.0));
        let (w, wd) = b.at(5.0);
        assert!((w - 0.2).abs() < 1e-12);
        let fd = (b.at(5.0 + 1e-6).0 - b.at(5.0 - 1e-6).0) / 2e-6;
        assert!((wd - fd).abs() < 1e-8);
    }
}
