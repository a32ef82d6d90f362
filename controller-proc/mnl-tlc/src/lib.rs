//! The MNL-TLC trajectory-tracking controller, as plain Rust with no IPC (`controller-proc`
//! runs it as a node of the process set, `vessel sim` in process). Each of the paper's four nested loops is a type of its own with a nominal
//! (open-loop) part and a feedback part:
//!
//! | loop | module | equations |
//! |---|---|---|
//! | lateral-force generation | [`lateral_force`] | (19), (25)-(32) |
//! | 1 translational kinematics P -> V | [`translational_kinematics`] | (17), (22), (37), (38), (42) |
//! | 2 translational dynamics V -> F | [`translational_dynamics`] | (18), (23), (39), (43) |
//! | 3 rotational kinematics psi -> r | [`rotational_kinematics`] | (20), (40), (44), (45) |
//! | 4 rotational dynamics r -> N | [`rotational_dynamics`] | (21), (24), (41), (46) |
//! | allocation | [`allocation`] | (49)-(53) |
//! | gains | [`gains`] | (47)-(48) |
//! | pseudo-differentiator | [`pseudo_differentiator`] | (22) |
//! | stability margins of a kinematics loop | [`margins`] | (42), (45) linearised |
//! | current estimate (not in the paper) | [`current_observer`] | (2) on nu_r |
//!
//! The vessel-model terms the inversions need (F_H, F_D, N_H, N_D, thrust, lift, drag)
//! are `vessel-model`'s own functions, evaluated with the controller's own model
//! parameters, so each equation lives in one place.

pub mod allocation;
pub mod config;
pub mod controller;
pub mod current_observer;
pub mod gains;
pub mod lateral_force;
pub mod margins;
pub mod pseudo_differentiator;
pub mod rotational_dynamics;
pub mod rotational_kinematics;
pub mod translational_dynamics;
pub mod translational_kinematics;
pub mod wave_filter;

pub use config::{ConfigError, ControllerConfig};
pub use controller::{ControllerSignals, IntegratorState, MnlTlc};

/// The nominal trajectory at one instant, as the planner publishes it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub time: f64,
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub acceleration: [f64; 2],
    /// Course chi_nom of the path, rad, continuous.
    pub course: f64,
    /// Still on the start-up speed ramp from rest (C14): step 2's model turns wait for
    /// its end (docs/controller.md C23).
    pub ramping: bool,
}

impl Reference {
    /// The reference carried to time `t` along its velocity and acceleration (second
    /// order; for the short gaps of a late wake-up).
    pub fn extrapolated_to(&self, t: f64) -> Self {
        let tau = t - self.time;
        // At its own instant (always, in lockstep and in process): itself, exactly.
        if tau == 0.0 {
            return *self;
        }
        let (_, _, course_rate) = lateral_force::reference_kinematics(self);
        let p = |i: usize| {
            self.position[i] + self.velocity[i] * tau + 0.5 * self.acceleration[i] * tau * tau
        };
        let v = |i: usize| self.velocity[i] + self.acceleration[i] * tau;
        Self {
            time: t,
            position: [p(0), p(1)],
            velocity: [v(0), v(1)],
            acceleration: self.acceleration,
            course: self.course + course_rate * tau,
            ramping: self.ramping,
        }
    }

    /// The reference carried to time `t` at its own speed and course rate: a constant
    /// turn, for a reference lost for seconds (docs/controller.md C26).
    /// Unlike [`Reference::extrapolated_to`], a circle stays a circle and a straight line
    /// a straight line however long the coast; the speed is held, not integrated.
    pub fn coasted_to(&self, t: f64) -> Self {
        let tau = t - self.time;
        let (speed, _, course_rate) = lateral_force::reference_kinematics(self);
        if tau == 0.0 || speed < 1e-9 {
            return Self { time: t, ..*self };
        }
        let chi0 = self.velocity[1].atan2(self.velocity[0]);
        let chi = chi0 + course_rate * tau;
        // The integral of speed * (cos chi, sin chi) over the turn; its straight-line
        // limit where the turn is too slight to divide by.
        let turn = course_rate * tau;
        let (dx, dy) = if turn.abs() < 1e-6 {
            let mid = chi0 + 0.5 * turn;
            (speed * tau * mid.cos(), speed * tau * mid.sin())
        } else {
            let radius = speed / course_rate;
            (
                radius * (chi.sin() - chi0.sin()),
                radius * (chi0.cos() - chi.cos()),
            )
        };
        let (velocity, normal) = (
            [speed * chi.cos(), speed * chi.sin()],
            [-chi.sin(), chi.cos()],
        );
        let centripetal = speed * course_rate;
        Self {
            time: t,
            position: [self.position[0] + dx, self.position[1] + dy],
            velocity,
            acceleration: [centripetal * normal[0], centripetal * normal[1]],
            course: self.course + turn,
            ramping: self.ramping,
        }
    }
}

/// The measured motion state (Assumption 3: all of it is measured).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    pub x: f64,
    pub y: f64,
    pub psi: f64,
    pub u: f64,
    pub v: f64,
    pub r: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper circle's reference at angle `theta` round it: radius 11 m, 0.13 m/s,
    /// counter-clockwise seen from above in NED (course increasing).
    fn on_circle(theta: f64, time: f64) -> Reference {
        let (radius, speed) = (11.0, 0.13);
        let omega = speed / radius;
        Reference {
            time,
            position: [radius * theta.cos(), radius * theta.sin()],
            velocity: [-speed * theta.sin(), speed * theta.cos()],
            acceleration: [-speed * omega * theta.cos(), -speed * omega * theta.sin()],
            course: theta + std::f64::consts::FRAC_PI_2,
            ramping: false,
        }
    }

    #[test]
    fn a_coasted_circle_stays_on_its_circle() {
        let start = on_circle(0.3, 100.0);
        let tau = 60.0;
        let coasted = start.coasted_to(100.0 + tau);
        let expected = on_circle(0.3 + 0.13 / 11.0 * tau, 100.0 + tau);
        for i in 0..2 {
            assert!((coasted.position[i] - expected.position[i]).abs() < 1e-9);
            assert!((coasted.velocity[i] - expected.velocity[i]).abs() < 1e-12);
            assert!((coasted.acceleration[i] - expected.acceleration[i]).abs() < 1e-12);
        }
        assert!((coasted.course - expected.course).abs() < 1e-12);
        // Second order leaves the circle: 60 s round it is 0.7 rad of turn.
        let second_order = start.extrapolated_to(100.0 + tau);
        let off = (second_order.position[0] - expected.position[0])
            .hypot(second_order.position[1] - expected.position[1]);
        assert!(off > 0.05, "second order off by only {off} m");
    }

    #[test]
    fn a_coasted_straight_line_and_a_reference_at_rest() {
        let line = Reference {
            time: 0.0,
            position: [1.0, 2.0],
            velocity: [0.3, 0.4],
            acceleration: [0.0, 0.0],
            course: 0.4f64.atan2(0.3),
            ramping: false,
        };
        let coasted = line.coasted_to(10.0);
        assert!((coasted.position[0] - 4.0).abs() < 1e-12);
        assert!((coasted.position[1] - 6.0).abs() < 1e-12);
        assert_eq!(coasted.acceleration, [0.0, 0.0]);
        let rest = Reference {
            velocity: [0.0, 0.0],
            ..line
        };
        assert_eq!(rest.coasted_to(10.0).position, rest.position);
        assert_eq!(rest.coasted_to(10.0).time, 10.0);
    }
}
