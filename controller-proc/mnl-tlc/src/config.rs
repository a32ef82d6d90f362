//! Controller configuration: Table I of the paper plus every limit and design choice the
//! paper leaves open, each a named field. Loaded from TOML; an unknown, missing or bad
//! field is an error that names it.

use serde::{Deserialize, Serialize};
use thiserror::Error;
use vessel_model::params::{Damping, PropellerRudder, RigidBody, VesselParams};

use crate::gains::Bandwidth;

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("controller config: {0}")]
    Parse(String),
    #[error("controller config: `{field}` {problem}")]
    Invalid { field: String, problem: String },
}

/// Pseudo-differentiator (22) of a two-channel loop: [x, y] or [u, v].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairFilter {
    pub zeta: [f64; 2],
    pub omega_n: [f64; 2],
}

/// Feedback design of a two-channel loop, (47)-(48) per channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairFeedback {
    pub zeta: [f64; 2],
    pub omega_n: [Bandwidth; 2],
}

/// Pseudo-differentiator (22) of a one-channel loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Filter {
    pub zeta: f64,
    pub omega_n: f64,
}

/// Feedback design of a one-channel loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedback {
    pub zeta: f64,
    pub omega_n: Bandwidth,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairLoop {
    pub nominal: PairFilter,
    pub feedback: PairFeedback,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SingleLoop {
    pub nominal: Filter,
    pub feedback: Feedback,
}

/// Where loop 2's nominal force (23) takes the rate of the velocity command from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NominalVelocityRate {
    /// The pseudo-differentiator (22) on V_com, at Table I's loop-2 bandwidths. The paper.
    #[default]
    PseudoDifferentiator,
    /// (17) on the path's own velocity, its rate worked out from the path's acceleration
    /// and r_nom, and (22) on V_com less it (docs/controller.md C29; not in the paper).
    Analytic,
}

/// How step 2 finds the sway a turn needs (docs/controller.md C16, C23).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwayModel {
    /// (28): the sway damping alone balances F_y,req of (27). The paper.
    Damping,
    /// The controller's own model's steady turn at the reference's speed and turn rate
    /// through the water: every term of the sway and yaw balance, the rudder's too.
    SteadyTurn,
    /// The steady turn, then the turn whose sideslip changes as fast as the steady
    /// turn's does along the path: the sway inertia of a changing sideslip too (C23).
    SlidingTurn,
}

/// Lateral-force generation, steps 1-5 (25)-(32).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LateralForce {
    /// Off: beta_nom = 0, psi_nom = chi_nom (the paper's "without it" ablation).
    pub enabled: bool,
    /// omega_B of (32), rad/s. The paper gives no value. 1 rad/s: docs/controller.md C1
    /// gives the trade-off against 0.05 rad/s.
    pub omega_b: f64,
    /// Adds the path's course rate chi-dot to (32): psi_nom-dot = chi-dot + omega_B
    /// (psi_req - psi_nom). Not in the paper (false reproduces (32) as printed); with it,
    /// omega_B shapes only the start-up and psi_nom has no steady lag r / omega_B in turns.
    pub course_rate_feedforward: bool,
    /// Step 2's sway: the sliding turn by default, or the paper's (28), or the steady
    /// turn (C23).
    pub sway_model: SwayModel,
    /// With a model turn: seconds over which step 2 hands over from (28) to it once the
    /// start-up ramp has ended; (28) alone while it lasts (C23).
    #[serde(default = "default_model_turn_handover")]
    pub model_turn_handover: f64,
}

fn default_model_turn_handover() -> f64 {
    30.0
}

/// The sideslip-error path (44): beta_ctrl = atan(v_err / u_nom), through a first-order
/// lag, subtracted from psi_nom to form psi_com.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideslipFeedback {
    pub enabled: bool,
    /// Bandwidth of the lag, rad/s; the paper gives none. 1/30: half the bandwidth of
    /// the heading loop it commands (1/15), and well above the rate at which the
    /// sideslip a path needs changes in a current (docs/controller.md C10).
    pub lag_omega: f64,
}

/// The current estimate (not in the paper; docs/controller.md C18): the inversions and
/// the sideslip work on the velocity through the water.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentEstimate {
    /// Off: the paper's controller, every velocity taken as through the water.
    pub enabled: bool,
    /// Bandwidth of the estimate, rad/s: the low-pass on the model's velocity residual.
    pub omega: f64,
}

/// A low-pass on the measured surge and sway before the loops (not in the paper;
/// docs/controller.md C28): the hull's wave-frequency motion is no business of the loops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaveFilter {
    /// Off: the loops read the measured u and v as they come (the paper).
    pub enabled: bool,
    /// Natural frequency of the second-order low-pass, rad/s.
    pub omega: f64,
    pub zeta: f64,
}

impl Default for WaveFilter {
    fn default() -> Self {
        Self {
            enabled: false,
            omega: 3.0,
            zeta: 0.7,
        }
    }
}

/// Integrator protection when an actuator saturates (not in the paper; docs/controller.md
/// C19): conditional integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AntiWindup {
    /// Off: every integrator integrates always, as printed.
    pub enabled: bool,
}

/// Guards the paper leaves implicit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guards {
    /// Below this surge speed, m/s, the sideslip terms (30) and (44), which divide by
    /// u_nom, fade out linearly to zero (docs/controller.md C3).
    pub fade_speed: f64,
    /// Thrust below which (53) uses this value instead, N: the rudder's authority goes
    /// to zero with thrust and the inversion would be singular (docs/controller.md C5).
    pub min_lift_thrust: f64,
    /// Fixed-point iterations of the allocation's drag-thrust-rudder loop (51)-(53).
    pub allocation_iterations: u32,
    /// Steerage first (docs/controller.md C27): where the yaw moment asked for is beyond
    /// the rudder at the thrust the surge force asks for, or that force is astern, the
    /// shaft turns as fast as the moment needs. Off: (49)-(53) as printed.
    #[serde(default)]
    pub yaw_priority: bool,
}

/// The vessel model the controller inverts: its own copy, so plant mismatch is a
/// plant-side change only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerModel {
    pub rigid_body: RigidBody,
    pub damping: Damping,
    pub propeller_rudder: PropellerRudder,
    /// Shaft speed limit, rad/s.
    pub shaft_speed_limit: f64,
    /// Rudder angle limit, rad.
    pub rudder_angle_limit: f64,
}

/// Everything that defines the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Controller step, s.
    pub step: f64,
    /// Feedback on (full MNL-TLC) or off (nominal controller alone, as in Figs. 6-7).
    pub feedback_enabled: bool,
    /// Feedback gains use m11 = m - X_udot and I_z - N_rdot (the inertia the plant has)
    /// instead of the paper's m and I_z, so that the realised bandwidths are the
    /// designed ones (docs/controller.md C6). false gives the paper's gains as printed.
    pub gains_use_added_mass: bool,
    /// Type-II kinematics loops (docs/controller.md C21; the paper's future work): loops 1
    /// and 3 add a double integral of their error, a third pole at -w_n. false: (42), (45).
    pub type2_kinematics: bool,
    /// The velocity command's rate in loop 2's nominal force (docs/controller.md C29).
    #[serde(default)]
    pub nominal_velocity_rate: NominalVelocityRate,
    /// Loop 1, translational kinematics P -> V ("guidance outer loop").
    pub guidance_outer: PairLoop,
    /// Loop 2, translational dynamics V -> F ("guidance inner loop").
    pub guidance_inner: PairLoop,
    /// Loop 3, rotational kinematics psi -> r ("steering outer loop").
    pub steering_outer: SingleLoop,
    /// Loop 4, rotational dynamics r -> N ("steering inner loop").
    pub steering_inner: SingleLoop,
    pub lateral_force: LateralForce,
    pub sideslip_feedback: SideslipFeedback,
    pub current_estimate: CurrentEstimate,
    pub anti_windup: AntiWindup,
    #[serde(default)]
    pub wave_filter: WaveFilter,
    pub guards: Guards,
    pub model: ControllerModel,
}

impl Default for ControllerConfig {
    /// Table I, with docs/controller.md C7 (".0.9" is 0.9).
    fn default() -> Self {
        let c = Bandwidth::Constant;
        Self {
            step: 0.01,
            feedback_enabled: true,
            gains_use_added_mass: true,
            type2_kinematics: false,
            nominal_velocity_rate: NominalVelocityRate::PseudoDifferentiator,
            guidance_outer: PairLoop {
                nominal: PairFilter {
                    zeta: [0.9, 0.9],
                    omega_n: [10.0, 10.0],
                },
                feedback: PairFeedback {
                    zeta: [0.9, 0.9],
                    omega_n: [c(1.0 / 500.0), c(1.0 / 500.0)],
                },
            },
            guidance_inner: PairLoop {
                nominal: PairFilter {
                    zeta: [1.4, 1.4],
                    omega_n: [1.0 / 27.0, 1.0 / 21.0],
                },
                feedback: PairFeedback {
                    zeta: [1.4, 0.7],
                    omega_n: [c(1.0 / 45.0), c(1.0 / 75.0)],
                },
            },
            steering_outer: SingleLoop {
                nominal: Filter {
                    zeta: 1.4,
                    omega_n: 1.0 / 5.0,
                },
                feedback: Feedback {
                    zeta: 1.4,
                    omega_n: c(1.0 / 15.0),
                },
            },
            steering_inner: SingleLoop {
                nominal: Filter {
                    zeta: 1.4,
                    omega_n: 1.0,
                },
                feedback: Feedback {
                    zeta: 0.9,
                    omega_n: c(1.0 / 3.0),
                },
            },
            lateral_force: LateralForce {
                enabled: true,
                omega_b: 1.0,
                course_rate_feedforward: false,
                sway_model: SwayModel::SlidingTurn,
                model_turn_handover: default_model_turn_handover(),
            },
            sideslip_feedback: SideslipFeedback {
                enabled: true,
                lag_omega: 1.0 / 30.0,
            },
            current_estimate: CurrentEstimate {
                enabled: true,
                omega: 0.02,
            },
            anti_windup: AntiWindup { enabled: true },
            wave_filter: WaveFilter::default(),
            guards: Guards {
                fade_speed: 0.02,
                min_lift_thrust: 1e-3,
                allocation_iterations: 4,
                yaw_priority: true,
            },
            model: ControllerModel {
                rigid_body: RigidBody::default(),
                damping: Damping::default(),
                propeller_rudder: PropellerRudder::default(),
                shaft_speed_limit: vessel_model::SHAFT_SPEED_LIMIT_RAD_S,
                rudder_angle_limit: vessel_model::RUDDER_ANGLE_LIMIT_RAD,
            },
        }
    }
}

impl ControllerConfig {
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the controller config serialises")
    }

    /// Checks every number; the error names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("step", self.step)?;
        self.validate_loops()?;
        positive("lateral_force.omega_b", self.lateral_force.omega_b)?;
        let handover = self.lateral_force.model_turn_handover;
        if !(handover.is_finite() && handover >= 0.0) {
            let why = format!("must be 0 or more seconds, got {handover}");
            return Err(invalid("lateral_force.model_turn_handover", &why));
        }
        let lag = self.sideslip_feedback.lag_omega;
        positive("sideslip_feedback.lag_omega", lag)?;
        positive("current_estimate.omega", self.current_estimate.omega)?;
        positive("wave_filter.omega", self.wave_filter.omega)?;
        positive("wave_filter.zeta", self.wave_filter.zeta)?;
        positive("guards.fade_speed", self.guards.fade_speed)?;
        positive("guards.min_lift_thrust", self.guards.min_lift_thrust)?;
        if !(1..=50).contains(&self.guards.allocation_iterations) {
            return Err(invalid("guards.allocation_iterations", "must be in 1..=50"));
        }
        self.validate_model()
    }

    /// Every loop's nominal and feedback (zeta, omega_n).
    fn validate_loops(&self) -> Result<(), ConfigError> {
        let step = self.step;
        let pairs = [
            ("guidance_outer", &self.guidance_outer),
            ("guidance_inner", &self.guidance_inner),
        ];
        for (name, l) in pairs {
            for i in 0..2 {
                let nominal = Bandwidth::Constant(l.nominal.omega_n[i]);
                let field = format!("{name}.nominal[{i}]");
                check_loop(&field, l.nominal.zeta[i], &nominal, step)?;
                let field = format!("{name}.feedback[{i}]");
                check_loop(&field, l.feedback.zeta[i], &l.feedback.omega_n[i], step)?;
            }
        }
        let singles = [
            ("steering_outer", &self.steering_outer),
            ("steering_inner", &self.steering_inner),
        ];
        for (name, l) in singles {
            let nominal = Bandwidth::Constant(l.nominal.omega_n);
            check_loop(&format!("{name}.nominal"), l.nominal.zeta, &nominal, step)?;
            let feedback = &l.feedback.omega_n;
            check_loop(&format!("{name}.feedback"), l.feedback.zeta, feedback, step)?;
        }
        Ok(())
    }

    /// The controller's own vessel model: what the inversions divide by must be usable.
    fn validate_model(&self) -> Result<(), ConfigError> {
        let (m, pr) = (&self.model, &self.model.propeller_rudder);
        let coefficients =
            VesselParams::model_coefficients(&m.rigid_body, &m.damping, &m.propeller_rudder);
        if let Some((name, _)) = coefficients.iter().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(&format!("model.{name}"), "must be finite"));
        }
        positive("model.shaft_speed_limit", m.shaft_speed_limit)?;
        positive("model.rudder_angle_limit", m.rudder_angle_limit)?;
        positive("model.rigid_body.m", m.rigid_body.m)?;
        positive("model.rigid_body.I_z", m.rigid_body.I_z)?;
        if !m.rigid_body.has_positive_definite_mass_matrix() {
            return Err(invalid(
                "model.rigid_body.x_g",
                vessel_model::params::NOT_POSITIVE_DEFINITE,
            ));
        }
        positive("model.propeller_rudder.k_Tp", pr.k_Tp)?;
        positive("model.propeller_rudder.k_Tn", pr.k_Tn)?;
        positive("model.propeller_rudder.k_Ldelta1", pr.k_Ldelta1)?;
        if !(pr.l_x.is_finite() && pr.l_x != 0.0) {
            return Err(invalid(
                "model.propeller_rudder.l_x",
                "must be finite and non-zero",
            ));
        }
        let d = &m.damping;
        if !(d.Y_v < 0.0 && d.Y_absv_v < 0.0) {
            return Err(invalid(
                "model.damping",
                "Y_v and Y_absv_v must be negative (SNAME signs) for the sideslip solve (28)",
            ));
        }
        Ok(())
    }

    /// Surge inertia used in the feedback gains (43).
    pub fn surge_gain_mass(&self) -> f64 {
        let rb = &self.model.rigid_body;
        if self.gains_use_added_mass {
            rb.m - rb.X_udot
        } else {
            rb.m
        }
    }

    /// Yaw inertia used in the feedback gains (46).
    pub fn yaw_gain_inertia(&self) -> f64 {
        let rb = &self.model.rigid_body;
        if self.gains_use_added_mass {
            rb.I_z - rb.N_rdot
        } else {
            rb.I_z
        }
    }
}

fn invalid(field: &str, problem: &str) -> ConfigError {
    ConfigError::Invalid {
        field: field.to_owned(),
        problem: problem.to_owned(),
    }
}

/// One loop's (zeta, omega_n): positive, and its faster pole, w_n (zeta + sqrt(zeta^2 - 1))
/// for an overdamped pair, below the Nyquist rate pi / step of the controller's period,
/// beyond which the discretised loop no longer has the designed eigenvalues
/// (docs/controller.md, "Loop bounds").
fn check_loop(field: &str, zeta: f64, omega_n: &Bandwidth, step: f64) -> Result<(), ConfigError> {
    positive(&format!("{field}.zeta"), zeta)?;
    if !omega_n.is_valid() {
        return Err(invalid(&format!("{field}.omega_n"), "must be positive"));
    }
    let w = omega_n.peak();
    let fast_pole = if zeta > 1.0 {
        w * (zeta + (zeta * zeta - 1.0).sqrt())
    } else {
        w
    };
    let nyquist = std::f64::consts::PI / step;
    // NaN-safe: a non-finite pole fails too.
    if fast_pole.is_nan() || fast_pole >= nyquist {
        return Err(invalid(
            field,
            &format!(
                "zeta {zeta} and omega_n {w} rad/s put a pole at {fast_pole:.4e} rad/s, beyond the Nyquist rate pi/step = {nyquist:.1} rad/s"
            ),
        ));
    }
    Ok(())
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            &format!("must be a positive number, got {v}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHIPPED: &str = include_str!("../../../config/controller/table1.toml");

    #[test]
    fn shipped_table1_file_is_the_default() {
        let parsed = ControllerConfig::from_toml(SHIPPED).unwrap();
        assert_eq!(parsed, ControllerConfig::default());
    }

    #[test]
    fn missing_unknown_and_bad_fields_are_named() {
        let without = |key: &str| {
            SHIPPED
                .lines()
                .filter(|l| !l.starts_with(key))
                .collect::<Vec<_>>()
                .join("\n")
        };
        let missing = without("omega_b");
        let e = ControllerConfig::from_toml(&missing)
            .unwrap_err()
            .to_string();
        assert!(e.contains("omega_b"), "{e}");

        let unknown = SHIPPED.replace("omega_b = 1.0", "omega_c = 2.0\nomega_b = 1.0");
        let e = ControllerConfig::from_toml(&unknown)
            .unwrap_err()
            .to_string();
        assert!(e.contains("omega_c"), "{e}");

        let bad = SHIPPED.replace("omega_b = 1.0", "omega_b = -1.0");
        let e = ControllerConfig::from_toml(&bad).unwrap_err().to_string();
        assert!(e.contains("lateral_force.omega_b"), "{e}");
        let bad = SHIPPED.replace("model_turn_handover = 30.0", "model_turn_handover = -5.0");
        let e = ControllerConfig::from_toml(&bad).unwrap_err().to_string();
        assert!(e.contains("lateral_force.model_turn_handover"), "{e}");

        let bad = SHIPPED.replace("x_g = 0.0", "x_g = 0.5");
        let e = ControllerConfig::from_toml(&bad).unwrap_err().to_string();
        assert!(e.contains("model.rigid_body.x_g"), "{e}");

        let e = ControllerConfig::from_toml("step = [")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("controller config"), "{e}");
    }
}
