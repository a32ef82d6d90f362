//! Loop 1, translational kinematics P -> V ("guidance outer loop"): nominal body
//! velocity from the pseudo-differentiated position command, plus PI feedback on the
//! position error expressed in the nominal body frame.

use nalgebra::{Matrix2, Vector2};

use crate::allocation::Saturation;
use crate::config::{ControllerConfig, PairFeedback};
use crate::gains::{pi_coefficients, type2_coefficients};
use crate::pseudo_differentiator::PseudoDifferentiator;
use vessel_model::model::Heading;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TranslationalKinematicsOutput {
    /// Nominal body velocity V_nom (17), m/s.
    pub v_nom: [f64; 2],
    /// (17) on the path's own velocity rather than (22)'s estimate of it, m/s, and its
    /// rate, m/s^2 (docs/controller.md C29).
    pub v_path: [f64; 2],
    pub v_path_rate: [f64; 2],
    /// Feedback velocity V_ctrl (42), m/s.
    pub v_ctrl: [f64; 2],
    /// Velocity command V_com = V_nom + V_ctrl, m/s.
    pub v_com: [f64; 2],
    /// Position error in the nominal body frame R_b (37): [along-track, cross-track], m.
    pub error_body: [f64; 2],
}

/// What loop 1 tracks: the position command and the nominal heading it is seen from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopOneCommand {
    pub p_com: [f64; 2],
    pub psi_nom: f64,
    pub r_nom: f64,
    /// The path's velocity less the current estimate, NED, m/s, and its rate, m/s^2:
    /// the path's acceleration less the estimate's rate (C29).
    pub v_through: [f64; 2],
    pub a_through: [f64; 2],
}

#[derive(Debug, Clone)]
pub struct TranslationalKinematics {
    differentiators: [PseudoDifferentiator; 2],
    feedback: PairFeedback,
    feedback_enabled: bool,
    type2: bool,
    integral: Vector2<f64>,
    /// The double integral of a Type-II loop (C21); zero otherwise.
    integral2: Vector2<f64>,
    step: f64,
}

/// Position error in the nominal body frame (37), docs/controller.md C9: R_b = R(psi_nom)^T P_err
/// with P_err = P_sen - P_com (33). The printed leading minus makes (42) destabilising.
pub fn body_frame_error(psi_nom: f64, p_sen: [f64; 2], p_com: [f64; 2]) -> [f64; 2] {
    body_frame_error_at(&Heading::of(psi_nom), p_sen, p_com)
}

/// [`body_frame_error`] with the rotation at psi_nom already known.
fn body_frame_error_at(nominal: &Heading, p_sen: [f64; 2], p_com: [f64; 2]) -> [f64; 2] {
    nominal.to_body([p_sen[0] - p_com[0], p_sen[1] - p_com[1]])
}

/// The rate of (17)'s V_nom = R(psi_nom)^T (P_com-dot - V_c): R^T turns `a_through`, the
/// rate of P_com-dot - V_c, into the nominal body frame, and that frame turns at r_nom,
/// which adds r_nom [v_nom, -u_nom] (docs/controller.md C29).
pub fn nominal_velocity_rate(
    nominal: &Heading,
    r_nom: f64,
    v_nom: [f64; 2],
    a_through: [f64; 2],
) -> [f64; 2] {
    let a = nominal.to_body(a_through);
    [a[0] + r_nom * v_nom[1], a[1] - r_nom * v_nom[0]]
}

impl TranslationalKinematics {
    pub fn new(config: &ControllerConfig) -> Self {
        let n = &config.guidance_outer.nominal;
        Self {
            differentiators: [0, 1]
                .map(|i| PseudoDifferentiator::new(n.zeta[i], n.omega_n[i], config.step)),
            feedback: config.guidance_outer.feedback,
            feedback_enabled: config.feedback_enabled,
            type2: config.type2_kinematics,
            integral: Vector2::zeros(),
            integral2: Vector2::zeros(),
            step: config.step,
        }
    }

    /// Starts the filters at the commanded position moving at the measured NED velocity.
    pub fn reset(&mut self, p_com: [f64; 2], velocity_ned: [f64; 2]) {
        for ((d, p), v) in self.differentiators.iter_mut().zip(p_com).zip(velocity_ned) {
            d.reset(p, v);
        }
        self.integral = Vector2::zeros();
        self.integral2 = Vector2::zeros();
    }

    /// K_P1 and K_I1 of (42) at time t: K_P1 = [[a111, r_nom], [-r_nom, a121]] cancels the
    /// rotation of (38); K_I1 = diag(a112, a122).
    pub fn gains(&self, t: f64, r_nom: f64) -> (nalgebra::Matrix2<f64>, nalgebra::Matrix2<f64>) {
        let (kp, ki, _) = self.type2_gains(t, r_nom);
        (kp, ki)
    }

    /// K_P1, K_I1 and, Type-II (C21), K_II1 = diag(a113, a123), zero otherwise.
    fn type2_gains(&self, t: f64, r_nom: f64) -> (Matrix2<f64>, Matrix2<f64>, Matrix2<f64>) {
        let c = [0, 1].map(|i| {
            let (w, wd) = self.feedback.omega_n[i].at(t);
            if self.type2 {
                type2_coefficients(self.feedback.zeta[i], w)
            } else {
                let (a1, a2) = pi_coefficients(self.feedback.zeta[i], w, wd);
                (a1, a2, 0.0)
            }
        });
        (
            Matrix2::new(c[0].0, r_nom, -r_nom, c[1].0),
            Matrix2::new(c[0].1, 0.0, 0.0, c[1].1),
            Matrix2::new(c[0].2, 0.0, 0.0, c[1].2),
        )
    }

    /// The integral of R_b in (42) and the Type-II double integral, for checkpoints.
    pub fn integral(&self) -> ([f64; 2], [f64; 2]) {
        (self.integral.into(), self.integral2.into())
    }

    pub fn set_integral(&mut self, value: ([f64; 2], [f64; 2])) {
        self.integral = Vector2::from(value.0);
        self.integral2 = Vector2::from(value.1);
    }

    /// `current` is the current estimate, NED (docs/controller.md C18): (17) then gives the
    /// velocity through the water that makes good the path's velocity over the ground.
    pub fn update(
        &mut self,
        t: f64,
        command: LoopOneCommand,
        p_sen: [f64; 2],
        current: [f64; 2],
        saturation: &Saturation,
    ) -> TranslationalKinematicsOutput {
        let LoopOneCommand {
            p_com,
            psi_nom,
            r_nom,
            v_through,
            a_through,
        } = command;
        for (d, p) in self.differentiators.iter_mut().zip(p_com) {
            d.update(p); // (22)
        }
        let p_dot = [
            self.differentiators[0].rate(),
            self.differentiators[1].rate(),
        ];
        let nominal = Heading::of(psi_nom);
        let v_nom = nominal.to_body([p_dot[0] - current[0], p_dot[1] - current[1]]); // (17)
        let error_body = body_frame_error_at(&nominal, p_sen, p_com); // (37)
        let mut v_ctrl = [0.0, 0.0];
        if self.feedback_enabled {
            let (kp, ki, kii) = self.type2_gains(t, r_nom);
            let e = Vector2::from(error_body);
            let u = -kp * e - ki * self.integral - kii * self.integral2; // (42), C21
            v_ctrl = [u[0], u[1]];
            // A step of the integral pushes u_com by -e_x (surge force) and v_com by -e_y,
            // which through (44) turns the bow and asks for yaw moment of the same sign.
            let stuck = [saturation.surge, saturation.yaw];
            for i in 0..2 {
                if Saturation::allows(-e[i], stuck[i]) {
                    self.integral2[i] += self.integral[i] * self.step;
                    self.integral[i] += e[i] * self.step;
                }
            }
        }
        let v_path = nominal.to_body(v_through); // (17) on the path's velocity, C29
        TranslationalKinematicsOutput {
            v_nom,
            v_path,
            v_path_rate: nominal_velocity_rate(&nominal, r_nom, v_path, a_through),
            v_ctrl,
            v_com: [v_nom[0] + v_ctrl[0], v_nom[1] + v_ctrl[1]],
            error_body,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a steady turn the path's velocity and the nominal frame turn together, so V_nom
    /// holds still; on a straight line the rate is the path's acceleration in that frame.
    #[test]
    fn the_nominal_velocity_rate_is_zero_on_a_steady_turn_and_the_acceleration_on_a_line() {
        let (speed, r, chi, beta) = (0.13, 0.0118, 0.7, -0.19);
        let psi_nom = chi - beta;
        let nominal = Heading::of(psi_nom);
        let velocity = [speed * chi.cos(), speed * chi.sin()];
        let v_nom = nominal.to_body(velocity);
        let centripetal = [-r * velocity[1], r * velocity[0]];
        let rate = nominal_velocity_rate(&nominal, r, v_nom, centripetal);
        assert!(rate[0].abs() < 1e-15 && rate[1].abs() < 1e-15, "{rate:?}");

        let along = [0.01 * chi.cos(), 0.01 * chi.sin()];
        let rate = nominal_velocity_rate(&Heading::of(chi), 0.0, [speed, 0.0], along);
        assert!(
            (rate[0] - 0.01).abs() < 1e-15 && rate[1].abs() < 1e-15,
            "{rate:?}"
        );
    }
}
