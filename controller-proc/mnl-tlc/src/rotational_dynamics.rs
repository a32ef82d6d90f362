//! Loop 4, rotational dynamics r -> N ("steering inner loop"): nominal yaw moment by
//! inversion (21), (24) at the loop commands, plus PI feedback (46) on the yaw-rate error.

use nalgebra::Vector3;

use crate::allocation::Saturation;
use crate::config::{ControllerConfig, ControllerModel, Feedback};
use crate::gains::pi_coefficients;
use crate::pseudo_differentiator::PseudoDifferentiator;
use vessel_model::model;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotationalDynamicsOutput {
    /// Derivative of the yaw-rate command (22), rad/s^2.
    pub r_com_rate: f64,
    /// Nominal actuator yaw moment N_C,nom (24), N m.
    pub moment_nom: f64,
    /// Feedback moment N_ctrl (46), N m.
    pub moment_ctrl: f64,
    /// Yaw-rate error r_sen - r_com (36), rad/s.
    pub r_error: f64,
}

/// Nominal actuator yaw moment: N_nom = I_z rdot (21) (plus N_CR, zero at x_g = 0),
/// minus the hull's inertia and damping moments, N_C,nom = N_nom - N_H - N_D (24).
pub fn nominal_yaw_moment(
    m: &ControllerModel,
    nu_com: &Vector3<f64>,
    nu_com_rate: &Vector3<f64>,
) -> f64 {
    let rb = &m.rigid_body;
    let rigid = rb.I_z * nu_com_rate[2]
        + rb.m * rb.x_g * (nu_com_rate[1])
        + model::rigid_body_coriolis(rb, nu_com)[2]; // (21), (8)
    let hydro = model::added_mass_force(rb, nu_com, nu_com_rate)[2]; // (9)
    let damping = model::damping_force(&m.damping, nu_com)[2]; // (10)
    rigid - hydro - damping // (24)
}

#[derive(Debug, Clone)]
pub struct RotationalDynamics {
    differentiator: PseudoDifferentiator,
    feedback: Feedback,
    feedback_enabled: bool,
    gain_inertia: f64,
    integral: f64,
    step: f64,
}

impl RotationalDynamics {
    pub fn new(config: &ControllerConfig) -> Self {
        let n = &config.steering_inner.nominal;
        Self {
            differentiator: PseudoDifferentiator::new(n.zeta, n.omega_n, config.step),
            feedback: config.steering_inner.feedback,
            feedback_enabled: config.feedback_enabled,
            gain_inertia: config.yaw_gain_inertia(),
            integral: 0.0,
            step: config.step,
        }
    }

    pub fn reset(&mut self, r: f64) {
        self.differentiator.reset(r, 0.0);
        self.integral = 0.0;
    }

    /// PI coefficients (a411, a412) at time t.
    pub fn coefficients(&self, t: f64) -> (f64, f64) {
        let (w, wd) = self.feedback.omega_n.at(t);
        pi_coefficients(self.feedback.zeta, w, wd)
    }

    /// The integral of the error in the PI law, for checkpoints.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    pub fn set_integral(&mut self, value: f64) {
        self.integral = value;
    }

    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        t: f64,
        model: &ControllerModel,
        v_com: [f64; 2],
        v_com_rate: [f64; 2],
        r_com: f64,
        r_sen: f64,
        saturation: &Saturation,
    ) -> RotationalDynamicsOutput {
        self.differentiator.update(r_com); // (22)
        let r_com_rate = self.differentiator.rate();
        let nu_com = Vector3::new(v_com[0], v_com[1], r_com);
        let nu_com_rate = Vector3::new(v_com_rate[0], v_com_rate[1], r_com_rate);
        let moment_nom = nominal_yaw_moment(model, &nu_com, &nu_com_rate);
        let r_error = r_sen - r_com; // (36)
        let mut moment_ctrl = 0.0;
        if self.feedback_enabled {
            let (a1, a2) = self.coefficients(t);
            moment_ctrl = -self.gain_inertia * (a1 * r_error + a2 * self.integral); // (46)
            if Saturation::allows(-r_error, saturation.yaw) {
                self.integral += r_error * self.step;
            }
        }
        RotationalDynamicsOutput {
            r_com_rate,
            moment_nom,
            moment_ctrl,
            r_error,
        }
    }
}
