//! CyberShip II, the 1:70 supply-ship model of the paper's section IV, in numbers.
//!
//! The paper prints no vessel data; every value here comes from the public sources
//! named in `docs/model.md` (Sources) and names its source. Signs follow SNAME/Fossen: dissipative derivatives are negative and all
//! hydrodynamic forces are sums on the right-hand side. A subscript `absr_v` reads
//! |r| v, `absv_v` reads |v| v.
#![allow(non_snake_case)]

use serde::{Deserialize, Serialize};

/// Why a rigid body whose mass matrix is not positive definite is refused.
pub const NOT_POSITIVE_DEFINITE: &str =
    "with m, I_z and the added masses gives a mass matrix that is not positive \
     definite: I_z about the body origin must include m x_g^2, so a CG moved this far needs a \
     larger I_z (docs/model.md M7)";

/// Which published set of damping derivatives to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum DampingSet {
    /// Skjetne, Smogeli, Fossen (2004), Modeling, Identification and Control 25(1).
    #[serde(alias = "a")]
    A,
    /// The widely used variant; its steady turn on the paper's circle gives the paper's
    /// sideslip of about 11 deg, so it is the default.
    #[default]
    #[serde(alias = "b")]
    B,
}

/// Rigid-body and added-mass data (docs/model.md, Rigid body and added mass; all public sources agree).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidBody {
    /// Mass m, kg.
    pub m: f64,
    /// Yaw moment of inertia about the body origin I_z, kg m^2.
    pub I_z: f64,
    /// Longitudinal CG position x_g, m. The paper puts the body origin at the CG (0);
    /// 0.046 m is the measured value, usable as a deliberate plant mismatch.
    pub x_g: f64,
    /// Added mass in surge X_udot, kg.
    pub X_udot: f64,
    /// Added mass in sway Y_vdot, kg.
    pub Y_vdot: f64,
    /// Sway-yaw added mass Y_rdot, kg m.
    pub Y_rdot: f64,
    /// Yaw-sway added mass N_vdot, kg m.
    pub N_vdot: f64,
    /// Added inertia in yaw N_rdot, kg m^2.
    pub N_rdot: f64,
}

impl RigidBody {
    /// Whether the mass matrix M of docs/model.md M4 (rigid body and added mass) is
    /// positive definite, as the kinetic energy of any motion must be. A CG moved far
    /// from the body origin without a larger I_z is not a body that exists: about the
    /// origin, I_z includes m x_g^2 (parallel axes), and the sway-yaw block's
    /// determinant (m - Y_vdot)(I_z - N_rdot) - (m x_g - Y_rdot)^2 turns negative.
    pub fn has_positive_definite_mass_matrix(&self) -> bool {
        let m = crate::model::mass_matrix(self);
        // Y_rdot and N_vdot may differ: the energy sees M's symmetric part.
        let coupling = 0.5 * (m[(1, 2)] + m[(2, 1)]);
        m[(0, 0)] > 0.0 && m[(1, 1)] > 0.0 && m[(1, 1)] * m[(2, 2)] - coupling * coupling > 0.0
    }
}

impl Default for RigidBody {
    fn default() -> Self {
        Self {
            m: 23.8,
            I_z: 1.76,
            x_g: 0.0,
            X_udot: -2.0,
            Y_vdot: -10.0,
            Y_rdot: 0.0,
            N_vdot: 0.0,
            N_rdot: -1.0,
        }
    }
}

/// Hydrodynamic damping derivatives of (7) and (10) (docs/model.md, Damping).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Damping {
    pub X_u: f64,
    pub X_absu_u: f64,
    pub X_uuu: f64,
    pub Y_v: f64,
    pub Y_absv_v: f64,
    pub Y_absr_v: f64,
    pub Y_r: f64,
    pub Y_absv_r: f64,
    pub Y_absr_r: f64,
    pub N_v: f64,
    pub N_absv_v: f64,
    pub N_absr_v: f64,
    pub N_r: f64,
    pub N_absv_r: f64,
    pub N_absr_r: f64,
}

impl Damping {
    pub fn set(set: DampingSet) -> Self {
        match set {
            DampingSet::A => Self {
                X_u: -0.72253,
                X_absu_u: -1.32742,
                X_uuu: -5.86643,
                Y_v: -0.88965,
                Y_absv_v: -36.47287,
                Y_absr_v: -0.805,
                Y_r: -7.250,
                Y_absv_r: -0.845,
                Y_absr_r: -3.450,
                N_v: 0.03130,
                N_absv_v: 3.95645,
                N_absr_v: 0.130,
                N_r: -1.900,
                N_absv_r: 0.080,
                N_absr_r: -0.750,
            },
            DampingSet::B => Self {
                X_u: -0.7225,
                X_absu_u: -1.3274,
                X_uuu: -5.8664,
                Y_v: -0.8612,
                Y_absv_v: -36.2823,
                Y_absr_v: -0.805,
                Y_r: 0.1079,
                Y_absv_r: -0.845,
                Y_absr_r: -3.450,
                N_v: 0.1052,
                N_absv_v: 5.0437,
                N_absr_v: 0.130,
                N_r: -1.900,
                N_absv_r: 0.080,
                N_absr_r: -0.750,
            },
        }
    }
}

impl Default for Damping {
    fn default() -> Self {
        Self::set(DampingSet::default())
    }
}

/// Propeller and rudder of the paper's equivalent single propeller-rudder unit,
/// (11)-(14). Coefficients from Fossen's MSS toolbox CyberShip II data (docs/model.md, Propeller and rudder).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropellerRudder {
    /// Forward thrust coefficient k_Tp: T = k_Tp w^2 for w >= 0, N/(rad/s)^2.
    pub k_Tp: f64,
    /// Reverse thrust coefficient k_Tn: T = k_Tn |w| w for w < 0.
    pub k_Tn: f64,
    /// Rudder lift, linear term k_L,delta1.
    pub k_Ldelta1: f64,
    /// Rudder lift, |delta| delta term k_L,delta2 (dropped in the paper; see `quadratic_rudder_terms`).
    pub k_Ldelta2: f64,
    /// Rudder drag, |delta| term k_D,delta1.
    pub k_Ddelta1: f64,
    /// Rudder drag, delta^2 term k_D,delta2 (dropped in the paper).
    pub k_Ddelta2: f64,
    /// Lift correction for shaft speed (1 + k_Ln w).
    pub k_Ln: f64,
    /// Drag correction for shaft speed (1 + k_Dn w).
    pub k_Dn: f64,
    /// Longitudinal position of the unit from the CG l_x, m (behind: negative).
    pub l_x: f64,
    /// Include the k_Ldelta2 and k_Ddelta2 terms. Off by default, as in the paper's (12)-(13);
    /// on, they are a deliberate mismatch against the controller's linear lift inversion (53).
    pub quadratic_rudder_terms: bool,
}

impl Default for PropellerRudder {
    fn default() -> Self {
        Self {
            k_Tp: 3.74e-3,
            k_Tn: 5.05e-3,
            k_Ldelta1: 0.927,
            k_Ldelta2: -0.557,
            k_Ddelta1: 0.079,
            k_Ddelta2: 0.615,
            k_Ln: 2.1e-2,
            k_Dn: 9.64e-3,
            l_x: -0.595,
            quadratic_rudder_terms: false,
        }
    }
}

/// A second-order actuator (15)-(16) with saturation. The paper gives no numbers;
/// w_n = 5 rad/s and zeta = 0.9 are our choice (docs/model.md, Actuator dynamics), about 15x the fastest
/// feedback loop of Table I (1/3 rad/s), so the actuator is a singular perturbation as
/// the paper's design assumes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorDynamics {
    /// Natural frequency w_n, rad/s.
    pub omega_n: f64,
    /// Damping ratio zeta.
    pub zeta: f64,
    /// Saturation of the actuator position (shaft speed rad/s, rudder angle rad).
    pub limit: f64,
    /// Optional rate limit of the actuator position (per second); `None` for none.
    pub rate_limit: Option<f64>,
}

impl ActuatorDynamics {
    pub fn shaft() -> Self {
        Self {
            omega_n: 5.0,
            zeta: 0.9,
            limit: crate::SHAFT_SPEED_LIMIT_RAD_S,
            rate_limit: None,
        }
    }

    pub fn rudder() -> Self {
        Self {
            omega_n: 5.0,
            zeta: 0.9,
            limit: crate::RUDDER_ANGLE_LIMIT_RAD,
            rate_limit: None,
        }
    }
}

/// Everything that defines the simulated vessel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VesselParams {
    pub rigid_body: RigidBody,
    pub damping: Damping,
    pub propeller_rudder: PropellerRudder,
    pub shaft: ActuatorDynamics,
    pub rudder: ActuatorDynamics,
}

impl Default for VesselParams {
    fn default() -> Self {
        Self::cybership2(DampingSet::B)
    }
}

impl VesselParams {
    pub fn cybership2(set: DampingSet) -> Self {
        Self {
            rigid_body: RigidBody::default(),
            damping: Damping::set(set),
            propeller_rudder: PropellerRudder::default(),
            shaft: ActuatorDynamics::shaft(),
            rudder: ActuatorDynamics::rudder(),
        }
    }

    /// Every coefficient of the rigid body, damping and propeller-rudder model, named as
    /// in the parameter file: what a validation checks for finiteness first.
    pub fn model_coefficients(
        rigid_body: &RigidBody,
        damping: &Damping,
        propeller_rudder: &PropellerRudder,
    ) -> [(&'static str, f64); 32] {
        let (rb, d, pr) = (rigid_body, damping, propeller_rudder);
        [
            ("rigid_body.m", rb.m),
            ("rigid_body.I_z", rb.I_z),
            ("rigid_body.x_g", rb.x_g),
            ("rigid_body.X_udot", rb.X_udot),
            ("rigid_body.Y_vdot", rb.Y_vdot),
            ("rigid_body.Y_rdot", rb.Y_rdot),
            ("rigid_body.N_vdot", rb.N_vdot),
            ("rigid_body.N_rdot", rb.N_rdot),
            ("damping.X_u", d.X_u),
            ("damping.X_absu_u", d.X_absu_u),
            ("damping.X_uuu", d.X_uuu),
            ("damping.Y_v", d.Y_v),
            ("damping.Y_absv_v", d.Y_absv_v),
            ("damping.Y_absr_v", d.Y_absr_v),
            ("damping.Y_r", d.Y_r),
            ("damping.Y_absv_r", d.Y_absv_r),
            ("damping.Y_absr_r", d.Y_absr_r),
            ("damping.N_v", d.N_v),
            ("damping.N_absv_v", d.N_absv_v),
            ("damping.N_absr_v", d.N_absr_v),
            ("damping.N_r", d.N_r),
            ("damping.N_absv_r", d.N_absv_r),
            ("damping.N_absr_r", d.N_absr_r),
            ("propeller_rudder.k_Tp", pr.k_Tp),
            ("propeller_rudder.k_Tn", pr.k_Tn),
            ("propeller_rudder.k_Ldelta1", pr.k_Ldelta1),
            ("propeller_rudder.k_Ldelta2", pr.k_Ldelta2),
            ("propeller_rudder.k_Ddelta1", pr.k_Ddelta1),
            ("propeller_rudder.k_Ddelta2", pr.k_Ddelta2),
            ("propeller_rudder.k_Ln", pr.k_Ln),
            ("propeller_rudder.k_Dn", pr.k_Dn),
            ("propeller_rudder.l_x", pr.l_x),
        ]
    }

    /// Checks that the numbers make a physical vessel; names the first that does not.
    pub fn validate(&self) -> Result<(), crate::ModelError> {
        use crate::ModelError::BadParameter;
        let rb = &self.rigid_body;
        let model =
            Self::model_coefficients(&self.rigid_body, &self.damping, &self.propeller_rudder);
        let actuators = [
            ("shaft.omega_n", self.shaft.omega_n),
            ("rudder.omega_n", self.rudder.omega_n),
        ];
        for (name, value) in model.into_iter().chain(actuators) {
            if !value.is_finite() {
                return Err(BadParameter(name, "is not finite"));
            }
        }
        if rb.m <= 0.0 || rb.m - rb.X_udot <= 0.0 || rb.m - rb.Y_vdot <= 0.0 {
            return Err(BadParameter(
                "rigid_body.m",
                "mass plus added mass must be positive",
            ));
        }
        if rb.I_z - rb.N_rdot <= 0.0 || rb.I_z <= 0.0 {
            return Err(BadParameter(
                "rigid_body.I_z",
                "inertia plus added inertia must be positive",
            ));
        }
        if !rb.has_positive_definite_mass_matrix() {
            return Err(BadParameter("rigid_body.x_g", NOT_POSITIVE_DEFINITE));
        }
        for (name, a) in [("shaft", &self.shaft), ("rudder", &self.rudder)] {
            if a.omega_n <= 0.0 || a.zeta <= 0.0 || a.limit <= 0.0 || !a.zeta.is_finite() {
                return Err(BadParameter(
                    name,
                    "omega_n, zeta and limit must be positive",
                ));
            }
            if matches!(a.rate_limit, Some(r) if r.is_nan() || r <= 0.0) {
                return Err(BadParameter(name, "rate_limit must be positive"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The measured CG (0.046 m) is a real body; one moved 0.5 m forward on the same
    /// I_z is not (m x_g^2 = 5.95 kg m^2 against I_z = 1.76), and the plant refuses it
    /// by name. The bound sits where the sway-yaw determinant crosses zero.
    #[test]
    fn a_cg_too_far_for_the_yaw_inertia_is_refused() {
        let mut params = VesselParams::default();
        params.rigid_body.x_g = 0.046;
        assert!(params.validate().is_ok());
        let rb = params.rigid_body;
        let bound = ((rb.m - rb.Y_vdot) * (rb.I_z - rb.N_rdot)).sqrt() / rb.m;
        params.rigid_body.x_g = 0.999 * bound;
        assert!(params.validate().is_ok(), "x_g {} m", 0.999 * bound);
        for x_g in [1.001 * bound, 0.5, -0.5] {
            params.rigid_body.x_g = x_g;
            let e = params.validate().unwrap_err().to_string();
            assert!(
                e.contains("rigid_body.x_g") && e.contains("positive"),
                "{e}"
            );
        }
        params.rigid_body.x_g = 0.5;
        params.rigid_body.I_z = 6.0;
        assert!(
            params.validate().is_ok(),
            "a larger I_z makes it a body again"
        );
    }
}
