//! The pseudo-differentiator (22): a second-order low-pass whose state carries the
//! filtered signal and its derivative, so a nominal controller can use d/dt of a command
//! without differentiating it (which is anticausal).

use nalgebra::{Matrix2, Matrix3, Vector2};

/// One channel of (22), discretised exactly for an input held over each step (zero-order
/// hold: a sampled controller sees exactly that).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PseudoDifferentiator {
    phi: Matrix2<f64>,
    gamma: Vector2<f64>,
    /// [filtered value, its derivative].
    state: Vector2<f64>,
}

impl PseudoDifferentiator {
    pub fn new(zeta: f64, omega_n: f64, dt: f64) -> Self {
        // exp([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, 1]] for
        // A = [[0, 1], [-w^2, -2 zeta w]], B = [0, w^2].
        let w2 = omega_n * omega_n;
        let augmented =
            Matrix3::new(0.0, 1.0, 0.0, -w2, -2.0 * zeta * omega_n, w2, 0.0, 0.0, 0.0) * dt;
        let e = augmented.exp();
        Self {
            phi: Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
            gamma: Vector2::new(e[(0, 2)], e[(1, 2)]),
            state: Vector2::zeros(),
        }
    }

    /// Sets the filter to `value` moving at `rate` (warm start without a kick).
    pub fn reset(&mut self, value: f64, rate: f64) {
        self.state = Vector2::new(value, rate);
    }

    /// Filtered value x-hat.
    pub fn value(&self) -> f64 {
        self.state[0]
    }

    /// Derivative estimate x-hat-dot.
    pub fn rate(&self) -> f64 {
        self.state[1]
    }

    /// Advances one step with `input` held over it.
    pub fn update(&mut self, input: f64) {
        self.state = self.phi * self.state + self.gamma * input;
    }
}

/// The first-order lag used for (32) and the sideslip-error path of (44):
/// xdot = omega (input - x), discretised exactly for a held input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLag {
    alpha: f64,
    omega: f64,
    pub value: f64,
}

impl FirstOrderLag {
    pub fn new(omega: f64, dt: f64) -> Self {
        Self {
            alpha: 1.0 - (-omega * dt).exp(),
            omega,
            value: 0.0,
        }
    }

    /// Rate of the lag for an input, omega (input - x), before the step.
    pub fn rate(&self, input: f64) -> f64 {
        self.omega * (input - self.value)
    }

    pub fn update(&mut self, input: f64) -> f64 {
        self.value += self.alpha * (input - self.value);
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_the_derivative_of_a_sine_with_the_predicted_lag() {
        // Input sin(w t) sampled every dt. The derivative channel of
        // G(s) = wn^2/(s^2 + 2 zeta wn s + wn^2) predicts w |G(jw)| cos(w t + arg G(jw)),
        // delayed by the hold's dt/2; the exact prediction for the sampled filter is its
        // discrete frequency response (zI - Phi)^-1 Gamma at z = exp(j w dt).
        use nalgebra::Complex;
        let (zeta, wn, dt) = (0.9, 10.0, 0.01);
        for w in [0.5, 2.0, 6.0] {
            let mut pd = PseudoDifferentiator::new(zeta, wn, dt);
            let g = Complex::new(wn * wn, 0.0) / Complex::new(wn * wn - w * w, 2.0 * zeta * wn * w);
            let z = Complex::from_polar(1.0, w * dt);
            let (p, gm) = (pd.phi, pd.gamma);
            let det = (z - p[(0, 0)]) * (z - p[(1, 1)]) - p[(0, 1)] * p[(1, 0)];
            let rate_response = ((z - p[(0, 0)]) * gm[1] + p[(1, 0)] * gm[0]) / det;
            let (mut worst_continuous, mut worst_discrete): (f64, f64) = (0.0, 0.0);
            for k in 0..20_000 {
                let t = k as f64 * dt;
                pd.update((w * t).sin());
                if t > 10.0 {
                    let t_next = t + dt;
                    let continuous = w * g.norm() * (w * (t_next - 0.5 * dt) + g.arg()).cos();
                    let discrete = (rate_response * Complex::from_polar(1.0, w * t_next)).im;
                    worst_continuous = worst_continuous.max((pd.rate() - continuous).abs());
                    worst_discrete = worst_discrete.max((pd.rate() - discrete).abs());
                }
            }
            println!(
                "w = {w}: |G| {:.4}, lag {:.2} deg, error vs continuous {:.1e}, vs discrete {:.1e}",
                g.norm(),
                -g.arg().to_degrees(),
                worst_continuous,
                worst_discrete
            );
            assert!(worst_discrete < 1e-9 * w, "w = {w}: {worst_discrete}");
            // Sampling adds ripple of order w dt / (2 pi) of the amplitude, nothing more.
            assert!(worst_continuous < 2e-3 * w, "w = {w}: {worst_continuous}");
        }
    }

    #[test]
    fn settles_on_a_ramp_with_the_exact_slope() {
        let mut pd = PseudoDifferentiator::new(1.4, 0.2, 0.01);
        for k in 0..200_000 {
            pd.update(0.0118 * k as f64 * 0.01);
        }
        assert!((pd.rate() - 0.0118).abs() < 1e-6 * 0.0118, "{}", pd.rate());
    }

    #[test]
    fn first_order_lag_settles_with_its_time_constant() {
        let mut lag = FirstOrderLag::new(1.0 / 75.0, 0.01);
        for _ in 0..7500 {
            lag.update(1.0);
        }
        // After one time constant (75 s): 1 - 1/e.
        assert!((lag.value - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }
}
