//! Lateral-force generation, steps 1-5 (25)-(32): the sideslip beta_nom that makes the
//! hull's own lift supply the force a turn needs, turned into the nominal heading psi_nom.
#![allow(non_snake_case)]

use crate::config::{ControllerConfig, LateralForce, SwayModel};
use crate::pseudo_differentiator::FirstOrderLag;
use crate::Reference;
use vessel_model::params::ActuatorDynamics;
use vessel_model::steady_turn::{calm_water, PathMotion, SteadyTurn, TurnSolver};
use vessel_model::VesselParams;

/// Nominal heading psi_nom and its rate r_nom, with the sideslip that produced them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NominalHeading {
    /// Required lateral force F_y,req of (27), N.
    pub lateral_force_required: f64,
    /// Required sway speed v_req of (28), m/s.
    pub sway_required: f64,
    /// Required sideslip beta_req of (30), rad.
    pub sideslip_required: f64,
    /// Nominal heading psi_nom, rad.
    pub psi_nom: f64,
    /// Nominal yaw rate r_nom = psi_nom-dot (20), (32), rad/s.
    pub r_nom: f64,
    /// Nominal sideslip beta_nom = chi_nom - psi_nom (19), rad.
    pub beta_nom: f64,
}

/// Steps 1-5 as one stateful block: the state is psi_nom of (32).
#[derive(Debug, Clone)]
pub struct LateralForceGeneration {
    config: LateralForce,
    m: f64,
    Y_v: f64,
    Y_absv_v: f64,
    fade_speed: f64,
    step: f64,
    heading: FirstOrderLag,
    /// The previous step's steady turn, the solver's start.
    last_turn: Option<SteadyTurn>,
    /// The steady turn's sideslip through a lag: its rate is beta-dot (C23).
    sideslip: FirstOrderLag,
    /// The previous step's sliding turn, the solver's start.
    last_sliding: Option<SteadyTurn>,
    /// Whether `sideslip` follows the steady turns of this stretch.
    sideslip_primed: bool,
    /// The steady turn's and the sliding turn's solvers on the controller's model (C23),
    /// each keeping its last Jacobian for its next step's solve.
    solvers: [TurnSolver; 2],
    /// Shaft speed (rad/s) and rudder angle (rad) the actuators can reach.
    shaft_limit: f64,
    rudder_limit: f64,
    /// How far step 2 has handed over from (28) to the model's turn, 0..=1 (C23).
    handover: f64,
}

/// Bandwidth of the lag whose rate is the steady turn's beta-dot, rad/s (C23): a lag of
/// 10 s on a sideslip that changes over minutes (the circle's lap in a current is 535 s).
/// 0.5 gave the same tracking and a higher heading peak on the ramp from rest.
const SIDESLIP_RATE_OMEGA: f64 = 0.1;

/// Linear fade to zero below `fade_speed`: the sideslip terms divide by u_nom (docs/controller.md C3).
pub fn low_speed_fade(u_nom: f64, fade_speed: f64) -> f64 {
    (u_nom / fade_speed).clamp(0.0, 1.0)
}

/// Course chi and speed U of the reference velocity, with their rates: V_ref of (25) is
/// [U, 0] and r_ref = chi-dot (26).
pub fn reference_kinematics(reference: &Reference) -> (f64, f64, f64) {
    let [xd, yd] = reference.velocity;
    let [xdd, ydd] = reference.acceleration;
    let speed = xd.hypot(yd);
    if speed < 1e-9 {
        return (0.0, 0.0, 0.0);
    }
    let speed_rate = (xd * xdd + yd * ydd) / speed;
    let course_rate = (xd * ydd - yd * xdd) / (speed * speed);
    (speed, speed_rate, course_rate)
}

/// The reference as the water sees it (docs/controller.md C18): its velocity less the
/// current, its course that velocity's, kept continuous with the path's. The acceleration
/// is unchanged: the current is taken as constant over the ground. Below `fade_speed`
/// through the water the course blends back to the path's (C3, C18): the course of a
/// velocity of a few mm/s is the direction of the estimate's noise. Started from rest
/// on sensors, the through-water course swung by up to 0.8 rad in the first 0.2 s and
/// the heading command by 0.16 rad.
pub fn through_water(reference: &Reference, current: [f64; 2], fade_speed: f64) -> Reference {
    let velocity = [
        reference.velocity[0] - current[0],
        reference.velocity[1] - current[1],
    ];
    let speed = velocity[0].hypot(velocity[1]);
    let mut course = reference.course;
    if speed > 1e-9 {
        let turn = velocity[1].atan2(velocity[0]) - reference.course;
        course +=
            crate::rotational_kinematics::wrap_angle(turn) * low_speed_fade(speed, fade_speed);
    }
    Reference {
        velocity,
        course,
        ..*reference
    }
}

/// Required lateral force (27): F_req = m Vdot_ref - m S(r_ref) V_ref with V_ref = [U, 0].
pub fn required_force(m: f64, speed: f64, speed_rate: f64, course_rate: f64) -> [f64; 2] {
    [m * speed_rate, m * course_rate * speed]
}

/// Required sway speed (28)-(29), with docs/controller.md C8: the printed root picks the wrong
/// sign for Fossen-signed (negative) Y_v, Y_|v|v. The hull force
/// Y_v v + Y_|v|v |v| v = F_y,req is solved for v, so v_req opposes F_y,req.
pub fn required_sway(Y_v: f64, Y_absv_v: f64, lateral_force: f64) -> f64 {
    let (a, b) = (Y_absv_v.abs(), Y_v.abs());
    let magnitude = ((b * b + 4.0 * a * lateral_force.abs()).sqrt() - b) / (2.0 * a);
    -lateral_force.signum() * magnitude
}

impl LateralForceGeneration {
    pub fn new(config: &ControllerConfig) -> Self {
        // The controller's model as the steady-turn solver takes it (C23).
        let model = VesselParams {
            rigid_body: config.model.rigid_body,
            damping: config.model.damping,
            propeller_rudder: config.model.propeller_rudder,
            shaft: ActuatorDynamics::shaft(),
            rudder: ActuatorDynamics::rudder(),
        };
        Self {
            config: config.lateral_force,
            m: config.model.rigid_body.m,
            Y_v: config.model.damping.Y_v,
            Y_absv_v: config.model.damping.Y_absv_v,
            fade_speed: config.guards.fade_speed,
            step: config.step,
            heading: FirstOrderLag::new(config.lateral_force.omega_b, config.step),
            last_turn: None,
            sideslip: FirstOrderLag::new(SIDESLIP_RATE_OMEGA, config.step),
            last_sliding: None,
            sideslip_primed: false,
            solvers: [TurnSolver::new(&model), TurnSolver::new(&model)],
            shaft_limit: config.model.shaft_speed_limit,
            rudder_limit: config.model.rudder_angle_limit,
            handover: 1.0,
        }
    }

    /// Step 2's sway: `by_damping` (28), or with `sway_model = "steady_turn"` the sway of
    /// the model's turn at this speed, speed rate and turn rate (C23); (28) where that
    /// turn has no solution or needs more shaft or rudder than the actuators have (a path
    /// the vessel cannot follow there, C20: the solver's sideslip is then no guide). With
    /// `"sliding_turn"`, that turn's sideslip rate is then put into the turn (C23).
    fn sway_required(
        &mut self,
        speed: f64,
        speed_rate: f64,
        course_rate: f64,
        by_damping: f64,
    ) -> f64 {
        if self.config.sway_model == SwayModel::Damping || speed < self.fade_speed {
            self.last_turn = None;
            self.last_sliding = None;
            self.sideslip_primed = false;
            return by_damping;
        }
        // The controller's model is calm water (C18).
        let motion = PathMotion::at_constant_sideslip(speed, speed_rate, course_rate);
        let start = self.last_turn.as_ref();
        let turn = self.solvers[0].solve(&motion, &calm_water, start).ok();
        self.last_turn = turn.filter(|t| self.within_reach(t));
        let Some(steady) = self.last_turn else {
            self.last_sliding = None;
            self.sideslip_primed = false;
            return by_damping;
        };
        if self.config.sway_model == SwayModel::SteadyTurn {
            return steady.v;
        }
        self.sliding_sway(speed, speed_rate, course_rate, &steady)
            .unwrap_or(steady.v)
    }

    /// The sway of the turn whose sideslip changes at the steady turn's rate (C23).
    fn sliding_sway(
        &mut self,
        speed: f64,
        speed_rate: f64,
        course_rate: f64,
        steady: &SteadyTurn,
    ) -> Option<f64> {
        // Primed once per stretch of steady turns: beta-dot stays continuous.
        if !self.sideslip_primed {
            self.sideslip.value = steady.sideslip;
            self.sideslip_primed = true;
        }
        let motion = PathMotion {
            speed,
            speed_rate,
            course_rate,
            sideslip_rate: self.sideslip.rate(steady.sideslip),
        };
        self.sideslip.update(steady.sideslip);
        let start = self.last_sliding.as_ref().or(Some(steady));
        let turn = self.solvers[1].solve(&motion, &calm_water, start).ok();
        // No reach test of its own: the steady turn's decides the fallback to (28). A
        // switch to the steady turn's sway where this turn's rudder passed 30 deg made a
        // limit cycle once a lap in a current (C23).
        self.last_sliding = turn;
        self.last_sliding.map(|t| t.v)
    }

    fn within_reach(&self, turn: &SteadyTurn) -> bool {
        (0.0..=self.shaft_limit).contains(&turn.shaft_speed)
            && turn.rudder_angle.abs() <= self.rudder_limit
    }

    /// Starts psi_nom at `psi` (the measured heading), so the first command has no jump;
    /// a start on the speed ramp from rest starts step 2 on (28) (C23).
    pub fn reset(&mut self, psi: f64, ramping: bool) {
        self.heading.value = psi;
        self.handover = if ramping { 0.0 } else { 1.0 };
    }

    /// Step 2's sway from (28) and from the configured model, handed over from the one
    /// to the other after the start-up ramp (C23): on the ramp the accelerating turn
    /// needs little sideslip, and as the ramp ends its sideslip builds faster than the
    /// bow can follow; (28)'s builds with the speed instead.
    fn handed_over(&mut self, reference: &Reference, by_damping: f64, by_model: f64) -> f64 {
        let seconds = self.config.model_turn_handover;
        if reference.ramping {
            self.handover = 0.0;
        } else if seconds > 0.0 {
            self.handover = (self.handover + self.step / seconds).min(1.0);
        } else {
            self.handover = 1.0;
        }
        match self.handover {
            h if h >= 1.0 => by_model,
            h => by_damping + h * (by_model - by_damping),
        }
    }

    /// One step. `u_nom` is loop 1's nominal surge speed from the step before: (30)
    /// divides by it, and this step's value is not known before psi_nom is.
    pub fn update(&mut self, reference: &Reference, u_nom: f64) -> NominalHeading {
        let (speed, speed_rate, course_rate) = reference_kinematics(reference);
        let chi = reference.course;
        if !self.config.enabled {
            self.heading.value = chi;
            return NominalHeading {
                psi_nom: chi,
                r_nom: course_rate,
                ..Default::default()
            };
        }
        let force = required_force(self.m, speed, speed_rate, course_rate); // (25)-(27)
        let by_damping = required_sway(self.Y_v, self.Y_absv_v, force[1]); // (28)-(29)
        let by_model = self.sway_required(speed, speed_rate, course_rate, by_damping); // C23
        let v_req = self.handed_over(reference, by_damping, by_model);
        let beta_req = v_req.atan2(u_nom.max(1e-9)) * low_speed_fade(u_nom, self.fade_speed); // (30)
        let psi_req = chi - beta_req; // (31)
        let feedforward = if self.config.course_rate_feedforward {
            course_rate
        } else {
            0.0
        };
        let r_nom = feedforward + self.heading.rate(psi_req); // (32)
        self.heading.value += feedforward * self.step;
        let psi_nom = self.heading.update(psi_req);
        NominalHeading {
            lateral_force_required: force[1],
            sway_required: v_req,
            sideslip_required: beta_req,
            psi_nom,
            r_nom,
            beta_nom: chi - psi_nom, // (19)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vessel_model::params::Damping;

    #[test]
    fn required_sway_satisfies_the_sway_damping_equation_in_both_turns() {
        let d = Damping::default();
        for f in [0.0366, -0.0366, 0.2, -0.2, 1e-6] {
            let v = required_sway(d.Y_v, d.Y_absv_v, f);
            let hull = d.Y_v * v + d.Y_absv_v * v.abs() * v;
            assert!(
                (hull - f).abs() < 1e-12,
                "F = {f}: v = {v}, hull force {hull}"
            );
            assert!(v * f < 0.0, "v_req opposes F_y,req");
        }
        assert_eq!(required_sway(d.Y_v, d.Y_absv_v, 0.0), 0.0);
        // The paper's circle: a starboard turn needs force to starboard and slides to port.
        let (speed, r) = (0.13, 0.13 / 11.0);
        let f = required_force(23.8, speed, 0.0, r)[1];
        let v = required_sway(d.Y_v, d.Y_absv_v, f);
        let beta = v.atan2(speed).to_degrees();
        println!("circle: F_y,req = {f:.4} N, v_req = {v:.4} m/s, beta_req = {beta:.2} deg");
        assert!(f > 0.0 && (-12.0..-8.0).contains(&beta));
    }

    #[test]
    fn reference_kinematics_of_a_circle() {
        let (u, ud, r) = reference_kinematics(&circle(false));
        assert!((u - 0.13).abs() < 1e-15 && ud.abs() < 1e-15);
        assert!((r - 0.13 / 11.0).abs() < 1e-15);
    }

    /// Started from rest, the velocity through the water is the current estimate's noise:
    /// its direction must not steer. Above the fade speed the course is the water's.
    #[test]
    fn the_course_through_the_water_follows_the_path_when_there_is_no_way_on() {
        let at = |speed: f64| Reference {
            time: 0.0,
            position: [0.0, 0.0],
            velocity: [speed * 0.8f64.cos(), speed * 0.8f64.sin()],
            acceleration: [0.0, 0.0],
            course: 0.8,
            ramping: false,
        };
        let noise = [2e-4, -3e-4];
        let creeping = through_water(&at(1e-4), noise, 0.02);
        assert!((creeping.course - 0.8).abs() < 0.03, "{}", creeping.course);
        let under_way = through_water(&at(0.13), [0.0, 0.05], 0.02);
        let expected = (0.13 * 0.8f64.sin() - 0.05).atan2(0.13 * 0.8f64.cos());
        assert!((under_way.course - expected).abs() < 1e-12);
        // The blend is continuous in the speed through the water.
        let below = through_water(&at(0.02 - 1e-9), [0.0, 0.0], 0.02);
        assert!((below.course - 0.8).abs() < 1e-12);
    }

    /// The paper's circle at 0.13 m/s, heading north at the origin.
    fn circle(ramping: bool) -> Reference {
        Reference {
            time: 0.0,
            position: [0.0, 0.0],
            velocity: [0.0, 0.13],
            acceleration: [-0.13 * 0.13 / 11.0, 0.0],
            course: std::f64::consts::FRAC_PI_2,
            ramping,
        }
    }

    /// C23: a model turn waits for the start ramp to end, then takes over from (28)
    /// linearly over `model_turn_handover` seconds.
    #[test]
    fn a_model_turn_takes_over_from_28_only_after_the_ramp_and_over_the_handover() {
        let mut config = ControllerConfig::default();
        config.lateral_force.sway_model = SwayModel::SlidingTurn;
        config.lateral_force.model_turn_handover = 30.0;
        let mut by_model = LateralForceGeneration::new(&config);
        let mut damping_only = config;
        damping_only.lateral_force.sway_model = SwayModel::Damping;
        let mut paper = LateralForceGeneration::new(&damping_only);
        by_model.reset(0.0, true);
        paper.reset(0.0, true);
        let step =
            |on_ramp: bool, a: &mut LateralForceGeneration, b: &mut LateralForceGeneration| {
                let r = circle(on_ramp);
                (
                    a.update(&r, 0.13).sway_required,
                    b.update(&r, 0.13).sway_required,
                )
            };
        for _ in 0..500 {
            let (model, damping) = step(true, &mut by_model, &mut paper);
            assert_eq!(model, damping, "on the ramp, (28)");
        }
        let steps = (30.0 / config.step).round() as usize;
        let mut halfway = (0.0, 0.0);
        for k in 1..=steps {
            let sways = step(false, &mut by_model, &mut paper);
            if k == steps / 2 {
                halfway = sways;
            }
        }
        let (model, damping) = step(false, &mut by_model, &mut paper);
        // The model's turn asks for about 12 % more sway than (28) on this circle (C16).
        assert!(model / damping > 1.05, "{model} against {damping}");
        let mid = 0.5 * (model + damping);
        assert!(
            (halfway.0 - mid).abs() < 1e-6,
            "{} against {mid}",
            halfway.0
        );
        // Started away from the ramp (a restart under way), the model's turn at once.
        let mut restarted = LateralForceGeneration::new(&config);
        restarted.reset(0.0, false);
        let now = restarted.update(&circle(false), 0.13).sway_required;
        assert!((now - model).abs() < 1e-6, "{now} against {model}");
    }
}
