//! Nominal trajectories P_nom(t) with analytic first and second derivatives.

use serde::{Deserialize, Serialize};

use crate::geometry::{Circle, Line, PathGeometry, Sine, WaypointPath};
use crate::speed_profile::SpeedProfile;
use crate::ReferenceError;

/// Direction of a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Turn {
    #[default]
    Starboard,
    Port,
}

/// The shape of the nominal path. Degrees at this user boundary, labelled as such.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// Straight line from the origin.
    Line { course_deg: f64 },
    /// Circle through the origin, starting northbound.
    Circle { radius: f64, turn: Turn },
    /// y = A sin(2 pi x / lambda) along north, at constant speed along the curve.
    Sine { amplitude: f64, wavelength: f64 },
    /// Waypoints (NED x, y in m) with corners rounded to at least `corner_radius` m.
    Path {
        waypoints: Vec<[f64; 2]>,
        corner_radius: f64,
    },
}

/// A trajectory: a shape run at a cruise speed after a start-up ramp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Cruise speed along the path, m/s.
    pub speed: f64,
    /// Duration of the C2 speed ramp from rest, s; 0 is full speed from t = 0.
    #[serde(default)]
    pub ramp_duration: f64,
    pub shape: Shape,
}

impl TrajectoryConfig {
    /// The paper's circle: R = 11 m, V = 0.13 m/s, full speed from t = 0.
    pub fn paper_circle() -> Self {
        Self::circle(11.0, 0.13)
    }

    /// A circle of `radius` m at `speed` m/s, turned as the paper's (to starboard), full
    /// speed from t = 0.
    pub fn circle(radius: f64, speed: f64) -> Self {
        Self {
            speed,
            ramp_duration: 0.0,
            shape: Shape::Circle {
                radius,
                turn: Turn::Starboard,
            },
        }
    }

    /// The paper's sine: amplitude 12 m, wavelength 74 m, 0.13 m/s along the curve.
    pub fn paper_sine() -> Self {
        Self {
            speed: 0.13,
            ramp_duration: 0.0,
            shape: Shape::Sine {
                amplitude: 12.0,
                wavelength: 74.0,
            },
        }
    }

    pub fn line() -> Self {
        Self {
            speed: 0.13,
            ramp_duration: 0.0,
            shape: Shape::Line { course_deg: 0.0 },
        }
    }
}

/// The user path file of the README:
/// ```toml
/// [path]
/// speed = 0.13
/// corner_radius = 8.0
/// waypoints = [[0.0, 0.0], [60.0, 0.0], [60.0, 25.0], [0.0, 25.0]]
/// ```
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathFile {
    path: PathSection,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathSection {
    speed: f64,
    corner_radius: f64,
    waypoints: Vec<[f64; 2]>,
    #[serde(default)]
    ramp_duration: f64,
}

impl TrajectoryConfig {
    /// Parses a user path file; the error names the offending field or line.
    pub fn from_path_toml(text: &str) -> Result<Self, ReferenceError> {
        let file: PathFile =
            toml::from_str(text).map_err(|e| ReferenceError::BadPathFile(e.to_string()))?;
        let p = file.path;
        let config = Self {
            speed: p.speed,
            ramp_duration: p.ramp_duration,
            shape: Shape::Path {
                waypoints: p.waypoints,
                corner_radius: p.corner_radius,
            },
        };
        Trajectory::new(&config)?; // reject unroundable paths at load time
        Ok(config)
    }
}

/// Position, velocity and acceleration of the nominal trajectory at one instant (NED).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    pub time: f64,
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub acceleration: [f64; 2],
    /// Course of the path tangent chi_nom, rad, continuous; defined at rest too.
    pub course: f64,
    /// Signed path curvature, 1/m.
    pub curvature: f64,
    /// Still on the speed ramp from rest.
    pub ramping: bool,
    /// Past the end of a finite path (it continues along its last leg).
    pub path_complete: bool,
}

/// A nominal trajectory, a pure function of mission time.
pub struct Trajectory {
    geometry: Box<dyn PathGeometry>,
    speed: SpeedProfile,
}

impl std::fmt::Debug for Trajectory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trajectory")
            .field("speed", &self.speed)
            .field("length", &self.geometry.length())
            .finish()
    }
}

impl Trajectory {
    pub fn new(config: &TrajectoryConfig) -> Result<Self, ReferenceError> {
        use ReferenceError::BadParameter;
        if !(config.speed.is_finite() && config.speed > 0.0 && config.speed <= crate::MAX_SPEED_M_S)
        {
            return Err(BadParameter(format!(
                "speed must be a positive number of m/s, at most {}, got {}",
                crate::MAX_SPEED_M_S,
                config.speed
            )));
        }
        let ramp = config.ramp_duration;
        if !(ramp.is_finite() && (0.0..=crate::MAX_RAMP_S).contains(&ramp)) {
            return Err(BadParameter(format!(
                "ramp_duration must be in [0, {}] s, got {ramp}",
                crate::MAX_RAMP_S
            )));
        }
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= crate::MAX_EXTENT_M {
                Ok(v)
            } else {
                Err(BadParameter(format!(
                    "{name} must be positive, at most {} m, got {v}",
                    crate::MAX_EXTENT_M
                )))
            }
        };
        let geometry: Box<dyn PathGeometry> = match &config.shape {
            Shape::Line { course_deg } => {
                if !course_deg.is_finite() {
                    return Err(BadParameter("course_deg must be finite".into()));
                }
                Box::new(Line {
                    start: [0.0, 0.0],
                    course: course_deg.to_radians(),
                })
            }
            Shape::Circle { radius, turn } => Box::new(Circle {
                radius: positive("radius", *radius)?,
                turn: match turn {
                    Turn::Starboard => 1.0,
                    Turn::Port => -1.0,
                },
            }),
            Shape::Sine {
                amplitude,
                wavelength,
            } => {
                if !(amplitude.is_finite() && (0.0..=crate::MAX_EXTENT_M).contains(amplitude)) {
                    return Err(BadParameter(format!(
                        "amplitude must be in [0, {}] m, got {amplitude}",
                        crate::MAX_EXTENT_M
                    )));
                }
                Box::new(Sine::new(*amplitude, positive("wavelength", *wavelength)?))
            }
            Shape::Path {
                waypoints,
                corner_radius,
            } => Box::new(WaypointPath::new(waypoints, *corner_radius)?),
        };
        Ok(Self {
            geometry,
            speed: SpeedProfile {
                speed: config.speed,
                ramp_duration: config.ramp_duration,
            },
        })
    }

    /// Length of a finite path, m.
    /// The speed along the path once off the ramp, m/s.
    pub fn cruise_speed(&self) -> f64 {
        self.speed.speed
    }

    pub fn path_length(&self) -> Option<f64> {
        self.geometry.length()
    }

    /// The trajectory at mission time `t`: P = P(s), Pdot = T s_dot,
    /// Pddot = kappa n s_dot^2 + T s_ddot.
    pub fn at(&self, t: f64) -> TrajectoryPoint {
        let arc = self.speed.at(t);
        let point = self.geometry.at(arc.s);
        let tangent = point.tangent();
        let normal = point.normal();
        let centripetal = point.curvature * arc.s_dot * arc.s_dot;
        TrajectoryPoint {
            time: t,
            position: point.position,
            velocity: [tangent[0] * arc.s_dot, tangent[1] * arc.s_dot],
            acceleration: [
                normal[0] * centripetal + tangent[0] * arc.s_ddot,
                normal[1] * centripetal + tangent[1] * arc.s_ddot,
            ],
            course: point.course,
            curvature: point.curvature,
            ramping: self.speed.is_ramping(t),
            path_complete: matches!(self.geometry.length(), Some(l) if arc.s >= l),
        }
    }
}
