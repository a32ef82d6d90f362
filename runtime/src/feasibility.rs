//! Can the vessel follow the path? (docs/controller.md C20.) Every couple of seconds
//! along the path, the turn the hull must make through the water, at the speed it must
//! make through the water, is solved as a steady turn of the simulated vessel; where that
//! turn needs more rudder or shaft speed than the vessel has, the path asks too much. In
//! a current the turn through the water is not the turn over the ground: upstream the
//! hull goes faster through the water and turns wider, downstream slower and tighter.
//! Wind and waves add their mean force, which the turn must hold against: abeam it asks
//! for sideslip, and the sideslip for rudder.

use nalgebra::Vector3;
use trajectory::{Trajectory, TrajectoryPoint};
use vessel_model::environment::Environment;
use vessel_model::model::Heading;
use vessel_model::steady_turn::{solve_turn_against, SteadyTurn};
use vessel_model::VesselParams;

/// A stretch of the path the vessel cannot follow (in `metrics.json` with its units in
/// the field names).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Infeasible {
    /// Mission times of the first and last sample found infeasible, s.
    #[serde(rename = "from_s")]
    pub from: f64,
    #[serde(rename = "to_s")]
    pub to: f64,
    /// Where the worst sample is, NED, m.
    #[serde(rename = "position_ned_m")]
    pub position: [f64; 2],
    /// The worst sample's speed and turn rate through the water, m/s and rad/s.
    #[serde(rename = "speed_through_water_m_s")]
    pub speed: f64,
    #[serde(rename = "turn_rate_rad_s")]
    pub turn_rate: f64,
    /// The rudder angle and shaft speed its steady turn needs (rad, rad/s); None where
    /// no steady turn exists at all.
    #[serde(rename = "rudder_angle_rad")]
    pub rudder_angle: Option<f64>,
    #[serde(rename = "shaft_speed_rad_s")]
    pub shaft_speed: Option<f64>,
    /// The mean wind and wave drift on the hull there, N (0 without them).
    #[serde(rename = "environment_force_n")]
    pub environment_force: f64,
}

impl std::fmt::Display for Infeasible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "t = {:.0}-{:.0} s near ({:.1}, {:.1}) m: a turn of {:.4} rad/s at {:.3} m/s through the water ",
            self.from, self.to, self.position[0], self.position[1], self.turn_rate, self.speed
        )?;
        match (self.rudder_angle, self.shaft_speed) {
            (Some(d), Some(w)) => write!(
                f,
                "needs rudder {:.1} deg and shaft {:.1} rad/s",
                d.to_degrees(),
                w
            ),
            _ => write!(f, "has no steady solution"),
        }?;
        if self.environment_force > 0.0 {
            write!(
                f,
                " against {:.2} N of mean wind and wave drift",
                self.environment_force
            )?;
        }
        Ok(())
    }
}

/// Spacing of the samples along the path, s.
const SAMPLE_S: f64 = 2.0;
/// Most samples checked: a long mission repeats its path.
const MAX_SAMPLES: usize = 2000;

/// Speed and turn rate through water moving at `current` (NED, m/s) of a path point.
pub fn through_water(p: &TrajectoryPoint, current: [f64; 2]) -> (f64, f64) {
    let v = [p.velocity[0] - current[0], p.velocity[1] - current[1]];
    let speed = v[0].hypot(v[1]);
    if speed < 1e-9 {
        return (0.0, 0.0);
    }
    let [ax, ay] = p.acceleration;
    (speed, (v[0] * ay - v[1] * ax) / (speed * speed))
}

/// What the sea around the path does to the hull: the mean current over the ground
/// (NED, m/s) and, for wind and waves, their mean force.
#[derive(Clone, Copy, Default)]
pub struct Surroundings<'a> {
    pub current: [f64; 2],
    pub forces: Option<&'a Environment>,
}

impl<'a> Surroundings<'a> {
    /// The surroundings an environment makes: its mean current, its wind and waves.
    pub fn of(environment: &'a Environment) -> Self {
        let c = environment.config().current;
        Self {
            current: [c.speed * c.direction.cos(), c.speed * c.direction.sin()],
            forces: Some(environment),
        }
    }

    /// The mean force on a hull at heading `psi` moving at `nu` through the water (body
    /// frame): wind acts on the velocity over the ground, the current's added.
    fn mean_force(&self, psi: f64, nu: &Vector3<f64>) -> Vector3<f64> {
        let Some(environment) = self.forces else {
            return Vector3::zeros();
        };
        let current = Heading::of(psi).to_body(self.current);
        Vector3::from(environment.mean_force(psi, [nu[0] + current[0], nu[1] + current[1]]))
    }
}

/// One sample: None if the vessel can make this turn, else what it would need. The
/// solve starts from the last sample's turn, where there was one: far from it, against
/// a strong force, Newton's method from a cold start can miss a turn that exists.
fn demand(
    vessel: &VesselParams,
    p: &TrajectoryPoint,
    surroundings: &Surroundings,
    last: &mut Option<SteadyTurn>,
) -> Option<Infeasible> {
    let current = surroundings.current;
    let (speed, turn_rate) = through_water(p, current);
    if speed < 1e-3 {
        return None;
    }
    let course = (p.velocity[1] - current[1]).atan2(p.velocity[0] - current[0]);
    let external = |beta: f64, nu: &Vector3<f64>| surroundings.mean_force(course - beta, nu);
    let within = |d: f64, w: f64| d.abs() <= vessel.rudder.limit && w.abs() <= vessel.shaft.limit;
    let solve_with = |share: f64, start: Option<&SteadyTurn>| {
        let force = |beta: f64, nu: &Vector3<f64>| share * external(beta, nu);
        solve_turn_against(vessel, speed, 0.0, turn_rate, &force, start).ok()
    };
    let turn = last
        .as_ref()
        .and_then(|t| solve_with(1.0, Some(t)))
        .or_else(|| solve_with(1.0, None))
        .or_else(|| by_continuation(solve_with));
    *last = turn;
    if matches!(turn, Some(t) if within(t.rudder_angle, t.shaft_speed)) {
        return None;
    }
    let environment_force = turn.map_or(0.0, |t| {
        let f = external(t.sideslip, &Vector3::new(t.u, t.v, t.r));
        f[0].hypot(f[1])
    });
    Some(Infeasible {
        from: p.time,
        to: p.time,
        position: p.position,
        speed,
        turn_rate,
        rudder_angle: turn.map(|t| t.rudder_angle),
        shaft_speed: turn.map(|t| t.shaft_speed),
        environment_force,
    })
}

/// Smallest step of the force's share in [`by_continuation`].
const MIN_SHARE_STEP: f64 = 1.0 / 256.0;

/// The turn against the whole force, reached from the calm-water turn by raising the
/// force's share step by step, each solve starting from the last. Newton's method from a
/// cold start against a strong force can miss a turn that exists (at the first sample
/// after the start ramp there is no last turn to start from); this finds it, or shows
/// that the branch of turns from calm water ends before the whole force.
fn by_continuation(
    solve: impl Fn(f64, Option<&SteadyTurn>) -> Option<SteadyTurn>,
) -> Option<SteadyTurn> {
    let mut turn = solve(0.0, None)?;
    let (mut share, mut step) = (0.0f64, 0.25f64);
    while share < 1.0 {
        let next = (share + step).min(1.0);
        match solve(next, Some(&turn)) {
            Some(t) => (turn, share, step) = (t, next, (2.0 * step).min(0.5)),
            None if step > MIN_SHARE_STEP => step *= 0.5,
            None => return None,
        }
    }
    Some(turn)
}

/// How far a demand is beyond the vessel: the larger of its rudder and shaft ratios.
fn excess(vessel: &VesselParams, d: &Infeasible) -> f64 {
    match (d.rudder_angle, d.shaft_speed) {
        (Some(r), Some(w)) => (r.abs() / vessel.rudder.limit).max(w.abs() / vessel.shaft.limit),
        _ => f64::INFINITY,
    }
}

/// The stretches of the first `duration` s of `trajectory` (after its start ramp) that
/// the vessel cannot follow in its `surroundings`, worst sample of each reported.
pub fn check_path(
    trajectory: &Trajectory,
    duration: f64,
    vessel: &VesselParams,
    surroundings: &Surroundings,
) -> Vec<Infeasible> {
    let samples = ((duration / SAMPLE_S) as usize).min(MAX_SAMPLES);
    let mut stretches: Vec<Infeasible> = Vec::new();
    let mut open = false;
    let mut last = None;
    for k in 0..=samples {
        let p = trajectory.at(k as f64 * duration / samples.max(1) as f64);
        let found = if p.ramping {
            None
        } else {
            demand(vessel, &p, surroundings, &mut last)
        };
        match (found, open, stretches.last_mut()) {
            (Some(d), true, Some(last)) => {
                last.to = d.from;
                if excess(vessel, &d) > excess(vessel, last) {
                    *last = Infeasible {
                        from: last.from,
                        ..d
                    };
                }
            }
            (Some(d), _, _) => {
                stretches.push(d);
                open = true;
            }
            (None, _, _) => open = false,
        }
    }
    stretches
}

#[cfg(test)]
mod tests {
    use super::*;
    use trajectory::TrajectoryConfig;

    fn circle(radius: f64) -> Trajectory {
        Trajectory::new(&TrajectoryConfig::circle(radius, 0.13)).unwrap()
    }

    #[test]
    fn the_paper_circle_is_feasible_in_calm_water_and_a_tight_one_is_not() {
        let vessel = VesselParams::default();
        let calm = Surroundings::default();
        assert!(check_path(&circle(11.0), 600.0, &vessel, &calm).is_empty());
        let tight = check_path(&circle(1.5), 600.0, &vessel, &calm);
        assert_eq!(tight.len(), 1, "one stretch, the whole circle: {tight:?}");
        let rudder = tight[0].rudder_angle.unwrap_or(f64::INFINITY).abs();
        assert!(rudder > vessel.rudder.limit, "{}", tight[0]);
        println!("{}", tight[0]);
    }

    #[test]
    fn a_current_makes_the_downstream_turn_too_tight() {
        let vessel = VesselParams::default();
        let east = Surroundings {
            current: [0.0, 0.06],
            forces: None,
        };
        let found = check_path(&circle(11.0), 600.0, &vessel, &east);
        assert!(!found.is_empty(), "0.06 m/s across an 0.13 m/s circle");
        for stretch in &found {
            println!("{stretch}");
            // Downstream: slower through the water than over the ground.
            assert!(stretch.speed < 0.13, "{stretch}");
        }
        let slower = Surroundings {
            current: [0.0, 0.03],
            forces: None,
        };
        assert!(check_path(&circle(11.0), 600.0, &vessel, &slower).is_empty());
    }

    /// Waves from 300 deg at H_s 2.3 m full scale on the paper's sine: the first sample
    /// after the start ramp has no last turn to start from, and Newton's method from a
    /// cold start against that drift missed a turn that exists (the same waves at 2.8 m
    /// found it). Raised from calm water, the turn is found at every height up to 3.5 m.
    #[test]
    fn a_turn_a_cold_start_misses_is_found_from_calm_water() {
        use vessel_model::environment::{EnvironmentConfig, WaveConfig};
        let vessel = VesselParams::default();
        let sine = Trajectory::new(&TrajectoryConfig::paper_sine()).unwrap();
        for hs in [2.1, 2.3, 2.5, 2.8, 3.5] {
            let environment = Environment::new(EnvironmentConfig {
                waves: WaveConfig::fully_developed(hs, 300f64.to_radians()),
                ..EnvironmentConfig::default()
            })
            .unwrap();
            let found = check_path(&sine, 400.0, &vessel, &Surroundings::of(&environment));
            assert!(found.is_empty(), "H_s {hs} m: {:?}", found.first());
        }
    }

    /// The `moderate` sea's waves alone, no current and no wind: from ahead of the
    /// paper's sine its mean drift is held; from abeam, where the hull meets them with
    /// its whole length, it is not, on one leg of each wavelength.
    #[test]
    fn beam_waves_make_the_sine_infeasible_where_head_waves_do_not() {
        use vessel_model::environment::{CurrentConfig, SeaState, WindConfig};
        let vessel = VesselParams::default();
        let sine = Trajectory::new(&TrajectoryConfig::paper_sine()).unwrap();
        let waves_from = |deg: f64| {
            let mut config = SeaState::Moderate.environment(7);
            config.current = CurrentConfig::default();
            config.wind = WindConfig::default();
            config.waves.from = deg.to_radians();
            Environment::new(config).unwrap()
        };
        let check = |environment: &Environment| {
            check_path(&sine, 800.0, &vessel, &Surroundings::of(environment))
        };
        let head = check(&waves_from(0.0));
        assert!(head.is_empty(), "{head:?}");
        let beam = check(&waves_from(90.0));
        assert!(!beam.is_empty());
        for stretch in &beam {
            println!("{stretch}");
            assert!(stretch.environment_force > 0.2, "{stretch}");
        }
    }
}
