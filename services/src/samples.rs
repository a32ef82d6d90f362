//! Fixed-layout samples exchanged over iceoryx2 shared memory.
//!
//! Every sample is `#[repr(C)]`, `Copy`, holds no pointer and carries an explicit
//! iceoryx2 type name with the layout version in it. iceoryx2 matches publishers and
//! subscribers by type name, size and alignment only; a reordered field of the same
//! size would pass unnoticed, so any change to a layout must bump
//! [`SAMPLE_LAYOUT_VERSION`] and the `.vN` suffix of every type name (the tests in this
//! file pin the offsets and fail until both are done).
//!
//! Units are SI, angles in radians, positions in the NED navigation frame, velocities
//! in the body frame (bow-starboard-down), as in the paper.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::error::ValidationError;

/// Version of every layout in this file. Part of each iceoryx2 type name.
pub const SAMPLE_LAYOUT_VERSION: u32 = 7;

/// Largest position magnitude accepted in any sample, m. A vessel mission that leaves a
/// 1000 km box around its origin is a corrupted sample, not a mission.
pub const MAX_POSITION_M: f64 = 1.0e6;
/// Largest speed accepted, m/s (CyberShip II tops out near 0.5 m/s; this is an envelope).
pub const MAX_SPEED_M_S: f64 = 20.0;
/// Largest yaw rate accepted, rad/s.
pub const MAX_YAW_RATE_RAD_S: f64 = 10.0;
/// Largest heading magnitude accepted, rad. Headings may be unwrapped (continuous), so
/// this is a corruption guard rather than +-pi.
pub const MAX_HEADING_RAD: f64 = 1.0e4;
/// Largest acceleration accepted in a reference, m/s^2.
pub const MAX_ACCELERATION_M_S2: f64 = 100.0;
/// Largest force or moment an [`EnvironmentTruth`] may carry, N or N m: far beyond any
/// force on a boat this controller steers, a bound that catches garbage, not physics.
pub const MAX_ENVIRONMENT_FORCE_N: f64 = 1.0e6;

/// Largest mission time accepted, s (about 31 years).
pub const MAX_MISSION_TIME_S: f64 = 1.0e9;

/// Shaft speed limit of CyberShip II's equivalent propeller, rad/s (paper, section IV).
pub const SHAFT_SPEED_LIMIT_RAD_S: f64 = 16.0;
/// Rudder angle limit, rad (paper, section IV: 30 deg).
pub const RUDDER_ANGLE_LIMIT_RAD: f64 = 30.0 * std::f64::consts::PI / 180.0;

/// Sequence number and time stamp carried by every sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.Header.v7")]
pub struct Header {
    /// Increases by one per sample of a publisher; restarts at 0 when it restarts.
    pub sequence: u64,
    /// Mission time of the data in the sample, s, on the set's one monotonic mission clock.
    pub mission_time_s: f64,
}

impl Header {
    pub const fn new(sequence: u64, mission_time_s: f64) -> Self {
        Self {
            sequence,
            mission_time_s,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), ValidationError> {
        check(
            "mission_time_s",
            self.mission_time_s,
            0.0,
            MAX_MISSION_TIME_S,
        )
    }
}

/// Flags of a [`ReferenceSample`].
pub mod reference_flags {
    /// The trajectory is still in its start-up speed ramp.
    pub const RAMPING: u32 = 1 << 0;
    /// A finite path has been run to its end; the reference continues along the last leg.
    pub const PATH_COMPLETE: u32 = 1 << 1;
    pub const ALL: u32 = RAMPING | PATH_COMPLETE;
}

/// The nominal trajectory at one instant: P_nom(t) and its analytic time derivatives.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.ReferenceSample.v7")]
pub struct ReferenceSample {
    pub header: Header,
    /// Nominal north position x_nom, m.
    pub x: f64,
    /// Nominal east position y_nom, m.
    pub y: f64,
    /// Course of the path chi_nom (direction of the tangent), rad; defined at rest too.
    pub course: f64,
    /// dx_nom/dt, m/s.
    pub x_dot: f64,
    /// dy_nom/dt, m/s.
    pub y_dot: f64,
    /// d2x_nom/dt2, m/s^2.
    pub x_ddot: f64,
    /// d2y_nom/dt2, m/s^2.
    pub y_ddot: f64,
    /// Bit set of [`reference_flags`].
    pub flags: u32,
    pub _reserved: u32,
}

impl ReferenceSample {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        check("x", self.x, -MAX_POSITION_M, MAX_POSITION_M)?;
        check("y", self.y, -MAX_POSITION_M, MAX_POSITION_M)?;
        check("course", self.course, -MAX_HEADING_RAD, MAX_HEADING_RAD)?;
        check("x_dot", self.x_dot, -MAX_SPEED_M_S, MAX_SPEED_M_S)?;
        check("y_dot", self.y_dot, -MAX_SPEED_M_S, MAX_SPEED_M_S)?;
        let a = MAX_ACCELERATION_M_S2;
        check("x_ddot", self.x_ddot, -a, a)?;
        check("y_ddot", self.y_ddot, -a, a)?;
        check_flags("flags", self.flags, reference_flags::ALL)
    }
}

/// Flags of a [`VesselState`].
pub mod state_flags {
    /// The plant's watchdog holds the actuators in failsafe (no fresh valid command).
    pub const FAILSAFE: u32 = 1 << 0;
    /// The shaft speed is at its limit.
    pub const SHAFT_SATURATED: u32 = 1 << 1;
    /// The rudder angle is at its limit.
    pub const RUDDER_SATURATED: u32 = 1 << 2;
    /// The plant was restarted and resumed a saved state.
    pub const RESUMED: u32 = 1 << 3;
    /// An estimate (docs/observer.md) predicted from the model alone: no fix for a while.
    pub const DEAD_RECKONING: u32 = 1 << 4;
    /// The shore ordered a stop (docs/shore.md): actuators held in failsafe until resumed.
    pub const SHORE_STOP: u32 = 1 << 5;
    pub const ALL: u32 =
        FAILSAFE | SHAFT_SATURATED | RUDDER_SATURATED | RESUMED | DEAD_RECKONING | SHORE_STOP;
}

/// The measured vessel state: pose eta = (x, y, psi) in NED and body velocities nu = (u, v, r).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.VesselState.v7")]
pub struct VesselState {
    pub header: Header,
    /// North position, m.
    pub x: f64,
    /// East position, m.
    pub y: f64,
    /// Heading psi, rad, continuous (not wrapped).
    pub psi: f64,
    /// Surge speed, m/s.
    pub u: f64,
    /// Sway speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub r: f64,
    /// Measured propeller shaft speed omega_sh, rad/s.
    pub shaft_speed: f64,
    /// Measured rudder angle delta_rd, rad.
    pub rudder_angle: f64,
    /// An estimate's 1-sigma uncertainty (docs/observer.md): position (the larger axis),
    /// m; heading, rad; speed (the larger of u and v), m/s. 0 for an exact state.
    pub position_sigma: f64,
    pub heading_sigma: f64,
    pub speed_sigma: f64,
    /// Bit set of [`state_flags`].
    pub flags: u32,
    pub _reserved: u32,
}

impl VesselState {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        check("x", self.x, -MAX_POSITION_M, MAX_POSITION_M)?;
        check("y", self.y, -MAX_POSITION_M, MAX_POSITION_M)?;
        check("psi", self.psi, -MAX_HEADING_RAD, MAX_HEADING_RAD)?;
        check("u", self.u, -MAX_SPEED_M_S, MAX_SPEED_M_S)?;
        check("v", self.v, -MAX_SPEED_M_S, MAX_SPEED_M_S)?;
        check("r", self.r, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)?;
        let w = SHAFT_SPEED_LIMIT_RAD_S;
        check("shaft_speed", self.shaft_speed, -w, w)?;
        let d = RUDDER_ANGLE_LIMIT_RAD;
        check("rudder_angle", self.rudder_angle, -d, d)?;
        check("position_sigma", self.position_sigma, 0.0, MAX_POSITION_M)?;
        check("heading_sigma", self.heading_sigma, 0.0, MAX_HEADING_RAD)?;
        check("speed_sigma", self.speed_sigma, 0.0, MAX_SPEED_M_S)?;
        check_flags("flags", self.flags, state_flags::ALL)
    }
}

/// Mode of the controller, carried in [`ActuatorCommand`] and [`ControllerStatus`].
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControllerMode {
    /// Not yet tracking (waiting for the first valid state and reference).
    #[default]
    Idle = 0,
    /// Full MNL-TLC: nominal plus feedback.
    Tracking = 1,
    /// Nominal (open-loop) controller only, feedback off.
    OpenLoop = 2,
    /// Inputs stale or invalid: a safe command is held, integrators and filters frozen.
    Degraded = 3,
}

impl ControllerMode {
    pub fn from_u32(raw: u32) -> Option<Self> {
        match raw {
            0 => Some(Self::Idle),
            1 => Some(Self::Tracking),
            2 => Some(Self::OpenLoop),
            3 => Some(Self::Degraded),
            _ => None,
        }
    }
}

/// The controller's answer to one state: commanded shaft speed and rudder angle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.ActuatorCommand.v7")]
pub struct ActuatorCommand {
    pub header: Header,
    /// Sequence number of the [`VesselState`] this command answers.
    pub state_sequence: u64,
    /// Commanded shaft speed omega_sh,com, rad/s.
    pub shaft_speed: f64,
    /// Commanded rudder angle delta_rd,com, rad.
    pub rudder_angle: f64,
    /// [`ControllerMode`] as u32.
    pub mode: u32,
    pub _reserved: u32,
}

impl ActuatorCommand {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        let w = SHAFT_SPEED_LIMIT_RAD_S;
        check("shaft_speed", self.shaft_speed, -w, w)?;
        let d = RUDDER_ANGLE_LIMIT_RAD;
        check("rudder_angle", self.rudder_angle, -d, d)?;
        ControllerMode::from_u32(self.mode)
            .map(|_| ())
            .ok_or(ValidationError::UnknownEnum {
                field: "mode",
                value: self.mode,
            })
    }

    pub fn mode(&self) -> Option<ControllerMode> {
        ControllerMode::from_u32(self.mode)
    }
}

/// Percentiles of one loop-timing figure, ns.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.TimingFigures.v7")]
pub struct TimingFigures {
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub max_ns: u64,
}

/// What the controller reports about itself: mode, counters and loop timing.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.ControllerStatus.v7")]
pub struct ControllerStatus {
    pub header: Header,
    /// [`ControllerMode`] as u32.
    pub mode: u32,
    pub _reserved: u32,
    /// Control cycles run since start.
    pub cycles: u64,
    /// Cycles whose command was published after its deadline.
    pub deadline_misses: u64,
    /// Cycles run on a state or reference older than allowed.
    pub stale_inputs: u64,
    /// Samples rejected by validation.
    pub rejected_samples: u64,
    /// Samples missing from input sequence numbers (lost).
    pub sequence_gaps: u64,
    /// Input samples seen twice.
    pub duplicates: u64,
    /// Input publishers that restarted (sequence numbers went back).
    pub publisher_restarts: u64,
    /// Cycles run in [`ControllerMode::Degraded`].
    pub degraded_cycles: u64,
    /// Cycles whose state came after the spin window, so the loop blocked for it.
    pub blocked_waits: u64,
    /// Time spent spinning for the state, summed, ns.
    pub spin_ns_total: u64,
    /// Wall time since the first cycle, ns (spin_ns_total / running_ns = share of a
    /// core burnt spinning).
    pub running_ns: u64,
    /// Wake-up lateness against the absolute schedule: how long after the cycle's
    /// release (the instant its state is due) the loop was awake.
    pub wakeup_lateness: TimingFigures,
    /// Compute time of one control step.
    pub compute_time: TimingFigures,
    /// Age of the state used, at the time of use.
    pub state_age: TimingFigures,
    /// Spin time per cycle.
    pub spin_time: TimingFigures,
    /// Command published after the release (the deadline is one period).
    pub publish_offset: TimingFigures,
}

impl ControllerStatus {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        ControllerMode::from_u32(self.mode)
            .map(|_| ())
            .ok_or(ValidationError::UnknownEnum {
                field: "mode",
                value: self.mode,
            })
    }
}

/// What the plant reports about itself: the watchdog's view of the command stream.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.PlantStatus.v7")]
pub struct PlantStatus {
    pub header: Header,
    /// Commands applied to the actuators.
    pub commands_applied: u64,
    /// Commands rejected as non-finite, out of range or of unknown mode.
    pub rejected_invalid: u64,
    /// Commands rejected as not newer than the newest one applied.
    pub rejected_stale: u64,
    /// Commands rejected as answering a state the plant has not published yet, or as
    /// stamped more than the watchdog timeout after the newest state it has.
    pub rejected_future: u64,
    /// Times the watchdog entered failsafe.
    pub failsafe_entries: u64,
    /// Samples missing from the command stream's sequence numbers.
    pub sequence_gaps: u64,
    pub duplicates: u64,
    pub publisher_restarts: u64,
    /// States that got no answering command before the next tick (realtime).
    pub unanswered_states: u64,
    /// Sensor to actuator: from publishing a state to holding the command that answers
    /// it (realtime).
    pub sensor_to_actuator: TimingFigures,
    /// Bit set of [`state_flags`] at the time of the status.
    pub flags: u32,
    pub _reserved: u32,
}

impl PlantStatus {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        check_flags("flags", self.flags, state_flags::ALL)
    }
}

/// The water and air the simulated plant's boat is in, for the recording: the true
/// current and the wind and wave-drift force on the hull (docs/model.md M9-M12).
/// Published by a simulated plant only, in a mission that is not calm water; no process
/// of the set reads it, and a bridge to a real boat has none to give.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.EnvironmentTruth.v7")]
pub struct EnvironmentTruth {
    pub header: Header,
    /// Water velocity over the ground, north and east, m/s.
    pub current_north: f64,
    pub current_east: f64,
    /// Wind and wave drift on the hull, body frame: surge and sway force, N; yaw
    /// moment, N m.
    pub force_x: f64,
    pub force_y: f64,
    pub moment_n: f64,
}

impl EnvironmentTruth {
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        let (v, f) = (MAX_SPEED_M_S, MAX_ENVIRONMENT_FORCE_N);
        check("current_north", self.current_north, -v, v)?;
        check("current_east", self.current_east, -v, v)?;
        check("force_x", self.force_x, -f, f)?;
        check("force_y", self.force_y, -f, f)?;
        check("moment_n", self.moment_n, -f, f)
    }
}

/// Flags of a [`ControllerTelemetry`].
pub mod telemetry_flags {
    /// The allocation asked for more rudder than the limit.
    pub const RUDDER_SATURATED: u32 = 1 << 0;
    /// The allocation asked for more shaft speed than the limit.
    pub const SHAFT_SATURATED: u32 = 1 << 1;
    /// Steerage first (docs/controller.md C27): the rudder is held at its share of its
    /// travel and the shaft turns faster than the surge force asks, for the moment; or,
    /// asked for thrust astern (from rest in a current, say), the shaft turns ahead.
    pub const STEERAGE_FIRST: u32 = 1 << 2;
    pub const ALL: u32 = RUDDER_SATURATED | SHAFT_SATURATED | STEERAGE_FIRST;
}

/// One controller cycle in full: the inputs it used, the commands it gave, and the
/// loop commands and errors of (33)-(37). Recorded, it is what `vessel report` judges a
/// run by, exactly as `vessel sim` judges its own.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.ControllerTelemetry.v7")]
pub struct ControllerTelemetry {
    pub header: Header,
    pub state_sequence: u64,
    pub reference_sequence: u64,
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
    /// Along-track error in the nominal body frame (37), m.
    pub e_xb: f64,
    /// Cross-track error in the nominal body frame (37), m.
    pub e_yb: f64,
    /// psi - psi_com wrapped (35), rad.
    pub e_psi: f64,
    /// psi - psi_nom wrapped, rad.
    pub e_psi_nom: f64,
    pub e_u: f64,
    pub e_v: f64,
    pub e_r: f64,
    /// The controller's current estimate, NED (north, east), m/s; zero when it is off.
    pub current_north: f64,
    pub current_east: f64,
    /// Bit set of [`telemetry_flags`].
    pub flags: u32,
    /// [`ControllerMode`] as u32.
    pub mode: u32,
}

/// Returns [`ValidationError::NonFinite`] naming the first of `self`'s listed fields that
/// is not finite.
macro_rules! finite_fields {
    ($sample:ident, $($field:ident),+ $(,)?) => {
        $(
            if !$sample.$field.is_finite() {
                return Err(ValidationError::NonFinite {
                    field: stringify!($field),
                    value: $sample.$field,
                });
            }
        )+
    };
}

impl ControllerTelemetry {
    /// Finite numbers, known flags and mode. Not range-checked: telemetry reports what the
    /// controller computed, however far off, so that a viewer shows it.
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        // One branch per field, no table of names built per sample: every step of
        // `vessel sim` validates one.
        finite_fields!(
            self,
            x_nom,
            y_nom,
            chi_nom,
            x,
            y,
            psi,
            u,
            v,
            r,
            shaft_speed,
            rudder_angle,
            shaft_speed_cmd,
            rudder_angle_cmd,
            psi_nom,
            psi_com,
            beta_nom,
            beta_ctrl,
            u_com,
            v_com,
            r_com,
            e_xb,
            e_yb,
            e_psi,
            e_psi_nom,
            e_u,
            e_v,
            e_r,
            current_north,
            current_east,
        );
        check_flags("flags", self.flags, telemetry_flags::ALL)?;
        ControllerMode::from_u32(self.mode)
            .map(|_| ())
            .ok_or(ValidationError::UnknownEnum {
                field: "mode",
                value: self.mode,
            })
    }
}

pub(crate) fn check(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
) -> Result<(), ValidationError> {
    if !value.is_finite() {
        return Err(ValidationError::NonFinite { field, value });
    }
    if value < min || value > max {
        return Err(ValidationError::OutOfRange {
            field,
            value,
            min,
            max,
        });
    }
    Ok(())
}

pub(crate) fn check_flags(
    field: &'static str,
    flags: u32,
    known: u32,
) -> Result<(), ValidationError> {
    if flags & !known != 0 {
        return Err(ValidationError::UnknownFlags { field, flags });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;
    use std::mem::{align_of, offset_of, size_of};

    fn type_name<T: ZeroCopySend>() -> &'static str {
        // SAFETY: type_name only returns the literal given to the derive.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn every_type_name_carries_the_layout_version() {
        let suffix = format!(".v{SAMPLE_LAYOUT_VERSION}");
        for name in [
            type_name::<Header>(),
            type_name::<ReferenceSample>(),
            type_name::<VesselState>(),
            type_name::<ActuatorCommand>(),
            type_name::<TimingFigures>(),
            type_name::<ControllerStatus>(),
            type_name::<ControllerTelemetry>(),
            type_name::<PlantStatus>(),
            type_name::<EnvironmentTruth>(),
            type_name::<crate::GnssSample>(),
            type_name::<crate::HeadingSample>(),
            type_name::<crate::SpeedLogSample>(),
            type_name::<crate::ShoreCommand>(),
        ] {
            assert!(name.ends_with(&suffix), "{name} lacks {suffix}");
            assert!(name.starts_with("vessel."), "{name}");
        }
    }

    // These pins fail whenever a layout changes. When one does, bump
    // SAMPLE_LAYOUT_VERSION and every ".vN" type name, then update the pins.
    #[test]
    fn layouts_are_pinned() {
        assert_eq!((size_of::<Header>(), align_of::<Header>()), (16, 8));
        assert_eq!(
            (size_of::<ReferenceSample>(), align_of::<ReferenceSample>()),
            (80, 8)
        );
        assert_eq!(offset_of!(ReferenceSample, x), 16);
        assert_eq!(offset_of!(ReferenceSample, course), 32);
        assert_eq!(offset_of!(ReferenceSample, y_ddot), 64);
        assert_eq!(offset_of!(ReferenceSample, flags), 72);

        assert_eq!(
            (size_of::<VesselState>(), align_of::<VesselState>()),
            (112, 8)
        );
        assert_eq!(offset_of!(VesselState, psi), 32);
        assert_eq!(offset_of!(VesselState, r), 56);
        assert_eq!(offset_of!(VesselState, rudder_angle), 72);
        assert_eq!(offset_of!(VesselState, position_sigma), 80);
        assert_eq!(offset_of!(VesselState, flags), 104);

        assert_eq!(
            (size_of::<ActuatorCommand>(), align_of::<ActuatorCommand>()),
            (48, 8)
        );
        assert_eq!(offset_of!(ActuatorCommand, state_sequence), 16);
        assert_eq!(offset_of!(ActuatorCommand, shaft_speed), 24);
        assert_eq!(offset_of!(ActuatorCommand, rudder_angle), 32);
        assert_eq!(offset_of!(ActuatorCommand, mode), 40);

        assert_eq!(size_of::<TimingFigures>(), 32);
        assert_eq!(
            (
                size_of::<ControllerStatus>(),
                align_of::<ControllerStatus>()
            ),
            (272, 8)
        );
        assert_eq!(offset_of!(ControllerStatus, cycles), 24);
        assert_eq!(offset_of!(ControllerStatus, degraded_cycles), 80);
        assert_eq!(offset_of!(ControllerStatus, running_ns), 104);
        assert_eq!(offset_of!(ControllerStatus, wakeup_lateness), 112);
        assert_eq!(offset_of!(ControllerStatus, state_age), 176);
        assert_eq!(offset_of!(ControllerStatus, publish_offset), 240);

        assert_eq!(
            (size_of::<PlantStatus>(), align_of::<PlantStatus>()),
            (128, 8)
        );
        assert_eq!(offset_of!(PlantStatus, rejected_future), 40);
        assert_eq!(offset_of!(PlantStatus, sensor_to_actuator), 88);
        assert_eq!(offset_of!(PlantStatus, flags), 120);

        assert_eq!(
            (
                size_of::<EnvironmentTruth>(),
                align_of::<EnvironmentTruth>()
            ),
            (56, 8)
        );
        assert_eq!(offset_of!(EnvironmentTruth, current_north), 16);
        assert_eq!(offset_of!(EnvironmentTruth, moment_n), 48);

        assert_eq!(
            (
                size_of::<ControllerTelemetry>(),
                align_of::<ControllerTelemetry>()
            ),
            (272, 8)
        );
        assert_eq!(offset_of!(ControllerTelemetry, x_nom), 32);
        assert_eq!(offset_of!(ControllerTelemetry, shaft_speed_cmd), 120);
        assert_eq!(offset_of!(ControllerTelemetry, e_xb), 192);
        assert_eq!(offset_of!(ControllerTelemetry, current_north), 248);
        assert_eq!(offset_of!(ControllerTelemetry, flags), 264);
    }

    fn good_state() -> VesselState {
        VesselState {
            header: Header::new(3, 1.5),
            x: 1.0,
            y: -2.0,
            psi: 0.3,
            u: 0.13,
            v: -0.02,
            r: 0.01,
            shaft_speed: 6.0,
            rudder_angle: -0.04,
            position_sigma: 0.01,
            heading_sigma: 0.001,
            speed_sigma: 0.002,
            flags: 0,
            _reserved: 0,
        }
    }

    #[test]
    fn valid_samples_pass() {
        assert_eq!(good_state().validate(), Ok(()));
        let reference = ReferenceSample {
            header: Header::new(0, 0.0),
            x_dot: 0.13,
            flags: reference_flags::RAMPING,
            ..Default::default()
        };
        assert_eq!(reference.validate(), Ok(()));
        let command = ActuatorCommand {
            shaft_speed: 16.0,
            rudder_angle: -RUDDER_ANGLE_LIMIT_RAD,
            mode: ControllerMode::Tracking as u32,
            ..Default::default()
        };
        assert_eq!(command.validate(), Ok(()));
        assert_eq!(ControllerStatus::default().validate(), Ok(()));
    }

    #[test]
    fn an_environment_truth_names_a_bad_field() {
        let good = EnvironmentTruth {
            current_north: 0.05,
            force_y: -0.3,
            ..Default::default()
        };
        assert_eq!(good.validate(), Ok(()));
        let bad = EnvironmentTruth {
            moment_n: f64::NAN,
            ..good
        };
        assert!(matches!(
            bad.validate(),
            Err(ValidationError::NonFinite {
                field: "moment_n",
                ..
            })
        ));
        let fast = EnvironmentTruth {
            current_east: 1.5 * MAX_SPEED_M_S,
            ..good
        };
        assert!(matches!(
            fast.validate(),
            Err(ValidationError::OutOfRange {
                field: "current_east",
                ..
            })
        ));
    }

    #[test]
    fn a_non_finite_telemetry_field_is_named() {
        assert_eq!(ControllerTelemetry::default().validate(), Ok(()));
        let mut t = ControllerTelemetry {
            e_psi_nom: f64::NAN,
            current_east: f64::INFINITY,
            ..Default::default()
        };
        assert!(matches!(
            t.validate(),
            Err(ValidationError::NonFinite {
                field: "e_psi_nom",
                ..
            })
        ));
        t.e_psi_nom = 0.0;
        assert!(matches!(
            t.validate(),
            Err(ValidationError::NonFinite {
                field: "current_east",
                ..
            })
        ));
    }

    #[test]
    fn non_finite_fields_are_rejected_by_name() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut s = good_state();
            s.v = bad;
            assert!(matches!(
                s.validate(),
                Err(ValidationError::NonFinite { field: "v", .. })
            ));
            let mut s = good_state();
            s.header.mission_time_s = bad;
            assert!(matches!(
                s.validate(),
                Err(ValidationError::NonFinite {
                    field: "mission_time_s",
                    ..
                })
            ));
            let c = ActuatorCommand {
                rudder_angle: bad,
                ..Default::default()
            };
            assert!(matches!(
                c.validate(),
                Err(ValidationError::NonFinite {
                    field: "rudder_angle",
                    ..
                })
            ));
            let r = ReferenceSample {
                y_ddot: bad,
                ..Default::default()
            };
            assert!(r.validate().is_err());
        }
    }

    #[test]
    fn out_of_range_fields_are_rejected() {
        let c = ActuatorCommand {
            shaft_speed: 16.5,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ValidationError::OutOfRange {
                field: "shaft_speed",
                ..
            })
        ));
        let c = ActuatorCommand {
            rudder_angle: 0.6,
            ..Default::default()
        };
        assert!(c.validate().is_err());
        let c = ActuatorCommand {
            mode: 9,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ValidationError::UnknownEnum {
                field: "mode",
                value: 9
            })
        );
        let mut s = good_state();
        s.header.mission_time_s = -1.0;
        assert!(s.validate().is_err());
        let mut s = good_state();
        s.flags = 1 << 20;
        assert!(matches!(
            s.validate(),
            Err(ValidationError::UnknownFlags { .. })
        ));
        let mut s = good_state();
        s.x = 2.0e6;
        assert!(s.validate().is_err());
    }
}
