//! Control allocation (49)-(53): commanded surge force and yaw moment to shaft speed
//! and rudder angle, by inverting the actuator model (11)-(14).
#![allow(non_snake_case)]

use crate::config::{ControllerModel, Guards};
use vessel_model::actuator::{rudder_drag, thrust};

/// What the allocation asks of the actuators, and whether it had to clip.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Allocation {
    /// Shaft speed command omega_sh,com (52), rad/s.
    pub shaft_speed: f64,
    /// Rudder angle command delta_rd,com (53), rad.
    pub rudder_angle: f64,
    /// Propeller thrust T_sh asked for (51), N.
    pub thrust: f64,
    pub shaft_saturated: bool,
    pub rudder_saturated: bool,
    /// The shaft turns faster than the surge force asks, for the rudder's moment (C27):
    /// less surge force cannot be had.
    pub surge_floored: bool,
}

/// Which way each actuator is stuck at its limit, for the integrators' anti-windup
/// (docs/controller.md C19): +1 or -1 when more surge force or yaw moment in that
/// direction cannot be had, 0 when the actuator has room.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Saturation {
    /// The shaft at its limit, or steerage first (C27) giving more surge force than asked.
    pub surge: f64,
    /// The shaft at its limit alone. Loop 2's integrator goes on under steerage's floor:
    /// it keeps the surge the boost gave in memory, so the boat gives the lead back
    /// after the boost instead of keeping it (C19, C27).
    pub shaft: f64,
    pub yaw: f64,
}

impl Saturation {
    /// From the allocation of the step before and the yaw moment it was asked for. Astern
    /// the rudder has no wash and so no authority at all: the moment asked for is stuck.
    pub fn of(allocation: &Allocation, yaw_moment: f64, enabled: bool) -> Self {
        if !enabled {
            return Self::default();
        }
        let shaft = if allocation.shaft_saturated {
            allocation.shaft_speed.signum()
        } else {
            0.0
        };
        let surge = if shaft == 0.0 && allocation.surge_floored {
            -1.0
        } else {
            shaft
        };
        let yaw_stuck = allocation.rudder_saturated || allocation.shaft_speed < 0.0;
        let yaw = if yaw_stuck && yaw_moment != 0.0 {
            yaw_moment.signum()
        } else {
            0.0
        };
        Self { surge, shaft, yaw }
    }

    /// Conditional integration: an integrator whose step would push the actuator with
    /// sign `push` further into the limit it is stuck at (`stuck`) holds still.
    pub fn allows(push: f64, stuck: f64) -> bool {
        push * stuck <= 0.0
    }
}

/// Shaft speed for a thrust (52), docs/controller.md C4: reverse thrust uses k_Tn,
/// omega = -sqrt(|T| / k_Tn).
pub fn shaft_speed_for_thrust(m: &ControllerModel, thrust: f64) -> f64 {
    let p = &m.propeller_rudder;
    if thrust >= 0.0 {
        (thrust / p.k_Tp).sqrt()
    } else {
        -(-thrust / p.k_Tn).sqrt()
    }
}

/// Allocates F_Cx,com = F_Cx,nom + F_x,ctrl (49) and N_C,com = N_nom + N_ctrl (50).
///
/// Rudder drag depends on the rudder angle it is solving for, so (51)-(53) is an
/// algebraic loop (docs/controller.md C4): it is iterated from the previous rudder angle. (53)
/// reads "I_x" for l_x and divides by the thrust: below `min_lift_thrust` the guard value
/// is used, and astern there is no wash over the rudder, so the rudder is held at zero.
pub fn allocate(
    m: &ControllerModel,
    guards: &Guards,
    surge_force: f64,
    yaw_moment: f64,
    previous_rudder_angle: f64,
) -> Allocation {
    let p = &m.propeller_rudder;
    let mut rudder_angle = previous_rudder_angle.clamp(-m.rudder_angle_limit, m.rudder_angle_limit);
    let mut shaft_speed = shaft_speed_for_thrust(m, surge_force.max(0.0));
    let mut thrust_sh = surge_force;
    let mut rudder_saturated = false;
    for _ in 0..guards.allocation_iterations {
        thrust_sh = surge_force + rudder_drag(p, shaft_speed, rudder_angle); // (51)
        shaft_speed = shaft_speed_for_thrust(m, thrust_sh) // (52)
            .clamp(-m.shaft_speed_limit, m.shaft_speed_limit);
        if shaft_speed < 0.0 {
            rudder_angle = 0.0;
            rudder_saturated = false;
            continue;
        }
        let delta = rudder_angle_for(m, guards, shaft_speed, yaw_moment); // (53)
        rudder_saturated = delta.abs() > m.rudder_angle_limit;
        rudder_angle = delta.clamp(-m.rudder_angle_limit, m.rudder_angle_limit);
    }
    let allocation = Allocation {
        shaft_speed,
        rudder_angle,
        thrust: thrust_sh,
        shaft_saturated: shaft_speed.abs() >= m.shaft_speed_limit,
        rudder_saturated,
        surge_floored: false,
    };
    // Engaged where the rudder passes the share steerage would give it, not at its stop:
    // there the shaft steerage needs is the allocated one, and the commands stay
    // continuous as it engages and lets go (C27).
    let beyond_share = rudder_angle.abs() > STEERAGE_RUDDER_SHARE * m.rudder_angle_limit;
    if guards.yaw_priority && (beyond_share || (shaft_speed < 0.0 && yaw_moment != 0.0)) {
        with_steerage(m, guards, allocation, yaw_moment)
    } else {
        allocation
    }
}

/// (53): the rudder angle whose linear lift gives `yaw_moment` at the thrust
/// `shaft_speed` actually gives (floored at `min_lift_thrust`, C5), unclamped.
fn rudder_angle_for(
    m: &ControllerModel,
    guards: &Guards,
    shaft_speed: f64,
    yaw_moment: f64,
) -> f64 {
    let p = &m.propeller_rudder;
    let t = thrust(p, shaft_speed).max(guards.min_lift_thrust);
    yaw_moment / (p.l_x * t * (1.0 + p.k_Ln * shaft_speed) * p.k_Ldelta1)
}

/// The share of the rudder's travel steerage asks of it, so that it is not on its stop
/// and the moment still has room to grow.
const STEERAGE_RUDDER_SHARE: f64 = 0.8;

/// Yaw priority (docs/controller.md C27): the rudder's lift is in the propeller's wash, so
/// a moment beyond 80 % of the rudder at the allocated thrust (or any moment astern) needs
/// the shaft faster. It turns at the speed whose thrust gives `yaw_moment` at 80 % of the
/// rudder's travel, up to its limit; the surge force then comes out larger than asked.
fn with_steerage(
    m: &ControllerModel,
    guards: &Guards,
    allocation: Allocation,
    yaw_moment: f64,
) -> Allocation {
    let p = &m.propeller_rudder;
    let angle = STEERAGE_RUDDER_SHARE * m.rudder_angle_limit;
    // |N| = |l_x| k_Tp w^2 (1 + k_Ln w) k_Ldelta1 angle: increasing in w >= 0, so Newton
    // from the root without the wash term converges from above in a few steps.
    let gain = (p.l_x * p.k_Tp * p.k_Ldelta1 * angle).abs();
    let target = yaw_moment.abs();
    let mut w = (target / gain).sqrt();
    for _ in 0..guards.allocation_iterations {
        let f = gain * w * w * (1.0 + p.k_Ln * w) - target;
        let slope = gain * (2.0 * w + 3.0 * p.k_Ln * w * w);
        if slope <= 0.0 {
            break;
        }
        w -= f / slope;
    }
    let w = w.clamp(0.0, m.shaft_speed_limit);
    if w.is_nan() || w <= allocation.shaft_speed {
        return allocation;
    }
    let delta = rudder_angle_for(m, guards, w, yaw_moment); // (53)
    let rudder_angle = delta.clamp(-m.rudder_angle_limit, m.rudder_angle_limit);
    Allocation {
        shaft_speed: w,
        rudder_angle,
        thrust: thrust(p, w),
        shaft_saturated: w >= m.shaft_speed_limit,
        rudder_saturated: delta.abs() > m.rudder_angle_limit,
        surge_floored: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerConfig;
    use vessel_model::actuator::control_force;

    #[test]
    fn allocation_then_actuator_model_returns_the_commanded_force_and_moment() {
        let c = ControllerConfig::default();
        for (f, n) in [
            (0.13, 0.003),
            (0.05, -0.002),
            (0.4, 0.0),
            (0.2, -0.02),
            (0.02, 0.0005),
        ] {
            let a = allocate(&c.model, &c.guards, f, n, 0.0);
            assert!(!a.rudder_saturated && !a.shaft_saturated, "{a:?}");
            let tau = control_force(&c.model.propeller_rudder, a.shaft_speed, a.rudder_angle);
            // Iterating from delta = 0 the drag loop converges geometrically.
            assert!(
                (tau[0] - f).abs() < 1e-6 * f.abs().max(1e-3),
                "F: {f} -> {}",
                tau[0]
            );
            assert!(
                (tau[2] - n).abs() < 1e-6 * n.abs().max(1e-4),
                "N: {n} -> {}",
                tau[2]
            );
        }
    }

    /// (49)-(53) as printed, without steerage first.
    fn as_printed() -> (ControllerConfig, Guards) {
        let c = ControllerConfig::default();
        let guards = Guards {
            yaw_priority: false,
            ..c.guards
        };
        (c, guards)
    }

    #[test]
    fn negative_thrust_and_zero_thrust_are_handled() {
        let (c, guards) = as_printed();
        let c = ControllerConfig { guards, ..c };
        let a = allocate(&c.model, &c.guards, -0.05, 0.01, 0.1);
        assert!(a.shaft_speed < 0.0 && a.rudder_angle == 0.0);
        let tau = control_force(&c.model.propeller_rudder, a.shaft_speed, a.rudder_angle);
        assert!((tau[0] + 0.05).abs() < 1e-12);
        let a = allocate(&c.model, &c.guards, 0.0, 0.01, 0.0);
        assert!(a.rudder_angle.is_finite() && a.rudder_angle.abs() <= c.model.rudder_angle_limit);
        assert!(a.rudder_saturated);
        let a = allocate(&c.model, &c.guards, 10.0, 0.0, 0.0);
        assert!(a.shaft_saturated && a.shaft_speed == c.model.shaft_speed_limit);
    }

    /// C27: as the moment asked grows past what the rudder gives at 80 % of its travel,
    /// steerage takes over without a jump in either command.
    #[test]
    fn steerage_first_engages_without_a_jump_in_the_commands() {
        let c = ControllerConfig::default();
        let surge_force = 0.05;
        let at = |n: f64| allocate(&c.model, &c.guards, surge_force, n, 0.0);
        let (mut last, mut engaged) = (at(0.0), false);
        for k in 1..=4000 {
            let a = at(k as f64 * 1e-5);
            engaged |= a.surge_floored;
            let (d_rudder, d_shaft) = (
                (a.rudder_angle - last.rudder_angle).abs(),
                (a.shaft_speed - last.shaft_speed).abs(),
            );
            assert!(
                d_rudder < 0.2_f64.to_radians() && d_shaft < 0.05,
                "at N = {:e}: {last:?} -> {a:?}",
                k as f64 * 1e-5
            );
            last = a;
        }
        assert!(engaged && !last.rudder_saturated, "{last:?}");
    }

    #[test]
    fn steerage_first_turns_the_shaft_for_a_moment_the_rudder_cannot_give() {
        let (c, printed) = as_printed();
        let p = &c.model.propeller_rudder;
        // Astern with a moment asked for, and a moment far beyond the rudder at a
        // creeping thrust: as printed the rudder is idle or on its stop.
        for (f, n) in [(-0.05, 0.01), (0.0, 0.01), (0.005, -0.02)] {
            let before = allocate(&c.model, &printed, f, n, 0.0);
            assert!(
                before.rudder_saturated || before.rudder_angle == 0.0,
                "{before:?}"
            );
            let a = allocate(&c.model, &c.guards, f, n, 0.0);
            assert!(
                a.surge_floored && !a.rudder_saturated && !a.shaft_saturated,
                "{a:?}"
            );
            let limit = c.model.rudder_angle_limit;
            assert!((a.rudder_angle.abs() - STEERAGE_RUDDER_SHARE * limit).abs() < 1e-9);
            let tau = control_force(p, a.shaft_speed, a.rudder_angle);
            assert!((tau[2] - n).abs() < 1e-9 * n.abs(), "N: {n} -> {}", tau[2]);
            assert!(tau[0] > f, "more surge force than asked: {f} -> {}", tau[0]);
            // Less surge force cannot be had: loop 1's integrator may not push for it;
            // loop 2's, on the shaft's own limit alone, integrates on.
            let s = Saturation::of(&a, n, true);
            assert!(!Saturation::allows(-1.0, s.surge) && Saturation::allows(1.0, s.surge));
            assert_eq!(s.shaft, 0.0, "{a:?}");
        }
        // A moment the rudder can give at the asked thrust is allocated as printed.
        let a = allocate(&c.model, &c.guards, 0.13, 0.003, 0.0);
        assert_eq!(a, allocate(&c.model, &printed, 0.13, 0.003, 0.0));
        // Beyond the rudder even at full shaft speed: the shaft at its limit, the rudder
        // on its stop, both flagged.
        let a = allocate(&c.model, &c.guards, 0.0, 10.0, 0.0);
        assert!(
            a.shaft_saturated && a.rudder_saturated && a.surge_floored,
            "{a:?}"
        );
    }

    #[test]
    fn saturation_stops_only_the_integration_that_pushes_into_the_limit() {
        let c = ControllerConfig::default();
        let full_ahead = allocate(&c.model, &c.guards, 10.0, 0.0, 0.0);
        let s = Saturation::of(&full_ahead, 0.0, true);
        assert_eq!((s.surge, s.shaft, s.yaw), (1.0, 1.0, 0.0));
        assert!(
            !Saturation::allows(1.0, s.surge),
            "more thrust cannot be had"
        );
        assert!(Saturation::allows(-1.0, s.surge), "less thrust can");
        assert!(Saturation::allows(1.0, s.yaw));
        let hard_over = allocate(&c.model, &c.guards, 0.1, -0.5, 0.0);
        assert!(hard_over.rudder_saturated);
        let s = Saturation::of(&hard_over, -0.5, true);
        assert_eq!(s.yaw, -1.0);
        assert!(!Saturation::allows(-0.2, s.yaw) && Saturation::allows(0.2, s.yaw));
        // Astern the rudder has no authority: the moment asked for is stuck (as printed;
        // steerage first does not go astern while a moment is asked for).
        let (_, printed) = as_printed();
        let astern = allocate(&c.model, &printed, -0.05, 0.01, 0.0);
        assert_eq!(Saturation::of(&astern, 0.01, true).yaw, 1.0);
        assert_eq!(
            Saturation::of(&hard_over, -0.5, false),
            Saturation::default()
        );
    }
}
