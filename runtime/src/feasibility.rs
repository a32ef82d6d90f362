//! Can the vessel follow the path? (docs/controller.md C20.) Every couple of seconds
//! along the path, the turn the hull must make through the water, at the speed it must
//! make through the water, is solved as a steady turn of the simulated vessel; where that
//! turn needs more rudder or shaft speed than the vessel has, the path asks too much. In
//! a current the turn through the water is not the turn over the ground: upstream the
//! hull goes faster through the water and turns wider, downstream slower and tighter.

use trajectory::{Trajectory, TrajectoryPoint};
use vessel_model::steady_turn::solve_steady_turn;
use vessel_model::VesselParams;

/// A stretch of the path the vessel cannot follow.
#[derive(Debug, Clone, PartialEq)]
pub struct Infeasible {
    /// Mission times of the first and last sample found infeasible, s.
    pub from: f64,
    pub to: f64,
    /// Where the worst sample is, NED, m.
    pub position: [f64; 2],
    /// The worst sample's speed and turn rate through the water, m/s and rad/s.
    pub speed: f64,
    pub turn_rate: f64,
    /// The rudder angle and shaft speed its steady turn needs (rad, rad/s); None where
    /// no steady turn exists at all.
    pub rudder_angle: Option<f64>,
    pub shaft_speed: Option<f64>,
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
        }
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

/// One sample: None if the vessel can make this turn, else what it would need.
fn demand(vessel: &VesselParams, p: &TrajectoryPoint, current: [f64; 2]) -> Option<Infeasible> {
    let (speed, turn_rate) = through_water(p, current);
    if speed < 1e-3 {
        return None;
    }
    let within = |d: f64, w: f64| d.abs() <= vessel.rudder.limit && w.abs() <= vessel.shaft.limit;
    let turn = solve_steady_turn(vessel, speed, turn_rate).ok();
    if matches!(turn, Some(t) if within(t.rudder_angle, t.shaft_speed)) {
        return None;
    }
    Some(Infeasible {
        from: p.time,
        to: p.time,
        position: p.position,
        speed,
        turn_rate,
        rudder_angle: turn.map(|t| t.rudder_angle),
        shaft_speed: turn.map(|t| t.shaft_speed),
    })
}

/// How far a demand is beyond the vessel: the larger of its rudder and shaft ratios.
fn excess(vessel: &VesselParams, d: &Infeasible) -> f64 {
    match (d.rudder_angle, d.shaft_speed) {
        (Some(r), Some(w)) => (r.abs() / vessel.rudder.limit).max(w.abs() / vessel.shaft.limit),
        _ => f64::INFINITY,
    }
}

/// The stretches of the first `duration` s of `trajectory` (after its start ramp) that
/// the vessel cannot follow in a constant `current`, worst sample of each reported.
pub fn check_path(
    trajectory: &Trajectory,
    duration: f64,
    vessel: &VesselParams,
    current: [f64; 2],
) -> Vec<Infeasible> {
    let samples = ((duration / SAMPLE_S) as usize).min(MAX_SAMPLES);
    let mut stretches: Vec<Infeasible> = Vec::new();
    let mut open = false;
    for k in 0..=samples {
        let p = trajectory.at(k as f64 * duration / samples.max(1) as f64);
        let found = if p.ramping {
            None
        } else {
            demand(vessel, &p, current)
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
        let mut config = TrajectoryConfig::paper_circle();
        if let trajectory::Shape::Circle { radius: r, .. } = &mut config.shape {
            *r = radius;
        }
        Trajectory::new(&config).unwrap()
    }

    #[test]
    fn the_paper_circle_is_feasible_in_calm_water_and_a_tight_one_is_not() {
        let vessel = VesselParams::default();
        assert!(check_path(&circle(11.0), 600.0, &vessel, [0.0, 0.0]).is_empty());
        let tight = check_path(&circle(1.5), 600.0, &vessel, [0.0, 0.0]);
        assert_eq!(tight.len(), 1, "one stretch, the whole circle: {tight:?}");
        let rudder = tight[0].rudder_angle.unwrap_or(f64::INFINITY).abs();
        assert!(rudder > vessel.rudder.limit, "{}", tight[0]);
        println!("{}", tight[0]);
    }

    #[test]
    fn a_current_makes_the_downstream_turn_too_tight() {
        let vessel = VesselParams::default();
        let east = [0.0, 0.06];
        let found = check_path(&circle(11.0), 600.0, &vessel, east);
        assert!(!found.is_empty(), "0.06 m/s across an 0.13 m/s circle");
        for stretch in &found {
            println!("{stretch}");
            // Downstream: slower through the water than over the ground.
            assert!(stretch.speed < 0.13, "{stretch}");
        }
        assert!(check_path(&circle(11.0), 600.0, &vessel, [0.0, 0.03]).is_empty());
    }
}
