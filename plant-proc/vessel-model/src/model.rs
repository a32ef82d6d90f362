//! The 3-DOF CyberShip II model of the paper's section II, one function per term.
//!
//! nu = [u, v, r] (body frame), eta = [x, y, psi] (NED). Every force vector is
//! [X, Y, N]: surge force, sway force, yaw moment. The paper writes the model as a
//! cascade (1)-(4) with the force sums (5)-(10); integrated as printed it is implicit in
//! the accelerations (added mass sits on both sides), so the plant uses the equivalent
//! explicit form M nudot = tau - C(nu) nu + F_D(nu) (docs/model.md M4), built from the same
//! terms the controller inverts.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Vector3};

use crate::params::{Damping, RigidBody};

/// The rotation between body and NED frame at one heading, its sine and cosine taken
/// once: an RK4 stage rotates three vectors by the same psi, and sin_cos was a quarter
/// of a calm `vessel sim` run's time when each rotation took its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    sin: f64,
    cos: f64,
}

impl Heading {
    pub fn of(psi: f64) -> Self {
        let (sin, cos) = psi.sin_cos();
        Self { sin, cos }
    }

    /// Body to NED, the translational kinematics (1).
    pub fn to_ned(&self, body: [f64; 2]) -> [f64; 2] {
        let (s, c) = (self.sin, self.cos);
        [c * body[0] - s * body[1], s * body[0] + c * body[1]]
    }

    /// NED to body, the inverse used in (17), (25), (37).
    pub fn to_body(&self, ned: [f64; 2]) -> [f64; 2] {
        let (s, c) = (self.sin, self.cos);
        [c * ned[0] + s * ned[1], -s * ned[0] + c * ned[1]]
    }
}

/// Rotation from body to NED frame for the translational kinematics (1).
pub fn body_to_ned(psi: f64, body: [f64; 2]) -> [f64; 2] {
    Heading::of(psi).to_ned(body)
}

/// Rotation from NED to body frame, the inverse used in (17), (25), (37).
pub fn ned_to_body(psi: f64, ned: [f64; 2]) -> [f64; 2] {
    Heading::of(psi).to_body(ned)
}

/// Rigid-body plus added-mass inertia M = M_RB + M_A, the left side of (2), (4) once the
/// added-mass terms of (6), (9) are moved over (docs/model.md M4).
pub fn mass_matrix(rb: &RigidBody) -> Matrix3<f64> {
    let mx = rb.m * rb.x_g;
    Matrix3::new(
        rb.m - rb.X_udot,
        0.0,
        0.0,
        0.0,
        rb.m - rb.Y_vdot,
        mx - rb.Y_rdot,
        0.0,
        mx - rb.N_vdot,
        rb.I_z - rb.N_rdot,
    )
}

/// Rigid-body Coriolis-centripetal force C_RB(nu) nu: the rotation terms of (2) and
/// N_CR of (8), which is zero when the body origin is at the CG (x_g = 0).
pub fn rigid_body_coriolis(rb: &RigidBody, nu: &Vector3<f64>) -> Vector3<f64> {
    let (u, v, r) = (nu[0], nu[1], nu[2]);
    Vector3::new(
        -rb.m * (v + rb.x_g * r) * r,
        rb.m * u * r,
        rb.m * rb.x_g * u * r,
    )
}

/// Hydrodynamic inertia force and moment [F_H; N_H] of (6) and (9), as corrected in
/// docs/model.md M1 and M3 (the Munk moment included): -M_A nudot - C_A(nu) nu.
pub fn added_mass_force(rb: &RigidBody, nu: &Vector3<f64>, nu_dot: &Vector3<f64>) -> Vector3<f64> {
    let (u, v, r) = (nu[0], nu[1], nu[2]);
    let (u_dot, v_dot, r_dot) = (nu_dot[0], nu_dot[1], nu_dot[2]);
    Vector3::new(
        rb.X_udot * u_dot - rb.Y_vdot * v * r - rb.Y_rdot * r * r,
        rb.Y_vdot * v_dot + rb.Y_rdot * r_dot + rb.X_udot * u * r,
        rb.N_vdot * v_dot + rb.N_rdot * r_dot + (rb.Y_vdot - rb.X_udot) * u * v + rb.Y_rdot * u * r,
    )
}

/// Hydrodynamic damping force and moment [F_D; N_D] of (7) and (10) (docs/model.md M2).
pub fn damping_force(d: &Damping, nu: &Vector3<f64>) -> Vector3<f64> {
    let (u, v, r) = (nu[0], nu[1], nu[2]);
    let (au, av, ar) = (u.abs(), v.abs(), r.abs());
    Vector3::new(
        d.X_u * u + d.X_absu_u * au * u + d.X_uuu * u * u * u,
        d.Y_v * v
            + d.Y_absv_v * av * v
            + d.Y_absr_v * ar * v
            + d.Y_r * r
            + d.Y_absv_r * av * r
            + d.Y_absr_r * ar * r,
        d.N_v * v
            + d.N_absv_v * av * v
            + d.N_absr_v * ar * v
            + d.N_r * r
            + d.N_absv_r * av * r
            + d.N_absr_r * ar * r,
    )
}

/// Surge force that accelerating at `u_dot` from surge speed `u` in a straight line takes,
/// N: (m - X_udot) u_dot against the damping of (7) (v = r = 0 in (2)).
pub fn straight_line_surge_force(rb: &RigidBody, d: &Damping, u: f64, u_dot: f64) -> f64 {
    (rb.m - rb.X_udot) * u_dot - damping_force(d, &Vector3::new(u, 0.0, 0.0))[0]
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// Body-frame acceleration nudot from M nudot = tau_C + F_D(nu_r) - C_RB(nu) nu -
/// C_A(nu_r) nu_r + M_A nudot_c, with nu_r = nu - nu_c the velocity relative to a
/// constant irrotational current nu_c (body frame) and nudot_c its rate of change as
/// the body turns. With no current this is exactly (2), (4) with (5)-(10).
pub fn body_acceleration(
    rb: &RigidBody,
    damping: &Damping,
    nu: &Vector3<f64>,
    current_body: [f64; 2],
    tau_control: &Vector3<f64>,
) -> Vector3<f64> {
    let m_inv = mass_matrix(rb).try_inverse().unwrap_or_else(Matrix3::zeros);
    body_acceleration_with(&m_inv, rb, damping, nu, current_body, tau_control)
}

/// [`body_acceleration`] with M^-1 given: the plant and the controller's current
/// estimate evaluate it at every step, and M does not change.
pub fn body_acceleration_with(
    m_inv: &Matrix3<f64>,
    rb: &RigidBody,
    damping: &Damping,
    nu: &Vector3<f64>,
    current_body: [f64; 2],
    tau_control: &Vector3<f64>,
) -> Vector3<f64> {
    let r = nu[2];
    let nu_c = Vector3::new(current_body[0], current_body[1], 0.0);
    let nu_r = nu - nu_c;
    // d/dt (R^T V_c) = -S(r) R^T V_c for a constant NED current.
    let nu_c_dot = Vector3::new(r * current_body[1], -r * current_body[0], 0.0);
    // -M_A nudot_r - C_A(nu_r) nu_r, evaluated with nudot_r = -nudot_c, leaves the
    // unknown -M_A nudot on the left as part of M.
    let hydro_inertia = added_mass_force(rb, &nu_r, &(-nu_c_dot));
    let rhs =
        tau_control + damping_force(damping, &nu_r) + hydro_inertia - rigid_body_coriolis(rb, nu);
    m_inv * rhs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coriolis_does_no_work() {
        // C(nu) is skew-symmetric for the sum C_RB + C_A: nu . C(nu) nu = 0.
        let rb = RigidBody {
            x_g: 0.046,
            ..RigidBody::default()
        };
        let nu = Vector3::new(0.3, -0.05, 0.2);
        let c = rigid_body_coriolis(&rb, &nu) - added_mass_force(&rb, &nu, &Vector3::zeros());
        assert!(nu.dot(&c).abs() < 1e-14, "{}", nu.dot(&c));
    }

    #[test]
    fn damping_dissipates_for_both_sets() {
        for set in [crate::DampingSet::A, crate::DampingSet::B] {
            let d = Damping::set(set);
            for nu in [
                Vector3::new(0.2, 0.0, 0.0),
                Vector3::new(0.0, 0.05, 0.0),
                Vector3::new(0.0, 0.0, 0.1),
                Vector3::new(-0.1, 0.02, -0.05),
            ] {
                assert!(nu.dot(&damping_force(&d, &nu)) < 0.0, "{set:?} {nu}");
            }
        }
    }

    #[test]
    fn rotations_are_inverse() {
        let b = ned_to_body(0.7, body_to_ned(0.7, [1.0, -2.0]));
        assert!((b[0] - 1.0).abs() < 1e-15 && (b[1] + 2.0).abs() < 1e-15);
        // Bow pointing east (psi = 90 deg): surge moves the vessel east.
        let n = body_to_ned(std::f64::consts::FRAC_PI_2, [1.0, 0.0]);
        assert!(n[0].abs() < 1e-15 && (n[1] - 1.0).abs() < 1e-15);
    }
}
