//! The wave filter (not in the paper; docs/controller.md C28): a second-order low-pass
//! on the measured surge and sway before the loops. Waves move the hull at their own
//! frequency (several rad/s at model scale) while the loops that read u and v work below
//! 0.2 rad/s; read raw, the orbital velocity reaches the surge loop, the shaft, and through
//! the thrust the rudder angle (53) asks for. Heading and yaw rate are left alone: the
//! heading loops are the fast ones, and the simulated waves move the hull in surge and
//! sway only (docs/model.md M11).

use crate::config::ControllerConfig;
use crate::pseudo_differentiator::PseudoDifferentiator;
use crate::Measurement;

#[derive(Debug, Clone)]
pub struct WaveFilter {
    enabled: bool,
    channels: [PseudoDifferentiator; 2],
}

impl WaveFilter {
    pub fn new(config: &ControllerConfig) -> Self {
        let c = config.wave_filter;
        Self {
            enabled: c.enabled,
            channels: [0, 1].map(|_| PseudoDifferentiator::new(c.zeta, c.omega, config.step)),
        }
    }

    /// Starts both channels at the measurement, at rest: the first output is the input.
    pub fn reset(&mut self, measured: &Measurement) {
        self.channels[0].reset(measured.u, 0.0);
        self.channels[1].reset(measured.v, 0.0);
    }

    /// The measurement the loops read: u and v low-passed, the rest as measured.
    pub fn apply(&mut self, measured: &Measurement) -> Measurement {
        if !self.enabled {
            return *measured;
        }
        self.channels[0].update(measured.u);
        self.channels[1].update(measured.v);
        Measurement {
            u: self.channels[0].value(),
            v: self.channels[1].value(),
            ..*measured
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Off, the measurement passes untouched; on, a steady speed passes unchanged and a
    /// wave-frequency oscillation on it comes out at the filter's gain at that frequency.
    #[test]
    fn a_steady_speed_passes_and_the_waves_are_cut() {
        let mut config = ControllerConfig::default();
        let m = Measurement {
            u: 0.13,
            v: -0.02,
            psi: 0.3,
            ..Default::default()
        };
        assert_eq!(WaveFilter::new(&config).apply(&m), m);
        config.wave_filter.enabled = true;
        let mut filter = WaveFilter::new(&config);
        filter.reset(&m);
        let wave = 8.6; // rad/s: the `moderate` sea's peak at model scale
        let mut peak: f64 = 0.0;
        for k in 0..3000 {
            let t = k as f64 * config.step;
            let seen = filter.apply(&Measurement {
                u: m.u + 0.01 * (wave * t).sin(),
                ..m
            });
            assert_eq!(seen.psi, m.psi);
            assert!(
                (seen.v - m.v).abs() < 1e-12,
                "a steady sway passes: {}",
                seen.v
            );
            if t > 10.0 {
                peak = peak.max((seen.u - m.u).abs());
            }
        }
        let w = config.wave_filter.omega;
        let ratio = wave / w;
        let zeta = config.wave_filter.zeta;
        let gain = 1.0 / ((1.0 - ratio * ratio).powi(2) + (2.0 * zeta * ratio).powi(2)).sqrt();
        assert!((peak / 0.01 - gain).abs() < 0.1 * gain, "{peak} vs {gain}");
        assert!(gain < 0.15, "the waves are cut: {gain}");
    }
}
