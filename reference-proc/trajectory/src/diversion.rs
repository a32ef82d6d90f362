//! Where the reference goes when the shore orders hold or return (docs/shore.md): it
//! leaves the mission's trajectory at the order's instant, at the point it had reached,
//! on the course it had, and runs on at the mission's speed.
//!
//! - hold: a loiter, a circle to starboard through that point, tangent to that course.
//!   An under-actuated boat cannot stop on a point and keep steering; circling it is
//!   the station a trajectory tracker can hold.
//! - return: the shortest way home a boat turning one way can take: on the hold's circle
//!   until the course points at the mission's start (the NED origin), straight there,
//!   then a loiter through it. With the start inside that circle, it holds.

use crate::geometry::{Circle, PathGeometry, PathPoint};
use crate::TrajectoryPoint;

/// The loiter radius when the mission names none, m (CyberShip II turns on about
/// 2 m at full rudder and the paper's speeds; 5 m leaves margin to correct).
pub const DEFAULT_LOITER_RADIUS: f64 = 5.0;

/// What the shore asked the reference to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiversionKind {
    Hold,
    ReturnToStart,
}

/// A trajectory taken over from another at `start.time`.
pub struct Diversion {
    t0: f64,
    speed: f64,
    /// A return: the turn towards home (its arc length) and the straight leg after it.
    home: Option<HomeLeg>,
    /// Arc length at which the final loiter starts (0 for a hold).
    path_length: f64,
    loiter: Loiter,
}

/// A circle to starboard through `start`, tangent to its course.
#[derive(Debug, Clone, Copy)]
struct Loiter {
    start: [f64; 2],
    course: f64,
    circle: Circle,
}

impl Loiter {
    fn new(start: [f64; 2], course: f64, radius: f64) -> Self {
        Self {
            start,
            course,
            circle: Circle { radius, turn: 1.0 },
        }
    }

    /// The circle through the origin heading north, turned to `course` and moved to
    /// `start`.
    fn at(&self, s: f64) -> PathPoint {
        let p = self.circle.at(s);
        let (sin, cos) = self.course.sin_cos();
        PathPoint {
            position: [
                self.start[0] + cos * p.position[0] - sin * p.position[1],
                self.start[1] + sin * p.position[0] + cos * p.position[1],
            ],
            course: self.course + p.course,
            curvature: p.curvature,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct HomeLeg {
    turn: Loiter,
    turn_length: f64,
    straight_from: [f64; 2],
    course: f64,
}

impl HomeLeg {
    /// The turn on the circle to starboard through `p0` (course `course0`) until the
    /// course points at the origin, and the leg there: with d = origin - centre at
    /// angle phi and |d| = D > R, the tangent course is phi + asin(R / D) and the leg
    /// sqrt(D^2 - R^2) long. None with the origin inside the circle.
    fn new(p0: [f64; 2], course0: f64, radius: f64) -> Option<(Self, f64)> {
        let turn = Loiter::new(p0, course0, radius);
        let centre = [
            p0[0] - radius * course0.sin(),
            p0[1] + radius * course0.cos(),
        ];
        let d = [-centre[0], -centre[1]];
        let distance = d[0].hypot(d[1]);
        if distance <= radius * (1.0 + 1e-9) {
            return None;
        }
        let target = d[1].atan2(d[0]) + (radius / distance).asin();
        let sweep = (target - course0).rem_euclid(2.0 * std::f64::consts::PI);
        let turn_length = radius * sweep;
        let leg = (distance * distance - radius * radius).sqrt();
        let end = turn.at(turn_length);
        let home = Self {
            turn,
            turn_length,
            straight_from: end.position,
            course: end.course,
        };
        Some((home, turn_length + leg))
    }

    fn at(&self, s: f64) -> PathPoint {
        if s < self.turn_length {
            return self.turn.at(s);
        }
        let along = s - self.turn_length;
        PathPoint {
            position: [
                self.straight_from[0] + along * self.course.cos(),
                self.straight_from[1] + along * self.course.sin(),
            ],
            course: self.course,
            curvature: 0.0,
        }
    }
}

impl Diversion {
    /// Leaves the trajectory at `from` (its point at the order), at `speed` m/s.
    pub fn new(kind: DiversionKind, from: &TrajectoryPoint, speed: f64, radius: f64) -> Self {
        let (t0, p0, course) = (from.time, from.position, from.course);
        let hold = Self {
            t0,
            speed,
            home: None,
            path_length: 0.0,
            loiter: Loiter::new(p0, course, radius),
        };
        if kind == DiversionKind::Hold {
            return hold;
        }
        let Some((home, length)) = HomeLeg::new(p0, course, radius) else {
            return hold;
        };
        Self {
            loiter: Loiter::new(home.at(length).position, home.course, radius),
            home: Some(home),
            path_length: length,
            ..hold
        }
    }

    /// The diverted reference at mission time `t` (at or after the order).
    pub fn at(&self, t: f64) -> TrajectoryPoint {
        let s = self.speed * (t - self.t0).max(0.0);
        let point = match &self.home {
            Some(home) if s < self.path_length => home.at(s),
            _ => self.loiter.at(s - self.path_length),
        };
        let (tangent, normal) = (point.tangent(), point.normal());
        let centripetal = point.curvature * self.speed * self.speed;
        TrajectoryPoint {
            time: t,
            position: point.position,
            velocity: [tangent[0] * self.speed, tangent[1] * self.speed],
            acceleration: [normal[0] * centripetal, normal[1] * centripetal],
            course: point.course,
            curvature: point.curvature,
            ramping: false,
            path_complete: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Trajectory, TrajectoryConfig};

    fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    #[test]
    fn hold_leaves_the_trajectory_without_a_jump_and_circles_that_point() {
        let mission = Trajectory::new(&TrajectoryConfig::paper_sine()).unwrap();
        let from = mission.at(100.0);
        let hold = Diversion::new(DiversionKind::Hold, &from, 0.13, 5.0);
        let at0 = hold.at(100.0);
        assert!(distance(at0.position, from.position) < 1e-9);
        assert!(distance(at0.velocity, from.velocity) < 1e-6);
        // A full lap later it is back; half a lap, a diameter away.
        let lap = 2.0 * std::f64::consts::PI * 5.0 / 0.13;
        assert!(distance(hold.at(100.0 + lap).position, from.position) < 1e-6);
        let across = distance(hold.at(100.0 + lap / 2.0).position, from.position);
        assert!((across - 10.0).abs() < 1e-6, "{across}");
    }

    #[test]
    fn return_reaches_the_start_and_loiters_through_it() {
        let mission = Trajectory::new(&TrajectoryConfig::paper_circle()).unwrap();
        let from = mission.at(200.0);
        let back = Diversion::new(DiversionKind::ReturnToStart, &from, 0.13, 3.0);
        assert!(back.home.is_some(), "the start is outside the 3 m loiter");
        assert!(distance(back.at(200.0).position, from.position) < 1e-9);
        // Continuous where the turn meets the leg home.
        let home = back.home.unwrap();
        let joint = 200.0 + home.turn_length / 0.13;
        assert!(distance(back.at(joint - 1e-6).position, back.at(joint).position) < 1e-6);
        let arrive = 200.0 + back.path_length / 0.13;
        let miss = distance(back.at(arrive).position, [0.0, 0.0]);
        assert!(miss < 1e-9, "{miss} m from the start");
        // Every later point stays on the loiter through the start.
        for k in 1..50 {
            let p = back.at(arrive + k as f64 * 10.0).position;
            assert!(distance(p, [0.0, 0.0]) <= 6.0 + 1e-9, "{p:?}");
        }
        // The start inside the circle: it holds.
        let mut near = mission.at(1.0);
        (near.position, near.course) = ([1.0, 0.0], std::f64::consts::FRAC_PI_2);
        let held = Diversion::new(DiversionKind::ReturnToStart, &near, 0.13, 3.0);
        assert!(held.home.is_none());
    }
}
