//! The integrated 3-DOF MNL-TLC controller: lateral-force generation and the four
//! nested loops of section III, then allocation. One call of [`MnlTlc::step`] per
//! controller period; the same call serves `vessel sim`, lockstep and realtime.

use crate::allocation::{allocate, Allocation, Saturation};
use crate::config::ControllerConfig;
use crate::current_observer::{relative_velocity, relative_velocity_at, CurrentObserver};
use crate::lateral_force::{through_water, LateralForceGeneration, NominalHeading};
use crate::rotational_dynamics::{RotationalDynamics, RotationalDynamicsOutput};
use crate::rotational_kinematics::{RotationalKinematics, RotationalKinematicsOutput};
use crate::translational_dynamics::{
    TranslationalDynamics, TranslationalDynamicsOutput, VelocityCommand,
};
use crate::translational_kinematics::{
    LoopOneCommand, TranslationalKinematics, TranslationalKinematicsOutput,
};
use crate::wave_filter::WaveFilter;
use crate::{Measurement, Reference};
use vessel_model::model::{body_to_ned, wrap_angle, Heading};

/// Every internal signal of one step, for traces and tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerSignals {
    pub heading: NominalHeading,
    pub loop1: TranslationalKinematicsOutput,
    pub loop2: TranslationalDynamicsOutput,
    pub loop3: RotationalKinematicsOutput,
    pub loop4: RotationalDynamicsOutput,
    /// F_Cx,com (49), N.
    pub surge_force: f64,
    /// N_C,com (50), N m.
    pub yaw_moment: f64,
    pub allocation: Allocation,
    /// The current estimate, NED, m/s (docs/controller.md C18; zero when off).
    pub current: [f64; 2],
    /// The measured surge and sway through the water the loops used, m/s.
    pub through_water: [f64; 2],
    /// The actuator limits the integrators respected this step (C19).
    pub saturation: Saturation,
}

/// The controller's memory that filters cannot rebuild from one measurement: the PI
/// integrators and the sideslip lag. Kept across outages and restarts (checkpoint).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct IntegratorState {
    pub loop1: [f64; 2],
    /// Type-II double integrals of loops 1 and 3 (C21); zero for the paper's loops.
    #[serde(default)]
    pub loop1_second: [f64; 2],
    #[serde(default)]
    pub loop3_second: f64,
    pub loop2: f64,
    pub loop3: f64,
    pub sideslip_lag: f64,
    pub loop4: f64,
    /// The current estimate, NED, m/s: it takes the hull's time constant to rebuild.
    #[serde(default)]
    pub current: [f64; 2],
}

#[derive(Debug, Clone)]
pub struct MnlTlc {
    config: ControllerConfig,
    lateral_force: LateralForceGeneration,
    loop1: TranslationalKinematics,
    loop2: TranslationalDynamics,
    loop3: RotationalKinematics,
    loop4: RotationalDynamics,
    current: CurrentObserver,
    wave_filter: WaveFilter,
    previous: ControllerSignals,
    started: bool,
}

/// Loop 1's input: the path, the nominal heading of (32), and the path's velocity
/// through the water with its rate, the path's acceleration less the current estimate's
/// (docs/controller.md C29).
fn loop_one_command(
    reference: &Reference,
    heading: &NominalHeading,
    current: [f64; 2],
    current_rate: [f64; 2],
) -> LoopOneCommand {
    let (v, a) = (reference.velocity, reference.acceleration);
    LoopOneCommand {
        p_com: reference.position,
        psi_nom: heading.psi_nom,
        r_nom: heading.r_nom,
        v_through: [v[0] - current[0], v[1] - current[1]],
        a_through: [a[0] - current_rate[0], a[1] - current_rate[1]],
    }
}

impl MnlTlc {
    pub fn new(config: ControllerConfig) -> Result<Self, crate::config::ConfigError> {
        config.validate()?;
        Ok(Self {
            lateral_force: LateralForceGeneration::new(&config),
            loop1: TranslationalKinematics::new(&config),
            loop2: TranslationalDynamics::new(&config),
            loop3: RotationalKinematics::new(&config),
            loop4: RotationalDynamics::new(&config),
            current: CurrentObserver::new(&config),
            wave_filter: WaveFilter::new(&config),
            config,
            previous: ControllerSignals::default(),
            started: false,
        })
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Initialises every filter and integrator from the measured state and the
    /// reference, so the first command follows from where the vessel is and how it
    /// moves: no jump in psi_nom, no fictitious acceleration in the differentiators.
    pub fn initialise(&mut self, reference: &Reference, measured: &Measurement) {
        self.initialise_with_current(reference, measured, [0.0, 0.0]);
    }

    fn initialise_with_current(
        &mut self,
        reference: &Reference,
        measured: &Measurement,
        current: [f64; 2],
    ) {
        self.wave_filter.reset(measured);
        self.current.reset(measured, current);
        let through_water = relative_velocity(measured, self.current.current());
        // A compass reads in [0, 2 pi) while psi_nom is integrated on from the heading it
        // starts at: start on the branch of the path's course (docs/controller.md C24).
        let psi = reference.course + wrap_angle(measured.psi - reference.course);
        self.lateral_force.reset(psi, reference.ramping);
        self.loop1.reset(
            reference.position,
            body_to_ned(measured.psi, [measured.u, measured.v]),
        );
        self.loop2.reset(through_water);
        self.loop3.reset(psi, measured.r);
        self.loop4.reset(measured.r);
        self.previous = ControllerSignals::default();
        self.previous.loop1.v_nom = through_water;
        self.previous.allocation.rudder_angle = 0.0;
        self.started = true;
    }

    pub fn integrators(&self) -> IntegratorState {
        let (loop3, sideslip_lag, loop3_second) = self.loop3.integral();
        let (loop1, loop1_second) = self.loop1.integral();
        IntegratorState {
            loop1,
            loop1_second,
            loop3_second,
            loop2: self.loop2.integral(),
            loop3,
            sideslip_lag,
            loop4: self.loop4.integral(),
            current: self.current.current(),
        }
    }

    fn set_integrators(&mut self, state: IntegratorState) {
        self.loop1.set_integral((state.loop1, state.loop1_second));
        self.loop2.set_integral(state.loop2);
        self.loop3
            .set_integral((state.loop3, state.sideslip_lag, state.loop3_second));
        self.loop4.set_integral(state.loop4);
    }

    /// Warm start: every filter from the measured state and the reference, integrators
    /// as given (kept from before an outage, or from a checkpoint after a restart).
    pub fn warm_start(
        &mut self,
        reference: &Reference,
        measured: &Measurement,
        integrators: IntegratorState,
    ) {
        self.initialise_with_current(reference, measured, integrators.current);
        self.set_integrators(integrators);
    }

    /// One controller period: reference and measurement at the same mission time in,
    /// actuator commands and every internal signal out.
    pub fn step(&mut self, reference: &Reference, measured: &Measurement) -> ControllerSignals {
        if !self.started {
            self.initialise(reference, measured);
        }
        let measured = &self.wave_filter.apply(measured); // C28
        let t = reference.time;
        let model = self.config.model;
        let previous = self.previous;
        let saturation = Saturation::of(
            &previous.allocation,
            previous.yaw_moment,
            self.config.anti_windup.enabled,
        ); // C19
        let a = previous.allocation;
        let measured_heading = Heading::of(measured.psi);
        self.current
            .update(measured, &measured_heading, a.shaft_speed, a.rudder_angle); // C18
        let current = self.current.current();
        let water = relative_velocity_at(&measured_heading, measured, current);

        let heading = self.lateral_force.update(
            &through_water(reference, current, self.config.guards.fade_speed),
            previous.loop1.v_nom[0],
        ); // (25)-(32)
        let command = loop_one_command(reference, &heading, current, self.current.rate());
        let p_sen = [measured.x, measured.y];
        let loop1 = self.loop1.update(t, command, p_sen, current, &saturation); // (17), (22), (37), (42)
        let v_error = water[1] - loop1.v_com[1];
        let loop3 = self.loop3.update(
            t,
            heading.psi_nom,
            v_error,
            loop1.v_nom[0],
            measured.psi,
            &saturation,
        ); // (19)-(20), (44), (45)
        let (v_com, r_com) = (loop1.v_com, loop3.r_com);
        let loop2 = self.loop2.update(
            t,
            &model,
            &VelocityCommand::from(&loop1),
            r_com,
            heading.r_nom,
            water,
            &saturation,
        ); // (18), (23), (43)
        let loop4 = self.loop4.update(
            t,
            &model,
            v_com,
            loop2.v_com_rate,
            r_com,
            measured.r,
            &saturation,
        ); // (21), (24), (46)
        let surge_force = loop2.force_nom + loop2.force_ctrl; // (49)
        let yaw_moment = loop4.moment_nom + loop4.moment_ctrl; // (50)
        let allocation = allocate(
            &model,
            &self.config.guards,
            surge_force,
            yaw_moment,
            a.rudder_angle,
        ); // (51)-(53)
        let signals = ControllerSignals {
            heading,
            loop1,
            loop2,
            loop3,
            loop4,
            surge_force,
            yaw_moment,
            allocation,
            current,
            through_water: water,
            saturation,
        };
        self.previous = signals;
        signals
    }
}
