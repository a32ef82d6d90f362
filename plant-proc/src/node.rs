//! The plant as a node: the simulated vessel behind its safety watchdog. Each step
//! applies the newest command the watchdog accepted (or its failsafe) since the previous
//! step, integrates the vessel up to the tick and emits the state there. No IPC: the
//! plant's ports, the lockstep and realtime drivers and `vessel sim` all step this.

use runtime::driver::{Node, Tick};
use runtime::estimation::{gnss_sample, heading_sample, Estimation};
use serde::{Deserialize, Serialize};
use services::{
    state_flags, ActuatorCommand, EnvironmentTruth, GnssSample, Header, HeadingSample, PlantStatus,
    VesselState,
};
use vessel_model::environment::{
    with_wave_motion, Environment, EnvironmentConfig, EnvironmentSample,
};
use vessel_model::sensors::Sensors;
use vessel_model::{ModelError, PlantState, Vessel, VesselParams};

use crate::watchdog::{Rejection, Watchdog, WatchdogConfig};

/// What survives a restart of the plant: the boat, where it was.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantCheckpoint {
    /// The step (lockstep: the sequence) of the state checkpointed.
    pub step: u64,
    pub state: PlantState,
}

/// A resumed plant flags its states `RESUMED` for this long, mission s.
const RESUMED_FLAG_S: f64 = 1.0;

/// The simulated sensors, and the observer that reads them when this process is the
/// one the controller gets its state from (docs/observer.md O6); in hardware-in-the-loop
/// the bridge observes instead.
#[derive(Debug, Clone)]
pub struct Instruments {
    pub sensors: Sensors,
    pub estimation: Option<Estimation>,
    fixes: u64,
    headings: u64,
}

impl Instruments {
    pub fn new(sensors: Sensors, estimation: Option<Estimation>) -> Self {
        Self {
            sensors,
            estimation,
            fixes: 0,
            headings: 0,
        }
    }
}

/// One step of the plant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantOutput {
    /// What the controller reads: the estimate when the plant observes, else the boat.
    pub state: VesselState,
    /// The boat itself, when `state` is an estimate or sensors are simulated.
    pub truth: Option<VesselState>,
    /// What the sensors reported during the step.
    pub gnss: Vec<GnssSample>,
    pub heading: Vec<HeadingSample>,
    /// The water and air the boat is in, unless the mission is calm water.
    pub environment: Option<EnvironmentTruth>,
}

#[derive(Debug, Clone)]
pub struct PlantNode {
    vessel: Vessel,
    /// Current, wind and waves (docs/model.md M9-M12), sampled at each emitted tick and
    /// held over the interval to the next.
    environment: Environment,
    surroundings: EnvironmentSample,
    pub watchdog: Watchdog,
    /// Largest RK4 step, s; each step is integrated in sub-steps no longer.
    integration_step: f64,
    /// Sequence and mission time of the newest state emitted.
    last_emitted: Option<(u64, f64)>,
    /// Lockstep: the first step (0, or the checkpoint's).
    first_step: u64,
    resumed_until: f64,
    instruments: Option<Instruments>,
}

impl PlantNode {
    pub fn new(
        params: VesselParams,
        environment: EnvironmentConfig,
        start: PlantState,
        watchdog: WatchdogConfig,
        integration_step: f64,
    ) -> Result<Self, ModelError> {
        Ok(Self {
            vessel: Vessel::new(params, start)?,
            environment: Environment::new(environment)?,
            surroundings: EnvironmentSample::default(),
            watchdog: Watchdog::new(watchdog),
            integration_step,
            last_emitted: None,
            first_step: 0,
            resumed_until: f64::NEG_INFINITY,
            instruments: None,
        })
    }

    /// Simulated sensors (and the observer, if given) instead of the exact state.
    pub fn with_instruments(mut self, instruments: Instruments) -> Self {
        self.instruments = Some(instruments);
        self
    }

    pub fn instruments(&self) -> Option<&Instruments> {
        self.instruments.as_ref()
    }

    /// Resumes the boat from a checkpoint taken at `mission_time`.
    pub fn resume(&mut self, mission_time: f64, c: &PlantCheckpoint) -> Result<(), ModelError> {
        self.vessel.set_state(c.state)?;
        self.sense(mission_time);
        let estimation = self
            .instruments
            .as_mut()
            .and_then(|i| i.estimation.as_mut());
        if let Some(estimation) = estimation {
            let s = c.state;
            estimation.restart_at([s.x, s.y, s.psi, s.u, s.v, s.r], mission_time);
        }
        self.first_step = c.step;
        self.resumed_until = mission_time + RESUMED_FLAG_S;
        Ok(())
    }

    /// Realtime, after a restart: the boat coasted, actuators at rest, from the
    /// checkpoint's time to `now`; so does the simulation.
    /// The `RESUMED` flag then lasts from the end of the coast: from the first state
    /// the restarted plant publishes, however long the restart took.
    pub fn coast(&mut self, duration: f64) -> Result<(), ModelError> {
        if duration > 0.0 {
            let rest = vessel_model::ActuatorInput::default();
            self.vessel.advance(rest, duration, self.integration_step)?;
            self.resumed_until += duration;
        }
        Ok(())
    }

    pub fn vessel(&self) -> &Vessel {
        &self.vessel
    }

    /// The current at the newest tick and the force the wind and waves put on the hull
    /// there, as the recording's sample.
    fn environment_truth(&self, header: Header) -> EnvironmentTruth {
        let [force_x, force_y, moment_n] = self.vessel.environment_force();
        let [current_north, current_east] = self.surroundings.current_ned;
        EnvironmentTruth {
            header,
            current_north,
            current_east,
            force_x,
            force_y,
            moment_n,
        }
    }

    /// The environment at the newest tick: what the boat is in, for plots and tests.
    pub fn surroundings(&self) -> &EnvironmentSample {
        &self.surroundings
    }

    /// Samples the environment at `t` for the boat where it is, to hold until the next
    /// tick; the boat as its sensors would see it, wave-frequency motion included.
    fn sense(&mut self, t: f64) -> PlantState {
        let s = *self.vessel.state();
        self.surroundings = self.environment.at(t, [s.x, s.y], s.psi);
        let hull = self.environment.config().hull;
        self.vessel.set_surroundings(hull, self.surroundings);
        let (position, nu) = with_wave_motion(&self.surroundings, [s.x, s.y], s.psi, [s.u, s.v]);
        PlantState {
            x: position[0],
            y: position[1],
            u: nu[0],
            v: nu[1],
            ..s
        }
    }

    /// Sequence of the newest state emitted (0 before the first).
    pub fn newest_state(&self) -> u64 {
        self.last_emitted.map_or(0, |(k, _)| k)
    }

    /// A received command, to the watchdog: applied at the next step if accepted.
    pub fn offer_command(&mut self, command: &ActuatorCommand) -> Result<(), Rejection> {
        self.watchdog.offer(command, self.last_emitted)
    }

    /// The command answering the newest state has been accepted.
    pub fn answered(&self) -> bool {
        matches!(
            (self.last_emitted, self.watchdog.last_command_time()),
            (Some((_, t)), Some(answer)) if answer >= t
        )
    }

    pub fn flags(&self, t: f64) -> u32 {
        let mut flags = 0;
        if self.watchdog.in_failsafe() {
            flags |= state_flags::FAILSAFE;
        }
        if t <= self.resumed_until {
            flags |= state_flags::RESUMED;
        }
        if self.watchdog.shore_stopped() {
            flags |= state_flags::SHORE_STOP;
        }
        flags
    }

    pub fn checkpoint(&self) -> PlantCheckpoint {
        PlantCheckpoint {
            step: self.newest_state(),
            state: *self.vessel.state(),
        }
    }

    pub fn status(&self, header: Header, t: f64) -> PlantStatus {
        self.watchdog.status(header, self.flags(t))
    }
}

/// The vessel's state as the contract's sample.
pub fn state_sample(state: &PlantState, header: Header, flags: u32) -> VesselState {
    VesselState {
        header,
        x: state.x,
        y: state.y,
        psi: state.psi,
        u: state.u,
        v: state.v,
        r: state.r,
        shaft_speed: state.shaft.position,
        rudder_angle: state.rudder.position,
        position_sigma: 0.0,
        heading_sigma: 0.0,
        speed_sigma: 0.0,
        flags,
        _reserved: 0,
    }
}

impl Node for PlantNode {
    type Output = Result<PlantOutput, ModelError>;
    const CLOCK: bool = true;

    /// The plant is the clock: its first state at once, each next one when the newest
    /// has been answered (in lockstep the answer carries the state's time stamp).
    fn lockstep_due(&self) -> Option<u64> {
        match self.last_emitted {
            None => Some(self.first_step),
            Some((k, _)) => self.answered().then_some(k + 1),
        }
    }

    fn step(&mut self, tick: &Tick) -> Self::Output {
        let input = self.watchdog.actuate(tick.t, tick.period);
        if let Some(dt) = tick.since_last {
            self.vessel.advance(input, dt, self.integration_step)?;
        }
        self.last_emitted = Some((tick.sequence, tick.t));
        let header = Header::new(tick.sequence, tick.t);
        let sensed = self.sense(tick.t);
        let truth = state_sample(&sensed, header, self.flags(tick.t));
        let mut out = match &mut self.instruments {
            None => PlantOutput {
                state: truth,
                ..Default::default()
            },
            Some(instruments) => instruments.read(&sensed, truth),
        };
        if !self.environment.config().is_calm() {
            out.environment = Some(self.environment_truth(header));
        }
        Ok(out)
    }
}

impl Instruments {
    /// The sensors' readings of the boat at `truth`'s time, and the estimate from them.
    fn read(&mut self, sensed: &PlantState, truth: VesselState) -> PlantOutput {
        let t = truth.header.mission_time_s;
        let readings = self.sensors.read(t, sensed);
        let mut out = PlantOutput {
            state: truth,
            truth: Some(truth),
            ..Default::default()
        };
        for fix in &readings.gnss {
            out.gnss.push(gnss_sample(fix, Header::new(self.fixes, t)));
            self.fixes += 1;
        }
        for h in &readings.heading {
            out.heading
                .push(heading_sample(h, Header::new(self.headings, t)));
            self.headings += 1;
        }
        if let Some(estimation) = &mut self.estimation {
            for fix in &out.gnss {
                // Simulated samples are valid by construction; a refusal is counted.
                let _ = estimation.offer_gnss(fix);
            }
            for h in &out.heading {
                let _ = estimation.offer_heading(h);
            }
            let (w, d) = (truth.shaft_speed, truth.rudder_angle);
            if let Some(estimate) = estimation.estimate(truth.header, w, d, truth.flags) {
                out.state = estimate;
            }
        }
        out
    }
}
