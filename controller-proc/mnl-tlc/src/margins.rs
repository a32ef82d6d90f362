//! Stability margins of a kinematics loop (loop 1's surge channel, loop 3), Type I or
//! Type II (docs/controller.md C21), from its linearised channel on a straight path.
//!
//! The loop is broken at its feedback's output. What it drives is the inner loop closed
//! with its own nominal part: (23)/(24) invert the model exactly, and the inner error
//! e = y - y_com then obeys e-dot + a_1 e + a_2 int e = (P(s) - 1) s y_com, where P is
//! the inner loop's pseudo-differentiator (22) on the command. So the inner loop passes
//!
//!   T(s) = 1 + (P(s) - 1) s^2 / (s^2 + a_1 s + a_2),
//!
//! the outer state integrates what it passes (1/s), and the controller's step delays it
//! (e^{-s dt}). The loop gain is L(s) = C(s) T(s) e^{-s dt} / s, C(s) = a_1 + a_2/s for
//! the PI of (42)/(45), + a_3/s^2 for Type II.

use nalgebra::Complex;

use crate::config::ControllerConfig;
use crate::gains::{pi_coefficients, type2_coefficients};
use vessel_model::model::wrap_angle;

/// Margins of a loop gain L(jw).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Gain crossover, |L| = 1, rad/s.
    pub crossover: f64,
    /// 180 deg + arg L at the crossover, in (-180, 180] deg, rad.
    pub phase_margin: f64,
    /// The delay that would use the phase margin up, s.
    pub delay_margin: f64,
    /// The factor on the gain that makes the loop unstable, > 1 (none: no phase crossing
    /// above the crossover).
    pub gain_margin_up: Option<f64>,
    /// The factor below 1 under which it is unstable (a conditionally stable loop, as
    /// every Type-II loop on an integrator is; none for Type I).
    pub gain_margin_down: Option<f64>,
}

/// One channel's linearised loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelLoop {
    /// Feedback coefficients a_1, a_2, a_3 of the outer loop (a_3 = 0 for Type I).
    pub feedback: [f64; 3],
    /// The inner loop's pseudo-differentiator (22), (zeta, omega_n); None: an ideal inner
    /// loop (T = 1).
    pub inner_differentiator: Option<(f64, f64)>,
    /// The inner loop's PI coefficients a_1, a_2 (47)-(48).
    pub inner_feedback: [f64; 2],
    /// The controller's step, s.
    pub step: f64,
}

/// Loop 1's surge channel on loop 2's, and loop 3 on loop 4, as `config` designs them
/// (a bandwidth schedule at its largest), Type I or Type II. Loop 1's sway channel has no
/// inner loop of its own (its path is the sideslip correction (44), the heading loops and
/// the hull's sway) and is left out.
pub fn kinematics_loops(
    config: &ControllerConfig,
    type2: bool,
) -> [(&'static str, ChannelLoop); 2] {
    let (outer, inner) = (&config.guidance_outer.feedback, &config.guidance_inner);
    let surge = channel(
        (outer.zeta[0], outer.omega_n[0].peak()),
        (inner.feedback.zeta[0], inner.feedback.omega_n[0].peak()),
        (inner.nominal.zeta[0], inner.nominal.omega_n[0]),
        type2,
        config.step,
    );
    let (outer, inner) = (&config.steering_outer.feedback, &config.steering_inner);
    let heading = channel(
        (outer.zeta, outer.omega_n.peak()),
        (inner.feedback.zeta, inner.feedback.omega_n.peak()),
        (inner.nominal.zeta, inner.nominal.omega_n),
        type2,
        config.step,
    );
    [
        ("loop 1 x on loop 2 u", surge),
        ("loop 3 psi on loop 4 r", heading),
    ]
}

/// A channel from (zeta, w_n) of its feedback, its inner loop's feedback and its inner
/// loop's pseudo-differentiator.
fn channel(
    outer: (f64, f64),
    inner: (f64, f64),
    differentiator: (f64, f64),
    type2: bool,
    step: f64,
) -> ChannelLoop {
    let feedback = if type2 {
        let (a1, a2, a3) = type2_coefficients(outer.0, outer.1);
        [a1, a2, a3]
    } else {
        let (a1, a2) = pi_coefficients(outer.0, outer.1, 0.0);
        [a1, a2, 0.0]
    };
    let (b1, b2) = pi_coefficients(inner.0, inner.1, 0.0);
    ChannelLoop {
        feedback,
        inner_differentiator: Some(differentiator),
        inner_feedback: [b1, b2],
        step,
    }
}

impl ChannelLoop {
    /// The outer loop's feedback coefficient of lowest order: its bandwidth's scale.
    pub fn slowest_coefficient(&self) -> f64 {
        let [a1, a2, a3] = self.feedback;
        if a3 > 0.0 {
            a3.cbrt()
        } else {
            a2.sqrt().min(a1)
        }
    }

    /// The same loop on an ideal inner loop (T = 1).
    pub fn with_ideal_inner(self) -> Self {
        Self {
            inner_differentiator: None,
            ..self
        }
    }

    /// The margins of this loop, searched from four decades below its bandwidth.
    pub fn margins(&self) -> Option<Margins> {
        margins(&|w| self.gain(w), self.slowest_coefficient() * 1e-4, 1e3)
    }

    /// L(jw).
    pub fn gain(&self, w: f64) -> Complex<f64> {
        let s = Complex::new(0.0, w);
        let [a1, a2, a3] = self.feedback;
        let feedback = a1 + a2 / s + a3 / (s * s);
        let inner = match self.inner_differentiator {
            None => Complex::new(1.0, 0.0),
            Some((zeta, wn)) => {
                let p = wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn);
                let [b1, b2] = self.inner_feedback;
                1.0 + (p - 1.0) * s * s / (s * s + b1 * s + b2)
            }
        };
        let delay = Complex::new(0.0, -w * self.step).exp();
        feedback * inner * delay / s
    }
}

/// The margins of `loop_gain` over [w_lo, w_hi] (rad/s): crossings found on a
/// logarithmic grid, then refined by bisection; the phase unwrapped along the grid.
pub fn margins(loop_gain: &dyn Fn(f64) -> Complex<f64>, w_lo: f64, w_hi: f64) -> Option<Margins> {
    const N: usize = 20_000;
    let grid: Vec<f64> = (0..=N)
        .map(|i| w_lo * (w_hi / w_lo).powf(i as f64 / N as f64))
        .collect();
    let values: Vec<Complex<f64>> = grid.iter().map(|&w| loop_gain(w)).collect();
    let phases = unwrapped(&values);
    let magnitude = |w: f64| loop_gain(w).norm();
    let i = (0..N).find(|&i| values[i].norm() >= 1.0 && values[i + 1].norm() < 1.0)?;
    let crossover = bisect(|w| magnitude(w) - 1.0, grid[i], grid[i + 1]);
    // Its distance above -180 deg, mod 360.
    let phase_margin = wrap_angle(loop_gain(crossover).arg() + std::f64::consts::PI);
    let (mut up, mut down) = (None::<f64>, None::<f64>);
    for k in 0..N {
        let Some(target) = odd_multiple_of_pi_between(phases[k], phases[k + 1]) else {
            continue;
        };
        let phase = |w: f64| phases[k] + wrap_angle(loop_gain(w).arg() - phases[k]);
        let factor = 1.0 / magnitude(bisect(|w| phase(w) - target, grid[k], grid[k + 1]));
        if factor > 1.0 {
            up = Some(up.map_or(factor, |u| u.min(factor)));
        } else {
            down = Some(down.map_or(factor, |d| d.max(factor)));
        }
    }
    Some(Margins {
        crossover,
        phase_margin,
        delay_margin: phase_margin / crossover,
        gain_margin_up: up,
        gain_margin_down: down,
    })
}

/// The phases of `values`, taken along them without jumps of 2 pi.
fn unwrapped(values: &[Complex<f64>]) -> Vec<f64> {
    let mut last = values[0].arg();
    values
        .iter()
        .map(|v| {
            last += wrap_angle(v.arg() - last);
            last
        })
        .collect()
}

/// The odd multiple of pi (a phase of -180 deg, mod 360) between two phases, if any.
fn odd_multiple_of_pi_between(a: f64, b: f64) -> Option<f64> {
    let pi = std::f64::consts::PI;
    let k = ((a.min(b) / pi - 1.0) / 2.0).ceil();
    let target = (2.0 * k + 1.0) * pi;
    (target > a.min(b) && target <= a.max(b)).then_some(target)
}

/// A root of `f` in [lo, hi] (log bisection; `f` changes sign there).
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let f_lo = f(lo);
    for _ in 0..80 {
        let mid = (lo * hi).sqrt();
        if (f(mid) > 0.0) == (f_lo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo * hi).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ideal(feedback: [f64; 3]) -> ChannelLoop {
        ChannelLoop {
            feedback,
            inner_differentiator: None,
            inner_feedback: [0.0, 0.0],
            step: 0.0,
        }
    }

    #[test]
    fn a_pi_loop_on_an_integrator_has_the_textbook_phase_margin() {
        // L = (2 zeta w s + w^2) / s^2: |L| = 1 at w_c^2 = w^2 (2 zeta^2 + sqrt(4 zeta^4 + 1)),
        // and there arg L = -pi + atan(2 zeta w_c / w).
        for (zeta, w) in [(0.9, 0.002), (1.4, 1.0 / 15.0), (0.5, 3.0)] {
            let (a1, a2) = pi_coefficients(zeta, w, 0.0);
            let l = ideal([a1, a2, 0.0]);
            let m = margins(&|x| l.gain(x), w * 1e-3, w * 1e3).unwrap();
            let x: f64 = 2.0 * zeta * zeta + (4.0 * zeta.powi(4) + 1.0).sqrt();
            let crossover = w * x.sqrt();
            assert!((m.crossover / crossover - 1.0).abs() < 1e-9, "{m:?}");
            let pm = (2.0 * zeta * x.sqrt()).atan();
            assert!((m.phase_margin - pm).abs() < 1e-9, "{m:?} against {pm}");
            assert_eq!((m.gain_margin_up, m.gain_margin_down), (None, None));
        }
    }

    #[test]
    fn a_type_two_loop_on_an_integrator_is_unstable_below_its_lower_gain_margin() {
        // k (a1 s^2 + a2 s + a3) / s^3 closes to s^3 + k a1 s^2 + k a2 s + k a3, stable
        // (Routh) while k a1 a2 > a3: below k = a3 / (a1 a2) = 1 / (1 + 2 zeta)^2.
        for zeta in [0.7, 0.9, 1.4] {
            let (a1, a2, a3) = type2_coefficients(zeta, 0.05);
            let m = margins(&|x| ideal([a1, a2, a3]).gain(x), 1e-6, 10.0).unwrap();
            let down = m.gain_margin_down.unwrap();
            let routh = 1.0 / (1.0 + 2.0 * zeta).powi(2);
            assert!((down / routh - 1.0).abs() < 1e-6, "{down} against {routh}");
            assert!(m.phase_margin > 0.0 && m.phase_margin < std::f64::consts::FRAC_PI_2);
            assert_eq!(m.gain_margin_up, None);
        }
    }

    #[test]
    fn a_delay_takes_the_phase_margin_it_is_given() {
        let (a1, a2) = pi_coefficients(0.9, 1.0, 0.0);
        let free = margins(&|x| ideal([a1, a2, 0.0]).gain(x), 1e-3, 1e3).unwrap();
        let delayed = ChannelLoop {
            step: 0.5 * free.delay_margin,
            ..ideal([a1, a2, 0.0])
        };
        let m = margins(&|x| delayed.gain(x), 1e-3, 1e3).unwrap();
        // The crossover does not move (|e^{-jwT}| = 1): half the margin is left.
        assert!((m.phase_margin - 0.5 * free.phase_margin).abs() < 1e-9);
        assert!(
            m.gain_margin_up.is_some(),
            "a delay brings a phase crossing"
        );
    }

    #[test]
    fn table_i_s_kinematics_loops_keep_their_margins_and_type_ii_adds_a_lower_one() {
        let config = ControllerConfig::default();
        for ((name, one), (_, two)) in kinematics_loops(&config, false)
            .into_iter()
            .zip(kinematics_loops(&config, true))
        {
            let (one, two) = (one.margins().unwrap(), two.margins().unwrap());
            for m in [one, two] {
                assert!(m.phase_margin > 60f64.to_radians(), "{name}: {m:?}");
                assert!(m.gain_margin_up.unwrap() > 10.0, "{name}: {m:?}");
            }
            assert_eq!(one.gain_margin_down, None, "{name}");
            assert!(two.gain_margin_down.unwrap() > 0.05, "{name}: {two:?}");
            assert!(
                two.delay_margin < one.delay_margin,
                "{name}: {one:?} {two:?}"
            );
        }
    }
}
