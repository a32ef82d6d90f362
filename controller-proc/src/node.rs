//! The controller as a node: the MNL-TLC behind its input checks, degraded mode and
//! warm start, on the contract's samples. What `controller-proc` runs every period (in
//! lockstep and in realtime) and what `vessel sim` runs every step: the same guarded
//! cycle, so the two cannot drift apart.

use mnl_tlc::rotational_kinematics::wrap_angle;
use mnl_tlc::{ControllerSignals, IntegratorState, Measurement, MnlTlc, Reference};
use runtime::driver::{Node, Tick};
use services::{
    telemetry_flags, ActuatorCommand, ControllerMode, ControllerTelemetry, Header, ReferenceSample,
    ValidationError, VesselState,
};

use crate::inputs::Inputs;

/// The contract's reference sample as the controller's reference.
pub fn reference_of(s: &ReferenceSample) -> Reference {
    Reference {
        time: s.header.mission_time_s,
        position: [s.x, s.y],
        velocity: [s.x_dot, s.y_dot],
        acceleration: [s.x_ddot, s.y_ddot],
        course: s.course,
        ramping: s.flags & services::reference_flags::RAMPING != 0,
    }
}

/// The contract's vessel state as the controller's measurement.
pub fn measurement_of(s: &VesselState) -> Measurement {
    Measurement {
        x: s.x,
        y: s.y,
        psi: s.psi,
        u: s.u,
        v: s.v,
        r: s.r,
    }
}

/// The controller with the bookkeeping of a node: command sequence numbers and mode.
#[derive(Debug, Clone)]
pub struct ControllerNode {
    controller: MnlTlc,
    /// The newest valid state and reference, and the counts of what was not.
    pub inputs: Inputs,
    /// Inputs older than this (mission s) put the controller in degraded mode.
    stale_after: f64,
    /// A reference older than `stale_after` but no older than this (mission s) is
    /// coasted on its constant turn instead (docs/controller.md C26); 0: never.
    reference_coast: f64,
    sequence: u64,
    /// The telemetry's own count: a degraded cycle publishes a command but no
    /// telemetry, and every publisher's sequence goes up by one per sample, so a gap in
    /// a recording's telemetry is a lost sample, not a degraded cycle.
    telemetry_sequence: u64,
    /// In degraded mode: the safe command held.
    degraded: Option<ActuatorCommand>,
    /// Lockstep: a cycle takes the reference of its state's step (the reference runs a
    /// step ahead); realtime takes the newest.
    lockstep: bool,
    last_command: Option<ActuatorCommand>,
    /// Mission time at which the current outage began.
    degraded_since: Option<f64>,
    /// Mission time of the last tracking cycle.
    last_tracking: Option<f64>,
    /// Integrators to start from on the first cycle (a restarted process's checkpoint).
    pending_warm_start: Option<IntegratorState>,
    pub degraded_cycles: u64,
    /// Cycles whose command came out invalid from valid inputs (published degraded).
    pub invalid_outputs: u64,
    /// Cycles run on a coasted reference.
    pub coasting_cycles: u64,
}

/// What a guarded cycle did.
// Returned by value once per control period: no allocation in the hot path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum Guarded {
    Tracking(CycleOutput),
    /// Inputs missing, stale or invalid: a safe command, integrators and filters frozen.
    Degraded(ActuatorCommand),
}

/// Rate at which the degraded controller brings the shaft to rest, rad/s per s (the
/// plant's failsafe uses the same default).
pub const SAFE_SHAFT_RAMP: f64 = 4.0;
/// For this long (mission s) a degraded controller holds its last command: a short
/// gap in the data is no reason to put the rudder amidships in a turn.
pub const DEGRADED_HOLD_S: f64 = 0.5;
/// Missed cycles a controller catches up on; a longer gap is an outage (warm start).
pub const MAX_CATCH_UP: u64 = 50;

/// What one cycle produces.
#[derive(Debug, Clone, Copy)]
pub struct CycleOutput {
    pub command: ActuatorCommand,
    pub telemetry: ControllerTelemetry,
    pub signals: ControllerSignals,
}

impl ControllerNode {
    pub fn new(controller: MnlTlc, stale_after: f64) -> Self {
        Self {
            controller,
            inputs: Inputs::default(),
            stale_after,
            reference_coast: 0.0,
            sequence: 0,
            telemetry_sequence: 0,
            degraded: None,
            lockstep: false,
            last_command: None,
            degraded_since: None,
            last_tracking: None,
            pending_warm_start: None,
            degraded_cycles: 0,
            invalid_outputs: 0,
            coasting_cycles: 0,
        }
    }

    /// Coasts a lost reference for up to `seconds` of mission time (docs/controller.md
    /// C26) before the outage degrades the controller.
    pub fn with_reference_coast(mut self, seconds: f64) -> Self {
        self.reference_coast = seconds;
        self
    }

    /// A received state: kept if it validates, counted if not.
    pub fn offer_state(&mut self, s: &VesselState) -> Result<(), ValidationError> {
        self.inputs.offer_state(s)
    }

    /// A received reference: kept if it validates, counted if not.
    pub fn offer_reference(&mut self, r: &ReferenceSample) -> Result<(), ValidationError> {
        self.inputs.offer_reference(r)
    }

    /// Driven in lockstep: see [`ControllerNode::lockstep`].
    pub fn in_lockstep(mut self) -> Self {
        self.lockstep = true;
        self
    }

    /// Starts a restarted controller from a checkpoint's integrators (warm start).
    pub fn warm_start_from(&mut self, integrators: IntegratorState) {
        self.pending_warm_start = Some(integrators);
    }

    pub fn integrators(&self) -> IntegratorState {
        self.controller.integrators()
    }

    /// The realtime cycle. Inputs older than `max_age` (mission s) at time `t`, or
    /// missing, put the controller in degraded mode: the last command is held for
    /// [`DEGRADED_HOLD_S`], then the rudder goes amidships and the shaft ramps to rest;
    /// nothing is integrated or filtered. When fresh inputs return within the hold, the
    /// spell is caught up as a late wake-up is. After a longer one the filters are
    /// initialised from the measured state and the reference (what they held belongs to
    /// the past) and the integrators kept (frozen, so nothing wound up). A reference lost for no longer than the coast is carried on its
    /// constant turn meanwhile (docs/controller.md C26), and tracking goes on.
    pub fn cycle_guarded(
        &mut self,
        t: f64,
        state: Option<&VesselState>,
        reference: Option<&ReferenceSample>,
        max_age: f64,
        dt: f64,
    ) -> Guarded {
        let fresh = |time: f64| t - time <= max_age && time <= t + max_age;
        let fresh_state = state.filter(|s| fresh(s.header.mission_time_s));
        match (
            fresh_state,
            reference.and_then(|r| self.usable_reference(t, r, max_age)),
        ) {
            (Some(s), Some((r, coasting))) => {
                // Cycles missed to a late wake-up: the loops are discretised for a fixed
                // step, so they catch up over the gap, on the reference carried back to
                // each missed instant along its own velocity and acceleration. Fed the
                // jump in P_com in one step instead, a pseudo-differentiator spikes.
                let missed = self
                    .last_tracking
                    .map_or(0, |last| ((t - last) / dt).round().max(1.0) as u64 - 1);
                let (reference, measured) = (reference_of(r), measurement_of(s));
                let carried = |at: f64| match coasting {
                    true => reference.coasted_to(at),
                    false => reference.extrapolated_to(at),
                };
                let long_gap = missed > MAX_CATCH_UP;
                // Degraded only while holding the last command (a stalled machine, a
                // late input): the boat got what a late wake-up would have left it, so
                // the spell is caught up like one. Warm-started instead, the filters
                // would jump to the measured heading and kick the rudder (28 deg in the
                // test below).
                let brief = self.degraded.is_some()
                    && self.pending_warm_start.is_none()
                    && self
                        .degraded_since
                        .is_some_and(|since| t - since < DEGRADED_HOLD_S);
                if (1..=MAX_CATCH_UP).contains(&missed) && (self.degraded.is_none() || brief) {
                    let last = self.last_tracking.unwrap_or(t);
                    for i in 1..=missed {
                        let at = last + i as f64 * dt;
                        self.controller.step(&carried(at), &measured);
                    }
                }
                // After an outage the filters' state is from the past: warm start.
                // A warm start asked for (a checkpoint, or a reset after an invalid
                // output) wins over the integrators as they are.
                let outage = (self.degraded.take().is_some() && !brief) || long_gap;
                let resume = self
                    .pending_warm_start
                    .take()
                    .or_else(|| outage.then(|| self.controller.integrators()));
                if let Some(integrators) = resume {
                    self.controller
                        .warm_start(&carried(t), &measured, integrators);
                }
                self.degraded_since = None;
                self.last_tracking = Some(t);
                // The reference runs on its own clock, at its own rate: carried to this
                // cycle's instant (exact when they coincide, as in lockstep).
                self.coasting_cycles += u64::from(coasting);
                let out = self.cycle_on(t, s, r.header.sequence, &carried(t));
                if out.command.validate().is_ok() && out.telemetry.validate().is_ok() {
                    return Guarded::Tracking(out);
                }
                // Valid inputs, yet no valid command (a controller configuration that
                // divides by zero, say): never published; the safe command instead, and
                // the loops start afresh from the inputs when they work again.
                self.invalid_outputs += 1;
                self.pending_warm_start = Some(IntegratorState::default());
                Guarded::Degraded(self.degraded_command(t, Some(s), dt))
            }
            _ => Guarded::Degraded(self.degraded_command(t, state, dt)),
        }
    }

    /// The reference to track at `t`: fresh, or lost for no longer than the coast
    /// (then carried on its constant turn: `true`); None once it is too old.
    fn usable_reference<'a>(
        &self,
        t: f64,
        r: &'a ReferenceSample,
        max_age: f64,
    ) -> Option<(&'a ReferenceSample, bool)> {
        let time = r.header.mission_time_s;
        if time > t + max_age {
            return None;
        }
        let age = t - time;
        if age <= max_age {
            Some((r, false))
        } else if age <= self.reference_coast && self.degraded.is_none() {
            Some((r, true))
        } else {
            None
        }
    }

    /// The safe command while inputs are missing, stale or invalid (or the controller's
    /// own output was): hold the last command briefly, then rudder to zero and the shaft
    /// ramped to rest. Integrators and filters are not stepped.
    fn degraded_command(
        &mut self,
        t: f64,
        state: Option<&VesselState>,
        dt: f64,
    ) -> ActuatorCommand {
        self.degraded_cycles += 1;
        let since = *self.degraded_since.get_or_insert(t);
        let previous = self.degraded.or(self.last_command);
        let shaft = previous.map_or(0.0, |c| c.shaft_speed);
        let holding = t - since < DEGRADED_HOLD_S;
        let step = if holding { 0.0 } else { SAFE_SHAFT_RAMP * dt };
        let rudder = match (holding, previous) {
            (true, Some(c)) => c.rudder_angle,
            _ => 0.0,
        };
        let command = ActuatorCommand {
            header: Header::new(self.sequence, t),
            state_sequence: state.map_or(0, |s| s.header.sequence),
            shaft_speed: shaft - shaft.clamp(-step, step),
            rudder_angle: rudder,
            mode: ControllerMode::Degraded as u32,
            _reserved: 0,
        };
        self.sequence += 1;
        self.degraded = Some(command);
        command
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

    fn cycle_on(
        &mut self,
        mission_time: f64,
        state: &VesselState,
        reference_sequence: u64,
        reference: &Reference,
    ) -> CycleOutput {
        let signals = self.controller.step(reference, &measurement_of(state));
        let header = Header::new(self.sequence, mission_time);
        let telemetry_header = Header::new(self.telemetry_sequence, mission_time);
        self.sequence += 1;
        self.telemetry_sequence += 1;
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
        if signals.allocation.surge_floored {
            flags |= telemetry_flags::STEERAGE_FIRST;
        }
        let telemetry = ControllerTelemetry {
            header: telemetry_header,
            state_sequence: state.header.sequence,
            reference_sequence,
            x_nom: reference.position[0],
            y_nom: reference.position[1],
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
            current_north: signals.current[0],
            current_east: signals.current[1],
            flags,
            mode,
        };
        // Only a valid command is one to hold through an outage.
        if command.validate().is_ok() {
            self.last_command = Some(command);
        }
        CycleOutput {
            command,
            telemetry,
            signals,
        }
    }
}

impl Node for ControllerNode {
    type Output = Guarded;

    /// Lockstep: a state and a reference of the same step.
    fn lockstep_due(&self) -> Option<u64> {
        let state = self.inputs.state.as_ref()?;
        let step = state.header.sequence;
        self.inputs.reference_of(step).map(|_| step)
    }

    fn step(&mut self, tick: &Tick) -> Guarded {
        let state = self.inputs.state;
        let reference = match (self.lockstep, &state) {
            (true, Some(s)) => self.inputs.reference_of(s.header.sequence),
            _ => self.inputs.reference,
        };
        let max_age = self.stale_after;
        self.cycle_guarded(
            tick.t,
            state.as_ref(),
            reference.as_ref(),
            max_age,
            tick.period,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mnl_tlc::ControllerConfig;

    fn inputs(t: f64, k: u64) -> (VesselState, ReferenceSample) {
        let state = VesselState {
            header: Header::new(k, t),
            u: 0.13,
            ..Default::default()
        };
        let reference = ReferenceSample {
            header: Header::new(k, t),
            x: 0.13 * t,
            x_dot: 0.13,
            ..Default::default()
        };
        (state, reference)
    }

    #[test]
    fn stale_inputs_degrade_to_a_safe_command_and_fresh_ones_resume() {
        let mut node = ControllerNode::new(MnlTlc::new(ControllerConfig::default()).unwrap(), 0.03);
        let (s, r) = inputs(1.0, 100);
        let Guarded::Tracking(first) = node.cycle_guarded(1.0, Some(&s), Some(&r), 0.03, 0.01)
        else {
            panic!("fresh inputs must track");
        };
        // The state stops arriving: after 0.03 s it is stale.
        let mut shaft = first.command.shaft_speed;
        for k in 1..300 {
            let t = 1.0 + k as f64 * 0.01;
            match node.cycle_guarded(t, Some(&s), Some(&r), 0.03, 0.01) {
                Guarded::Tracking(out) => {
                    assert!(t <= 1.03 + 1e-9, "stale at {t}");
                    shaft = out.command.shaft_speed;
                }
                Guarded::Degraded(c) => {
                    if t > 1.03 + DEGRADED_HOLD_S + 0.011 {
                        assert_eq!(c.rudder_angle, 0.0);
                    }
                    assert_eq!(c.mode, ControllerMode::Degraded as u32);
                    assert!(c.shaft_speed.abs() <= shaft.abs() && c.shaft_speed * shaft >= 0.0);
                    assert!(c.validate().is_ok());
                    shaft = c.shaft_speed;
                }
            }
        }
        assert!(node.degraded_cycles > 250);
        // Missing inputs degrade too.
        assert!(matches!(
            node.cycle_guarded(4.0, None, Some(&r), 0.03, 0.01),
            Guarded::Degraded(_)
        ));
        // Fresh inputs again: tracking resumes from the measured state, finite commands.
        let (s, r) = inputs(4.01, 401);
        let Guarded::Tracking(out) = node.cycle_guarded(4.01, Some(&s), Some(&r), 0.03, 0.01)
        else {
            panic!("fresh inputs must track again");
        };
        assert!(out.command.validate().is_ok());
        assert_eq!(out.command.mode, ControllerMode::Tracking as u32);
    }

    #[test]
    fn a_lost_reference_is_coasted_for_its_coast_then_degrades() {
        let config = ControllerConfig::default();
        let mut fed = ControllerNode::new(MnlTlc::new(config).unwrap(), 0.03);
        let mut lost =
            ControllerNode::new(MnlTlc::new(config).unwrap(), 0.03).with_reference_coast(2.0);
        let (_, first_reference) = inputs(1.0, 100);
        for k in 0..400 {
            let t = 1.0 + k as f64 * 0.01;
            let (s, r) = inputs(t, 100 + k);
            let Guarded::Tracking(expected) = fed.cycle_guarded(t, Some(&s), Some(&r), 0.03, 0.01)
            else {
                panic!("fresh inputs must track");
            };
            // The reference of t = 1 s only: a straight line at constant speed, which
            // coasting carries exactly.
            match lost.cycle_guarded(t, Some(&s), Some(&first_reference), 0.03, 0.01) {
                Guarded::Tracking(out) => {
                    assert!(t <= 3.0 + 1e-9, "still tracking at {t} s");
                    let (a, b) = (out.command, expected.command);
                    assert!((a.shaft_speed - b.shaft_speed).abs() < 1e-9, "at {t} s");
                    assert!((a.rudder_angle - b.rudder_angle).abs() < 1e-9, "at {t} s");
                }
                Guarded::Degraded(_) => assert!(t > 3.0 - 1e-9, "degraded at {t} s"),
            }
        }
        // Older than 0.03 s and no older than 2 s: 197 cycles, one more or less as the
        // edges round.
        assert!(
            (196..=198).contains(&lost.coasting_cycles),
            "{}",
            lost.coasting_cycles
        );
        assert!(lost.degraded_cycles >= 99);
        // Once degraded, the old reference is not coasted again.
        let (s, _) = inputs(5.0, 500);
        assert!(matches!(
            lost.cycle_guarded(5.0, Some(&s), Some(&first_reference), 0.03, 0.01),
            Guarded::Degraded(_)
        ));
    }

    /// The paper's circle (R = 11 m at 0.13 m/s) from the origin, heading north.
    fn circle_reference(t: f64, k: u64) -> ReferenceSample {
        let (radius, speed) = (11.0, 0.13);
        let w = speed / radius;
        let (s, c) = (w * t).sin_cos();
        ReferenceSample {
            header: Header::new(k, t),
            x: radius * s,
            y: radius * (1.0 - c),
            course: w * t,
            x_dot: speed * c,
            y_dot: speed * s,
            x_ddot: -speed * w * s,
            y_ddot: speed * w * c,
            ..Default::default()
        }
    }

    /// The closed loop on the circle for `seconds`; the state the controller is given
    /// stops being refreshed for the cycles in `frozen`. Every command, rad.
    fn circle_rudder_commands(seconds: f64, frozen: std::ops::Range<u64>) -> Vec<f64> {
        use vessel_model::{ActuatorInput, PlantState, Vessel, VesselParams};
        let mut node = ControllerNode::new(MnlTlc::new(ControllerConfig::default()).unwrap(), 0.03);
        let mut plant = Vessel::new(VesselParams::default(), PlantState::default()).unwrap();
        let mut seen = VesselState::default();
        let mut rudder = Vec::new();
        for k in 0..(seconds / 0.01) as u64 {
            let t = k as f64 * 0.01;
            let p = *plant.state();
            if !frozen.contains(&k) {
                seen = VesselState {
                    header: Header::new(k, t),
                    x: p.x,
                    y: p.y,
                    psi: p.psi,
                    u: p.u,
                    v: p.v,
                    r: p.r,
                    shaft_speed: p.shaft.position,
                    rudder_angle: p.rudder.position,
                    ..Default::default()
                };
            }
            let reference = circle_reference(t, k);
            let command = match node.cycle_guarded(t, Some(&seen), Some(&reference), 0.03, 0.01) {
                Guarded::Tracking(out) => out.command,
                Guarded::Degraded(c) => c,
            };
            rudder.push(command.rudder_angle);
            let input = ActuatorInput {
                shaft_speed: command.shaft_speed,
                rudder_angle: command.rudder_angle,
            };
            plant.step(input, 0.01).unwrap();
        }
        rudder
    }

    /// A state a few cycles late (a stalled machine: the controller degrades for two
    /// cycles, holding its command) must not kick the rudder when it comes back: the
    /// spell is a late wake-up, caught up, not an outage that starts the filters again.
    #[test]
    fn a_brief_stale_spell_resumes_without_a_kick() {
        let (spell, seconds) = (14_000..14_005, 150.0);
        let steady = circle_rudder_commands(seconds, 0..0);
        let stalled = circle_rudder_commands(seconds, spell.clone());
        let worst = steady
            .iter()
            .zip(&stalled)
            .skip(spell.start as usize)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let steady_swing = steady[spell.start as usize..]
            .iter()
            .map(|a| (a - steady[spell.start as usize]).abs())
            .fold(0.0, f64::max);
        println!(
            "after the spell: rudder within {:.3} deg of the uninterrupted run (which moved {:.3} deg)",
            worst.to_degrees(),
            steady_swing.to_degrees()
        );
        assert!(
            worst.to_degrees() < 0.5,
            "rudder kicked by {:.2} deg",
            worst.to_degrees()
        );
    }
}
