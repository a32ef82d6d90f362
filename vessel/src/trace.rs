//! One row of a closed-loop trace: reference, state, commands and errors at one step.
//! It is the controller's telemetry sample, so `vessel sim` and `vessel report` (on a
//! recorded live run) reduce the very same rows to metrics and plots.

use serde::{Deserialize, Serialize};
use services::{telemetry_flags, ControllerTelemetry};

/// Column names are the CSV header; units in the names where not SI-obvious.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct TraceRow {
    pub t: f64,
    pub x_nom: f64,
    pub y_nom: f64,
    pub chi_nom: f64,
    pub x: f64,
    pub y: f64,
    pub psi: f64,
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub shaft_speed: f64,
    pub rudder_angle: f64,
    pub shaft_speed_cmd: f64,
    pub rudder_angle_cmd: f64,
    pub psi_nom: f64,
    pub psi_com: f64,
    pub beta_nom: f64,
    pub beta_ctrl: f64,
    pub u_com: f64,
    pub v_com: f64,
    pub r_com: f64,
    /// Along-track error, nominal body frame (37), m.
    pub e_xb: f64,
    /// Cross-track error, nominal body frame (37), m.
    pub e_yb: f64,
    /// psi - psi_com wrapped (35), rad.
    pub e_psi: f64,
    /// psi - psi_nom wrapped, rad.
    pub e_psi_nom: f64,
    pub e_u: f64,
    pub e_v: f64,
    pub e_r: f64,
    /// The controller's current estimate, NED, m/s (docs/controller.md C18).
    pub current_north: f64,
    pub current_east: f64,
    pub rudder_saturated: bool,
    pub shaft_saturated: bool,
    /// The simulated plant's truth (`vessel sim`, or a recording of a mission that is not
    /// calm water; zero otherwise): wind and wave drift force and moment on the hull,
    /// body frame, N and N m, and the true current, NED, m/s.
    pub env_x: f64,
    pub env_y: f64,
    pub env_n: f64,
    pub true_current_north: f64,
    pub true_current_east: f64,
    /// `vessel sim --sensors` only: the observer's estimate less the truth (docs/observer.md)
    /// in x, y (m), psi (rad), u, v (m/s), r (rad/s); and whether it was dead reckoning.
    /// The pose, velocities and the position and heading errors of such a row are the
    /// true boat's, not the estimate the controller tracked on.
    pub est_err_x: f64,
    pub est_err_y: f64,
    pub est_err_psi: f64,
    pub est_err_u: f64,
    pub est_err_v: f64,
    pub est_err_r: f64,
    pub dead_reckoning: bool,
    /// Steerage first held the rudder at its share of its travel and turned the shaft up
    /// for the moment, or turned it ahead where the surge loop asked astern
    /// (docs/controller.md C27).
    pub steerage_first: bool,
}

impl From<&ControllerTelemetry> for TraceRow {
    fn from(c: &ControllerTelemetry) -> Self {
        Self {
            t: c.header.mission_time_s,
            x_nom: c.x_nom,
            y_nom: c.y_nom,
            chi_nom: c.chi_nom,
            x: c.x,
            y: c.y,
            psi: c.psi,
            u: c.u,
            v: c.v,
            r: c.r,
            shaft_speed: c.shaft_speed,
            rudder_angle: c.rudder_angle,
            shaft_speed_cmd: c.shaft_speed_cmd,
            rudder_angle_cmd: c.rudder_angle_cmd,
            psi_nom: c.psi_nom,
            psi_com: c.psi_com,
            beta_nom: c.beta_nom,
            beta_ctrl: c.beta_ctrl,
            u_com: c.u_com,
            v_com: c.v_com,
            r_com: c.r_com,
            e_xb: c.e_xb,
            e_yb: c.e_yb,
            e_psi: c.e_psi,
            e_psi_nom: c.e_psi_nom,
            e_u: c.e_u,
            e_v: c.e_v,
            e_r: c.e_r,
            current_north: c.current_north,
            current_east: c.current_east,
            rudder_saturated: c.flags & telemetry_flags::RUDDER_SATURATED != 0,
            shaft_saturated: c.flags & telemetry_flags::SHAFT_SATURATED != 0,
            steerage_first: c.flags & telemetry_flags::STEERAGE_FIRST != 0,
            ..Default::default()
        }
    }
}

impl TraceRow {
    /// Surge and sway through the water, m/s: u and v less the true current seen in the
    /// body frame (docs/model.md M8). u_com and v_com are through the water too, and in
    /// calm water (or on a recorded run, whose rows hold no true current) these are u, v.
    pub fn through_water(&self) -> [f64; 2] {
        let current = [self.true_current_north, self.true_current_east];
        if current == [0.0, 0.0] {
            return [self.u, self.v];
        }
        let c = vessel_model::model::ned_to_body(self.psi, current);
        [self.u - c[0], self.v - c[1]]
    }

    /// Sideslip of the hull, the angle it meets the water at: atan2(v, u) through the
    /// water, rad. Over the ground it would swing with a current's direction.
    pub fn sideslip(&self) -> f64 {
        let [u, v] = self.through_water();
        v.atan2(u)
    }
}

#[cfg(test)]
mod tests {
    use super::TraceRow;

    /// A hull heading east at 0.13 m/s through a current flowing north at 0.05 m/s moves
    /// over the ground with 0.05 m/s to port: its sideslip through the water is zero,
    /// where atan2 over the ground would say -21 deg.
    #[test]
    fn the_sideslip_is_the_angle_the_hull_meets_the_water_at() {
        let row = TraceRow {
            psi: std::f64::consts::FRAC_PI_2,
            u: 0.13,
            v: -0.05,
            true_current_north: 0.05,
            ..Default::default()
        };
        let [u, v] = row.through_water();
        assert!((u - 0.13).abs() < 1e-12 && v.abs() < 1e-12, "{u} {v}");
        assert!(row.sideslip().abs() < 1e-10);
        let calm = TraceRow {
            true_current_north: 0.0,
            ..row
        };
        assert_eq!(calm.through_water(), [0.13, -0.05]);
        assert!((calm.sideslip().to_degrees() + 21.04).abs() < 0.01);
    }
}
