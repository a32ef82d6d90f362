//! Estimate of the water's velocity over the ground (not in the paper; docs/controller.md
//! C18). The controller measures motion over the ground (GNSS, compass, gyro), but the
//! hull's forces, and so the inversions (23), (24) and the sideslip (28)-(30), act on the
//! velocity through the water. In a current the two differ by the current itself.
//!
//! The observer runs the controller's own hull model on the forces it commanded,
//! predicting the velocity through the water nu_r; what the measured velocity over the
//! ground has beyond that prediction, turned to NED, is the current. The estimate is
//! that residual low-passed at `omega`:
//!
//!   nu_r-dot = M^-1 (tau - C(nu_r) nu_r - D(nu_r) nu_r)   (2) with nu_r, calm-water terms
//!   V_c-dot  = omega (R(psi) (nu_sen - nu_r) - V_c)
//!
//! For a constant, irrotational current the rigid-body and hydrodynamic terms in nu_r
//! are exactly the vessel's equations of motion (docs/model.md M8), so a perfect model
//! gives the current itself; a mismatched one gives the equivalent current that makes
//! the model agree with the motion, which is what the inversions need.

use nalgebra::Vector3;

use crate::config::{ControllerConfig, ControllerModel, CurrentEstimate};
use crate::Measurement;
use vessel_model::actuator::control_force;
use vessel_model::model::{body_acceleration_with, mass_matrix, Heading};

#[derive(Debug, Clone)]
pub struct CurrentObserver {
    config: CurrentEstimate,
    model: ControllerModel,
    /// M^-1 of the controller's model, inverted once.
    mass_inverse: nalgebra::Matrix3<f64>,
    step: f64,
    /// The low-pass's factor per step, 1 - exp(-omega step).
    alpha: f64,
    /// Predicted surge and sway through the water, m/s.
    relative: [f64; 2],
    /// Estimated current, NED, m/s.
    current: [f64; 2],
    /// Its rate over the last step, NED, m/s^2.
    rate: [f64; 2],
}

impl CurrentObserver {
    pub fn new(config: &ControllerConfig) -> Self {
        Self {
            config: config.current_estimate,
            model: config.model,
            mass_inverse: mass_matrix(&config.model.rigid_body)
                .try_inverse()
                .unwrap_or_else(nalgebra::Matrix3::zeros),
            step: config.step,
            alpha: 1.0 - (-config.current_estimate.omega * config.step).exp(),
            relative: [0.0, 0.0],
            current: [0.0, 0.0],
            rate: [0.0, 0.0],
        }
    }

    /// The current estimate, NED, m/s: zero when the estimate is switched off.
    pub fn current(&self) -> [f64; 2] {
        self.current
    }

    /// How fast the estimate moved over the last step, NED, m/s^2 (docs/controller.md
    /// C29): a hull-model error the estimate takes for a current turns with the boat.
    pub fn rate(&self) -> [f64; 2] {
        self.rate
    }

    /// Starts from a known current (zero, or kept over an outage): the velocity through
    /// the water is then what the measurement and that current imply.
    pub fn reset(&mut self, measured: &Measurement, current: [f64; 2]) {
        let current = if self.config.enabled {
            current
        } else {
            [0.0, 0.0]
        };
        self.current = current;
        self.rate = [0.0, 0.0];
        self.relative = relative_velocity(measured, current);
    }

    /// One controller period: `shaft_speed` and `rudder_angle` are the commands that
    /// were applied over the period that ends at `measured`.
    /// `heading` is the rotation at `measured.psi`.
    pub fn update(
        &mut self,
        measured: &Measurement,
        heading: &Heading,
        shaft_speed: f64,
        rudder_angle: f64,
    ) {
        if !self.config.enabled {
            return;
        }
        let m = &self.model;
        let tau = control_force(&m.propeller_rudder, shaft_speed, rudder_angle);
        let nu_r = Vector3::new(self.relative[0], self.relative[1], measured.r);
        let nu_r_dot = body_acceleration_with(
            &self.mass_inverse,
            &m.rigid_body,
            &m.damping,
            &nu_r,
            [0.0, 0.0],
            &tau,
        );
        let residual =
            heading.to_ned([measured.u - self.relative[0], measured.v - self.relative[1]]);
        for i in 0..2 {
            self.relative[i] += nu_r_dot[i] * self.step;
            let change = self.alpha * (residual[i] - self.current[i]);
            self.current[i] += change;
            self.rate[i] = change / self.step;
        }
    }
}

/// Surge and sway through the water: the measured body velocity less the current seen
/// in the body frame.
pub fn relative_velocity(measured: &Measurement, current_ned: [f64; 2]) -> [f64; 2] {
    relative_velocity_at(&Heading::of(measured.psi), measured, current_ned)
}

/// [`relative_velocity`] with the rotation at `measured.psi` already known.
pub fn relative_velocity_at(
    heading: &Heading,
    measured: &Measurement,
    current_ned: [f64; 2],
) -> [f64; 2] {
    let c = heading.to_body(current_ned);
    [measured.u - c[0], measured.v - c[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use vessel_model::model::ned_to_body;

    /// A hull in steady straight motion through a current: the observer, given the
    /// thrust that holds that speed, finds the current from any heading.
    #[test]
    fn a_steady_run_through_a_current_gives_the_current() {
        let config = ControllerConfig::default();
        let m = &config.model;
        let u_r = 0.13;
        // The shaft speed whose thrust balances the surge damping at u_r.
        let drag = -vessel_model::model::damping_force(&m.damping, &Vector3::new(u_r, 0.0, 0.0))[0];
        let shaft = (drag / m.propeller_rudder.k_Tp).sqrt();
        let current = [0.03, -0.04];
        for psi in [0.0, 1.0, 2.5, -2.0] {
            let c_body = ned_to_body(psi, current);
            let measured = Measurement {
                psi,
                u: u_r + c_body[0],
                v: c_body[1],
                ..Default::default()
            };
            let mut observer = CurrentObserver::new(&config);
            observer.reset(&measured, [0.0, 0.0]);
            for _ in 0..(600.0 / config.step) as usize {
                observer.update(&measured, &Heading::of(measured.psi), shaft, 0.0);
            }
            let estimate = observer.current();
            let error = (estimate[0] - current[0]).hypot(estimate[1] - current[1]);
            assert!(error < 1e-3, "psi {psi}: {estimate:?} for {current:?}");
        }
    }

    #[test]
    fn switched_off_it_estimates_nothing() {
        let mut config = ControllerConfig::default();
        config.current_estimate.enabled = false;
        let mut observer = CurrentObserver::new(&config);
        let measured = Measurement {
            u: 0.2,
            v: 0.05,
            ..Default::default()
        };
        observer.reset(&measured, [0.1, 0.1]);
        observer.update(&measured, &Heading::of(measured.psi), 0.0, 0.0);
        assert_eq!(observer.current(), [0.0, 0.0]);
    }
}
