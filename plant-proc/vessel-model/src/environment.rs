//! Wind, waves and current on the simulated vessel (not in the paper; docs/model.md M9-M13).
//! Everything at model scale, SI, radians; a seed fixes every random phase and path.
//!
//! - current: mean speed and direction, each a first-order Gauss-Markov process about its
//!   mean (M9);
//! - wind: mean speed from a direction, gusts from the Harris spectrum, forces and moment
//!   from projected areas and drag coefficients (M10);
//! - waves: a long-crested JONSWAP sea; first-order wave-frequency motion of the hull and
//!   the slowly varying second-order drift force (M11);
//! - named sea states scaled to the model by Froude's law (M12).

use serde::{Deserialize, Serialize};

use crate::model::{ned_to_body, Heading};
use crate::rng::SplitMix64;
use crate::ModelError;

pub const RHO_WATER: f64 = 1025.0;
pub const RHO_AIR: f64 = 1.226;
pub const GRAVITY: f64 = 9.81;
/// CyberShip II's scale: a 1:70 model of a supply vessel.
pub const MODEL_SCALE: f64 = 70.0;

/// Current: constant (sigmas zero) or slowly varying about its mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CurrentConfig {
    /// Mean speed, m/s.
    pub speed: f64,
    /// Mean direction the water flows towards, rad from north.
    pub direction: f64,
    /// Stationary standard deviation of the speed about its mean, m/s.
    pub speed_sigma: f64,
    /// Stationary standard deviation of the direction, rad.
    pub direction_sigma: f64,
    /// Correlation time of both Gauss-Markov processes, s.
    pub time_constant: f64,
}

/// Wind at the reference height, 10 m at full scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// Mean speed, m/s.
    pub speed: f64,
    /// Direction the wind blows from, rad from north.
    pub from: f64,
    /// Gusts from the Harris spectrum on top of the mean.
    pub gusts: bool,
}

/// A long-crested JONSWAP sea.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WaveConfig {
    /// Significant wave height H_s, m; 0: no waves.
    pub significant_height: f64,
    /// Peak period T_p, s.
    pub peak_period: f64,
    /// Direction the waves come from, rad from north.
    pub from: f64,
    /// Peak enhancement gamma; 1 is Pierson-Moskowitz.
    pub gamma: f64,
}

/// What wind and waves see of the hull (docs/model.md M10, M11): a 1:70 supply vessel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HullExposure {
    /// Frontal projected area above water, m^2.
    pub frontal_area: f64,
    /// Lateral projected area above water, m^2.
    pub lateral_area: f64,
    /// Length overall, m.
    pub length: f64,
    pub beam: f64,
    pub draft: f64,
    /// Wind coefficients: C_X = -c_x cos(g), C_Y = -c_y sin(g), C_N = -c_n sin(2 g).
    pub c_x: f64,
    pub c_y: f64,
    pub c_n: f64,
}

impl Default for HullExposure {
    fn default() -> Self {
        let area = MODEL_SCALE * MODEL_SCALE;
        Self {
            frontal_area: 240.0 / area,
            lateral_area: 700.0 / area,
            length: 1.255,
            beam: 0.29,
            draft: 0.08,
            c_x: 0.7,
            c_y: 0.8,
            c_n: 0.1,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentConfig {
    pub seed: u64,
    pub current: CurrentConfig,
    pub wind: WindConfig,
    pub waves: WaveConfig,
    pub hull: HullExposure,
}

/// The strongest current, wind and sea the plant takes, at full scale. They are bounds of
/// nature, not of the controller: a typo (1000 m/s of wind) gets a clear error before it
/// blows the hull's velocity past what a sample may carry.
pub const FULL_SCALE_LIMITS: [(&str, f64, &str, &str); 3] = [
    (
        "current.speed",
        10.0,
        "m/s",
        "the fastest tidal races run at about 20 kn",
    ),
    (
        "wind.speed",
        100.0,
        "m/s",
        "no sustained wind on record is stronger",
    ),
    (
        "waves.significant_height",
        20.0,
        "m",
        "the highest significant wave height measured is 19 m",
    ),
];

/// Steepness at which a wave breaks, H / lambda (Stokes' limit, about 1/7).
pub const BREAKING_STEEPNESS: f64 = 1.0 / 7.0;

/// A sea's significant steepness, H_s over the deep-water length of its peak period,
/// 2 pi H_s / (g T_p^2). Froude scaling keeps it: the same sea at model scale.
pub fn steepness(waves: &WaveConfig) -> f64 {
    std::f64::consts::TAU * waves.significant_height / (GRAVITY * waves.peak_period.powi(2))
}

/// The environment at one instant, as the plant uses it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnvironmentSample {
    /// Water velocity over the ground, NED, m/s.
    pub current_ned: [f64; 2],
    /// Air velocity over the ground (where the wind blows to), NED, m/s.
    pub wind_ned: [f64; 2],
    /// Second-order wave drift force, NED, N.
    pub wave_drift_ned: [f64; 2],
    /// First-order wave-frequency displacement of the hull, NED, m, and its rate, m/s.
    pub wave_offset_ned: [f64; 2],
    pub wave_velocity_ned: [f64; 2],
}

impl EnvironmentSample {
    /// No wind and no wave drift: no force on the hull beyond calm water's.
    pub fn is_still(&self) -> bool {
        self.wind_ned == [0.0, 0.0] && self.wave_drift_ned == [0.0, 0.0]
    }
}

impl EnvironmentConfig {
    /// No current, no wind and no waves: the paper's calm water, whatever the seed and
    /// the hull's exposure.
    pub fn is_calm(&self) -> bool {
        let c = &self.current;
        c.speed == 0.0
            && c.speed_sigma == 0.0
            && self.wind.speed == 0.0
            && self.waves.significant_height == 0.0
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let c = &self.current;
        let w = &self.waves;
        let h = &self.hull;
        let checks: [(&'static str, f64, bool); 11] = [
            ("current.speed", c.speed, true),
            ("current.speed_sigma", c.speed_sigma, true),
            ("current.direction_sigma", c.direction_sigma, true),
            ("current.time_constant", c.time_constant, true),
            ("wind.speed", self.wind.speed, true),
            ("waves.significant_height", w.significant_height, true),
            ("hull.frontal_area", h.frontal_area, true),
            ("hull.lateral_area", h.lateral_area, true),
            ("hull.length", h.length, false),
            ("hull.beam", h.beam, false),
            ("hull.draft", h.draft, false),
        ];
        for (name, value, zero_ok) in checks {
            let ok = value.is_finite() && (value > 0.0 || (zero_ok && value == 0.0));
            if !ok {
                return Err(ModelError::BadEnvironment(
                    name,
                    "must be a finite number >= 0",
                ));
            }
        }
        let varying = c.speed_sigma > 0.0 || c.direction_sigma > 0.0;
        if varying && c.time_constant <= 0.0 {
            return Err(ModelError::BadEnvironment(
                "current.time_constant",
                "must be > 0 s when the current varies",
            ));
        }
        if w.significant_height > 0.0 && !(w.peak_period > 0.0 && w.gamma >= 1.0) {
            return Err(ModelError::BadEnvironment(
                "waves.peak_period",
                "must be > 0 s when there are waves (and gamma >= 1)",
            ));
        }
        if w.significant_height > 0.0 && steepness(w) > BREAKING_STEEPNESS {
            return Err(ModelError::BadEnvironment(
                "waves",
                "is a sea steeper than water waves can be: 2 pi H_s / (g T_p^2) must stay below \
                 1/7, where they break (docs/model.md M11)",
            ));
        }
        self.check_full_scale_limits()?;
        let angles = [c.direction, self.wind.from, w.from];
        if angles.iter().any(|a| !a.is_finite()) {
            return Err(ModelError::BadEnvironment("direction", "must be finite"));
        }
        Ok(())
    }

    /// The mean current, the mean wind and H_s against
    /// [`FULL_SCALE_LIMITS`], scaled up by Froude's law (M12).
    fn check_full_scale_limits(&self) -> Result<(), ModelError> {
        let velocity = MODEL_SCALE.sqrt();
        let values = [
            (self.current.speed, velocity),
            (self.wind.speed, velocity),
            (self.waves.significant_height, MODEL_SCALE),
        ];
        for ((name, limit, unit, why), (value, scale)) in FULL_SCALE_LIMITS.into_iter().zip(values)
        {
            if value * scale > limit {
                return Err(ModelError::BeyondNature {
                    name,
                    value,
                    full_scale: value * scale,
                    limit,
                    unit,
                    why,
                });
            }
        }
        Ok(())
    }
}

/// JONSWAP spectrum S(omega), m^2 s (DNV-RP-C205 form; docs/model.md M11). With gamma = 1
/// it is Pierson-Moskowitz, whose zeroth moment is exactly H_s^2 / 16.
pub fn jonswap(omega: f64, significant_height: f64, peak_period: f64, gamma: f64) -> f64 {
    if omega <= 0.0 {
        return 0.0;
    }
    let wp = std::f64::consts::TAU / peak_period;
    let sigma = if omega <= wp { 0.07 } else { 0.09 };
    let normalise = 1.0 - 0.287 * gamma.ln();
    let pm = 5.0 / 16.0
        * significant_height.powi(2)
        * wp.powi(4)
        * omega.powi(-5)
        * (-1.25 * (omega / wp).powi(-4)).exp();
    let peak = gamma.powf((-(omega - wp).powi(2) / (2.0 * sigma * sigma * wp * wp)).exp());
    normalise * pm * peak
}

/// Harris gust spectrum S(f), (m/s)^2/Hz, at mean speed `mean` (docs/model.md M10):
/// S = 4 kappa L V / (2 + (L f / V)^2)^(5/6) with kappa = 0.0026 and L = 1800 m at full
/// scale. Froude scaling leaves L f / V unchanged, so the model uses L / 70.
pub fn harris(f: f64, mean: f64) -> f64 {
    const KAPPA: f64 = 0.0026;
    let length = 1800.0 / MODEL_SCALE;
    if mean <= 0.0 {
        return 0.0;
    }
    let x = length * f / mean;
    4.0 * KAPPA * length * mean / (2.0 + x * x).powf(5.0 / 6.0)
}

/// Wind force and moment on the hull, body frame [X, Y, N] (docs/model.md M10). `gamma`
/// is the bearing, from the bow and positive to starboard, that the air relative to the
/// moving hull comes from.
pub fn wind_force(hull: &HullExposure, psi: f64, nu: [f64; 2], wind_ned: [f64; 2]) -> [f64; 3] {
    wind_force_at(hull, &Heading::of(psi), nu, wind_ned)
}

/// [`wind_force`] at a heading whose rotation is already known.
fn wind_force_at(
    hull: &HullExposure,
    heading: &Heading,
    nu: [f64; 2],
    wind_ned: [f64; 2],
) -> [f64; 3] {
    let air = heading.to_body(wind_ned);
    let (ua, va) = (air[0] - nu[0], air[1] - nu[1]);
    let speed2 = ua * ua + va * va;
    if speed2 == 0.0 {
        return [0.0; 3];
    }
    let gamma = (-va).atan2(-ua);
    let q = 0.5 * RHO_AIR * speed2;
    [
        -hull.c_x * gamma.cos() * q * hull.frontal_area,
        -hull.c_y * gamma.sin() * q * hull.lateral_area,
        -hull.c_n * (2.0 * gamma).sin() * q * hull.lateral_area * hull.length,
    ]
}

/// One harmonic of a spectrum: amplitude, angular frequency, phase.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Harmonic {
    amplitude: f64,
    omega: f64,
    phase: f64,
}

/// Harmonics of `spectrum` (per rad/s) on `n` bins of [lo, hi], each frequency drawn at
/// random within its bin so the sum does not repeat.
fn harmonics(
    rng: &mut SplitMix64,
    n: usize,
    (lo, hi): (f64, f64),
    spectrum: impl Fn(f64) -> f64,
) -> Vec<Harmonic> {
    let width = (hi - lo) / n as f64;
    (0..n)
        .map(|i| {
            let omega = lo + (i as f64 + rng.next_f64()) * width;
            Harmonic {
                amplitude: (2.0 * spectrum(omega) * width).sqrt(),
                omega,
                phase: std::f64::consts::TAU * rng.next_f64(),
            }
        })
        .collect()
}

/// A first-order Gauss-Markov process about `mean`, stationary standard deviation
/// `sigma`, sampled exactly on a fixed grid and interpolated between, so its value at a
/// time depends only on the seed and that time.
#[derive(Debug, Clone)]
struct GaussMarkov {
    mean: f64,
    sigma: f64,
    decay: f64,
    seed: u64,
    rng: SplitMix64,
    node: u64,
    values: [f64; 2],
}

/// Grid step of the Gauss-Markov processes, s: far below any time constant used.
const MARKOV_STEP_S: f64 = 0.5;

impl GaussMarkov {
    fn new(mean: f64, sigma: f64, time_constant: f64, seed: u64) -> Self {
        let decay = if time_constant > 0.0 {
            (-MARKOV_STEP_S / time_constant).exp()
        } else {
            0.0
        };
        let mut process = Self {
            mean,
            sigma,
            decay,
            seed,
            rng: SplitMix64::new(seed),
            node: 0,
            values: [mean, mean],
        };
        process.restart();
        process
    }

    fn restart(&mut self) {
        self.rng = SplitMix64::new(self.seed);
        self.node = 0;
        let first = self.mean + self.sigma * self.rng.next_gaussian();
        self.values = [first, self.next(first)];
    }

    fn next(&mut self, value: f64) -> f64 {
        let spread = self.sigma * (1.0 - self.decay * self.decay).sqrt();
        self.mean + (value - self.mean) * self.decay + spread * self.rng.next_gaussian()
    }

    fn at(&mut self, t: f64) -> f64 {
        if self.sigma == 0.0 {
            return self.mean;
        }
        let t = t.max(0.0);
        let wanted = (t / MARKOV_STEP_S).floor() as u64;
        if wanted < self.node {
            self.restart();
        }
        while self.node < wanted {
            self.values = [self.values[1], self.next(self.values[1])];
            self.node += 1;
        }
        let s = t / MARKOV_STEP_S - self.node as f64;
        self.values[0] + s * (self.values[1] - self.values[0])
    }
}

/// Harmonics per spectrum: enough that the sums look random over a 2000 s run.
const HARMONICS: usize = 80;

/// The environment of one run: its random phases drawn once from the seed.
#[derive(Debug, Clone)]
pub struct Environment {
    config: EnvironmentConfig,
    current_speed: GaussMarkov,
    current_direction: GaussMarkov,
    gusts: Vec<Harmonic>,
    waves: Vec<Harmonic>,
    /// Per wave harmonic: the deep-water wave number k = w^2 / g, rad/m, and the
    /// reflection R = sqrt(1 - exp(-2 k T)) of the hull's draft (M11).
    wave_numbers: Vec<(f64, f64)>,
    /// sum a_i^2 R_i^2, m^2: the mean drift's share of the waves (M11).
    reflected_energy: f64,
}

impl Environment {
    pub fn new(config: EnvironmentConfig) -> Result<Self, ModelError> {
        config.validate()?;
        let c = &config.current;
        let mut rng = SplitMix64::new(config.seed);
        let mut seed = || rng.next_u64();
        let current_speed = GaussMarkov::new(c.speed, c.speed_sigma, c.time_constant, seed());
        let current_direction =
            GaussMarkov::new(c.direction, c.direction_sigma, c.time_constant, seed());
        let mut rng = SplitMix64::new(seed());
        let wind = config.wind;
        let gusts = if wind.gusts && wind.speed > 0.0 {
            // Up to 1 Hz at model scale (0.12 Hz at full scale): beyond it the hull's
            // inertia filters the gusts out, and the spectrum holds little energy.
            let band = (1e-4 * std::f64::consts::TAU, std::f64::consts::TAU);
            let spectrum = |omega: f64| {
                harris(omega / std::f64::consts::TAU, wind.speed) / std::f64::consts::TAU
            };
            harmonics(&mut rng, HARMONICS, band, spectrum)
        } else {
            Vec::new()
        };
        let w = config.waves;
        let waves = if w.significant_height > 0.0 {
            let wp = std::f64::consts::TAU / w.peak_period;
            let spectrum =
                |omega: f64| jonswap(omega, w.significant_height, w.peak_period, w.gamma);
            harmonics(&mut rng, HARMONICS, (0.5 * wp, 3.0 * wp), spectrum)
        } else {
            Vec::new()
        };
        let draft = config.hull.draft;
        let wave_numbers = waves
            .iter()
            .map(|w| {
                let k = w.omega * w.omega / GRAVITY;
                (k, (1.0 - (-2.0 * k * draft).exp()).sqrt())
            })
            .collect::<Vec<_>>();
        let reflected_energy = waves
            .iter()
            .zip(&wave_numbers)
            .map(|(w, &(_, reflection))| (w.amplitude * reflection).powi(2))
            .sum();
        Ok(Self {
            config,
            current_speed,
            current_direction,
            gusts,
            waves,
            wave_numbers,
            reflected_energy,
        })
    }

    pub fn config(&self) -> &EnvironmentConfig {
        &self.config
    }

    /// The environment at mission time `t` for the hull at `position` (NED, m) heading
    /// `psi`.
    pub fn at(&mut self, t: f64, position: [f64; 2], psi: f64) -> EnvironmentSample {
        let speed = self.current_speed.at(t).max(0.0);
        let direction = self.current_direction.at(t);
        let wind = self.config.wind;
        let gust: f64 = self
            .gusts
            .iter()
            .map(|h| h.amplitude * (h.omega * t + h.phase).cos())
            .sum();
        let towards = wind.from + std::f64::consts::PI;
        let wind_speed = (wind.speed + gust).max(0.0);
        let (offset, velocity, drift) = self.waves_at(t, position, psi);
        EnvironmentSample {
            current_ned: polar(speed, direction),
            wind_ned: polar(wind_speed, towards),
            wave_drift_ned: drift,
            wave_offset_ned: offset,
            wave_velocity_ned: velocity,
        }
    }

    /// Wave-frequency displacement and velocity, and the drift force (docs/model.md M11).
    fn waves_at(&self, t: f64, position: [f64; 2], psi: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        if self.waves.is_empty() {
            return ([0.0; 2], [0.0; 2], [0.0; 2]);
        }
        let towards = self.config.waves.from + std::f64::consts::PI;
        let e = [towards.cos(), towards.sin()];
        let (along, across) = self.exposure(psi);
        let distance = position[0] * e[0] + position[1] * e[1];
        let (mut xi, mut xi_dot, mut re, mut im) = (0.0, 0.0, 0.0, 0.0);
        for (w, &(k, reflection)) in self.waves.iter().zip(&self.wave_numbers) {
            let theta = w.omega * t - k * distance + w.phase;
            let half = 0.5 * k * along;
            let averaging = if half > 1e-9 { half.sin() / half } else { 1.0 };
            xi += w.amplitude * averaging * theta.sin();
            xi_dot += w.amplitude * averaging * w.omega * theta.cos();
            re += w.amplitude * reflection * theta.cos();
            im += w.amplitude * reflection * theta.sin();
        }
        let drift = 0.5 * RHO_WATER * GRAVITY * across * (re * re + im * im);
        (
            [xi * e[0], xi * e[1]],
            [xi_dot * e[0], xi_dot * e[1]],
            [drift * e[0], drift * e[1]],
        )
    }

    /// The hull's extent along the waves (it averages the orbits over it) and across
    /// them (what the waves push against), m, heading `psi` (M11).
    fn exposure(&self, psi: f64) -> (f64, f64) {
        let h = &self.config.hull;
        let relative = self.config.waves.from + std::f64::consts::PI - psi;
        let (sin, cos) = relative.sin_cos();
        (
            h.length * cos.abs() + h.beam * sin.abs(),
            h.length * sin.abs() + h.beam * cos.abs(),
        )
    }

    /// The mean wave drift, NED, N: 1/2 rho g w sum a_i^2 R_i^2 along the waves (M11).
    pub fn mean_drift_ned(&self, psi: f64) -> [f64; 2] {
        if self.waves.is_empty() {
            return [0.0; 2];
        }
        let drift = 0.5 * RHO_WATER * GRAVITY * self.exposure(psi).1 * self.reflected_energy;
        polar(drift, self.config.waves.from + std::f64::consts::PI)
    }

    /// What a steady turn must hold against (docs/controller.md C20): the mean wind, its
    /// gusts left out, and the mean wave drift, body frame [X, Y, N], on the hull heading
    /// `psi` and moving at `nu` over the ground (body frame, m/s).
    pub fn mean_force(&self, psi: f64, nu: [f64; 2]) -> [f64; 3] {
        let wind = self.config.wind;
        let sample = EnvironmentSample {
            wind_ned: polar(wind.speed, wind.from + std::f64::consts::PI),
            wave_drift_ned: self.mean_drift_ned(psi),
            ..Default::default()
        };
        environment_force(&self.config.hull, &sample, &Heading::of(psi), nu)
    }
}

/// The forces wind and wave drift put on the hull, body frame [X, Y, N], N and N m.
pub fn environment_force(
    hull: &HullExposure,
    sample: &EnvironmentSample,
    heading: &Heading,
    nu: [f64; 2],
) -> [f64; 3] {
    // Still air is the paper's calm water: the hull's own air drag (0.4 mN at 0.13 m/s)
    // is left out with it.
    let wind = if sample.wind_ned == [0.0, 0.0] {
        [0.0; 3]
    } else {
        wind_force_at(hull, heading, nu, sample.wind_ned)
    };
    let drift = heading.to_body(sample.wave_drift_ned);
    [wind[0] + drift[0], wind[1] + drift[1], wind[2]]
}

/// A vector of `length` towards `direction` (rad from north); calm water's zero vectors
/// skip the trigonometry.
fn polar(length: f64, direction: f64) -> [f64; 2] {
    if length == 0.0 {
        return [0.0; 2];
    }
    let (s, c) = direction.sin_cos();
    [length * c, length * s]
}

/// The wave-frequency motion added to a low-frequency pose and body velocity.
pub fn with_wave_motion(
    sample: &EnvironmentSample,
    position: [f64; 2],
    psi: f64,
    nu: [f64; 2],
) -> ([f64; 2], [f64; 2]) {
    let o = sample.wave_offset_ned;
    let v = if sample.wave_velocity_ned == [0.0, 0.0] {
        [0.0; 2]
    } else {
        ned_to_body(psi, sample.wave_velocity_ned)
    };
    (
        [position[0] + o[0], position[1] + o[1]],
        [nu[0] + v[0], nu[1] + v[1]],
    )
}

/// Named sea states (docs/model.md M12), defined at full scale and Froude-scaled to the
/// 1:70 model: speeds by 1/sqrt(70), lengths by 1/70, times by 1/sqrt(70).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SeaState {
    #[default]
    Calm,
    /// Current 0.5 m/s, wind 10 m/s, H_s 1.5 m at full scale.
    Moderate,
    /// Current 1 m/s, wind 15 m/s, H_s 3 m at full scale.
    Rough,
}

impl WaveConfig {
    /// A fully developed Pierson-Moskowitz sea (gamma 1) of significant height `hs` m at
    /// full scale, coming from `from` (rad from north), Froude-scaled to the model (M12).
    pub fn fully_developed(hs: f64, from: f64) -> Self {
        // Pierson-Moskowitz: H_s = 0.21 U^2 / g and omega_p = 0.877 g / U, so
        // T_p = 2 pi / (0.877 sqrt(0.21 g)) sqrt(H_s) = 4.99 sqrt(H_s).
        let peak_period = 5.0 * hs.sqrt();
        Self {
            significant_height: hs / MODEL_SCALE,
            peak_period: peak_period / MODEL_SCALE.sqrt(),
            from,
            gamma: 1.0,
        }
    }
}

/// The name a mission and the command line give it (`calm`, `moderate`, `rough`).
impl std::fmt::Display for SeaState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Calm => "calm",
            Self::Moderate => "moderate",
            Self::Rough => "rough",
        })
    }
}

impl SeaState {
    /// Its mean current (m/s), mean wind (m/s) and significant wave height (m) at full
    /// scale.
    pub fn full_scale(self) -> (f64, f64, f64) {
        match self {
            Self::Calm => (0.0, 0.0, 0.0),
            Self::Moderate => (0.5, 10.0, 1.5),
            Self::Rough => (1.0, 15.0, 3.0),
        }
    }

    /// The model-scale environment: wind and waves from north, the current setting east
    /// (across them), the current varying by 10 % and 10 deg over 30 full-scale minutes;
    /// the waves a fully developed Pierson-Moskowitz sea, T_p = 5 sqrt(H_s) (gamma 1).
    pub fn environment(self, seed: u64) -> EnvironmentConfig {
        self.scaled(seed, 1.0)
    }

    /// The sea state with its full-scale current, wind and H_s each `factor` times its
    /// own (the waves still fully developed), laid out as [`Self::environment`] lays it.
    pub fn scaled(self, seed: u64, factor: f64) -> EnvironmentConfig {
        let (current, wind, hs) = self.full_scale();
        let (current, wind, hs) = (factor * current, factor * wind, factor * hs);
        let speed = |v: f64| v / MODEL_SCALE.sqrt();
        let time = |t: f64| t / MODEL_SCALE.sqrt();
        let varying = current > 0.0;
        EnvironmentConfig {
            seed,
            current: CurrentConfig {
                speed: speed(current),
                direction: std::f64::consts::FRAC_PI_2,
                speed_sigma: 0.1 * speed(current),
                direction_sigma: if varying { 10f64.to_radians() } else { 0.0 },
                time_constant: if varying { time(1800.0) } else { 0.0 },
            },
            wind: WindConfig {
                speed: speed(wind),
                from: 0.0,
                gusts: wind > 0.0,
            },
            waves: WaveConfig::fully_developed(hs, 0.0),
            hull: HullExposure::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let h = (hi - lo) / n as f64;
        (0..n).map(|i| f(lo + (i as f64 + 0.5) * h) * h).sum()
    }

    #[test]
    fn the_spectra_hold_their_definitions() {
        // Pierson-Moskowitz: m0 = H_s^2 / 16 exactly; JONSWAP's normalisation to within 2 %.
        for (gamma, tolerance) in [(1.0, 1e-4), (3.3, 0.02)] {
            let m0 = integrate(|w| jonswap(w, 2.0, 8.0, gamma), 0.05, 20.0, 200_000);
            let want = 2.0f64.powi(2) / 16.0;
            assert!(
                (m0 / want - 1.0).abs() < tolerance,
                "gamma {gamma}: m0 {m0} vs {want}"
            );
        }
        // Peak at the peak period.
        let wp = std::f64::consts::TAU / 8.0;
        let s = |w: f64| jonswap(w, 2.0, 8.0, 3.3);
        assert!(s(wp) > s(0.95 * wp) && s(wp) > s(1.05 * wp));
        // Harris: variance 4 kappa V^2 times the integral of (2 + x^2)^(-5/6), 1.669.
        let v = 1.2;
        let variance = integrate(|f| harris(f, v), 0.0, 2000.0, 2_000_000);
        let want = 4.0 * 0.0026 * v * v * 1.6690;
        assert!((variance / want - 1.0).abs() < 0.01, "{variance} vs {want}");
    }

    #[test]
    fn a_constant_wind_pushes_as_its_coefficients_say() {
        let hull = HullExposure::default();
        let q = 0.5 * RHO_AIR * 1.2 * 1.2;
        // From ahead (the air moves south past a boat heading north): straight astern.
        let f = wind_force(&hull, 0.0, [0.0, 0.0], [-1.2, 0.0]);
        assert!((f[0] + hull.c_x * q * hull.frontal_area).abs() < 1e-12 && f[1].abs() < 1e-12);
        // From starboard (from the east): to port, no moment.
        let f = wind_force(&hull, 0.0, [0.0, 0.0], [0.0, -1.2]);
        assert!((f[1] + hull.c_y * q * hull.lateral_area).abs() < 1e-12 && f[2].abs() < 1e-12);
        // From the starboard bow: the bow is pushed away from the wind (to port).
        let f = wind_force(&hull, 0.0, [0.0, 0.0], [-0.8485, -0.8485]);
        assert!(f[2] < 0.0 && f[1] < 0.0 && f[0] < 0.0);
        // A boat moving at the wind's own velocity feels none.
        assert_eq!(
            wind_force(&hull, 0.3, [0.5, 0.0], body_to_ned_of(0.3, [0.5, 0.0])),
            [0.0; 3]
        );
    }

    fn body_to_ned_of(psi: f64, v: [f64; 2]) -> [f64; 2] {
        crate::model::body_to_ned(psi, v)
    }

    #[test]
    fn waves_have_their_height_and_their_mean_drift() {
        let mut config = SeaState::Rough.environment(3);
        config.current = CurrentConfig::default();
        config.wind = WindConfig::default();
        let mut env = Environment::new(config).unwrap();
        let (n, dt) = (400_000, 0.01);
        let (mut drift_sum, mut xi2) = (0.0, 0.0);
        for k in 0..n {
            let s = env.at(k as f64 * dt, [0.0, 0.0], 0.0);
            drift_sum += s.wave_drift_ned[0];
            xi2 += s.wave_offset_ned[0].powi(2);
        }
        // Head seas from north: the drift pushes south, on average by its definition,
        // 1/2 rho g B sum a_i^2 R_i^2.
        let h = &config.hull;
        let want: f64 = env
            .waves
            .iter()
            .map(|w| {
                let k = w.omega * w.omega / GRAVITY;
                w.amplitude.powi(2) * (1.0 - (-2.0 * k * h.draft).exp())
            })
            .sum::<f64>()
            * 0.5
            * RHO_WATER
            * GRAVITY
            * h.beam;
        let mean = -drift_sum / n as f64;
        assert!(
            (mean / want - 1.0).abs() < 0.05,
            "mean drift {mean} N vs {want} N"
        );
        // What the feasibility check takes for it: the same mean, pushing south (-X
        // heading north), nothing abeam.
        let steady = env.mean_force(0.0, [0.0, 0.0]);
        assert!(
            (-steady[0] / want - 1.0).abs() < 1e-12,
            "{steady:?} vs {want}"
        );
        assert!(steady[1].abs() < 1e-12 && steady[2] == 0.0, "{steady:?}");
        // Abeam the waves meet the hull's length instead of its beam.
        let abeam = env.mean_force(std::f64::consts::FRAC_PI_2, [0.0, 0.0]);
        let ratio = abeam[1] / -steady[0];
        assert!(
            (ratio - h.length / h.beam).abs() < 1e-9,
            "{abeam:?}: {ratio}"
        );
        // The harmonics carry the spectrum's energy: sum a_i^2 / 2 = m0 within the band.
        let m0: f64 = env.waves.iter().map(|w| w.amplitude.powi(2) / 2.0).sum();
        let hs = config.waves.significant_height;
        assert!(
            (4.0 * m0.sqrt() / hs - 1.0).abs() < 0.05,
            "H_s {} vs {hs}",
            4.0 * m0.sqrt()
        );
        // The hull moves less than the water (it averages the orbits along its length).
        assert!((xi2 / n as f64) < m0);
    }

    #[test]
    fn the_current_wanders_about_its_mean_and_a_seed_repeats_it() {
        let config = EnvironmentConfig {
            seed: 11,
            current: CurrentConfig {
                speed: 0.05,
                direction: 1.0,
                speed_sigma: 0.005,
                direction_sigma: 0.2,
                time_constant: 20.0,
            },
            ..Default::default()
        };
        let mut a = Environment::new(config).unwrap();
        let samples: Vec<f64> = (0..200_000)
            .map(|k| a.current_direction.at(k as f64 * 0.5))
            .collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let sd =
            (samples.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < 0.02 && (sd / 0.2 - 1.0).abs() < 0.05,
            "{mean} {sd}"
        );
        // Same seed, same water, also when asked out of order.
        let mut b = Environment::new(config).unwrap();
        let later = b.at(900.0, [0.0; 2], 0.0).current_ned;
        let earlier = b.at(10.0, [0.0; 2], 0.0).current_ned;
        let mut c = Environment::new(config).unwrap();
        assert_eq!(c.at(10.0, [0.0; 2], 0.0).current_ned, earlier);
        assert_eq!(c.at(900.0, [0.0; 2], 0.0).current_ned, later);
    }

    #[test]
    fn sea_states_scale_by_froude() {
        let m = SeaState::Moderate.environment(0);
        assert!((m.current.speed - 0.5 / 70f64.sqrt()).abs() < 1e-12);
        assert!((m.wind.speed - 10.0 / 70f64.sqrt()).abs() < 1e-12);
        assert!((m.waves.significant_height - 1.5 / 70.0).abs() < 1e-12);
        assert!((m.waves.peak_period - 5.0 * 1.5f64.sqrt() / 70f64.sqrt()).abs() < 1e-12);
        assert_eq!(SeaState::Calm.environment(0).current.speed, 0.0);
        assert!(Environment::new(SeaState::Rough.environment(1)).is_ok());
    }

    #[test]
    fn bad_numbers_are_named() {
        let mut c = EnvironmentConfig::default();
        c.waves.significant_height = 0.02;
        let e = Environment::new(c).unwrap_err().to_string();
        assert!(e.contains("waves"), "{e}");
        // A sea as steep as it can stand is accepted; past the breaking limit it is refused.
        let mut c = SeaState::Rough.environment(0);
        c.waves.peak_period = (std::f64::consts::TAU * c.waves.significant_height
            / (GRAVITY * 0.99 * BREAKING_STEEPNESS))
            .sqrt();
        assert!(Environment::new(c).is_ok());
        c.waves.peak_period *= 0.99;
        let e = Environment::new(c).unwrap_err().to_string();
        assert!(e.contains("waves") && e.contains("break"), "{e}");
        let mut c = EnvironmentConfig::default();
        c.current.speed = f64::NAN;
        let e = Environment::new(c).unwrap_err().to_string();
        assert!(e.contains("current.speed"), "{e}");
    }

    #[test]
    fn a_current_wind_or_sea_beyond_nature_is_refused_at_its_full_scale() {
        // Each at its full-scale limit is taken; above it, refused, naming the field and
        // the full-scale figure.
        let at = |limit: f64, scale: f64| limit / scale * (1.0 - 1e-12);
        let (v, l) = (MODEL_SCALE.sqrt(), MODEL_SCALE);
        let mut c = EnvironmentConfig::default();
        c.current.speed = at(10.0, v);
        c.wind.speed = at(100.0, v);
        c.waves = WaveConfig {
            significant_height: at(20.0, l),
            peak_period: 20.0 / v,
            from: 0.0,
            gamma: 1.0,
        };
        assert!(Environment::new(c).is_ok());
        let over = |mut c: EnvironmentConfig, set: fn(&mut EnvironmentConfig)| {
            set(&mut c);
            Environment::new(c).unwrap_err().to_string()
        };
        let e = over(c, |c| c.current.speed *= 1.1);
        assert!(
            e.contains("current.speed") && e.contains("11 m/s at full scale"),
            "{e}"
        );
        let e = over(c, |c| c.wind.speed = 1000.0);
        assert!(
            e.contains("wind.speed") && e.contains("8367 m/s at full scale"),
            "{e}"
        );
        let e = over(c, |c| c.waves.significant_height *= 1.1);
        assert!(
            e.contains("waves.significant_height") && e.contains("22 m at"),
            "{e}"
        );
    }
}
