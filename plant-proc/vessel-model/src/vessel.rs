//! The simulated vessel: state, one fixed RK4 step, nothing else.

use nalgebra::{SVector, Vector3};

use crate::actuator::{self, ActuatorState};
use crate::environment::{environment_force, EnvironmentSample, HullExposure};
use crate::model;
use crate::params::VesselParams;
use crate::ModelError;

/// Full simulation state: pose, body velocities and both actuators.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PlantState {
    /// North position, m.
    pub x: f64,
    /// East position, m.
    pub y: f64,
    /// Heading, rad (continuous).
    pub psi: f64,
    /// Surge speed, m/s.
    pub u: f64,
    /// Sway speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub r: f64,
    /// Propeller shaft speed, rad/s, and its rate.
    pub shaft: ActuatorState,
    /// Rudder angle, rad, and its rate.
    pub rudder: ActuatorState,
}

type StateVector = SVector<f64, 10>;

impl PlantState {
    /// At rest at `position` (NED, m) with the bow at `heading` (rad), actuators idle.
    pub fn at_rest(position: [f64; 2], heading: f64) -> Self {
        Self {
            x: position[0],
            y: position[1],
            psi: heading,
            ..Default::default()
        }
    }

    fn to_vector(self) -> StateVector {
        StateVector::from_column_slice(&[
            self.x,
            self.y,
            self.psi,
            self.u,
            self.v,
            self.r,
            self.shaft.position,
            self.shaft.rate,
            self.rudder.position,
            self.rudder.rate,
        ])
    }

    fn from_vector(s: &StateVector) -> Self {
        Self {
            x: s[0],
            y: s[1],
            psi: s[2],
            u: s[3],
            v: s[4],
            r: s[5],
            shaft: ActuatorState {
                position: s[6],
                rate: s[7],
            },
            rudder: ActuatorState {
                position: s[8],
                rate: s[9],
            },
        }
    }

    /// Body velocities nu = [u, v, r].
    pub fn nu(&self) -> Vector3<f64> {
        Vector3::new(self.u, self.v, self.r)
    }

    pub fn is_finite(&self) -> bool {
        self.to_vector().iter().all(|x| x.is_finite())
    }
}

/// What the actuators are told to do: commanded shaft speed (rad/s) and rudder angle (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorInput {
    pub shaft_speed: f64,
    pub rudder_angle: f64,
}

/// CyberShip II with its propeller and rudder.
#[derive(Debug, Clone)]
pub struct Vessel {
    params: VesselParams,
    state: PlantState,
    /// Current, wind and wave drift, held over each step (calm water until set).
    surroundings: EnvironmentSample,
    hull: HullExposure,
    /// M^-1 of (2), (4): constant, so inverted once.
    mass_inverse: nalgebra::Matrix3<f64>,
}

impl Vessel {
    pub fn new(params: VesselParams, initial: PlantState) -> Result<Self, ModelError> {
        params.validate()?;
        if !initial.is_finite() {
            return Err(ModelError::NonFiniteState);
        }
        let mass_inverse = model::mass_matrix(&params.rigid_body).try_inverse().ok_or(
            ModelError::BadParameter("rigid_body", "mass matrix is singular"),
        )?;
        Ok(Self {
            params,
            mass_inverse,
            state: initial,
            surroundings: EnvironmentSample::default(),
            hull: HullExposure::default(),
        })
    }

    /// The environment to hold over the next steps (docs/model.md M9-M11): the current
    /// the hull moves through, and the wind and wave drift forces on `hull`.
    pub fn set_surroundings(&mut self, hull: HullExposure, sample: EnvironmentSample) {
        self.hull = hull;
        self.surroundings = sample;
    }

    /// Wind and wave drift force on the hull now, body frame [X, Y, N]. Still surroundings
    /// return before the heading's sine and cosine are taken.
    pub fn environment_force(&self) -> [f64; 3] {
        let s = &self.state;
        if self.surroundings.is_still() {
            return [0.0; 3];
        }
        let heading = model::Heading::of(s.psi);
        environment_force(&self.hull, &self.surroundings, &heading, [s.u, s.v])
    }

    pub fn params(&self) -> &VesselParams {
        &self.params
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Replaces the state, e.g. to resume a saved one after a restart.
    pub fn set_state(&mut self, state: PlantState) -> Result<(), ModelError> {
        if !state.is_finite() {
            return Err(ModelError::NonFiniteState);
        }
        self.state = state;
        Ok(())
    }

    /// Advances the vessel by one classical RK4 step of `dt` seconds holding `input`.
    /// Commands beyond the actuator limits are saturated; non-finite commands are
    /// rejected and leave the state untouched.
    pub fn step(&mut self, input: ActuatorInput, dt: f64) -> Result<PlantState, ModelError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ModelError::BadStep(dt));
        }
        if !input.shaft_speed.is_finite() {
            return Err(ModelError::NonFiniteCommand("shaft_speed"));
        }
        if !input.rudder_angle.is_finite() {
            return Err(ModelError::NonFiniteCommand("rudder_angle"));
        }
        let input = ActuatorInput {
            shaft_speed: actuator::saturate_command(&self.params.shaft, input.shaft_speed),
            rudder_angle: actuator::saturate_command(&self.params.rudder, input.rudder_angle),
        };
        let s0 = self.state.to_vector();
        let f = |s: &StateVector| self.derivative(s, input);
        let k1 = f(&s0);
        let k2 = f(&(s0 + k1 * (0.5 * dt)));
        let k3 = f(&(s0 + k2 * (0.5 * dt)));
        let k4 = f(&(s0 + k3 * dt));
        let s1 = s0 + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        let mut next = PlantState::from_vector(&s1);
        actuator::enforce_limits(&self.params.shaft, &mut next.shaft);
        actuator::enforce_limits(&self.params.rudder, &mut next.rudder);
        if !next.is_finite() {
            return Err(ModelError::NonFiniteState);
        }
        self.state = next;
        Ok(next)
    }

    /// Advances by `duration` in equal RK4 steps no longer than `max_step`.
    pub fn advance(
        &mut self,
        input: ActuatorInput,
        duration: f64,
        max_step: f64,
    ) -> Result<PlantState, ModelError> {
        if !(max_step.is_finite() && max_step > 0.0) {
            return Err(ModelError::BadStep(max_step));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(ModelError::BadStep(duration));
        }
        let steps = (duration / max_step - 1e-9).ceil().max(1.0) as usize;
        let dt = duration / steps as f64;
        for _ in 0..steps {
            self.step(input, dt)?;
        }
        Ok(self.state)
    }

    /// Time derivative of the full state: kinematics (1), (3), dynamics (2), (4) with
    /// (5)-(14), actuator dynamics (15)-(16).
    fn derivative(&self, s: &StateVector, input: ActuatorInput) -> StateVector {
        let p = &self.params;
        let state = PlantState::from_vector(s);
        // Forces come from the actuator positions within their stops, so an RK4 stage
        // that overshoots a stop cannot produce force the actuator cannot.
        let shaft_speed = state.shaft.position.clamp(-p.shaft.limit, p.shaft.limit);
        let rudder_angle = state.rudder.position.clamp(-p.rudder.limit, p.rudder.limit);
        let heading = model::Heading::of(state.psi);
        let environment =
            environment_force(&self.hull, &self.surroundings, &heading, [state.u, state.v]);
        let tau = actuator::control_force(&p.propeller_rudder, shaft_speed, rudder_angle)
            + Vector3::from(environment);
        let current_body = heading.to_body(self.surroundings.current_ned);
        let nu = state.nu();
        let nu_dot = model::body_acceleration_with(
            &self.mass_inverse,
            &p.rigid_body,
            &p.damping,
            &nu,
            current_body,
            &tau,
        );
        let position_dot = heading.to_ned([state.u, state.v]);
        StateVector::from_column_slice(&[
            position_dot[0],
            position_dot[1],
            state.r,
            nu_dot[0],
            nu_dot[1],
            nu_dot[2],
            state.shaft.rate,
            actuator::actuator_acceleration(&p.shaft, state.shaft, input.shaft_speed),
            state.rudder.rate,
            actuator::actuator_acceleration(&p.rudder, state.rudder, input.rudder_angle),
        ])
    }
}
