//! Loop 3, rotational kinematics psi -> r ("steering outer loop"): the heading command
//! from psi_nom and the sideslip-error correction (44), its pseudo-differentiated rate as
//! r_nom (20), and PI feedback (45) on the heading error.

use crate::allocation::Saturation;
use crate::config::{ControllerConfig, Feedback};
use crate::gains::{pi_coefficients, type2_coefficients};
use crate::lateral_force::low_speed_fade;
use crate::pseudo_differentiator::{FirstOrderLag, PseudoDifferentiator};

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotationalKinematicsOutput {
    /// Sideslip correction beta_ctrl after its lag (44), rad.
    pub beta_ctrl: f64,
    /// Heading command psi_com = psi_nom - beta_ctrl, rad.
    pub psi_com: f64,
    /// Nominal yaw rate from the pseudo-differentiated heading command (20), rad/s.
    pub r_nom: f64,
    /// Feedback yaw rate r_ctrl (45), rad/s.
    pub r_ctrl: f64,
    /// Yaw-rate command r_com = r_nom + r_ctrl, rad/s.
    pub r_com: f64,
    /// Heading error psi_sen - psi_com wrapped to (-pi, pi] (35), rad.
    pub psi_error: f64,
}

pub use vessel_model::model::wrap_angle;

/// Sideslip-error correction (44), docs/controller.md C10: beta_ctrl = atan(v_err / u_nom),
/// faded out at low speed. Printed, (44) only defines beta_ctrl; how it enters the
/// heading is ours: psi_com = psi_nom - lag(beta_ctrl). A sway deficit (v_err < 0: the
/// hull slides to port of its command) turns the bow to starboard, where surge supplies
/// the missing lateral velocity. The sign is tested in the closed loop.
pub fn sideslip_correction(v_error: f64, u_nom: f64, fade_speed: f64) -> f64 {
    v_error.atan2(u_nom.max(1e-9)) * low_speed_fade(u_nom, fade_speed)
}

#[derive(Debug, Clone)]
pub struct RotationalKinematics {
    differentiator: PseudoDifferentiator,
    sideslip_lag: FirstOrderLag,
    sideslip_enabled: bool,
    feedback: Feedback,
    feedback_enabled: bool,
    fade_speed: f64,
    type2: bool,
    integral: f64,
    /// The double integral of a Type-II loop (C21); zero otherwise.
    integral2: f64,
    step: f64,
}

impl RotationalKinematics {
    pub fn new(config: &ControllerConfig) -> Self {
        let n = &config.steering_outer.nominal;
        Self {
            differentiator: PseudoDifferentiator::new(n.zeta, n.omega_n, config.step),
            sideslip_lag: FirstOrderLag::new(config.sideslip_feedback.lag_omega, config.step),
            sideslip_enabled: config.sideslip_feedback.enabled && config.feedback_enabled,
            feedback: config.steering_outer.feedback,
            feedback_enabled: config.feedback_enabled,
            fade_speed: config.guards.fade_speed,
            type2: config.type2_kinematics,
            integral: 0.0,
            integral2: 0.0,
            step: config.step,
        }
    }

    pub fn reset(&mut self, psi: f64, r: f64) {
        self.differentiator.reset(psi, r);
        self.sideslip_lag.value = 0.0;
        self.integral = 0.0;
        self.integral2 = 0.0;
    }

    /// PI coefficients (a311, a312) at time t, and the Type-II a313 (C21; else 0).
    pub fn coefficients(&self, t: f64) -> (f64, f64, f64) {
        let (w, wd) = self.feedback.omega_n.at(t);
        if self.type2 {
            type2_coefficients(self.feedback.zeta, w)
        } else {
            let (a1, a2) = pi_coefficients(self.feedback.zeta, w, wd);
            (a1, a2, 0.0)
        }
    }

    /// The heading-error integral of (45), the sideslip lag of (44) and the Type-II
    /// double integral, for checkpoints.
    pub fn integral(&self) -> (f64, f64, f64) {
        (self.integral, self.sideslip_lag.value, self.integral2)
    }

    pub fn set_integral(&mut self, value: (f64, f64, f64)) {
        self.integral = value.0;
        self.sideslip_lag.value = value.1;
        self.integral2 = value.2;
    }

    pub fn update(
        &mut self,
        t: f64,
        psi_nom: f64,
        v_error: f64,
        u_nom: f64,
        psi_sen: f64,
        saturation: &Saturation,
    ) -> RotationalKinematicsOutput {
        let mut beta_ctrl = self.sideslip_lag.value;
        if self.sideslip_enabled {
            beta_ctrl =
                self.sideslip_lag
                    .update(sideslip_correction(v_error, u_nom, self.fade_speed));
            // (44)
        }
        let psi_com = psi_nom - beta_ctrl;
        self.differentiator.update(psi_com); // (22)
        let r_nom = self.differentiator.rate(); // (20)
        let psi_error = wrap_angle(psi_sen - psi_com); // (35)
        let mut r_ctrl = 0.0;
        if self.feedback_enabled {
            let (a1, a2, a3) = self.coefficients(t);
            r_ctrl = -a1 * psi_error - a2 * self.integral - a3 * self.integral2; // (45), C21
                                                                                 // More r_com asks for more yaw moment: a step pushes the moment by -psi_error.
            if Saturation::allows(-psi_error, saturation.yaw) {
                self.integral2 += self.integral * self.step;
                self.integral += psi_error * self.step;
            }
        }
        RotationalKinematicsOutput {
            beta_ctrl,
            psi_com,
            r_nom,
            r_ctrl,
            r_com: r_nom + r_ctrl,
            psi_error,
        }
    }
}
