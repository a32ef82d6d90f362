//! The in-process driver: the reference, controller and plant nodes of the process set,
//! stepped in lockstep order in one process with no IPC, deterministically. The same
//! nodes, the same guarded controller cycle and the same watchdog the processes run;
//! only the ports are missing.

use controller_proc::{ControllerNode, Guarded};
use mnl_tlc::{ControllerConfig, MnlTlc};
use observer::ObserverModel;
use plant_proc::node::Instruments;
use plant_proc::watchdog::WatchdogConfig;
use plant_proc::PlantNode;
use reference_proc::ReferenceNode;
use runtime::driver::{Node, Tick};
use runtime::estimation::Estimation;
use runtime::MissionConfig;
use services::{state_flags, EnvironmentTruth, VesselState};
use trajectory::{Trajectory, TrajectoryConfig};
use vessel_model::environment::EnvironmentConfig;
use vessel_model::model::ned_to_body;
use vessel_model::sensors::{SensorProfile, Sensors};
use vessel_model::{PlantState, VesselParams};

use crate::metrics::{Metrics, MetricsSoFar};
use crate::trace::TraceRow;

/// One simulation run.
#[derive(Debug, Clone)]
pub struct SimConfig {
    pub scenario: String,
    pub trajectory: TrajectoryConfig,
    pub controller: ControllerConfig,
    /// The simulated vessel: may differ from the controller's model (mismatch runs).
    pub vessel: VesselParams,
    /// Current, wind and waves on the simulated vessel (the controller knows none of it).
    pub environment: EnvironmentConfig,
    /// Sensors and the observer between plant and controller (docs/observer.md); None:
    /// the controller reads the exact state (the paper's Assumption 3).
    pub sensors: Option<SensorProfile>,
    pub sensor_seed: u64,
    /// Simulated time, s.
    pub duration: f64,
    /// Largest RK4 step of the plant, s; the plant sub-steps each controller period.
    pub plant_step: f64,
    /// The controller's staleness bound and the plant's watchdog, as in the processes.
    pub stale_after: f64,
    /// How long the controller coasts a lost reference (never lost in process).
    pub reference_coast: f64,
    pub watchdog: WatchdogConfig,
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Config(#[from] runtime::ConfigError),
    #[error(transparent)]
    Mission(#[from] runtime::mission::MissionError),
    #[error(transparent)]
    Reference(#[from] trajectory::ReferenceError),
    #[error(transparent)]
    Controller(#[from] mnl_tlc::ConfigError),
    #[error("vessel: {0}")]
    Model(vessel_model::ModelError),
    #[error("duration must be a positive number of seconds, got {0}")]
    BadDuration(f64),
    #[error("{steps} controller steps is more than the {MAX_STEPS} one run keeps")]
    TooLong { steps: f64 },
    #[error("at t = {t:.2} s the controller went to degraded mode: {why}")]
    Degraded { t: f64, why: String },
}

// By hand, not `#[from]`: the message already holds the cause, and as a source it would
// be printed twice in an error chain.
impl From<vessel_model::ModelError> for SimError {
    fn from(e: vessel_model::ModelError) -> Self {
        Self::Model(e)
    }
}

/// One run keeps a trace row per step in memory: 1e8 rows (about 28 h at 1 kHz, 11 d at
/// 100 Hz) is a few tens of GB, the most a run may ask for.
pub const MAX_STEPS: u64 = 100_000_000;

impl SimConfig {
    /// The simulation of a mission: the configurations the processes resolve from it.
    pub fn from_mission(mission: &MissionConfig) -> Result<Self, SimError> {
        Ok(Self {
            scenario: mission.name.clone(),
            trajectory: mission.trajectory_config()?,
            controller: mission.controller_config()?,
            vessel: mission.vessel_params()?,
            environment: mission.environment_config()?,
            sensors: mission.sensor_profile(),
            sensor_seed: mission.plant.sensor_seed,
            duration: mission.steps() as f64 * mission.controller_step(),
            plant_step: mission.plant.integration_step,
            stale_after: mission.stale_after(),
            reference_coast: mission.reference_coast(),
            watchdog: WatchdogConfig::of(mission),
        })
    }

    /// A run of the built-in mission's set-up with these parts (tests and benchmarks).
    pub fn with(
        scenario: &str,
        trajectory: TrajectoryConfig,
        controller: ControllerConfig,
        vessel: VesselParams,
        duration: f64,
    ) -> Self {
        let mission = MissionConfig::builtin_default();
        Self {
            scenario: scenario.to_owned(),
            trajectory,
            controller,
            vessel,
            environment: EnvironmentConfig::default(),
            sensors: None,
            sensor_seed: 0,
            duration,
            plant_step: mission.plant.integration_step,
            stale_after: mission.stale_after(),
            reference_coast: mission.reference_coast(),
            watchdog: WatchdogConfig::of(&mission),
        }
    }
}

/// The three nodes of the set, wired in process.
struct InProcess {
    reference: ReferenceNode,
    controller: ControllerNode,
    plant: PlantNode,
}

/// The simulated sensors and the observer on them, as the plant process builds them.
fn instruments(config: &SimConfig, profile: &SensorProfile, start: &PlantState) -> Instruments {
    let m = &config.controller.model;
    let model = ObserverModel {
        rigid_body: m.rigid_body,
        damping: m.damping,
        propeller_rudder: m.propeller_rudder,
    };
    let s = start;
    let known = ([s.x, s.y, s.psi, s.u, s.v, s.r], 0.0);
    let estimation = Estimation::new(model, profile.clone(), Some(known));
    Instruments::new(
        Sensors::new(profile.clone(), config.sensor_seed),
        Some(estimation),
    )
}

/// A row with the water and air the boat was in (calm water: none).
pub fn with_environment(row: TraceRow, environment: Option<EnvironmentTruth>) -> TraceRow {
    let e = environment.unwrap_or_default();
    TraceRow {
        env_x: e.force_x,
        env_y: e.force_y,
        env_n: e.moment_n,
        true_current_north: e.current_north,
        true_current_east: e.current_east,
        ..row
    }
}

/// A row of the run with sensors: the true boat's pose, velocities and errors, and the
/// estimate's own error.
pub fn with_truth(row: TraceRow, truth: &VesselState, seen: &VesselState) -> TraceRow {
    let e = ned_to_body(row.psi_nom, [truth.x - row.x_nom, truth.y - row.y_nom]);
    let wrap = mnl_tlc::rotational_kinematics::wrap_angle;
    TraceRow {
        x: truth.x,
        y: truth.y,
        psi: truth.psi,
        u: truth.u,
        v: truth.v,
        r: truth.r,
        e_xb: e[0],
        e_yb: e[1],
        e_psi: wrap(truth.psi - row.psi_com),
        e_psi_nom: wrap(truth.psi - row.psi_nom),
        est_err_x: seen.x - truth.x,
        est_err_y: seen.y - truth.y,
        est_err_psi: wrap(seen.psi - truth.psi),
        est_err_u: seen.u - truth.u,
        est_err_v: seen.v - truth.v,
        est_err_r: seen.r - truth.r,
        dead_reckoning: seen.flags & state_flags::DEAD_RECKONING != 0,
        ..row
    }
}

impl InProcess {
    fn new(config: &SimConfig) -> Result<Self, SimError> {
        let trajectory = Trajectory::new(&config.trajectory)?;
        let start = trajectory.at(0.0);
        let at_rest = PlantState::at_rest(start.position, start.course);
        let mut plant = PlantNode::new(
            config.vessel,
            config.environment,
            at_rest,
            config.watchdog,
            config.plant_step,
        )?;
        if let Some(profile) = &config.sensors {
            plant = plant.with_instruments(instruments(config, profile, &at_rest));
        }
        let controller = MnlTlc::new(config.controller)?;
        Ok(Self {
            reference: ReferenceNode::new(trajectory),
            controller: ControllerNode::new(controller, config.stale_after)
                .with_reference_coast(config.reference_coast),
            plant,
        })
    }

    /// One step in lockstep order: the plant's state k, the reference k, command k.
    fn step(&mut self, tick: &Tick) -> Result<TraceRow, SimError> {
        let plant = self.plant.step(tick)?;
        let state = plant.state;
        self.reference.offer_state(&state);
        let reference = self.reference.step(tick);
        let rejected = self.controller.offer_state(&state).err();
        // A reference the trajectory made is always valid; a state can fail the
        // contract's bounds only if the boat diverged.
        let _ = self.controller.offer_reference(&reference);
        match self.controller.step(tick) {
            Guarded::Tracking(out) => {
                // Every command answers the state just published: never refused.
                let _ = self.plant.offer_command(&out.command);
                let row = with_environment(TraceRow::from(&out.telemetry), plant.environment);
                Ok(match plant.truth {
                    Some(truth) => with_truth(row, &truth, &state),
                    None => row,
                })
            }
            Guarded::Degraded(_) => Err(SimError::Degraded {
                t: tick.t,
                why: rejected.map_or("stale inputs".to_owned(), |e| e.to_string()),
            }),
        }
    }
}

/// Runs the closed loop for `config.duration` and returns one row per controller step.
/// `progress` is called now and then with the fraction done.
pub fn simulate(config: &SimConfig, progress: impl FnMut(f64)) -> Result<Vec<TraceRow>, SimError> {
    let steps = step_count(config)?;
    let mut rows = Vec::with_capacity(steps as usize + 1);
    ask_for_huge_pages(&rows);
    run_steps(config, steps, progress, |_, row| rows.push(row))?;
    Ok(rows)
}

/// A run reduced as it goes: the metrics of every step, and only every `keep_every`-th
/// row (and the last), for the trace and the plots.
#[derive(Debug, Clone)]
pub struct SimSummary {
    pub rows: Vec<TraceRow>,
    pub metrics: Metrics,
}

/// [`simulate`] without keeping every row: a 2000 s run's rows are 70 MB, and the
/// kernel's zeroing of their pages alone took a fifth of the run. The metrics are
/// those of [`crate::metrics::compute`] over every row, bit for bit; with sensors they
/// carry the estimation figures.
pub fn simulate_summary(
    config: &SimConfig,
    steady_window_s: f64,
    keep_every: u64,
    progress: impl FnMut(f64),
) -> Result<SimSummary, SimError> {
    let steps = step_count(config)?;
    let keep_every = keep_every.max(1);
    let last_t = steps as f64 * config.controller.step;
    let mut metrics = MetricsSoFar::new(0.0, last_t, steady_window_s);
    let mut rows = Vec::with_capacity((steps / keep_every) as usize + 2);
    run_steps(config, steps, progress, |k, row| {
        metrics.push(&row);
        if k % keep_every == 0 || k == steps {
            rows.push(row);
        }
    })?;
    let mut summary = metrics.metrics(&config.scenario);
    if config.sensors.is_some() {
        summary.estimation = Some(metrics.estimation());
    }
    Ok(SimSummary {
        rows,
        metrics: summary,
    })
}

/// The number of controller steps a run takes, or why it cannot be run.
fn step_count(config: &SimConfig) -> Result<u64, SimError> {
    if !(config.duration.is_finite() && config.duration > 0.0) {
        return Err(SimError::BadDuration(config.duration));
    }
    let steps = (config.duration / config.controller.step).round();
    if steps > MAX_STEPS as f64 {
        return Err(SimError::TooLong { steps });
    }
    Ok(steps as u64)
}

/// Steps 0..=steps of the closed loop, each step's row handed to `on_row`.
fn run_steps(
    config: &SimConfig,
    steps: u64,
    mut progress: impl FnMut(f64),
    mut on_row: impl FnMut(u64, TraceRow),
) -> Result<(), SimError> {
    let dt = config.controller.step;
    let mut set = InProcess::new(config)?;
    for k in 0..=steps {
        // Mission time from the step index, not by accumulation: lockstep does the same.
        let tick = Tick {
            k,
            t: k as f64 * dt,
            period: dt,
            since_last: (k > 0).then_some(dt),
            sequence: k,
        };
        on_row(k, set.step(&tick)?);
        if k % 2000 == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    progress(1.0);
    Ok(())
}

/// A long run's trace is tens of MB, each page touched once, and its page faults were
/// a tenth of a calm run's time: huge pages, where the kernel gives them on request
/// (transparent huge pages in `madvise` mode), take one fault per 2 MB, not per 4 KB.
fn ask_for_huge_pages<T>(rows: &Vec<T>) {
    const HUGE: usize = 2 << 20;
    let start = rows.as_ptr() as usize;
    let end = start + rows.capacity() * std::mem::size_of::<T>();
    let aligned = start.next_multiple_of(HUGE);
    let length = end.saturating_sub(aligned) / HUGE * HUGE;
    if length > 0 {
        // SAFETY: advice on whole pages inside our own allocation; it never changes
        // their contents, and a refusal (no THP) leaves them as they were.
        unsafe { libc::madvise(aligned as *mut libc::c_void, length, libc::MADV_HUGEPAGE) };
    }
}
