//! The mission file: what a launch runs. Every process reads the same file and takes
//! its own section; the launcher reads the rest. User-facing units: SI, angles in
//! degrees where labelled `_deg`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use services::ProcessId;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum MissionError {
    #[error("cannot read mission file {path}: {reason}")]
    Read {
        path: PathBuf,
        /// Not a `source`: the message carries it, once.
        reason: std::io::Error,
    },
    #[error("mission file {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("mission file {path}: `{field}` {problem}")]
    Invalid {
        path: PathBuf,
        field: &'static str,
        problem: String,
    },
}

/// How the processes keep time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The plant is the clock: state k, then reference and command k, then step.
    /// Deterministic, as fast as IPC allows: tests and batch runs.
    #[default]
    Lockstep,
    /// Every process on its own schedule against the mission clock: the vessel.
    Realtime,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    #[default]
    Circle,
    Sine,
    Line,
    Path,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSection {
    #[serde(default)]
    pub scenario: Scenario,
    /// Path file (the `[path]` TOML) for `scenario = "path"`, relative to the mission file.
    pub path_file: Option<PathBuf>,
    /// C2 speed ramp from rest, s; 0 is full speed from t = 0; none: what the trajectory
    /// (or the path file) says.
    pub ramp_duration: Option<f64>,
    /// Cruise speed along the path, m/s; none: the scenario's (the paper's 0.13 m/s) or
    /// the path file's.
    pub speed: Option<f64>,
    /// Radius of the circle, m (`scenario = "circle"` only); none: the paper's 11 m.
    pub radius: Option<f64>,
    /// Publication rate in realtime mode, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
}

/// How the realtime controller times its cycles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Schedule {
    /// Released at each plant tick: sleep until just before the state is due, spin a
    /// bounded window for it, block on its wake-up event if it is later, compute, publish.
    #[default]
    TimeTriggered,
    /// Released `phase` of a period after each plant tick (plain absolute sleep); uses
    /// the newest state, whatever its age.
    Periodic,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// Controller TOML (the library's `ControllerConfig`), relative to the mission file;
    /// none: Table I.
    pub config_file: Option<PathBuf>,
    /// Control rate, Hz; sets the controller step to 1 / rate.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    #[serde(default)]
    pub open_loop: bool,
    #[serde(default = "yes")]
    pub lateral_force: bool,
    /// Type-II kinematics loops (docs/controller.md C21), over the controller file's.
    #[serde(default)]
    pub type2: bool,
    /// Realtime: how each cycle gets its state (see [`Schedule`]).
    #[serde(default)]
    pub schedule: Schedule,
    /// Time-triggered: the longest lead (wall us) by which a cycle wakes before the
    /// plant's tick; the lead itself follows the measured wake-up lateness (its 75th
    /// percentile over the last 64 cycles, plus 5 us).
    #[serde(default = "default_max_lead")]
    pub max_wake_lead_us: f64,
    /// Time-triggered: how long (wall us) past the tick to spin for a late state before
    /// blocking on the plant's wake-up event.
    #[serde(default = "default_spin_past_due")]
    pub spin_past_due_us: f64,
    /// Periodic: release of each cycle after the plant's tick, as a fraction of the period.
    #[serde(default = "default_phase")]
    pub phase: f64,
    /// Inputs older than this (s of mission time) put the controller in degraded mode;
    /// none: 3 controller periods.
    pub stale_after: Option<f64>,
    /// A reference lost for up to this long (s of mission time) is coasted on its
    /// constant turn and tracking goes on (docs/controller.md C26); 0: degrade at once.
    /// None: 20 s, or 4 s of wall time where the time scale makes that longer.
    pub reference_coast: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Vessel parameter TOML (the library's `VesselParams`), relative to the mission file;
    /// none: CyberShip II with the options below.
    pub params_file: Option<PathBuf>,
    /// Damping set of the simulated vessel, "A" or "B" (`docs/model.md`).
    #[serde(default)]
    pub damping: vessel_model::DampingSet,
    #[serde(default = "one")]
    pub iz_scale: f64,
    /// CG position x_g of the simulated vessel, m (the paper: 0; measured: 0.046); none:
    /// the parameter set's.
    pub x_g: Option<f64>,
    #[serde(default)]
    pub quadratic_rudder: bool,
    /// What the controller reads (docs/observer.md): "truth" (the exact state, the
    /// default), or the sensors of a profile ("lab", "rtk", "gnss") through the observer.
    /// In-process (`vessel sim`) for now.
    #[serde(default)]
    pub sensors: vessel_model::sensors::SensorSet,
    #[serde(default)]
    pub sensor_seed: u64,
    /// No GNSS fix in these [from, to] windows, s of mission time.
    #[serde(default)]
    pub gnss_dropouts: Vec<[f64; 2]>,
    /// Hardware in the loop: the simulated boat sends its sensors as NMEA 0183 and
    /// obeys MAVLink like an autopilot board, to the `[bridge]` (docs/bridge.md).
    #[serde(default)]
    pub hil: bool,
    /// Largest RK4 step, s.
    #[serde(default = "default_step")]
    pub integration_step: f64,
    /// State publication rate in realtime mode, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Watchdog: longest command silence before failsafe, s of mission time; none: 3
    /// controller periods.
    pub watchdog_timeout: Option<f64>,
    /// Failsafe: rate at which the shaft is brought to rest, rad/s per s.
    #[serde(default = "default_ramp")]
    pub failsafe_shaft_ramp: f64,
    /// Realtime: after publishing a state, spin this long (wall us) for the answering
    /// command before blocking on the controller's wake-up (sensor-to-actuator figure).
    #[serde(default = "default_answer_spin")]
    pub answer_spin_us: f64,
    /// Realtime: the plant first waits this long (wall us) for the answer before it
    /// calls the controller's wake-up: a spinning controller, the usual case, answers
    /// sooner and the call (a system call) stays off the sensor-to-actuator path; a
    /// blocked one is woken this much later. 0 = call it with every state.
    #[serde(default = "default_wake_controller_after")]
    pub wake_controller_after_us: f64,
    /// Realtime: the longest lead (wall us) by which the plant wakes before each tick to
    /// spin to it, so states go out on the tick despite the wake-up lateness; the lead
    /// follows the measured lateness as the controller's does; 0 = plain absolute sleep.
    #[serde(default = "default_max_lead")]
    pub max_tick_lead_us: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSection {
    /// Restarts allowed per process before the mission is declared failed.
    #[serde(default = "default_restarts")]
    pub max_restarts: u32,
    /// First restart delay, s; doubles per restart up to `backoff_max`.
    #[serde(default = "default_backoff")]
    pub backoff_initial: f64,
    #[serde(default = "default_backoff_max")]
    pub backoff_max: f64,
    /// Realtime: a process whose output has been silent this long (wall s) is taken as
    /// hung and restarted, like systemd's `WatchdogSec=`.
    #[serde(default = "default_hang")]
    pub hang_timeout: f64,
}

/// Scheduling requests of one process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessScheduling {
    /// SCHED_FIFO priority, 1-99.
    pub fifo_priority: Option<u8>,
    /// CPUs to pin the process to.
    pub cpus: Option<Vec<usize>>,
    #[serde(default)]
    pub mlockall: bool,
}

impl ProcessScheduling {
    pub fn to_rt_args(&self) -> crate::rt::RtArgs {
        crate::rt::RtArgs {
            fifo: self.fifo_priority,
            cpus: self.cpus.clone().map(crate::rt::CpuList),
            mlockall: self.mlockall,
        }
    }
}

/// `[scheduling]`: one table per process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchedulingSection {
    #[serde(default)]
    pub reference: ProcessScheduling,
    #[serde(default)]
    pub controller: ProcessScheduling,
    #[serde(default)]
    pub plant: ProcessScheduling,
}

impl SchedulingSection {
    /// The table of `process`.
    pub fn of(&self, process: ProcessId) -> &ProcessScheduling {
        match process {
            ProcessId::Reference => &self.reference,
            ProcessId::Controller => &self.controller,
            ProcessId::Plant => &self.plant,
        }
    }
}

/// A section as an empty table gives it: every field at its serde default, so that
/// an absent section and an empty one are the same mission.
fn empty_section<T: serde::de::DeserializeOwned>() -> T {
    // Fails only if a field of the section lost its default, which the tests would show.
    toml::from_str("").expect("every field of a mission section has a default")
}

impl Default for ReferenceSection {
    fn default() -> Self {
        empty_section()
    }
}

impl Default for ControllerSection {
    fn default() -> Self {
        empty_section()
    }
}

impl Default for PlantSection {
    fn default() -> Self {
        empty_section()
    }
}

/// A whole mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    pub name: String,
    /// Service namespace; two sets on one machine need two namespaces.
    #[serde(default = "default_namespace")]
    pub namespace: String,
    #[serde(default)]
    pub mode: Mode,
    /// Mission length, s of mission time.
    pub duration: f64,
    /// Realtime: mission seconds per wall second (1 on the vessel).
    #[serde(default = "one")]
    pub time_scale: f64,
    /// MCAP recording, relative to the working directory; none: out/<name>/run.mcap.
    pub record: Option<PathBuf>,
    /// Every field of these three has a default: an absent section is an empty one.
    #[serde(default)]
    pub reference: ReferenceSection,
    #[serde(default)]
    pub controller: ControllerSection,
    #[serde(default)]
    pub plant: PlantSection,
    /// Current, wind and waves on the simulated vessel; calm water when absent.
    #[serde(default)]
    pub environment: EnvironmentSection,
    #[serde(default)]
    pub supervisor: SupervisorSection,
    /// Realtime scheduling of each process (`[scheduling.controller]`, ...); a process's
    /// own `--fifo`, `--cpus`, `--mlockall` override it.
    #[serde(default)]
    pub scheduling: SchedulingSection,
    /// The boat's sensors and autopilot board (docs/bridge.md): `bridge-proc` takes the
    /// plant's place, or (with `[plant] hil = true`) talks to the simulated one.
    pub bridge: Option<crate::mission_bridge::BridgeSection>,
    /// The shore link over Zenoh (docs/shore.md): `shore-link` runs beside the set.
    pub zenoh: Option<crate::mission_zenoh::ZenohSection>,
    /// Folder of the mission file, for relative paths; not part of the file.
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Where the mission came from, for error messages; not part of the file.
    #[serde(skip)]
    pub source: PathBuf,
}

/// The water, the air and the sea the simulated vessel is in (docs/model.md M9-M12): a
/// named sea state, each option below replacing one of its numbers. Model scale, SI,
/// directions in degrees from north. The controller is told none of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    /// calm (the default), moderate or rough, Froude-scaled from full scale.
    #[serde(default)]
    pub sea_state: vessel_model::environment::SeaState,
    /// Seed of the gusts, the wave phases and the current's wandering.
    #[serde(default)]
    pub seed: u64,
    /// Mean current speed, m/s.
    pub current_speed: Option<f64>,
    /// Direction the current flows towards, deg.
    pub current_towards_deg: Option<f64>,
    /// Gauss-Markov wandering of the current: speed sd (m/s), direction sd (deg), time
    /// constant (s); zero sds: a constant current.
    pub current_speed_sigma: Option<f64>,
    pub current_direction_sigma_deg: Option<f64>,
    pub current_time_constant: Option<f64>,
    /// Mean wind speed, m/s, and the direction it blows from, deg.
    pub wind_speed: Option<f64>,
    pub wind_from_deg: Option<f64>,
    /// Harris-spectrum gusts on the mean wind.
    pub gusts: Option<bool>,
    /// Significant wave height H_s, m, peak period T_p, s, and the direction the waves
    /// come from, deg.
    pub wave_height: Option<f64>,
    pub wave_period: Option<f64>,
    pub waves_from_deg: Option<f64>,
}

/// The overrides every process and the launcher take on the command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub namespace: Option<String>,
    pub mode: Option<Mode>,
    pub time_scale: Option<f64>,
    pub duration: Option<f64>,
}

impl Overrides {
    pub fn apply(&self, mission: &mut MissionConfig) {
        if let Some(ns) = &self.namespace {
            mission.namespace = ns.clone();
        }
        if let Some(mode) = self.mode {
            mission.mode = mode;
        }
        if let Some(scale) = self.time_scale {
            mission.time_scale = scale;
        }
        if let Some(duration) = self.duration {
            mission.duration = duration;
        }
    }
}

fn default_rate() -> f64 {
    100.0
}
fn default_phase() -> f64 {
    0.25
}
fn default_max_lead() -> f64 {
    200.0
}
fn default_spin_past_due() -> f64 {
    50.0
}
fn default_answer_spin() -> f64 {
    50.0
}
fn default_wake_controller_after() -> f64 {
    20.0
}
fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn default_step() -> f64 {
    0.01
}
fn default_restarts() -> u32 {
    5
}
fn default_backoff() -> f64 {
    0.1
}
fn default_backoff_max() -> f64 {
    2.0
}
fn default_ramp() -> f64 {
    4.0
}
fn default_hang() -> f64 {
    1.0
}
fn default_namespace() -> String {
    services::service_names::DEFAULT_NAMESPACE.into()
}

impl Default for SupervisorSection {
    fn default() -> Self {
        Self {
            max_restarts: default_restarts(),
            backoff_initial: default_backoff(),
            backoff_max: default_backoff_max(),
            hang_timeout: default_hang(),
        }
    }
}

/// Floor of the default watchdog and staleness timeouts, s of wall time.
pub const MIN_TIMEOUT_WALL_S: f64 = 0.02;

/// The mission `vessel launch` runs with no argument: the paper's circle for 300 s in
/// lockstep, which finishes in seconds and shows the start-up and the first lap.
pub const DEFAULT_MISSION: &str = r#"
name = "default-circle"
mode = "lockstep"
duration = 300.0

[reference]
scenario = "circle"

[controller]
rate_hz = 100.0

[plant]
damping = "B"
"#;

/// A mission enum from its name on the command line, through the same serde
/// definition the mission file uses (so both accept and refuse the same words).
pub fn parse_enum<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    use serde::de::value::{Error, StrDeserializer};
    T::deserialize(StrDeserializer::<Error>::new(text)).map_err(|e| e.to_string())
}

/// A TOML error on one line: what is wrong and where ("... at line 3, column 7").
pub fn one_line(e: &toml::de::Error) -> String {
    let text = e.to_string();
    let location = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("TOML parse error "))
        .unwrap_or("");
    let message: Vec<&str> = e
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    format!("{} {location}", message.join("; "))
        .trim()
        .to_owned()
}

impl MissionConfig {
    pub fn builtin_default() -> Self {
        Self::parse(DEFAULT_MISSION, Path::new("<built-in default mission>"))
            .expect("the built-in mission is valid")
    }

    pub fn load(path: &Path) -> Result<Self, MissionError> {
        let text = std::fs::read_to_string(path).map_err(|reason| MissionError::Read {
            path: path.to_owned(),
            reason,
        })?;
        let mut mission = Self::parse(&text, path)?;
        mission.base_dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(mission)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, MissionError> {
        let mut mission: Self = toml::from_str(text).map_err(|e| MissionError::Parse {
            path: path.to_owned(),
            message: one_line(&e),
        })?;
        mission.source = path.to_owned();
        mission.validate(path)?;
        Ok(mission)
    }

    /// The mission file, or the built-in default mission when there is none.
    pub fn open(file: Option<&Path>) -> Result<Self, MissionError> {
        match file {
            Some(path) => Self::load(path),
            None => Ok(Self::builtin_default()),
        }
    }

    /// The mission with `edit` (command-line overrides) applied, checked again as a
    /// whole: the one way an option changes a mission.
    pub fn edited(mut self, edit: impl FnOnce(&mut Self)) -> Result<Self, MissionError> {
        edit(&mut self);
        let source = format!("{} with command-line options", self.source.display());
        self.validate(Path::new(&source))?;
        Ok(self)
    }

    /// A path from the mission file, resolved against the file's folder.
    pub fn resolve(&self, relative: &Path) -> PathBuf {
        if relative.is_absolute() {
            relative.to_owned()
        } else {
            self.base_dir.join(relative)
        }
    }

    /// The recording's path.
    pub fn record_path(&self) -> PathBuf {
        self.record
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&self.name).join("run.mcap"))
    }

    /// Controller period, s.
    /// A wall-time spin or lead option, us, as ns, capped at a quarter of the
    /// controller's wall period so that waiting never eats the cycle.
    pub fn wall_budget_ns(&self, us: f64) -> u64 {
        let quarter_ns = 0.25e9 / self.controller.rate_hz / self.time_scale;
        (us * 1e3).min(quarter_ns).max(0.0) as u64
    }

    pub fn controller_step(&self) -> f64 {
        1.0 / self.controller.rate_hz
    }

    /// The plant watchdog's timeout, s of mission time: 3 controller periods, but never
    /// less than [`MIN_TIMEOUT_WALL_S`] of wall time, so that scheduling jitter on a
    /// loaded machine, magnified by a time scale, does not pass for a lost controller.
    pub fn watchdog_timeout(&self) -> f64 {
        self.plant
            .watchdog_timeout
            .unwrap_or((3.0 * self.controller_step()).max(MIN_TIMEOUT_WALL_S * self.time_scale))
    }

    /// Age beyond which the controller's inputs are stale, s of mission time; the same
    /// default as the watchdog's.
    pub fn stale_after(&self) -> f64 {
        self.controller
            .stale_after
            .unwrap_or((3.0 * self.controller_step()).max(MIN_TIMEOUT_WALL_S * self.time_scale))
    }

    /// How long a lost reference is coasted, s of mission time: long enough to ride out
    /// a reference process's restart (about 2 s of wall time).
    pub fn reference_coast(&self) -> f64 {
        self.controller
            .reference_coast
            .unwrap_or((20.0f64).max(4.0 * self.time_scale))
    }

    /// Number of controller steps in the mission (lockstep: the plant's step count).
    pub fn steps(&self) -> u64 {
        (self.duration / self.controller_step()).round() as u64
    }

    fn validate(&self, path: &Path) -> Result<(), MissionError> {
        self.check_timing()
            .and_then(|_| self.check_schedule())
            .and_then(|_| self.check_reference_and_plant())
            .and_then(|_| {
                self.environment_config()
                    .map(|_| ())
                    .map_err(|e| ("environment", e.to_string()))
            })
            .and_then(|_| self.check_scheduling())
            .and_then(|_| self.check_supervisor())
            .and_then(|_| self.check_bridge())
            .and_then(|_| self.zenoh.as_ref().map_or(Ok(()), |z| z.check()))
            .map_err(|(field, problem)| MissionError::Invalid {
                path: path.to_owned(),
                field,
                problem,
            })
    }

    /// The bridge's table, and the hardware-in-the-loop plant that needs one.
    fn check_bridge(&self) -> Checked {
        if let Some(bridge) = &self.bridge {
            bridge.check()?;
            if self.mode == Mode::Lockstep {
                return Err((
                    "bridge",
                    "needs mode = \"realtime\": real sensors keep their own time".into(),
                ));
            }
        }
        if self.plant.hil {
            match &self.bridge {
                None => return Err(("plant.hil", "needs a [bridge] table to talk to".into())),
                Some(b) if b.nmea_udp().is_none() || b.mavlink.is_none() => {
                    return Err((
                        "plant.hil",
                        "needs bridge.nmea_udp and bridge.mavlink (UDP) to talk over".into(),
                    ))
                }
                Some(_) if self.plant.sensors == vessel_model::sensors::SensorSet::Truth => {
                    return Err((
                        "plant.sensors",
                        "must name a sensor profile in hardware-in-the-loop (the NMEA it sends)"
                            .into(),
                    ))
                }
                Some(_) if self.time_scale != 1.0 => {
                    return Err((
                        "time_scale",
                        "must be 1 in hardware-in-the-loop: NMEA carries UTC".into(),
                    ))
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Name, namespace, duration, time scale and rates.
    fn check_timing(&self) -> Checked {
        if self.name.is_empty() || self.name.contains(['/', '\\']) {
            return Err(("name", "must be a non-empty file name".into()));
        }
        services::ServiceNames::new(&self.namespace).map_err(|e| ("namespace", e.to_string()))?;
        positive("duration", self.duration)?;
        positive("time_scale", self.time_scale)?;
        // The samples carry mission time up to MAX_MISSION_TIME_S (about 31 years).
        at_most("duration", self.duration, services::MAX_MISSION_TIME_S, "s")?;
        // Beyond this a 100 Hz period is 10 us of wall time: no machine keeps it.
        at_most("time_scale", self.time_scale, MAX_TIME_SCALE, "x")?;
        for (field, rate) in [
            ("reference.rate_hz", self.reference.rate_hz),
            ("controller.rate_hz", self.controller.rate_hz),
            ("plant.rate_hz", self.plant.rate_hz),
        ] {
            positive(field, rate)?;
            within(field, rate, MIN_RATE_HZ, MAX_RATE_HZ, "Hz")?;
        }
        positive("plant.integration_step", self.plant.integration_step)?;
        // Below a microsecond the RK4 sub-steps of one 10 kHz tick alone number in the
        // hundreds, and a typo of 1e-30 would never finish a step.
        within(
            "plant.integration_step",
            self.plant.integration_step,
            MIN_INTEGRATION_STEP_S,
            1.0,
            "s",
        )?;
        Ok(())
    }

    /// The realtime schedule's options, and the plant ticks it releases cycles on.
    fn check_schedule(&self) -> Checked {
        if !(0.0..1.0).contains(&self.controller.phase) {
            return Err(("controller.phase", "must be in [0, 1)".into()));
        }
        let c = &self.controller;
        for (field, v) in [
            ("controller.max_wake_lead_us", c.max_wake_lead_us),
            ("controller.spin_past_due_us", c.spin_past_due_us),
            ("plant.answer_spin_us", self.plant.answer_spin_us),
            (
                "plant.wake_controller_after_us",
                self.plant.wake_controller_after_us,
            ),
            ("plant.max_tick_lead_us", self.plant.max_tick_lead_us),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((field, format!("must be >= 0 us, got {v}")));
            }
        }
        let ticks_per_cycle = self.plant.rate_hz / c.rate_hz;
        let whole = ticks_per_cycle.round() >= 1.0
            && (ticks_per_cycle - ticks_per_cycle.round()).abs() <= 1e-9;
        if self.mode == Mode::Realtime && c.schedule == Schedule::TimeTriggered && !whole {
            return Err((
                "controller.schedule",
                format!(
                    "\"time-triggered\" releases the controller on plant ticks, so \
                     plant.rate_hz must be a whole multiple of controller.rate_hz \
                     (got {} and {}); use schedule = \"periodic\" otherwise",
                    self.plant.rate_hz, c.rate_hz
                ),
            ));
        }
        if let Some(t) = c.stale_after {
            positive("controller.stale_after", t)?;
        }
        if let Some(t) = c.reference_coast {
            within("controller.reference_coast", t, 0.0, 3600.0, "s")?;
        }
        Ok(())
    }

    fn check_reference_and_plant(&self) -> Checked {
        let (r, p) = (&self.reference, &self.plant);
        if r.ramp_duration
            .is_some_and(|r| !(r.is_finite() && r >= 0.0))
        {
            return Err(("reference.ramp_duration", "must be >= 0 s".into()));
        }
        if r.speed.is_some_and(|u| !(u.is_finite() && u > 0.0)) {
            return Err(("reference.speed", "must be > 0 m/s".into()));
        }
        if r.radius
            .is_some_and(|radius| !(radius.is_finite() && radius > 0.0))
        {
            return Err(("reference.radius", "must be > 0 m".into()));
        }
        if r.radius.is_some() && r.scenario != Scenario::Circle {
            return Err((
                "reference.radius",
                "sizes the circle only (scenario = \"circle\")".into(),
            ));
        }
        if r.scenario == Scenario::Path && r.path_file.is_none() {
            return Err((
                "reference.path_file",
                "is required for scenario = \"path\"".into(),
            ));
        }
        positive("plant.iz_scale", p.iz_scale)?;
        if p.x_g.is_some_and(|x| !x.is_finite()) {
            return Err(("plant.x_g", "must be finite".into()));
        }
        positive("plant.failsafe_shaft_ramp", p.failsafe_shaft_ramp)?;
        if p.gnss_dropouts
            .iter()
            .any(|w| !(w[0].is_finite() && w[1] >= w[0]))
        {
            return Err((
                "plant.gnss_dropouts",
                "each must be [from, to] with to >= from".into(),
            ));
        }
        if let Some(t) = p.watchdog_timeout {
            positive("plant.watchdog_timeout", t)?;
        }
        Ok(())
    }

    fn check_scheduling(&self) -> Checked {
        for process in ProcessId::ALL {
            let p = self.scheduling.of(process);
            let name = match process {
                ProcessId::Reference => "scheduling.reference",
                ProcessId::Controller => "scheduling.controller",
                ProcessId::Plant => "scheduling.plant",
            };
            if p.fifo_priority.is_some_and(|f| !(1..=99).contains(&f)) {
                return Err((name, "fifo_priority must be in 1-99".into()));
            }
            let bad_cpu =
                |c: &Vec<usize>| c.is_empty() || c.iter().any(|&c| c >= libc::CPU_SETSIZE as usize);
            if p.cpus.as_ref().is_some_and(bad_cpu) {
                return Err((name, "cpus must be a non-empty list of CPU numbers".into()));
            }
        }
        Ok(())
    }

    fn check_supervisor(&self) -> Checked {
        let s = &self.supervisor;
        positive("supervisor.hang_timeout", s.hang_timeout)?;
        positive("supervisor.backoff_initial", s.backoff_initial)?;
        positive("supervisor.backoff_max", s.backoff_max)
    }
}

/// A field that failed its check, and why.
type Checked = Result<(), (&'static str, String)>;

/// Bounds of what a mission may ask for.
pub const MAX_TIME_SCALE: f64 = 1000.0;
pub const MIN_RATE_HZ: f64 = 1.0;
pub const MAX_RATE_HZ: f64 = 10_000.0;
pub const MIN_INTEGRATION_STEP_S: f64 = 1e-6;

fn at_most(field: &'static str, v: f64, max: f64, unit: &str) -> Checked {
    if v <= max {
        Ok(())
    } else {
        Err((field, format!("is {v} {unit}; the limit is {max} {unit}")))
    }
}

fn within(field: &'static str, v: f64, min: f64, max: f64, unit: &str) -> Checked {
    if (min..=max).contains(&v) {
        Ok(())
    } else {
        Err((
            field,
            format!("is {v} {unit}; it must be within [{min}, {max}] {unit}"),
        ))
    }
}

fn positive(field: &'static str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((field, format!("must be a positive number, got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_default_parses() {
        let m = MissionConfig::builtin_default();
        assert_eq!(m.mode, Mode::Lockstep);
        assert_eq!(m.steps(), 30_000);
        assert_eq!(m.namespace, "vessel");
    }

    #[test]
    fn an_absent_section_is_an_empty_one() {
        let path = Path::new("short.toml");
        let short = MissionConfig::parse("name = \"short\"\nduration = 10.0\n", path).unwrap();
        let full = MissionConfig::parse(
            "name = \"short\"\nduration = 10.0\n[reference]\n[controller]\n[plant]\n",
            path,
        )
        .unwrap();
        assert_eq!(short, full);
        assert_eq!(short.plant.rate_hz, 100.0);
        assert!(short.controller.lateral_force);
    }

    #[test]
    fn values_that_cannot_be_run_get_one_line_naming_the_limit() {
        let cases = [
            ("duration = 1e12", "", "duration", "1000000000 s"),
            (
                "duration = 10\ntime_scale = 1e4",
                "",
                "time_scale",
                "1000 x",
            ),
            (
                "duration = 10",
                "rate_hz = 20000.0",
                "plant.rate_hz",
                "10000] Hz",
            ),
            ("duration = 10", "rate_hz = 0.5", "plant.rate_hz", "[1,"),
            (
                "duration = 10",
                "integration_step = 5.0",
                "plant.integration_step",
                "1] s",
            ),
            (
                "duration = 10",
                "integration_step = 1e-300",
                "plant.integration_step",
                "[0.000001,",
            ),
        ];
        for (top, plant, field, limit) in cases {
            let text = format!(
                "name = \"x\"\nmode = \"realtime\"\n{top}\n[reference]\n[controller]\n[plant]\n{plant}\n"
            );
            let e = MissionConfig::parse(&text, Path::new("m.toml"));
            let e = e.expect_err(field).to_string();
            assert!(e.contains(field) && e.contains(limit), "{field}: {e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }

    #[test]
    fn the_reference_sizes_the_circle_and_sets_any_path_s_speed() {
        let mission = |reference: &str| {
            let text = format!(
                "name = \"x\"\nduration = 1.0\n[reference]\n{reference}\n[controller]\n[plant]\n"
            );
            MissionConfig::parse(&text, Path::new("m.toml"))
        };
        let m = mission("scenario = \"circle\"\nspeed = 0.2\nradius = 22.0").unwrap();
        let c = m.trajectory_config().unwrap();
        assert_eq!(c.speed, 0.2);
        assert!(matches!(c.shape, trajectory::Shape::Circle { radius, .. } if radius == 22.0));
        // The start ramp follows the speed: faster takes longer from rest.
        let paper = mission("scenario = \"circle\"")
            .unwrap()
            .trajectory_config()
            .unwrap();
        assert!(c.ramp_duration > paper.ramp_duration, "{c:?}");
        let sine = mission("scenario = \"sine\"\nspeed = 0.1").unwrap();
        assert_eq!(sine.trajectory_config().unwrap().speed, 0.1);
        for (bad, field) in [
            ("scenario = \"sine\"\nradius = 5.0", "reference.radius"),
            ("scenario = \"circle\"\nradius = -5.0", "reference.radius"),
            ("speed = 0.0", "reference.speed"),
        ] {
            let e = mission(bad).expect_err(bad).to_string();
            assert!(e.contains(field), "{bad}: {e}");
        }
        let fast = mission("speed = 50.0").unwrap().trajectory_config();
        assert!(fast.is_err(), "beyond the contract's speed: {fast:?}");
    }

    #[test]
    fn a_bad_environment_names_the_mission_key_the_user_wrote() {
        let cases = [
            ("wind_speed = 50.0", "`wind_speed` = 50 m/s", "wind.speed"),
            (
                "current_speed = -0.1",
                "`current_speed` must be",
                "current.speed",
            ),
            (
                "wave_height = 0.02",
                "`wave_period` must be > 0 s",
                "peak_period",
            ),
            (
                "wave_height = 0.02\nwave_period = 0.2",
                "`wave_height / wave_period` is a sea steeper",
                "waves`",
            ),
            (
                "current_speed_sigma = 0.01\ncurrent_time_constant = 0.0",
                "`current_time_constant` must be > 0 s",
                "current.time_constant",
            ),
        ];
        for (environment, expected, model_name) in cases {
            let text = format!(
                "name = \"x\"\nduration = 1.0\n[reference]\n[controller]\n[plant]\n\
                 [environment]\n{environment}\n"
            );
            let e = MissionConfig::parse(&text, Path::new("m.toml"))
                .expect_err(environment)
                .to_string();
            assert!(e.contains(expected), "{environment}: {e}");
            assert!(!e.contains(model_name), "{environment}: {e}");
        }
    }

    #[test]
    fn bad_missions_name_the_field() {
        let p = Path::new("m.toml");
        let e = MissionConfig::parse(
            "name = \"x\"\nduration = 1.0\nbogus = 3\n[reference]\n[controller]\n[plant]\n",
            p,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("bogus") && e.contains("m.toml"), "{e}");
        let e = MissionConfig::parse(
            "name = \"x\"\nduration = -1.0\n[reference]\n[controller]\n[plant]\n",
            p,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("duration"), "{e}");
        let e = MissionConfig::parse("name = \"x\"\n[reference]\n[controller]\n[plant]\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("duration"), "{e}");
        let e = MissionConfig::parse(
            "name = \"x\"\nduration = 1.0\n[reference]\nscenario = \"path\"\n[controller]\n[plant]\n",
            p,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("path_file"), "{e}");
        let e = MissionConfig::parse("name = \"x\"\nduration = [\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line"), "{e}");
        assert!(matches!(
            MissionConfig::load(Path::new("/nonexistent/mission.toml")),
            Err(MissionError::Read { .. })
        ));
    }

    #[test]
    fn scheduling_tables_parse_and_bad_ones_are_named() {
        let p = Path::new("m.toml");
        let base = "name = \"x\"\nduration = 1.0\n[reference]\n[controller]\n[plant]\n";
        let m = MissionConfig::parse(
            &format!(
                "{base}[scheduling.controller]\nfifo_priority = 80\ncpus = [1]\nmlockall = true\n"
            ),
            p,
        )
        .unwrap();
        let rt = m.scheduling.of(ProcessId::Controller).to_rt_args();
        assert_eq!(rt.fifo, Some(80));
        assert_eq!(rt.cpus.unwrap().0, vec![1]);
        assert!(rt.mlockall);
        assert_eq!(
            m.scheduling.of(ProcessId::Plant),
            &ProcessScheduling::default()
        );
        for (bad, needle) in [
            ("[scheduling.plant]\nfifo_priority = 0\n", "1-99"),
            ("[scheduling.plant]\ncpus = []\n", "non-empty"),
            ("[scheduling.plant]\npriority = 3\n", "priority"),
            ("[scheduling.boat]\n", "boat"),
        ] {
            let e = MissionConfig::parse(&format!("{base}{bad}"), p)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn schedule_options_are_checked() {
        let p = Path::new("m.toml");
        let mission = |controller: &str, plant: &str| {
            MissionConfig::parse(
                &format!(
                    "name = \"x\"\nmode = \"realtime\"\nduration = 1.0\n[reference]\n\
                     [controller]\nrate_hz = 1000.0\n{controller}\n[plant]\n{plant}\n"
                ),
                p,
            )
        };
        let m = mission("", "rate_hz = 1000.0").unwrap();
        assert_eq!(m.controller.schedule, Schedule::TimeTriggered);
        assert_eq!(
            (m.controller.max_wake_lead_us, m.controller.spin_past_due_us),
            (200.0, 50.0)
        );
        let e = mission("", "rate_hz = 1500.0").unwrap_err().to_string();
        assert!(e.contains("whole multiple"), "{e}");
        assert!(mission("schedule = \"periodic\"", "rate_hz = 1500.0").is_ok());
        assert!(mission("", "rate_hz = 2000.0").is_ok());
        let e = mission("spin_past_due_us = -1.0", "rate_hz = 1000.0")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("spin_past_due_us") && e.contains(">= 0 us"),
            "{e}"
        );
        let e = mission("schedule = \"spinning\"", "rate_hz = 1000.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected `time-triggered` or `periodic`"), "{e}");
    }
}

#[cfg(test)]
mod shipped {
    use super::*;

    #[test]
    fn every_shipped_mission_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/missions");
        let mut count = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let m = MissionConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
                if let Some(file) = &m.controller.config_file {
                    assert!(
                        m.resolve(file).exists(),
                        "{}: {}",
                        path.display(),
                        file.display()
                    );
                }
                if let Some(file) = &m.reference.path_file {
                    assert!(
                        m.resolve(file).exists(),
                        "{}: {}",
                        path.display(),
                        file.display()
                    );
                }
                count += 1;
            }
        }
        assert!(count >= 5);
    }
}
