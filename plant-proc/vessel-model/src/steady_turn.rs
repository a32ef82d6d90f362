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
    let still = |_: f64, _: &Vector3<f64>| Vector3::zeros();
    solve_turn_against(params, speed, speed_rate, yaw_rate, &still, start)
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
    let motion = PathMotion {
        speed,
        speed_rate,
        course_rate: yaw_rate,
        sideslip_rate: 0.0,
    };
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
    let PathMotion {
        speed,
        speed_rate,
        course_rate,
        sideslip_rate,
    } = *motion;
    let yaw_rate = course_rate - sideslip_rate;
    let residual = |x: &Vector3<f64>| -> Vector3<f64> {
        let (beta, w, delta) = (x[0], x[1], x[2]);
        let (sin_b, cos_b) = beta.sin_cos();
        let nu = Vector3::new(speed * cos_b, speed * sin_b, yaw_rate);
        let tau = actuator::control_force(&params.propeller_rudder, w, delta) + external(beta, &nu);
        let nu_dot =
            model::body_acceleration(&params.rigid_body, &params.damping, &nu, [0.0, 0.0], &tau);
        // d/dt [U cos beta, U sin beta]; yaw scaled so the three residuals are of like size.
        Vector3::new(
            nu_dot[0] - (speed_rate * cos_b - speed * sideslip_rate * sin_b),
            nu_dot[1] - (speed_rate * sin_b + speed * sideslip_rate * cos_b),
            nu_dot[2] * 0.5,
        )
    };
    let mut x = match start {
        Some(t) => Vector3::new(t.sideslip, t.shaft_speed, t.rudder_angle),
        None => Vector3::new(-0.1 * yaw_rate.signum(), 6.0, -0.04 * yaw_rate.signum()),
    };
    for _ in 0..100 {
        let f = residual(&x);
        if f.norm() < 1e-13 {
            let (beta, w, delta) = (x[0], x[1], x[2]);
            return Ok(SteadyTurn {
                sideslip: beta,
                u: speed * beta.cos(),
                v: speed * beta.sin(),
                r: yaw_rate,
                shaft_speed: w,
                rudder_angle: delta,
            });
        }
        let mut jacobian = Matrix3::zeros();
        for j in 0..3 {
            let mut dx = Vector3::zeros();
            dx[j] = 1e-7;
            jacobian.set_column(j, &((residual(&(x + dx)) - residual(&(x - dx))) / 2e-7));
        }
        let step = jacobian
            .lu()
            .solve(&(-f))
            .ok_or_else(|| ModelError::NoSteadyTurn("singular Jacobian".into()))?;
        x += step;
    }
    Err(ModelError::NoSteadyTurn(format!(
        "no convergence for U = {speed} m/s, r = {yaw_rate} rad/s"
    )))
}
