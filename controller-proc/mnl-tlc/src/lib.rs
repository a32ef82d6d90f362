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
pub mod pseudo_differentiator;
pub mod rotational_dynamics;
pub mod rotational_kinematics;
pub mod translational_dynamics;
pub mod translational_kinematics;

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
