//! The equivalent single propeller-rudder unit: forces (11)-(14) and the second-order
//! actuator dynamics (15)-(16) with saturation.
#![allow(non_snake_case)]

use nalgebra::Vector3;

use crate::params::{ActuatorDynamics, PropellerRudder};

/// Propeller thrust T(w) (11).
pub fn thrust(p: &PropellerRudder, shaft_speed: f64) -> f64 {
    if shaft_speed >= 0.0 {
        p.k_Tp * shaft_speed * shaft_speed
    } else {
        p.k_Tn * shaft_speed.abs() * shaft_speed
    }
}

/// Rudder drag D(w, delta) (12): only in propeller wash, so zero astern.
pub fn rudder_drag(p: &PropellerRudder, shaft_speed: f64, rudder_angle: f64) -> f64 {
    if shaft_speed < 0.0 {
        return 0.0;
    }
    let mut shape = p.k_Ddelta1 * rudder_angle.abs();
    if p.quadratic_rudder_terms {
        shape += p.k_Ddelta2 * rudder_angle * rudder_angle;
    }
    thrust(p, shaft_speed) * (1.0 + p.k_Dn * shaft_speed) * shape
}

/// Rudder lift L(w, delta) (13): only in propeller wash, so zero astern.
pub fn rudder_lift(p: &PropellerRudder, shaft_speed: f64, rudder_angle: f64) -> f64 {
    if shaft_speed < 0.0 {
        return 0.0;
    }
    let mut shape = p.k_Ldelta1 * rudder_angle;
    if p.quadratic_rudder_terms {
        shape += p.k_Ldelta2 * rudder_angle.abs() * rudder_angle;
    }
    thrust(p, shaft_speed) * (1.0 + p.k_Ln * shaft_speed) * shape
}

/// Generalised control force [F_Cx; F_Cy; N_C] = [T - D; L; l_x L] (14), docs/model.md M5.
pub fn control_force(p: &PropellerRudder, shaft_speed: f64, rudder_angle: f64) -> Vector3<f64> {
    let lift = rudder_lift(p, shaft_speed, rudder_angle);
    Vector3::new(
        thrust(p, shaft_speed) - rudder_drag(p, shaft_speed, rudder_angle),
        lift,
        p.l_x * lift,
    )
}

/// Position and rate of one second-order actuator.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ActuatorState {
    pub position: f64,
    pub rate: f64,
}

/// The command an actuator can follow: the input clamped to its limit.
pub fn saturate_command(a: &ActuatorDynamics, command: f64) -> f64 {
    command.clamp(-a.limit, a.limit)
}

/// Acceleration of the actuator position, G(s) = w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)
/// of (15)/(16) in state-space form.
pub fn actuator_acceleration(a: &ActuatorDynamics, state: ActuatorState, command: f64) -> f64 {
    let wn = a.omega_n;
    wn * wn * (command - state.position) - 2.0 * a.zeta * wn * state.rate
}

/// Enforces position saturation (and the optional rate limit) after an integration step:
/// a position at its stop cannot keep moving outwards.
pub fn enforce_limits(a: &ActuatorDynamics, state: &mut ActuatorState) {
    if let Some(rate_limit) = a.rate_limit {
        state.rate = state.rate.clamp(-rate_limit, rate_limit);
    }
    if state.position >= a.limit {
        state.position = a.limit;
        state.rate = state.rate.min(0.0);
    } else if state.position <= -a.limit {
        state.position = -a.limit;
        state.rate = state.rate.max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thrust_is_continuous_and_signed() {
        let p = PropellerRudder::default();
        assert_eq!(thrust(&p, 0.0), 0.0);
        assert!(thrust(&p, 1e-9) > 0.0 && thrust(&p, -1e-9) < 0.0);
        assert!((thrust(&p, 16.0) - 0.95744).abs() < 1e-9);
        assert!((thrust(&p, -2.0) + 4.0 * 5.05e-3).abs() < 1e-15);
    }

    #[test]
    fn positive_rudder_gives_positive_lift_and_negative_yaw_moment() {
        let p = PropellerRudder::default();
        let f = control_force(&p, 8.0, 0.1);
        assert!(f[1] > 0.0 && f[2] < 0.0);
        assert!(f[0] < thrust(&p, 8.0), "drag reduces surge force");
        // Astern there is no wash over the rudder.
        let f = control_force(&p, -8.0, 0.3);
        assert_eq!((f[1], f[2]), (0.0, 0.0));
    }
}
