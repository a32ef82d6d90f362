//! One controller cycle on the contract's samples: what `controller-proc` runs per
//! period and what `vessel sim` runs per step, so the two cannot drift apart.

use services::{
    telemetry_flags, ActuatorCommand, ControllerMode, ControllerTelemetry, Header, ReferenceSample,
    VesselState,
};

use crate::controller::{ControllerSignals, MnlTlc};
use crate::rotational_kinematics::wrap_angle;
use crate::{Measurement, Reference};

/// The controller with the bookkeeping of a node: command sequence numbers and mode.
#[derive(Debug, Clone)]
pub struct ControllerNode {
    controller: MnlTlc,
    sequence: u64,
}

/// What one cycle produces.
#[derive(Debug, Clone, Copy)]
pub struct CycleOutput {
    pub command: ActuatorCommand,
    pub telemetry: ControllerTelemetry,
    pub signals: ControllerSignals,
}

impl ControllerNode {
    pub fn new(controller: MnlTlc) -> Self {
        Self {
            controller,
            sequence: 0,
        }
    }

    pub fn controller(&self) -> &MnlTlc {
        &self.controller
    }

    pub fn mode(&self) -> ControllerMode {
        if self.controller.config().feedback_enabled {
            ControllerMode::Tracking
        } else {
            ControllerMode::OpenLoop
        }
    }

    /// Runs the controller on a state and a reference, stamped with `mission_time`.
    pub fn cycle(
        &mut self,
        mission_time: f64,
        state: &VesselState,
        reference: &ReferenceSample,
    ) -> CycleOutput {
        let signals = self
            .controller
            .step(&Reference::from(reference), &Measurement::from(state));
        let header = Header::new(self.sequence, mission_time);
        self.sequence += 1;
        let mode = self.mode() as u32;
        let command = ActuatorCommand {
            header,
            state_sequence: state.header.sequence,
            shaft_speed: signals.allocation.shaft_speed,
            rudder_angle: signals.allocation.rudder_angle,
            mode,
            _reserved: 0,
        };
        let mut flags = 0;
        if signals.allocation.rudder_saturated {
            flags |= telemetry_flags::RUDDER_SATURATED;
        }
        if signals.allocation.shaft_saturated {
            flags |= telemetry_flags::SHAFT_SATURATED;
        }
        let telemetry = ControllerTelemetry {
            header,
            state_sequence: state.header.sequence,
            reference_sequence: reference.header.sequence,
            x_nom: reference.x,
            y_nom: reference.y,
            chi_nom: reference.course,
            x: state.x,
            y: state.y,
            psi: state.psi,
            u: state.u,
            v: state.v,
            r: state.r,
            shaft_speed: state.shaft_speed,
            rudder_angle: state.rudder_angle,
            shaft_speed_cmd: command.shaft_speed,
            rudder_angle_cmd: command.rudder_angle,
            psi_nom: signals.heading.psi_nom,
            psi_com: signals.loop3.psi_com,
            beta_nom: signals.heading.beta_nom,
            beta_ctrl: signals.loop3.beta_ctrl,
            u_com: signals.loop1.v_com[0],
            v_com: signals.loop1.v_com[1],
            r_com: signals.loop3.r_com,
            e_xb: signals.loop1.error_body[0],
            e_yb: signals.loop1.error_body[1],
            e_psi: signals.loop3.psi_error,
            e_psi_nom: wrap_angle(state.psi - signals.heading.psi_nom),
            e_u: signals.loop2.velocity_error[0],
            e_v: signals.loop2.velocity_error[1],
            e_r: signals.loop4.r_error,
            flags,
            mode,
        };
        CycleOutput {
            command,
            telemetry,
            signals,
        }
    }
}
