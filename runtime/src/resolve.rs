//! The mission resolved into the pure libraries' configurations: the one path from a
//! mission file (with its command-line overrides applied) to what the reference, the
//! controller and the simulated vessel run with. `vessel sim` and every process call
//! these same functions.

use std::path::{Path, PathBuf};
use vessel_model::environment::EnvironmentConfig;

use mnl_tlc::ControllerConfig;
use trajectory::{Trajectory, TrajectoryConfig};
use vessel_model::VesselParams;

use crate::mission::{MissionConfig, Scenario};

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {what} {path}: {message}")]
    Read {
        what: &'static str,
        path: PathBuf,
        message: String,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error(transparent)]
    Trajectory(#[from] trajectory::ReferenceError),
    #[error("controller: {0}")]
    Controller(mnl_tlc::ConfigError),
    #[error("vessel: {0}")]
    Vessel(vessel_model::ModelError),
    #[error("reference speed {speed} m/s is beyond the {limit} m/s the contract accepts")]
    SpeedBeyondContract { speed: f64, limit: f64 },
}

// By hand, not `#[from]` (these two): the message already holds the cause, and as a
// source it would be printed twice in an error chain.
impl From<vessel_model::ModelError> for ConfigError {
    fn from(e: vessel_model::ModelError) -> Self {
        Self::Vessel(e)
    }
}

impl From<mnl_tlc::ConfigError> for ConfigError {
    fn from(e: mnl_tlc::ConfigError) -> Self {
        Self::Controller(e)
    }
}

/// The environment model's field names and the `[environment]` keys of a mission file
/// that set them (`vessel sim`'s --current, --wind and --waves set the same keys).
const ENVIRONMENT_KEYS: [(&str, &str); 9] = [
    ("current.speed", "current_speed"),
    ("current.speed_sigma", "current_speed_sigma"),
    ("current.direction_sigma", "current_direction_sigma_deg"),
    ("current.time_constant", "current_time_constant"),
    ("wind.speed", "wind_speed"),
    ("waves.significant_height", "wave_height"),
    ("waves.peak_period", "wave_period"),
    ("waves", "wave_height / wave_period"),
    (
        "direction",
        "current_towards_deg / wind_from_deg / waves_from_deg",
    ),
];

/// An environment error named in the mission's keys rather than the model's fields,
/// so that the user finds what to change; a field without a key (the hull's exposure,
/// from the vessel's parameters) keeps its own name.
fn in_mission_terms(e: vessel_model::ModelError) -> vessel_model::ModelError {
    use vessel_model::ModelError::{BadEnvironment, BeyondNature};
    let key = |name: &'static str| {
        ENVIRONMENT_KEYS
            .iter()
            .find(|(field, _)| *field == name)
            .map_or(name, |(_, key)| *key)
    };
    match e {
        BadEnvironment(name, problem) => BadEnvironment(key(name), problem),
        BeyondNature {
            name,
            value,
            full_scale,
            limit,
            unit,
            why,
        } => BeyondNature {
            name: key(name),
            value,
            full_scale,
            limit,
            unit,
            why,
        },
        other => other,
    }
}

fn read(what: &'static str, path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
        what,
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// Share of the propeller's largest surge force the reference's start may ask for.
pub const START_THRUST_SHARE: f64 = 0.5;

/// Merges `overlay` into `base`: tables field by field, anything else replaced.
pub fn merge(base: &mut toml::Value, overlay: toml::Value) {
    match (base, overlay) {
        (toml::Value::Table(base), toml::Value::Table(overlay)) => {
            for (key, value) in overlay {
                match base.get_mut(&key) {
                    Some(existing) => merge(existing, value),
                    None => {
                        base.insert(key, value);
                    }
                }
            }
        }
        (base, overlay) => *base = overlay,
    }
}

/// A controller file: an overlay naming only the fields it changes on top of Table I
/// (`config/controller/table1.toml` lists them all). Unknown fields are refused.
pub fn controller_overlay(text: &str, path: &Path) -> Result<ControllerConfig, ConfigError> {
    let parse = |message: String| ConfigError::Parse {
        path: path.to_owned(),
        message,
    };
    let overlay: toml::Value = toml::from_str(text).map_err(|e| parse(e.message().into()))?;
    let mut merged =
        toml::Value::try_from(ControllerConfig::default()).expect("Table I serialises to TOML");
    merge(&mut merged, overlay);
    let config: ControllerConfig = merged
        .try_into()
        .map_err(|e: toml::de::Error| parse(e.message().trim().to_owned()))?;
    Ok(config)
}

impl MissionConfig {
    /// The nominal trajectory of `[reference]`.
    pub fn trajectory_config(&self) -> Result<TrajectoryConfig, ConfigError> {
        let r = &self.reference;
        let mut config = match r.scenario {
            Scenario::Circle => TrajectoryConfig::paper_circle(),
            Scenario::Sine => TrajectoryConfig::paper_sine(),
            Scenario::Line => TrajectoryConfig::line(),
            Scenario::Path => {
                // The mission's validation guarantees the file is named.
                let file = r.path_file.as_deref().unwrap_or(Path::new(""));
                let path = self.resolve(file);
                TrajectoryConfig::from_path_toml(&read("path file", &path)?).map_err(|e| {
                    ConfigError::Parse {
                        path,
                        message: e.to_string(),
                    }
                })?
            }
        };
        config.speed = r.speed.unwrap_or(config.speed);
        if let (Some(radius), trajectory::Shape::Circle { radius: own, .. }) =
            (r.radius, &mut config.shape)
        {
            *own = radius;
        }
        match r.ramp_duration {
            Some(ramp) => config.ramp_duration = ramp,
            // A path file may set its own; otherwise the start the vessel can follow.
            None if config.ramp_duration == 0.0 => {
                config.ramp_duration = self.start_ramp(config.speed)?;
            }
            None => {}
        }
        if config.speed > services::MAX_SPEED_M_S {
            return Err(ConfigError::SpeedBeyondContract {
                speed: config.speed,
                limit: services::MAX_SPEED_M_S,
            });
        }
        Trajectory::new(&config)?;
        Ok(config)
    }

    /// The controller of `[controller]`: Table I, or the mission's overlay on it, with
    /// the mission's rate and switches.
    pub fn controller_config(&self) -> Result<ControllerConfig, ConfigError> {
        let section = &self.controller;
        let mut config = match &section.config_file {
            Some(file) => {
                let path = self.resolve(file);
                controller_overlay(&read("controller file", &path)?, &path)?
            }
            None => ControllerConfig::default(),
        };
        config.step = self.controller_step();
        if section.open_loop {
            config.feedback_enabled = false;
        }
        if !section.lateral_force {
            config.lateral_force.enabled = false;
        }
        config.type2_kinematics |= section.type2;
        config.validate()?;
        Ok(config)
    }

    /// The simulated vessel of `[plant]`: CyberShip II (or the mission's parameter file)
    /// with the mission's mismatch options. The controller keeps its own model.
    pub fn vessel_params(&self) -> Result<VesselParams, ConfigError> {
        let p = &self.plant;
        let mut params = match &p.params_file {
            Some(file) => {
                let path = self.resolve(file);
                toml::from_str(&read("vessel parameters", &path)?).map_err(
                    |e: toml::de::Error| ConfigError::Parse {
                        path,
                        message: e.message().trim().to_owned(),
                    },
                )?
            }
            None => VesselParams::cybership2(p.damping),
        };
        params.rigid_body.I_z *= p.iz_scale;
        if let Some(x_g) = p.x_g {
            params.rigid_body.x_g = x_g;
        }
        if p.quadratic_rudder {
            params.propeller_rudder.quadratic_rudder_terms = true;
        }
        params.validate()?;
        Ok(params)
    }

    /// The environment of the simulated vessel: the named sea state with the mission's
    /// numbers in place of its own, directions turned to radians.
    pub fn environment_config(&self) -> Result<EnvironmentConfig, vessel_model::ModelError> {
        let e = &self.environment;
        let mut c = e.sea_state.environment(e.seed);
        let set = |target: &mut f64, value: Option<f64>| *target = value.unwrap_or(*target);
        let set_deg = |target: &mut f64, value: Option<f64>| {
            *target = value.map_or(*target, f64::to_radians);
        };
        set(&mut c.current.speed, e.current_speed);
        set_deg(&mut c.current.direction, e.current_towards_deg);
        set(&mut c.current.speed_sigma, e.current_speed_sigma);
        set_deg(
            &mut c.current.direction_sigma,
            e.current_direction_sigma_deg,
        );
        set(&mut c.current.time_constant, e.current_time_constant);
        set(&mut c.wind.speed, e.wind_speed);
        set_deg(&mut c.wind.from, e.wind_from_deg);
        c.wind.gusts = e.gusts.unwrap_or(c.wind.gusts);
        set(&mut c.waves.significant_height, e.wave_height);
        set(&mut c.waves.peak_period, e.wave_period);
        set_deg(&mut c.waves.from, e.waves_from_deg);
        if c.waves.gamma < 1.0 {
            c.waves.gamma = 1.0;
        }
        c.validate().map_err(in_mission_terms)?;
        Ok(c)
    }

    /// The sensor profile of `[plant] sensors`, with the mission's dropouts; None: truth.
    pub fn sensor_profile(&self) -> Option<vessel_model::sensors::SensorProfile> {
        let mut profile = self.plant.sensors.profile()?;
        profile.gnss_dropouts = self.plant.gnss_dropouts.clone();
        Some(profile)
    }

    /// The model the observer predicts with: the controller's own (docs/observer.md).
    pub fn observer_model(&self) -> Result<observer::ObserverModel, ConfigError> {
        let m = self.controller_config()?.model;
        Ok(observer::ObserverModel {
            rigid_body: m.rigid_body,
            damping: m.damping,
            propeller_rudder: m.propeller_rudder,
        })
    }

    /// The stretches of the mission's path the simulated vessel cannot follow in the
    /// mission's mean current (docs/controller.md C20).
    pub fn path_feasibility(&self) -> Result<Vec<crate::feasibility::Infeasible>, ConfigError> {
        let trajectory = trajectory::Trajectory::new(&self.trajectory_config()?)?;
        let environment = vessel_model::environment::Environment::new(self.environment_config()?)?;
        let surroundings = crate::feasibility::Surroundings::of(&environment);
        let vessel = self.vessel_params()?;
        Ok(crate::feasibility::check_path(
            &trajectory,
            self.duration,
            &vessel,
            &surroundings,
        ))
    }

    /// Warns, naming each stretch, where the path asks more than the vessel can turn;
    /// returns the stretches.
    pub fn warn_if_infeasible(&self) -> Result<Vec<crate::feasibility::Infeasible>, ConfigError> {
        let stretches = self.path_feasibility()?;
        if let Some(first) = stretches.first() {
            tracing::warn!(
                "the path asks more than the vessel can turn in {} stretch(es); the first: {first}",
                stretches.len()
            );
            for s in &stretches[1..] {
                tracing::warn!("  also {s}");
            }
            tracing::info!(
                "`vessel capability` with this mission draws how much current, wind and \
                 sea the path takes from each direction (docs/controller.md C31)"
            );
        }
        Ok(stretches)
    }

    /// The default start from rest (docs/controller.md C14): the shortest C2 speed ramp
    /// along which the nominal surge force (the controller's own model: inertia and
    /// damping in a straight line) stays within [`START_THRUST_SHARE`] of the largest
    /// the propeller gives, leaving the rest to the feedback.
    pub fn start_ramp(&self, speed: f64) -> Result<f64, ConfigError> {
        let model = self.controller_config()?.model;
        let (rb, d, pr) = (&model.rigid_body, &model.damping, &model.propeller_rudder);
        let most = vessel_model::actuator::control_force(pr, model.shaft_speed_limit, 0.0)[0];
        let bound = START_THRUST_SHARE * most;
        Ok(trajectory::speed_profile::SpeedProfile::shortest_ramp(
            speed,
            |u, u_dot| vessel_model::model::straight_line_surge_force(rb, d, u, u_dot) <= bound,
        ))
    }

    /// Where the vessel starts: at rest at the trajectory's start, bow along its course.
    pub fn start_pose(&self) -> Result<([f64; 2], f64), ConfigError> {
        let start = Trajectory::new(&self.trajectory_config()?)?.at(0.0);
        Ok((start.position, start.course))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1() -> (String, PathBuf) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/controller/table1.toml");
        (std::fs::read_to_string(&path).unwrap(), path)
    }

    #[test]
    fn table1_file_as_an_overlay_is_table_i() {
        let (text, path) = table1();
        let c = controller_overlay(&text, &path).unwrap();
        assert_eq!(c, ControllerConfig::default());
    }

    #[test]
    fn an_overlay_changes_only_what_it_names() {
        let p = Path::new("o.toml");
        let c = controller_overlay("[lateral_force]\nomega_b = 2.5\n", p).unwrap();
        let mut expected = ControllerConfig::default();
        expected.lateral_force.omega_b = 2.5;
        assert_eq!(c, expected);
        let e = controller_overlay("[lateral_force]\nomega_bee = 2.5\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("omega_bee") && e.contains("o.toml"), "{e}");
    }

    #[test]
    fn shipped_tuning_overlays_scale_every_pseudo_differentiator() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/controller");
        let table1 = ControllerConfig::default();
        for (file, k) in [("under-tuned.toml", 0.2), ("over-tuned.toml", 5.0)] {
            let path = dir.join(file);
            let c = controller_overlay(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
            let (n, n1) = (&c.guidance_outer.nominal, &table1.guidance_outer.nominal);
            assert!(close(n.omega_n[0], k * n1.omega_n[0]), "{file}");
            let (n, n1) = (&c.steering_inner.nominal, &table1.steering_inner.nominal);
            assert!(close(n.omega_n, k * n1.omega_n), "{file}");
            // Nothing else moved.
            let mut back = c;
            back.guidance_outer.nominal = table1.guidance_outer.nominal;
            back.guidance_inner.nominal = table1.guidance_inner.nominal;
            back.steering_outer.nominal = table1.steering_outer.nominal;
            back.steering_inner.nominal = table1.steering_inner.nominal;
            assert_eq!(back, table1, "{file}");
        }
    }

    #[test]
    fn the_shipped_analytic_rate_overlay_sets_that_option_alone() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/controller/analytic-rate.toml");
        let c = controller_overlay(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
        let expected = ControllerConfig {
            nominal_velocity_rate: mnl_tlc::config::NominalVelocityRate::Analytic,
            ..ControllerConfig::default()
        };
        assert_eq!(c, expected);
    }

    #[test]
    fn the_default_start_follows_from_the_propeller_and_the_hull() {
        let mission = MissionConfig::builtin_default();
        let ramp = mission.trajectory_config().unwrap().ramp_duration;
        let model = mission.controller_config().unwrap().model;
        let most = vessel_model::actuator::control_force(&model.propeller_rudder, 16.0, 0.0)[0];
        println!("start ramp {ramp:.3} s; largest surge force {most:.4} N");
        // The ramp's hardest instant asks for exactly half the largest force.
        let profile = trajectory::speed_profile::SpeedProfile {
            speed: 0.13,
            ramp_duration: ramp,
        };
        let (rb, d) = (&model.rigid_body, &model.damping);
        let peak = (1..1000)
            .map(|i| profile.at(ramp * i as f64 / 1000.0))
            .map(|a| vessel_model::model::straight_line_surge_force(rb, d, a.s_dot, a.s_ddot))
            .fold(0.0, f64::max);
        assert!(
            (peak / (START_THRUST_SHARE * most) - 1.0).abs() < 1e-3,
            "{peak} of {most}"
        );
        // An explicit ramp, and the step start, win over the derived one.
        let step = mission
            .clone()
            .edited(|m| m.reference.ramp_duration = Some(0.0))
            .unwrap();
        assert_eq!(step.trajectory_config().unwrap().ramp_duration, 0.0);
    }
}
