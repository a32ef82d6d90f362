//! Simulated sensors (docs/observer.md): what a GNSS receiver and a compass with a rate
//! gyro would report of the true motion, with named profiles, seeded noise, a gyro bias
//! that wanders, GNSS latency and dropouts. Nothing here measures u or v.

use serde::{Deserialize, Serialize};

use crate::environment::MODEL_SCALE;
use crate::rng::SplitMix64;
use crate::PlantState;

/// What a profile's sensors are like. Model scale, SI, radians.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorProfile {
    /// GNSS fixes per second.
    pub gnss_rate_hz: f64,
    /// Standard deviation of each position coordinate, m.
    pub gnss_sigma_m: f64,
    /// Age of a fix when it arrives, s.
    pub gnss_latency_s: f64,
    /// Heading and yaw-rate readings per second.
    pub heading_rate_hz: f64,
    pub heading_sigma_rad: f64,
    /// White noise on the gyro, rad/s.
    pub gyro_sigma_rad_s: f64,
    /// Stationary sd and correlation time of the gyro bias (first-order Gauss-Markov).
    pub gyro_bias_sigma_rad_s: f64,
    pub gyro_bias_time_s: f64,
    /// No GNSS fix in these [from, to] mission-time windows, s.
    #[serde(default)]
    pub gnss_dropouts: Vec<[f64; 2]>,
}

/// The named profiles (docs/observer.md); `truth` is no sensor at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SensorSet {
    /// The exact state, every tick: the paper's Assumption 3.
    #[default]
    Truth,
    /// Motion capture in a basin: 50 Hz, 1 mm.
    Lab,
    /// RTK GNSS 10 Hz, 2 cm, 50 ms latency; heading 0.2 deg; a MEMS gyro.
    Rtk,
    /// Plain GNSS 5 Hz, 2.5 m at full scale; heading 1 deg.
    Gnss,
}

impl SensorSet {
    pub fn profile(self) -> Option<SensorProfile> {
        let deg = f64::to_radians;
        let gyro = |sigma_deg_s: f64, bias_deg_s: f64| (deg(sigma_deg_s), deg(bias_deg_s));
        let (gnss_rate_hz, gnss_sigma_m, gnss_latency_s, heading_sigma_rad, (gs, gb)) = match self {
            SensorSet::Truth => return None,
            SensorSet::Lab => (50.0, 0.001, 0.0, deg(0.05), gyro(0.02, 0.0)),
            SensorSet::Rtk => (10.0, 0.02, 0.05, deg(0.2), gyro(0.1, 0.05)),
            // 2.5 m at full scale is 3.6 cm at 1:70.
            SensorSet::Gnss => (5.0, 2.5 / MODEL_SCALE, 0.1, deg(1.0), gyro(0.2, 0.2)),
        };
        Some(SensorProfile {
            gnss_rate_hz,
            gnss_sigma_m,
            gnss_latency_s,
            heading_rate_hz: 50.0,
            heading_sigma_rad,
            gyro_sigma_rad_s: gs,
            gyro_bias_sigma_rad_s: gb,
            gyro_bias_time_s: 300.0,
            gnss_dropouts: Vec::new(),
        })
    }
}

/// A position fix: NED, m, measured at `time` (mission s), arriving later by the latency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssFix {
    pub time: f64,
    pub position: [f64; 2],
}

/// Heading (rad) and yaw rate (rad/s, with the gyro's bias), measured at `time`; a
/// compass and a rate sensor may report apart (NMEA HDT and ROT), so each is optional.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingReading {
    pub time: f64,
    pub psi: Option<f64>,
    pub r: Option<f64>,
}

/// What arrived during one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Readings {
    pub gnss: Vec<GnssFix>,
    pub heading: Vec<HeadingReading>,
}

/// The sensors of one run.
#[derive(Debug, Clone)]
pub struct Sensors {
    profile: SensorProfile,
    rng: SplitMix64,
    bias: f64,
    next_fix: f64,
    next_heading: f64,
    in_flight: std::collections::VecDeque<(f64, GnssFix)>,
    last_time: Option<f64>,
}

impl Sensors {
    pub fn new(profile: SensorProfile, seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed ^ 0x5E45_0125);
        let bias = profile.gyro_bias_sigma_rad_s * rng.next_gaussian();
        Self {
            profile,
            rng,
            bias,
            next_fix: 0.0,
            next_heading: 0.0,
            in_flight: Default::default(),
            last_time: None,
        }
    }

    pub fn profile(&self) -> &SensorProfile {
        &self.profile
    }

    /// The readings that arrive at tick `t` of the true state `truth`.
    pub fn read(&mut self, t: f64, truth: &PlantState) -> Readings {
        let p = self.profile.clone();
        self.wander_bias(t);
        if t + 1e-9 >= self.next_fix {
            self.next_fix += 1.0 / p.gnss_rate_hz;
            let out = p.gnss_dropouts.iter().any(|w| t >= w[0] && t <= w[1]);
            if !out {
                let mut noisy = || p.gnss_sigma_m * self.rng.next_gaussian();
                let fix = GnssFix {
                    time: t,
                    position: [truth.x + noisy(), truth.y + noisy()],
                };
                self.in_flight.push_back((t + p.gnss_latency_s, fix));
            }
        }
        let mut readings = Readings::default();
        while matches!(self.in_flight.front(), Some((arrives, _)) if *arrives <= t + 1e-9) {
            readings
                .gnss
                .extend(self.in_flight.pop_front().map(|(_, f)| f));
        }
        if t + 1e-9 >= self.next_heading {
            self.next_heading += 1.0 / p.heading_rate_hz;
            readings.heading.push(HeadingReading {
                time: t,
                psi: Some(truth.psi + p.heading_sigma_rad * self.rng.next_gaussian()),
                r: Some(truth.r + self.bias + p.gyro_sigma_rad_s * self.rng.next_gaussian()),
            });
        }
        readings
    }

    /// The gyro bias's Gauss-Markov step from the previous tick to `t`.
    fn wander_bias(&mut self, t: f64) {
        let p = &self.profile;
        if let Some(last) = self.last_time {
            let h = (t - last).max(0.0);
            let decay = (-h / p.gyro_bias_time_s).exp();
            let spread = p.gyro_bias_sigma_rad_s * (1.0 - decay * decay).sqrt();
            self.bias = self.bias * decay + spread * self.rng.next_gaussian();
        }
        self.last_time = Some(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixes_come_at_their_rate_late_by_their_latency_and_not_in_a_dropout() {
        let mut profile = SensorSet::Rtk.profile().unwrap();
        profile.gnss_dropouts = vec![[2.0, 3.0]];
        let mut s = Sensors::new(profile, 1);
        let truth = PlantState::at_rest([10.0, -5.0], 0.3);
        let mut fixes = Vec::new();
        for k in 0..500 {
            let t = k as f64 * 0.01;
            for f in s.read(t, &truth).gnss {
                fixes.push((t, f));
            }
        }
        // 10 Hz over 5 s, less the second without fixes.
        assert!((38..=41).contains(&fixes.len()), "{}", fixes.len());
        for (arrived, f) in &fixes {
            assert!(
                (arrived - f.time - 0.05).abs() < 0.011,
                "latency {}",
                arrived - f.time
            );
            assert!(!(2.0..=3.0).contains(&f.time));
            assert!((f.position[0] - 10.0).abs() < 0.1);
        }
    }

    #[test]
    fn truth_has_no_profile_and_a_seed_repeats_the_noise() {
        assert!(SensorSet::Truth.profile().is_none());
        let truth = PlantState::at_rest([0.0, 0.0], 0.0);
        let run = || {
            let mut s = Sensors::new(SensorSet::Gnss.profile().unwrap(), 4);
            (0..100)
                .map(|k| s.read(k as f64 * 0.01, &truth))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }
}
