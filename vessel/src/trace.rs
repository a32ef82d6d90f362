//! One row of a closed-loop trace: reference, state, commands and errors at one step.
//! `vessel sim` and `vessel report` both reduce such rows to metrics and plots.

use controller_proc::{ControllerSignals, Reference};
use plant_proc::PlantState;
use serde::{Deserialize, Serialize};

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
    pub rudder_saturated: bool,
    pub shaft_saturated: bool,
}

impl TraceRow {
    pub fn new(t: f64, reference: &Reference, state: &PlantState, s: &ControllerSignals) -> Self {
        let wrap = controller_proc::rotational_kinematics::wrap_angle;
        Self {
            t,
            x_nom: reference.position[0],
            y_nom: reference.position[1],
            chi_nom: reference.course,
            x: state.x,
            y: state.y,
            psi: state.psi,
            u: state.u,
            v: state.v,
            r: state.r,
            shaft_speed: state.shaft.position,
            rudder_angle: state.rudder.position,
            shaft_speed_cmd: s.allocation.shaft_speed,
            rudder_angle_cmd: s.allocation.rudder_angle,
            psi_nom: s.heading.psi_nom,
            psi_com: s.loop3.psi_com,
            beta_nom: s.heading.beta_nom,
            beta_ctrl: s.loop3.beta_ctrl,
            u_com: s.loop1.v_com[0],
            v_com: s.loop1.v_com[1],
            r_com: s.loop3.r_com,
            e_xb: s.loop1.error_body[0],
            e_yb: s.loop1.error_body[1],
            e_psi: s.loop3.psi_error,
            e_psi_nom: wrap(state.psi - s.heading.psi_nom),
            e_u: s.loop2.velocity_error[0],
            e_v: s.loop2.velocity_error[1],
            e_r: s.loop4.r_error,
            rudder_saturated: s.allocation.rudder_saturated,
            shaft_saturated: s.allocation.shaft_saturated,
        }
    }

    /// Sideslip of the vessel, atan2(v, u), rad.
    pub fn sideslip(&self) -> f64 {
        self.v.atan2(self.u)
    }
}
