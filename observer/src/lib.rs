//! The state observer (docs/observer.md): an extended Kalman filter on the vessel model
//! that turns GNSS fixes, compass heading and gyro rate into the full state the
//! controller needs (position, heading, u, v, r), with the gyro's bias and the current as
//! states of their own. Pure: no IPC. Multi-rate (each reading is fused when it comes),
//! GNSS latency handled by predicting the fix back to when it was taken, and dead
//! reckoning on the model when fixes stop.

use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};
use vessel_model::actuator::control_force;
use vessel_model::model::{
    body_acceleration_with, body_to_ned, mass_matrix, ned_to_body, wrap_angle,
};
use vessel_model::params::{Damping, PropellerRudder, RigidBody};
use vessel_model::sensors::{GnssFix, HeadingReading, Readings, SensorProfile};

/// States: x, y (NED, m), psi (rad), u, v (m/s over the ground), r (rad/s), the gyro's
/// bias (rad/s), the current (NED, m/s).
pub const N: usize = 9;
type State = SVector<f64, N>;
type Cov = SMatrix<f64, N, N>;

/// The model the filter predicts with: the controller's own vessel model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverModel {
    pub rigid_body: RigidBody,
    pub damping: Damping,
    pub propeller_rudder: PropellerRudder,
}

/// Process noise densities (per second) and the dead-reckoning bound (docs/observer.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObserverTuning {
    /// Unmodelled acceleration in surge and sway, m/s^2, and in yaw, rad/s^2.
    pub acceleration_sigma: f64,
    pub yaw_acceleration_sigma: f64,
    /// Random walk of the current estimate, m/s per sqrt(s).
    pub current_walk: f64,
    /// No fix for longer than this and the estimate is dead reckoning, s.
    pub dead_reckoning_after_s: f64,
}

impl Default for ObserverTuning {
    fn default() -> Self {
        Self {
            acceleration_sigma: 2e-3,
            yaw_acceleration_sigma: 2e-3,
            current_walk: 2e-4,
            dead_reckoning_after_s: 1.0,
        }
    }
}

/// The estimate at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub x: f64,
    pub y: f64,
    pub psi: f64,
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub gyro_bias: f64,
    pub current: [f64; 2],
    /// 1-sigma of the position (the larger axis), m; of the heading, rad; of the speed
    /// (the larger of u and v), m/s.
    pub position_sigma: f64,
    pub heading_sigma: f64,
    pub speed_sigma: f64,
    /// No GNSS fix for longer than the tuning allows: predicted from the model alone.
    pub dead_reckoning: bool,
}

#[derive(Debug, Clone)]
pub struct Observer {
    model: ObserverModel,
    mass_inverse: nalgebra::Matrix3<f64>,
    tuning: ObserverTuning,
    profile: SensorProfile,
    state: State,
    covariance: Cov,
    time: f64,
    last_fix: f64,
    /// Measurements refused by the innovation gate.
    pub gated: u64,
}

/// Normalised innovation beyond which a measurement is refused as an outlier (a fix
/// jumped by multipath or a corrupted sentence that still parsed): docs/observer.md,
/// "Innovation gate". At 5 sigma a Gaussian measurement of the filter's own noise is
/// refused about once in 1.7 million.
pub const INNOVATION_GATE_SIGMA: f64 = 5.0;

impl Observer {
    /// Starts at `start` (x, y, psi, u, v, r), as uncertain as the sensors say.
    pub fn new(
        model: ObserverModel,
        tuning: ObserverTuning,
        profile: SensorProfile,
        start: [f64; 6],
        time: f64,
    ) -> Self {
        let mut state = State::zeros();
        for (i, s) in start.iter().enumerate() {
            state[i] = *s;
        }
        let p = &profile;
        let diag = [
            p.gnss_sigma_m.powi(2),
            p.gnss_sigma_m.powi(2),
            p.heading_sigma_rad.powi(2),
            1e-4,
            1e-4,
            1e-4,
            p.gyro_bias_sigma_rad_s.powi(2).max(1e-10),
            1e-4,
            1e-4,
        ];
        Self {
            mass_inverse: mass_matrix(&model.rigid_body)
                .try_inverse()
                .unwrap_or_else(nalgebra::Matrix3::zeros),
            model,
            tuning,
            profile,
            state,
            covariance: Cov::from_diagonal(&State::from_column_slice(&diag)),
            time,
            last_fix: time,
            gated: 0,
        }
    }

    /// d/dt of the state: (1), (3) and the model's (2), (4) through the water.
    fn rate(&self, s: &State, tau: &Vector3<f64>) -> State {
        let m = &self.model;
        let nu = Vector3::new(s[3], s[4], s[5]);
        let current_body = ned_to_body(s[2], [s[7], s[8]]);
        let nu_dot = body_acceleration_with(
            &self.mass_inverse,
            &m.rigid_body,
            &m.damping,
            &nu,
            current_body,
            tau,
        );
        let p_dot = body_to_ned(s[2], [s[3], s[4]]);
        State::from_column_slice(&[
            p_dot[0], p_dot[1], s[5], nu_dot[0], nu_dot[1], nu_dot[2], 0.0, 0.0, 0.0,
        ])
    }

    /// Prediction to `t` with the actuators at `shaft_speed` and `rudder_angle`.
    fn predict(&mut self, t: f64, shaft_speed: f64, rudder_angle: f64) {
        let dt = t - self.time;
        if dt <= 0.0 {
            return;
        }
        let tau = control_force(&self.model.propeller_rudder, shaft_speed, rudder_angle);
        let f0 = self.rate(&self.state, &tau);
        let mut jacobian = Cov::zeros();
        for j in 0..N {
            let mut d = State::zeros();
            let h = 1e-6 * (1.0 + self.state[j].abs());
            d[j] = h;
            let column = (self.rate(&(self.state + d), &tau) - f0) / h;
            jacobian.set_column(j, &column);
        }
        let phi = Cov::identity() + jacobian * dt;
        self.state += f0 * dt;
        let tu = &self.tuning;
        let bias_walk = 2.0 * self.profile.gyro_bias_sigma_rad_s.powi(2)
            / self.profile.gyro_bias_time_s.max(1.0);
        let q = [
            1e-10,
            1e-10,
            1e-10,
            tu.acceleration_sigma.powi(2),
            tu.acceleration_sigma.powi(2),
            tu.yaw_acceleration_sigma.powi(2),
            bias_walk.max(1e-14),
            tu.current_walk.powi(2),
            tu.current_walk.powi(2),
        ];
        let q = Cov::from_diagonal(&State::from_column_slice(&q)) * dt;
        self.covariance = phi * self.covariance * phi.transpose() + q;
        self.time = t;
    }

    /// One measurement z = h(state) + noise of variance `variance`, with `h`'s row `row`.
    /// Refused (and counted) when the innovation is beyond the gate.
    fn fuse(&mut self, innovation: f64, row: SMatrix<f64, 1, N>, variance: f64) -> bool {
        let s = (row * self.covariance * row.transpose())[(0, 0)] + variance;
        let squared = innovation * innovation;
        // NaN-safe: a non-finite innovation is refused too.
        if squared.is_nan() || squared > INNOVATION_GATE_SIGMA.powi(2) * s {
            self.gated += 1;
            return false;
        }
        let gain = self.covariance * row.transpose() / s;
        self.state += gain * innovation;
        self.covariance = (Cov::identity() - gain * row) * self.covariance;
        // Keep it symmetric against round-off.
        self.covariance = (self.covariance + self.covariance.transpose()) * 0.5;
        true
    }

    /// A fix taken `age` s ago: the position then, predicted back along the velocity.
    fn fuse_fix(&mut self, fix: &GnssFix) {
        let age = (self.time - fix.time).max(0.0);
        let s = self.state;
        let (c, sn) = (s[2].cos(), s[2].sin());
        let variance = self.profile.gnss_sigma_m.powi(2);
        let mut fused = false;
        for axis in 0..2 {
            let (dpsi, du, dv) = if axis == 0 {
                (-(-sn * s[3] - c * s[4]), -c, sn)
            } else {
                (-(c * s[3] - sn * s[4]), -sn, -c)
            };
            let velocity = body_to_ned(s[2], [s[3], s[4]]);
            let predicted = self.state[axis] - age * velocity[axis];
            let mut row = SMatrix::<f64, 1, N>::zeros();
            row[axis] = 1.0;
            row[2] = age * dpsi;
            row[3] = age * du;
            row[4] = age * dv;
            fused |= self.fuse(fix.position[axis] - predicted, row, variance);
        }
        // A gated fix is no fix: dead reckoning goes on being flagged.
        if fused {
            self.last_fix = fix.time;
        }
    }

    fn fuse_heading(&mut self, h: &HeadingReading) {
        if let Some(psi) = h.psi {
            let mut row = SMatrix::<f64, 1, N>::zeros();
            row[2] = 1.0;
            let innovation = wrap_angle(psi - self.state[2]);
            self.fuse(innovation, row, self.profile.heading_sigma_rad.powi(2));
        }
        if let Some(r) = h.r {
            let mut row = SMatrix::<f64, 1, N>::zeros();
            row[5] = 1.0;
            row[6] = 1.0;
            let innovation = r - (self.state[5] + self.state[6]);
            let variance = self.profile.gyro_sigma_rad_s.powi(2).max(1e-12);
            self.fuse(innovation, row, variance);
        }
    }

    /// One tick: predict to `t` on the measured actuators, fuse what arrived.
    pub fn step(
        &mut self,
        t: f64,
        readings: &Readings,
        shaft_speed: f64,
        rudder_angle: f64,
    ) -> Estimate {
        self.predict(t, shaft_speed, rudder_angle);
        for fix in &readings.gnss {
            self.fuse_fix(fix);
        }
        for h in &readings.heading {
            self.fuse_heading(h);
        }
        self.estimate()
    }

    pub fn estimate(&self) -> Estimate {
        let s = &self.state;
        let p = &self.covariance;
        Estimate {
            x: s[0],
            y: s[1],
            psi: s[2],
            u: s[3],
            v: s[4],
            r: s[5],
            gyro_bias: s[6],
            current: [s[7], s[8]],
            position_sigma: p[(0, 0)].max(p[(1, 1)]).max(0.0).sqrt(),
            heading_sigma: p[(2, 2)].max(0.0).sqrt(),
            speed_sigma: p[(3, 3)].max(p[(4, 4)]).max(0.0).sqrt(),
            dead_reckoning: self.time - self.last_fix > self.tuning.dead_reckoning_after_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vessel_model::environment::EnvironmentSample;
    use vessel_model::sensors::{SensorSet, Sensors};
    use vessel_model::{ActuatorInput, PlantState, Vessel, VesselParams};

    /// The boat turning steadily through a current: the filter, told nothing of it,
    /// finds the velocities, the gyro's bias and the current.
    #[test]
    fn a_turning_boat_in_a_current_is_estimated_whole() {
        let params = VesselParams::default();
        let mut boat = Vessel::new(params, PlantState::default()).unwrap();
        let current = [0.02, -0.01];
        boat.set_surroundings(
            Default::default(),
            EnvironmentSample {
                current_ned: current,
                ..Default::default()
            },
        );
        let profile = SensorSet::Rtk.profile().unwrap();
        let mut sensors = Sensors::new(profile.clone(), 5);
        let model = ObserverModel {
            rigid_body: params.rigid_body,
            damping: params.damping,
            propeller_rudder: params.propeller_rudder,
        };
        let mut observer = Observer::new(model, ObserverTuning::default(), profile, [0.0; 6], 0.0);
        let input = ActuatorInput {
            shaft_speed: 7.0,
            rudder_angle: -0.05,
        };
        let mut estimate = observer.estimate();
        let mut squares = [0.0; 3];
        let mut n = 0.0;
        for k in 1..=60_000 {
            let t = k as f64 * 0.01;
            let s = boat.advance(input, 0.01, 0.01).unwrap();
            let readings = sensors.read(t, &s);
            estimate = observer.step(t, &readings, s.shaft.position, s.rudder.position);
            if t > 500.0 {
                let e = [estimate.u - s.u, estimate.v - s.v, estimate.r - s.r];
                for i in 0..3 {
                    squares[i] += e[i] * e[i];
                }
                n += 1.0;
            }
        }
        let [u, v, r] = squares.map(|q| (q / n).sqrt());
        println!(
            "last 100 s rms: u {u:.5} v {v:.5} m/s, r {r:.5} rad/s; current {:?}",
            estimate.current
        );
        assert!(u < 0.003 && v < 0.003 && r < 0.001, "{u} {v} {r}");
        let miss = (estimate.current[0] - current[0]).hypot(estimate.current[1] - current[1]);
        assert!(
            miss < 0.005,
            "current {:?} vs {current:?}",
            estimate.current
        );
        assert!(!estimate.dead_reckoning && estimate.position_sigma < 0.02);
    }
}
