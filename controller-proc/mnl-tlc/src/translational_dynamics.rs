//! Loop 2, translational dynamics V -> F ("guidance inner loop"): nominal surge force by
//! inversion (18), (23) at the velocity command, plus PI feedback (43) on the surge error.
//! The vessel has no lateral actuator, so F_y,ctrl is not used (section III-B); the
//! lateral velocity error is fed to the heading instead (44), in loop 3.

use nalgebra::Vector3;

use crate::allocation::Saturation;
use crate::config::{ControllerConfig, ControllerModel, NominalVelocityRate, PairFeedback};
use crate::gains::pi_coefficients;
use crate::pseudo_differentiator::PseudoDifferentiator;
use crate::translational_kinematics::TranslationalKinematicsOutput;
use vessel_model::model;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TranslationalDynamicsOutput {
    /// Derivative of the velocity command from the pseudo-differentiator (22), m/s^2.
    pub v_com_rate: [f64; 2],
    /// Nominal actuator surge force F_Cx,nom (23), N.
    pub force_nom: f64,
    /// Feedback surge force F_x,ctrl (43), N.
    pub force_ctrl: f64,
    /// Velocity errors V_err = V_sen - V_com (34), m/s.
    pub velocity_error: [f64; 2],
}

/// Nominal actuator surge force: F_x,nom = m udot - m r v (18) (with the rigid-body
/// Coriolis term in full, so x_g != 0 is handled), minus the hydrodynamic inertia and
/// damping forces the hull supplies, F_Cx,nom = F_x,nom - F_H,x - F_D,x (23). Every
/// non-derivative term at the loop commands nu_com (docs/controller.md C11).
pub fn nominal_surge_force(
    m: &ControllerModel,
    nu_com: &Vector3<f64>,
    nu_com_rate: &Vector3<f64>,
) -> f64 {
    let rb = &m.rigid_body;
    let rigid = rb.m * nu_com_rate[0] + model::rigid_body_coriolis(rb, nu_com)[0]; // (18)
    let hydro = model::added_mass_force(rb, nu_com, nu_com_rate)[0]; // (6)
    let damping = model::damping_force(&m.damping, nu_com)[0]; // (7)
    rigid - hydro - damping // (23)
}

/// Loop 1's velocity command, split as (17) + (42) builds it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// V_com = V_nom + V_ctrl, m/s.
    pub v_com: [f64; 2],
    /// (17) on the path's own velocity, m/s, and its rate worked out from the path's
    /// acceleration (C29), m/s^2.
    pub v_path: [f64; 2],
    pub v_path_rate: [f64; 2],
}

impl From<&TranslationalKinematicsOutput> for VelocityCommand {
    fn from(loop1: &TranslationalKinematicsOutput) -> Self {
        Self {
            v_com: loop1.v_com,
            v_path: loop1.v_path,
            v_path_rate: loop1.v_path_rate,
        }
    }
}

#[derive(Debug, Clone)]
pub struct TranslationalDynamics {
    /// (22) on V_com, or with the analytic rate on V_com - V_path alone (C29).
    differentiators: [PseudoDifferentiator; 2],
    analytic_rate: bool,
    /// The velocity the last reset started from, until the first step: with the analytic
    /// rate the filters start from it less that step's V_path (C29).
    reset_to: Option<[f64; 2]>,
    feedback: PairFeedback,
    feedback_enabled: bool,
    gain_mass: f64,
    integral: f64,
    step: f64,
}

impl TranslationalDynamics {
    pub fn new(config: &ControllerConfig) -> Self {
        let n = &config.guidance_inner.nominal;
        Self {
            differentiators: [0, 1]
                .map(|i| PseudoDifferentiator::new(n.zeta[i], n.omega_n[i], config.step)),
            analytic_rate: config.nominal_velocity_rate == NominalVelocityRate::Analytic,
            reset_to: None,
            feedback: config.guidance_inner.feedback,
            feedback_enabled: config.feedback_enabled,
            gain_mass: config.surge_gain_mass(),
            integral: 0.0,
            step: config.step,
        }
    }

    /// Starts (22) at `velocity` with zero rate, at the next step (C2, C29).
    pub fn reset(&mut self, velocity: [f64; 2]) {
        self.reset_to = Some(velocity);
        self.integral = 0.0;
    }

    /// Surge PI coefficients (a211, a212) at time t.
    pub fn surge_coefficients(&self, t: f64) -> (f64, f64) {
        let (w, wd) = self.feedback.omega_n[0].at(t);
        pi_coefficients(self.feedback.zeta[0], w, wd)
    }

    /// The integral of the error in the PI law, for checkpoints.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    pub fn set_integral(&mut self, value: f64) {
        self.integral = value;
    }

    /// `v_sen` is the measured velocity through the water (docs/controller.md C18).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        t: f64,
        model: &ControllerModel,
        command: &VelocityCommand,
        r_com: f64,
        r_nom: f64,
        v_sen: [f64; 2],
        saturation: &Saturation,
    ) -> TranslationalDynamicsOutput {
        let v_com = command.v_com;
        let v_com_rate = self.command_rate(command);
        let nu_com = Vector3::new(v_com[0], v_com[1], r_com);
        let nu_com_rate = Vector3::new(v_com_rate[0], v_com_rate[1], 0.0);
        let force_nom = nominal_surge_force(model, &nu_com, &nu_com_rate);
        let velocity_error = [v_sen[0] - v_com[0], v_sen[1] - v_com[1]]; // (34)
        let mut force_ctrl = 0.0;
        if self.feedback_enabled {
            let (a1, a2) = self.surge_coefficients(t);
            // (43), first row of K_P2 = m [[a211, r_nom], ...]: the r_nom v_err term cancels
            // the coupling of (39).
            force_ctrl = -self.gain_mass
                * (a1 * velocity_error[0] + r_nom * velocity_error[1] + a2 * self.integral);
            // Held on the shaft's limit only: under steerage's floor (C27) the boat runs
            // faster than commanded, and the integral keeps that for after the boost (C19).
            if Saturation::allows(-velocity_error[0], saturation.shaft) {
                self.integral += velocity_error[0] * self.step;
            }
        }
        TranslationalDynamicsOutput {
            v_com_rate,
            force_nom,
            force_ctrl,
            velocity_error,
        }
    }

    /// d/dt V_com: (22) on V_com (the paper), or V_path's analytic rate plus (22) on
    /// V_com - V_path, the feedback and loop 1's filter lag (C29). At Table I's 1/27 and
    /// 1/21 rad/s, (22) on V_com gives the path's acceleration tens of seconds late.
    fn command_rate(&mut self, command: &VelocityCommand) -> [f64; 2] {
        // (22) filters V_com less the part whose rate is known: nothing, or V_path.
        let (offset, base) = if self.analytic_rate {
            (command.v_path, command.v_path_rate)
        } else {
            ([0.0, 0.0], [0.0, 0.0])
        };
        let mut rate = base;
        for (i, d) in self.differentiators.iter_mut().enumerate() {
            if let Some(v) = self.reset_to {
                d.reset(v[i] - offset[i], 0.0);
            }
            d.update(command.v_com[i] - offset[i]); // (22)
            rate[i] += d.rate();
        }
        self.reset_to = None;
        rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::allocate;

    /// One step of loop 2 at the paper's speed with the boat `surge_error` m/s off its
    /// command, under `saturation`; the integral it leaves.
    fn integral_after(surge_error: f64, saturation: &Saturation) -> f64 {
        let config = ControllerConfig::default();
        let mut lp = TranslationalDynamics::new(&config);
        lp.reset([0.13, 0.0]);
        let v_sen = [0.13 + surge_error, 0.0];
        let command = VelocityCommand {
            v_com: [0.13, 0.0],
            ..Default::default()
        };
        lp.update(0.0, &config.model, &command, 0.0, 0.0, v_sen, saturation);
        lp.integral()
    }

    /// Steerage first (C27) turns the shaft faster than the surge force asks: the boat runs
    /// ahead of its command. Loop 1's integrator holds (less force cannot be had), but
    /// loop 2's integrates on, so the boat gives the lead back once the boost ends (C19).
    /// At the shaft's own limit it holds as before.
    #[test]
    fn loop_2_integrates_under_steerage_s_floor_and_holds_at_the_shaft_s_limit() {
        let c = ControllerConfig::default();
        let floored = allocate(&c.model, &c.guards, 0.05, 0.02, 0.0);
        assert!(
            floored.surge_floored && !floored.shaft_saturated,
            "{floored:?}"
        );
        let s = Saturation::of(&floored, 0.02, true);
        assert_eq!((s.surge, s.shaft), (-1.0, 0.0));
        assert!(integral_after(0.01, &s) > 0.0, "runs ahead: integrates");
        let full_ahead = allocate(&c.model, &c.guards, 10.0, 0.0, 0.0);
        let s = Saturation::of(&full_ahead, 0.0, true);
        assert_eq!(s.shaft, 1.0);
        assert_eq!(
            integral_after(-0.01, &s),
            0.0,
            "too slow at full shaft: holds"
        );
        assert!(integral_after(0.01, &s) > 0.0, "less thrust can be had");
    }

    /// With the analytic rate (C29), (22) filters only V_com - V_path: a path that speeds up at
    /// 0.01 m/s^2 gives that rate from the first step, where (22) on V_com at Table I's
    /// 1/27 rad/s has not yet given a tenth of it.
    #[test]
    fn the_analytic_rate_gives_the_path_s_rate_where_22_lags_it() {
        let rate_after = |rate, steps: usize| {
            let c = ControllerConfig {
                nominal_velocity_rate: rate,
                ..Default::default()
            };
            let mut lp = TranslationalDynamics::new(&c);
            lp.reset([0.05, 0.0]);
            let mut out = TranslationalDynamicsOutput::default();
            for k in 0..steps {
                let u = 0.05 + 0.01 * k as f64 * c.step;
                let command = VelocityCommand {
                    v_com: [u, 0.0],
                    v_path: [u, 0.0],
                    v_path_rate: [0.01, 0.0],
                };
                let free = Saturation::default();
                out = lp.update(0.0, &c.model, &command, 0.0, 0.0, [u, 0.0], &free);
            }
            out.v_com_rate[0]
        };
        let analytic = rate_after(NominalVelocityRate::Analytic, 1000);
        assert!((analytic - 0.01).abs() < 1e-12, "{analytic}");
        let paper = rate_after(NominalVelocityRate::PseudoDifferentiator, 100);
        assert!(paper < 0.001, "{paper}");
    }
}
