//! How much sea a path can take (docs/controller.md C31): from each direction, the
//! strongest current, wind, waves and scaled sea state in which every stretch of the path
//! stays feasible (C20). It is the field's DP capability plot, drawn for a path to follow
//! rather than a station to hold. Like the feasibility check, it bounds what any
//! controller can do: beyond the limit, some turn of the path needs more rudder or shaft
//! than the vessel has.

use trajectory::Trajectory;
use vessel_model::environment::{
    CurrentConfig, Environment, EnvironmentConfig, SeaState, WaveConfig, WindConfig,
    FULL_SCALE_LIMITS, MODEL_SCALE,
};
use vessel_model::VesselParams;

use crate::feasibility::{check_path, Surroundings};

/// What pushes the boat, from one direction at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Push {
    /// A constant current flowing towards the direction; value: its speed, m/s.
    Current,
    /// A mean wind (no gusts) blowing from the direction; value: its speed, m/s.
    Wind,
    /// A fully developed sea from the direction; value: its H_s, m.
    Waves,
    /// A named sea state's current, wind and H_s, each times the value; the wind and
    /// waves from the direction, the current across them as M12 lays it.
    Sea(SeaState),
}

impl Push {
    /// The value at full scale of a model-scale one (Froude's law, M12).
    pub fn full_scale(self, value: f64) -> f64 {
        match self {
            Self::Current | Self::Wind => value * MODEL_SCALE.sqrt(),
            Self::Waves => value * MODEL_SCALE,
            Self::Sea(_) => value,
        }
    }

    /// This push in a named sea state, at full scale: its current, wind or H_s, and for
    /// the sea state scaled, 1 in that sea state itself (None in another).
    pub fn in_sea_state(self, sea: SeaState) -> Option<f64> {
        let (current, wind, hs) = sea.full_scale();
        match self {
            Self::Current => Some(current),
            Self::Wind => Some(wind),
            Self::Waves => Some(hs),
            Self::Sea(own) => (own == sea).then_some(1.0),
        }
    }

    /// The strongest value nature makes (`FULL_SCALE_LIMITS`), at model scale; for a
    /// scaled sea state, the factor at which its first part reaches its limit.
    pub fn natural_limit(self) -> f64 {
        let [current, wind, hs] = FULL_SCALE_LIMITS.map(|(_, limit, _, _)| limit);
        match self {
            Self::Current => current / MODEL_SCALE.sqrt(),
            Self::Wind => wind / MODEL_SCALE.sqrt(),
            Self::Waves => hs / MODEL_SCALE,
            // Both at full scale: the factor is the same at the model.
            Self::Sea(sea) => {
                let (c, w, h) = sea.full_scale();
                [(c, current), (w, wind), (h, hs)]
                    .iter()
                    .filter(|(part, _)| *part > 0.0)
                    .map(|(part, limit)| limit / part)
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }

    /// This push in an environment: its model-scale value and its direction (rad from
    /// north), None where the environment has none of it (or for a scaled sea state,
    /// which an environment holds only as its parts). The waves are given by their H_s,
    /// whatever their period.
    pub fn in_environment(self, environment: &EnvironmentConfig) -> Option<(f64, f64)> {
        let (value, direction) = match self {
            Self::Current => (environment.current.speed, environment.current.direction),
            Self::Wind => (environment.wind.speed, environment.wind.from),
            Self::Waves => (environment.waves.significant_height, environment.waves.from),
            Self::Sea(_) => return None,
        };
        (value > 0.0).then_some((value, direction))
    }

    /// The mean environment of `value` from `direction` (rad from north).
    pub fn environment(self, value: f64, direction: f64) -> EnvironmentConfig {
        let calm = EnvironmentConfig::default();
        match self {
            Self::Current => EnvironmentConfig {
                current: CurrentConfig {
                    speed: value,
                    direction,
                    ..CurrentConfig::default()
                },
                ..calm
            },
            Self::Wind => EnvironmentConfig {
                wind: WindConfig {
                    speed: value,
                    from: direction,
                    gusts: false,
                },
                ..calm
            },
            Self::Waves => EnvironmentConfig {
                waves: WaveConfig::fully_developed(value * MODEL_SCALE, direction),
                ..calm
            },
            Self::Sea(sea) => {
                let mut c = sea.scaled(0, value);
                c.current.direction += direction;
                c.wind.from += direction;
                c.waves.from += direction;
                c
            }
        }
    }
}

/// The strongest push from one direction under which the path stays feasible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Model-scale value (m/s, m, or the sea state's factor); 0 if the path is
    /// infeasible without any push.
    pub value: f64,
    /// The path is feasible up to [`Push::natural_limit`]: `value` is that limit, and the
    /// path's own limit lies beyond nature.
    pub beyond_nature: bool,
}

/// Ratio between the values tried on the way up, before the bracket is halved.
const SCAN_RATIO: f64 = 1.25;
/// The first value tried, as a share of the natural limit.
const SCAN_START: f64 = 1.0 / 4096.0;
/// Relative width of the final bracket.
const TOLERANCE: f64 = 1e-3;

/// The strongest `push` from `direction` under which `check_path` finds no stretch of
/// the first `duration` s of `trajectory` that `vessel` cannot follow. Found by raising
/// the push by [`SCAN_RATIO`] from a 4096th of nature's limit until the path first turns
/// infeasible, then halving that bracket: a path that turns infeasible, feasible again
/// and infeasible once more within one step of the scan is given its first limit.
pub fn strongest(
    push: Push,
    direction: f64,
    trajectory: &Trajectory,
    duration: f64,
    vessel: &VesselParams,
) -> Limit {
    let feasible = |value: f64| {
        // The values tried stay within nature's limits, which is all that validation
        // of a mean environment can refuse.
        Environment::new(push.environment(value, direction)).is_ok_and(|environment| {
            check_path(
                trajectory,
                duration,
                vessel,
                &Surroundings::of(&environment),
            )
            .is_empty()
        })
    };
    // Just inside nature's limit, which validation refuses past the last bit.
    let top = push.natural_limit() * (1.0 - 1e-9);
    if !feasible(0.0) {
        return Limit {
            value: 0.0,
            beyond_nature: false,
        };
    }
    let (mut lo, mut hi) = (0.0, top * SCAN_START);
    while feasible(hi) {
        if hi >= top {
            return Limit {
                value: top,
                beyond_nature: true,
            };
        }
        lo = hi;
        hi = (hi * SCAN_RATIO).min(top);
    }
    while hi - lo > TOLERANCE * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Limit {
        value: lo,
        beyond_nature: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trajectory::TrajectoryConfig;

    fn feasible(push: Push, value: f64, direction: f64, path: &Trajectory) -> bool {
        let environment = Environment::new(push.environment(value, direction)).unwrap();
        let vessel = VesselParams::default();
        check_path(path, 600.0, &vessel, &Surroundings::of(&environment)).is_empty()
    }

    /// The limit is the edge: the path holds just below it and not just above, and the
    /// circle, which turns through every heading, has nearly the same limit from every
    /// direction (its samples, 2 s apart, fall at other points of the lap).
    #[test]
    fn the_circle_s_current_limit_is_an_edge_and_the_same_from_every_side() {
        let circle = Trajectory::new(&TrajectoryConfig::paper_circle()).unwrap();
        let vessel = VesselParams::default();
        let mut limits = Vec::new();
        for k in 0..8 {
            let direction = f64::from(k) * std::f64::consts::FRAC_PI_4;
            let limit = strongest(Push::Current, direction, &circle, 600.0, &vessel);
            assert!(!limit.beyond_nature);
            assert!(feasible(Push::Current, limit.value, direction, &circle));
            assert!(!feasible(
                Push::Current,
                limit.value * 1.002,
                direction,
                &circle
            ));
            limits.push(limit.value);
        }
        let (lo, hi) = limits.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
        println!("circle, current limits over 8 directions: {lo:.5}-{hi:.5} m/s");
        assert!(hi / lo < 1.02, "{limits:?}");
        // C20's test: 0.03 m/s across the circle is feasible and 0.06 m/s is not.
        assert!(lo > 0.03 && hi < 0.06, "{limits:?}");
    }

    /// The sine swings as far to port as to starboard, so a push from 60 deg meets the
    /// turns a push from 300 deg meets, mirrored. Before the feasibility check continued
    /// from calm water (C20), a cold start missed the turn at the first sample after the
    /// ramp under waves from 300 deg, and gave them half the limit from 60 deg.
    #[test]
    fn the_sine_s_limits_are_mirror_images_about_its_axis() {
        let sine = Trajectory::new(&TrajectoryConfig::paper_sine()).unwrap();
        let vessel = VesselParams::default();
        for push in [Push::Current, Push::Wind, Push::Waves] {
            for deg in [60.0f64, 105.0] {
                let limit = |d: f64| strongest(push, d.to_radians(), &sine, 2000.0, &vessel).value;
                let (starboard, port) = (limit(deg), limit(360.0 - deg));
                println!(
                    "{push:?} from {deg} / {} deg: {starboard:.5} / {port:.5}",
                    360.0 - deg
                );
                assert!((starboard / port - 1.0).abs() < 0.01, "{push:?} {deg}");
            }
        }
    }

    /// A mission's weather read back as pushes: a push from the environment it makes is
    /// the same push, and calm water holds none.
    #[test]
    fn a_push_is_found_again_in_the_environment_it_makes() {
        for push in [Push::Current, Push::Wind, Push::Waves] {
            let (value, direction) = (0.01, 2.0);
            let found = push.in_environment(&push.environment(value, direction));
            let (v, d) = found.unwrap_or_else(|| panic!("{push:?} not found"));
            assert!((v / value - 1.0).abs() < 1e-12 && (d - direction).abs() < 1e-12);
            assert_eq!(push.in_environment(&EnvironmentConfig::default()), None);
        }
        let sea = SeaState::Moderate.environment(0);
        assert_eq!(Push::Sea(SeaState::Moderate).in_environment(&sea), None);
    }

    #[test]
    fn a_path_infeasible_in_calm_water_takes_no_push_and_a_scaled_sea_is_its_parts() {
        let tight = Trajectory::new(&TrajectoryConfig::circle(1.5, 0.13)).unwrap();
        let limit = strongest(Push::Wind, 0.0, &tight, 600.0, &VesselParams::default());
        assert_eq!(limit.value, 0.0);
        // The `moderate` sea once over, turned to come from the east: M12's own sea,
        // its current across the wind and waves.
        let sea = Push::Sea(SeaState::Moderate).environment(1.0, std::f64::consts::FRAC_PI_2);
        let named = SeaState::Moderate.environment(0);
        assert_eq!(sea.current.speed, named.current.speed);
        assert_eq!(sea.waves.significant_height, named.waves.significant_height);
        assert!((sea.current.direction - std::f64::consts::PI).abs() < 1e-12);
        assert!((sea.wind.from - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Nature's limit of the scaled sea: its wind reaches 100 m/s first, at 10 times.
        assert!((Push::Sea(SeaState::Moderate).natural_limit() - 10.0).abs() < 1e-9);
    }
}
