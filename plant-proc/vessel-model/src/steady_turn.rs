//! Steady turns of the vessel found by a solve (no controller involved): the sideslip,
//! shaft speed and rudder angle that hold nudot = 0 at a given speed and turn radius.

use nalgebra::{Matrix3, Vector3};

use crate::{actuator, model, ModelError, VesselParams};

/// A steady turn: constant speed over ground U on a circle of radius R.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyTurn {
    /// Sideslip beta = atan2(v, u), rad.
    pub sideslip: f64,
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub shaft_speed: f64,
    pub rudder_angle: f64,
}

/// Solves surge, sway and yaw equilibrium for (beta, w, delta) at speed `speed` (m/s)
/// and yaw rate `yaw_rate` = +-U/R (rad/s, positive to starboard), in calm water.
pub fn solve_steady_turn(
    params: &VesselParams,
    speed: f64,
    yaw_rate: f64,
) -> Result<SteadyTurn, ModelError> {
    solve_steady_turn_from(params, speed, yaw_rate, None)
}

/// [`solve_steady_turn`] started from a nearby turn (a controller solving it every step
/// starts from the previous step's, and converges in a step or two).
pub fn solve_steady_turn_from(
    params: &VesselParams,
    speed: f64,
    yaw_rate: f64,
    start: Option<&SteadyTurn>,
) -> Result<SteadyTurn, ModelError> {
    solve_turn_from(params, speed, 0.0, yaw_rate, start)
}

/// A turn at speed `speed` gaining `speed_rate` (m/s^2) along the path: the sideslip,
/// shaft speed and rudder angle that give nudot = U-dot [cos beta, sin beta, 0] at a
/// constant sideslip. With `speed_rate` = 0 it is the steady turn; while the vessel
/// speeds up the shaft turns faster than the steady turn's, so the rudder has more wash
/// and the turn needs less sideslip.
pub fn solve_turn_from(
    params: &VesselParams,
    speed: f64,
    speed_rate: f64,
    yaw_rate: f64,
    start: Option<&SteadyTurn>,
) -> Result<SteadyTurn, ModelError> {
    solve_turn_against(params, speed, speed_rate, yaw_rate, &calm_water, start)
}

/// [`solve_turn_from`] holding against a steady force on the hull: `external(beta, nu)`
/// is that force, body frame [X, Y, N], for a trial sideslip and the body velocity
/// through the water it gives (a force fixed over the ground, such as the mean wind and
/// wave drift, turns with the heading, which is the course less the sideslip).
pub fn solve_turn_against(
    params: &VesselParams,
    speed: f64,
    speed_rate: f64,
    yaw_rate: f64,
    external: &dyn Fn(f64, &Vector3<f64>) -> Vector3<f64>,
    start: Option<&SteadyTurn>,
) -> Result<SteadyTurn, ModelError> {
    let motion = PathMotion::at_constant_sideslip(speed, speed_rate, yaw_rate);
    solve_sliding_turn(params, &motion, external, start)
}

/// How the velocity through the water moves: speed U and its rate, the course's rate
/// chi-dot, and the rate at which the sideslip beta = chi - psi changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMotion {
    pub speed: f64,
    pub speed_rate: f64,
    pub course_rate: f64,
    pub sideslip_rate: f64,
}

impl PathMotion {
    /// The motion of a turn whose sideslip holds still (beta-dot = 0).
    pub fn at_constant_sideslip(speed: f64, speed_rate: f64, course_rate: f64) -> Self {
        Self {
            speed,
            speed_rate,
            course_rate,
            sideslip_rate: 0.0,
        }
    }
}

/// No force on the hull but the actuators': `external` for a turn in calm water.
pub fn calm_water(_: f64, _: &Vector3<f64>) -> Vector3<f64> {
    Vector3::zeros()
}

/// A turn whose sideslip changes at `sideslip_rate` (docs/controller.md C23): the yaw
/// rate is then chi-dot - beta-dot, and the body velocity [U cos beta, U sin beta]
/// turns with beta-dot, so the hull must also supply the sway inertia of that change.
/// With beta-dot = 0 it is [`solve_turn_against`]. The yaw acceleration is taken as
/// zero: it enters through I_z - N_rdot only, a thousandth of the rudder's moment here.
pub fn solve_sliding_turn(
    params: &VesselParams,
    motion: &PathMotion,
    external: &dyn Fn(f64, &Vector3<f64>) -> Vector3<f64>,
    start: Option<&SteadyTurn>,
) -> Result<SteadyTurn, ModelError> {
    TurnSolver::new(params).solve(motion, external, start)
}

/// Largest residual of a solved turn, m/s^2 (yaw rad/s^2, halved): the turn's own
/// accelerations are of order 1e-3, and the sway it gives is good to about 1e-9 m/s.
/// (1e-13 cost the controller a fourth residual a solve for nothing it could use.)
const RESIDUAL_TOLERANCE: f64 = 1e-11;

/// How much a kept Jacobian must shrink the residual in one step to be kept for the next.
const KEPT_JACOBIAN_CONTRACTION: f64 = 0.01;

/// [`solve_sliding_turn`] for one model, solved again and again: M^-1 is inverted once,
/// and the factored Jacobian of the last solve is kept for the next. A controller solving
/// a turn every step starts a hair from the last answer, where the last Jacobian still
/// serves: a solve then costs two or three residuals instead of five. The answer is the
/// same to the solve's tolerance either way.
#[derive(Debug, Clone)]
pub struct TurnSolver {
    params: VesselParams,
    /// M^-1, or None for a singular M (every solve then fails with that reason).
    mass_inverse: Option<Matrix3<f64>>,
    jacobian: Option<nalgebra::LU<f64, nalgebra::U3, nalgebra::U3>>,
}

impl TurnSolver {
    pub fn new(params: &VesselParams) -> Self {
        Self {
            params: *params,
            mass_inverse: model::mass_matrix(&params.rigid_body).try_inverse(),
            jacobian: None,
        }
    }

    /// The turn `motion` asks for against `external`, by Newton's method from `start`
    /// (or from a generic guess).
    pub fn solve(
        &mut self,
        motion: &PathMotion,
        external: &dyn Fn(f64, &Vector3<f64>) -> Vector3<f64>,
        start: Option<&SteadyTurn>,
    ) -> Result<SteadyTurn, ModelError> {
        let PathMotion {
            speed,
            speed_rate,
            course_rate,
            sideslip_rate,
        } = *motion;
        let yaw_rate = course_rate - sideslip_rate;
        let m_inv = self
            .mass_inverse
            .ok_or_else(|| ModelError::NoSteadyTurn("singular mass matrix".into()))?;
        let params = &self.params;
        let residual = |x: &Vector3<f64>| -> Vector3<f64> {
            let (beta, w, delta) = (x[0], x[1], x[2]);
            let (sin_b, cos_b) = beta.sin_cos();
            let nu = Vector3::new(speed * cos_b, speed * sin_b, yaw_rate);
            let tau =
                actuator::control_force(&params.propeller_rudder, w, delta) + external(beta, &nu);
            let (rb, damping) = (&params.rigid_body, &params.damping);
            let nu_dot = model::body_acceleration_with(&m_inv, rb, damping, &nu, [0.0, 0.0], &tau);
            // d/dt [U cos beta, U sin beta]; yaw scaled so the three residuals are of like size.
            Vector3::new(
                nu_dot[0] - (speed_rate * cos_b - speed * sideslip_rate * sin_b),
                nu_dot[1] - (speed_rate * sin_b + speed * sideslip_rate * cos_b),
                nu_dot[2] * 0.5,
            )
        };
        let x = match start {
            Some(t) => Vector3::new(t.sideslip, t.shaft_speed, t.rudder_angle),
            None => Vector3::new(-0.1 * yaw_rate.signum(), 6.0, -0.04 * yaw_rate.signum()),
        };
        let x = newton(&residual, x, &mut self.jacobian).map_err(|why| {
            ModelError::NoSteadyTurn(match why {
                NewtonFailure::SingularJacobian => "singular Jacobian".into(),
                NewtonFailure::NoConvergence => {
                    format!("no convergence for U = {speed} m/s, r = {yaw_rate} rad/s")
                }
            })
        })?;
        let (beta, w, delta) = (x[0], x[1], x[2]);
        Ok(SteadyTurn {
            sideslip: beta,
            u: speed * beta.cos(),
            v: speed * beta.sin(),
            r: yaw_rate,
            shaft_speed: w,
            rudder_angle: delta,
        })
    }
}

/// Why Newton's method stopped without an answer.
enum NewtonFailure {
    SingularJacobian,
    NoConvergence,
}

/// Newton's method on `residual` from `x`, with the Jacobian in `lu` kept while it still
/// shrinks the residual a hundredfold a step (a Jacobian costs three residuals, a step
/// one), for at most 100 steps.
fn newton(
    residual: &dyn Fn(&Vector3<f64>) -> Vector3<f64>,
    mut x: Vector3<f64>,
    lu: &mut Option<nalgebra::LU<f64, nalgebra::U3, nalgebra::U3>>,
) -> Result<Vector3<f64>, NewtonFailure> {
    let mut last_norm = f64::INFINITY;
    for _ in 0..100 {
        let f = residual(&x);
        let norm = f.norm();
        if norm < RESIDUAL_TOLERANCE {
            return Ok(x);
        }
        let kept = lu.is_some() && norm <= KEPT_JACOBIAN_CONTRACTION * last_norm;
        if !kept {
            *lu = Some(forward_difference_jacobian(residual, &x, &f).lu());
        }
        last_norm = norm;
        match lu.as_ref().and_then(|lu| lu.solve(&(-f))) {
            Some(step) => x += step,
            // A kept Jacobian gone singular is replaced on the next pass.
            None if kept => *lu = None,
            None => return Err(NewtonFailure::SingularJacobian),
        }
    }
    Err(NewtonFailure::NoConvergence)
}

/// The residual's Jacobian at `x` by forward differences from its value `f` there.
fn forward_difference_jacobian(
    residual: &dyn Fn(&Vector3<f64>) -> Vector3<f64>,
    x: &Vector3<f64>,
    f: &Vector3<f64>,
) -> Matrix3<f64> {
    let mut jacobian = Matrix3::zeros();
    for j in 0..3 {
        let mut dx = Vector3::zeros();
        dx[j] = 1e-7;
        jacobian.set_column(j, &((residual(&(x + dx)) - f) / 1e-7));
    }
    jacobian
}
