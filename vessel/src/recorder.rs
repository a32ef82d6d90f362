//! The recorder: subscribes to every service of a set and writes the run to an MCAP file
//! (the format Foxglove and other robotics tools open). Samples are CDR, one channel per
//! service, each with a ros2msg schema naming every field; the vessel, the reference,
//! the planned path and the wake also go out in Foxglove's well-known schemas for the 3D
//! panel. Chunked, zstd-compressed and indexed (a viewer seeks without loading it all);
//! log time is when the recorder received a message (wall clock), publish time the
//! sample's own mission-time stamp. A chunk is closed every second, so a killed run
//! stays readable up to its last second.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use iceoryx2::prelude::ZeroCopySend;
use runtime::ipc::{create_node, Inlet};
use serde::Serialize;
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, EnvironmentTruth, GnssSample, Header,
    HeadingSample, PlantStatus, ReferenceSample, ServiceNames, VesselState,
};

/// A chunk closes at this size (uncompressed) or at the next flush.
const CHUNK_BYTES: u64 = 1 << 20;
/// How often the recorder drains its subscribers.
const PUMP_EVERY: Duration = Duration::from_millis(10);
/// How often the recorder closes a chunk and flushes the file.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// Topic of the one message that describes the recorded mission.
pub const MISSION_TOPIC: &str = "/vessel/mission";

/// What a report needs to know of the mission beyond the samples.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct MissionInfo {
    pub name: String,
    pub namespace: String,
    pub mode: String,
    pub duration_s: f64,
    /// Window of the steady-sideslip mean: the last lap or period, s.
    pub steady_window_s: f64,
    /// The controller reads an estimate from sensors (simulated, or a bridge's): the
    /// recording then holds the sensor samples and, when simulated, the truth.
    #[serde(default)]
    pub estimated: bool,
    /// The mission is not calm water and its plant is simulated (alone, or behind a
    /// bridge in hardware in the loop): the recording then
    /// holds the true current and the wind and wave force on the hull.
    #[serde(default)]
    pub environment: bool,
}

impl MissionInfo {
    pub fn of(mission: &runtime::MissionConfig) -> Result<Self> {
        let sim = crate::sim::SimConfig::from_mission(mission)?;
        Ok(Self {
            name: mission.name.clone(),
            namespace: mission.namespace.clone(),
            mode: format!("{:?}", mission.mode).to_lowercase(),
            duration_s: mission.duration,
            steady_window_s: crate::scenario::steady_window(&sim.trajectory, mission.duration),
            estimated: mission.sensor_profile().is_some() || mission.bridge.is_some(),
            // The plant is simulated unless a bridge stands in for it (hardware in the
            // loop keeps the simulated plant behind the bridge).
            environment: (mission.bridge.is_none() || mission.plant.hil)
                && !mission.environment_config()?.is_calm(),
        })
    }
}

/// A UTC date and time for file names, `YYYYMMDD-HHMMSSZ` (sorts as it reads).
pub fn utc_stamp(at: std::time::SystemTime) -> String {
    let secs = at
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (the proleptic Gregorian calendar).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let (h, m, s) = (rest / 3600, rest % 3600 / 60, rest % 60);
    format!("{year:04}{month:02}{day:02}-{h:02}{m:02}{s:02}Z")
}

/// Where the recorder runs: the CPUs the mission leaves to others than the controller
/// (none pinned: anywhere).
fn recorder_cpus(mission: &runtime::MissionConfig) -> Option<Vec<usize>> {
    let controller = mission.scheduling.controller.cpus.as_ref()?;
    let others: Vec<usize> = runtime::rt::current_affinity()
        .into_iter()
        .filter(|c| !controller.contains(c))
        .collect();
    (!others.is_empty()).then_some(others)
}

/// How the recorder's thread runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderPlacement {
    /// CPUs to keep to (None: anywhere).
    pub cpus: Option<Vec<usize>>,
    /// SCHED_IDLE: the loop's deadlines first. Off in lockstep, which has no deadline
    /// and runs as fast as it can: at SCHED_IDLE beside a set that keeps both CPUs busy
    /// the recorder fell behind and lost a quarter of a 2000 s mission (8192-sample
    /// buffers overflowed); at normal priority it takes its share and keeps every sample.
    pub idle: bool,
}

impl RecorderPlacement {
    /// The mission's: off the controller's CPUs; SCHED_IDLE in realtime only.
    pub fn of(mission: &runtime::MissionConfig) -> Self {
        Self {
            cpus: recorder_cpus(mission),
            idle: mission.mode == runtime::Mode::Realtime,
        }
    }
}

/// The planned path of `mission`, a point a second of mission time (at most 5000), ned m.
pub fn planned_path(mission: &runtime::MissionConfig) -> Result<Vec<[f64; 2]>> {
    let trajectory = trajectory::Trajectory::new(&mission.trajectory_config()?)?;
    let step = (mission.duration / 5000.0).max(1.0);
    let n = (mission.duration / step).ceil() as usize;
    Ok((0..=n)
        .map(|i| trajectory.at(i as f64 * step).position)
        .collect())
}

/// What the recorder saw, per service.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub messages: BTreeMap<String, u64>,
    /// Samples missing from sequence numbers (lost, or a publisher restarted ahead).
    pub gaps: BTreeMap<String, u64>,
    /// Times a publisher's sequence went backwards (it restarted).
    pub restarts: BTreeMap<String, u64>,
    /// CPU time of the recorder's thread, s.
    pub cpu_s: f64,
    /// Messages the live view handed to its viewers.
    pub live_messages: u64,
    /// Recorders that wrote the file: 1, or more where one died and was restarted
    /// (their segments joined, docs/architecture.md "The recorder").
    #[serde(default)]
    pub lives: u32,
    /// Samples published while no recorder ran, by sequence number: the recording's
    /// own gap, not a loss between processes.
    #[serde(default)]
    pub unrecorded: BTreeMap<String, u64>,
}

pub struct Recorder {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<RecordSummary>>,
    /// The live view's port, when one is served.
    pub live_port: Option<u16>,
}

/// A sample type the recorder writes: its header, and what it shows in the 3D panel.
pub trait Recorded: ZeroCopySend + std::fmt::Debug + Copy + Serialize + Default + 'static {
    fn header(&self) -> Header;
    /// Foxglove's well-known messages derived from this sample, if any.
    fn visualise(&self, _visuals: &mut Visuals, _out: &mut Outputs, _log_time: u64) -> Result<()> {
        Ok(())
    }
}

macro_rules! recorded {
    ($($t:ty),*) => {$(impl Recorded for $t {
        fn header(&self) -> Header { self.header }
    })*};
}
recorded!(
    EnvironmentTruth,
    GnssSample,
    HeadingSample,
    ActuatorCommand,
    ControllerStatus,
    ControllerTelemetry,
    PlantStatus
);

impl Recorded for VesselState {
    fn header(&self) -> Header {
        self.header
    }
    fn visualise(&self, v: &mut Visuals, out: &mut Outputs, log_time: u64) -> Result<()> {
        let t = self.header.mission_time_s;
        let slot = visual_slot(t);
        if v.boat_slot != Some(slot) {
            v.boat_slot = Some(slot);
            let boat = crate::foxglove::boat_transform(t, self.x, self.y, self.psi);
            v.write(out, Visual::Tf, log_time, t, &boat)?;
        }
        // The wake: a point a second of mission time, the last WAKE_POINTS of them,
        // drawn into the recording every WAKE_DRAW_S (a whole line each time, so a
        // viewer that seeks has it at once) and to a live viewer every second.
        if v.wake_due.is_none_or(|due| t >= due) {
            v.wake_due = Some(t + 1.0);
            if v.wake.len() == WAKE_POINTS {
                v.wake.remove(0);
            }
            v.wake.push([self.x, self.y]);
            if v.wake_drawn
                .is_none_or(|drawn| t >= drawn + WAKE_DRAW_S - 1e-6)
            {
                v.wake_drawn = Some(t);
                let line = crate::foxglove::line(t, "wake", &v.wake, WAKE_RGBA);
                v.write(out, Visual::Scene, log_time, t, &line)?;
            } else {
                v.offer_live(out, Visual::Scene, log_time, t, || {
                    crate::foxglove::line(t, "wake", &v.wake, WAKE_RGBA)
                });
            }
            v.refresh_live(out, t, log_time);
        }
        Ok(())
    }
}

impl Recorded for ReferenceSample {
    fn header(&self) -> Header {
        self.header
    }
    fn visualise(&self, v: &mut Visuals, out: &mut Outputs, log_time: u64) -> Result<()> {
        let t = self.header.mission_time_s;
        let slot = visual_slot(t);
        if v.reference_slot == Some(slot) {
            return Ok(());
        }
        v.reference_slot = Some(slot);
        let pose = crate::foxglove::pose(t, self.x, self.y, self.course);
        v.write(out, Visual::Reference, log_time, t, &pose)
    }
}

/// The 3D panel's boat and reference go out at 20 Hz of mission time; every sample of
/// the set's own channels is kept whole.
const VISUAL_PERIOD_S: f64 = 0.05;

/// The visual period a mission time falls in (a microsecond of slack: tick times are
/// sums of periods, not exact in binary).
fn visual_slot(t: f64) -> i64 {
    (t / VISUAL_PERIOD_S + 1e-6).floor() as i64
}

/// Points of the wake line (one a second of mission time: the last 10 minutes).
const WAKE_POINTS: usize = 600;
/// How often the recording gets the wake line, mission s: each is the whole line (up to
/// 600 points, 29 KB of JSON), and at every second it was 39 % of the recorder's CPU.
const WAKE_DRAW_S: f64 = 5.0;
const WAKE_RGBA: [f64; 4] = [0.1, 0.45, 0.7, 1.0];

/// Where every message goes: the MCAP file, and the live view when one is served.
pub struct Outputs {
    writer: Writer,
    live: Option<crate::live::LiveView>,
    /// Every channel so far (topic, schema name, JSON Schema), for a live view that
    /// starts after them.
    advertised: Vec<(String, String, String)>,
}

impl Outputs {
    /// A channel of the recording (and of the live view, now or when it starts).
    fn add_channel(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<u16> {
        let id = self
            .writer
            .add_schema(schema_name, "jsonschema", schema.as_bytes())?;
        let channel = self
            .writer
            .add_channel(id, topic, "json", &BTreeMap::new())?;
        self.advertise_live(topic, schema_name, schema)?;
        Ok(channel)
    }

    /// The live view's side of a channel (JSON, its JSON Schema), now or when it starts.
    fn advertise_live(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<()> {
        if let Some(live) = &mut self.live {
            live.add_channel(topic, schema_name, &schema)?;
        }
        self.advertised
            .push((topic.to_owned(), schema_name.to_owned(), schema));
        Ok(())
    }

    /// A channel of the set's samples: CDR with a `ros2msg` schema in the file, JSON with
    /// its JSON Schema in the live view (what a WebSocket viewer takes most simply).
    fn add_sample_channel<T: Recorded>(&mut self, topic: &str) -> Result<u16> {
        // SAFETY: type_name only returns the literal of the derive.
        let type_name = unsafe { <T as ZeroCopySend>::type_name() };
        // `vessel.VesselState.v7` is `vessel_tlc/msg/VesselState` to ROS 2 readers (a
        // message name is one capitalised word); the layout version stays in the JSON
        // Schema's title, and the ros2msg text itself describes every byte.
        let short = type_name
            .split('.')
            .find(|part| part.starts_with(|c: char| c.is_ascii_uppercase()))
            .unwrap_or("Sample");
        let ros2msg = crate::cdr::ros2msg_schema::<T>()?;
        let id = self.writer.add_schema(
            &format!("vessel_tlc/msg/{short}"),
            "ros2msg",
            ros2msg.as_bytes(),
        )?;
        let channel = self
            .writer
            .add_channel(id, topic, "cdr", &BTreeMap::new())?;
        self.advertise_live(topic, type_name, crate::foxglove::schema_of::<T>(type_name))?;
        Ok(channel)
    }

    /// One sample to the file as CDR (`cdr`, written by the caller), and (decimated, as
    /// JSON) to the live view.
    fn write_sample<T: Serialize>(
        &mut self,
        topic: &str,
        header: mcap::records::MessageHeader,
        cdr: &[u8],
        sample: &T,
    ) -> Result<()> {
        self.writer.write_to_known_channel(&header, cdr)?;
        if let Some(live) = &mut self.live {
            let t = header.publish_time as f64 * 1e-9;
            live.offer_with(topic, t, header.log_time, false, |send| {
                if let Ok(json) = serde_json::to_vec(sample) {
                    send(&json);
                }
            });
        }
        Ok(())
    }

    /// One JSON message to the file, and (decimated) to the live view.
    fn write(
        &mut self,
        topic: &str,
        header: mcap::records::MessageHeader,
        json: &[u8],
    ) -> Result<()> {
        self.writer.write_to_known_channel(&header, json)?;
        if let Some(live) = &mut self.live {
            let t = header.publish_time as f64 * 1e-9;
            live.offer(topic, t, json, header.log_time, false);
        }
        Ok(())
    }

    fn attach_live(&mut self, mut live: crate::live::LiveView) -> Result<()> {
        for (topic, name, schema) in &self.advertised {
            live.add_channel(topic, name, schema)?;
        }
        self.live = Some(live);
        Ok(())
    }
}

/// The well-known channels of the 3D panel.
#[derive(Debug, Clone, Copy)]
enum Visual {
    Tf,
    Reference,
    Scene,
}

/// The channels of the 3D panel and the wake so far.
pub struct Visuals {
    /// Channel id and topic of each [`Visual`].
    channels: [(u16, String); 3],
    wake: Vec<[f64; 2]>,
    wake_due: Option<f64>,
    /// When the recording last got the wake, mission s.
    wake_drawn: Option<f64>,
    /// The visual periods the boat and the reference were last drawn in.
    boat_slot: Option<i64>,
    reference_slot: Option<i64>,
    written: u64,
    /// What a recording has once, at its start, and a live viewer needs whenever it
    /// joins: the world-to-NED transform and the planned path.
    statics: Vec<(Visual, Vec<u8>)>,
}

impl Visuals {
    /// Adds the well-known channels under `<namespace>/foxglove/`, the world-to-NED
    /// transform and the planned path.
    fn open(out: &mut Outputs, names: &ServiceNames, path: &[[f64; 2]]) -> Result<Self> {
        use crate::foxglove::schemas;
        let mut channel =
            |leaf: &str, schema_name: &str, schema: String| -> Result<(u16, String)> {
                let topic = format!("/{}/foxglove/{leaf}", names.namespace());
                Ok((out.add_channel(&topic, schema_name, schema)?, topic))
            };
        let channels = [
            channel("tf", "foxglove.FrameTransform", schemas::frame_transform())?,
            channel(
                "reference",
                "foxglove.PoseInFrame",
                schemas::pose_in_frame(),
            )?,
            channel("scene", "foxglove.SceneUpdate", schemas::scene_update())?,
        ];
        let world = crate::foxglove::world_to_ned();
        let planned = crate::foxglove::line(0.0, "path", path, [0.2, 0.2, 0.2, 0.8]);
        let mut visuals = Self {
            channels,
            wake: Vec::with_capacity(WAKE_POINTS),
            wake_due: None,
            wake_drawn: None,
            boat_slot: None,
            reference_slot: None,
            written: 0,
            statics: vec![
                (Visual::Tf, serde_json::to_vec(&world)?),
                (Visual::Scene, serde_json::to_vec(&planned)?),
            ],
        };
        let now = wall_ns();
        visuals.write(out, Visual::Tf, now, 0.0, &world)?;
        visuals.write(out, Visual::Scene, now, 0.0, &planned)?;
        Ok(visuals)
    }

    fn write(
        &mut self,
        out: &mut Outputs,
        visual: Visual,
        log_time: u64,
        t: f64,
        message: &impl Serialize,
    ) -> Result<()> {
        let (id, topic) = &self.channels[visual as usize];
        let header = mcap::records::MessageHeader {
            channel_id: *id,
            sequence: self.written as u32,
            log_time,
            publish_time: mission_ns(t),
        };
        out.write(topic, header, &serde_json::to_vec(message)?)?;
        self.written += 1;
        Ok(())
    }

    /// A message to the live view only, made only if a viewer gets it.
    fn offer_live(
        &self,
        out: &mut Outputs,
        visual: Visual,
        log_time: u64,
        t: f64,
        make: impl FnOnce() -> serde_json::Value,
    ) {
        let Some(live) = &mut out.live else {
            return;
        };
        let topic = &self.channels[visual as usize].1;
        live.offer_with(topic, t, log_time, true, |send| {
            if let Ok(json) = serde_json::to_vec(&make()) {
                send(&json);
            }
        });
    }

    /// The transform and the path again, to the live view only (a viewer that joined
    /// since has them within a second).
    fn refresh_live(&self, out: &mut Outputs, t: f64, log_time: u64) {
        let Some(live) = &mut out.live else {
            return;
        };
        for (visual, json) in &self.statics {
            live.offer(&self.channels[*visual as usize].1, t, json, log_time, true);
        }
    }
}

/// CLOCK_REALTIME, ns since the Unix epoch: MCAP's log time is when a message was recorded.
fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A sample's own stamp, mission time, as MCAP's publish time (ns).
fn mission_ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9) as u64
}

/// How every recording is written: chunked, zstd level 1.
pub fn write_options() -> mcap::WriteOptions {
    // Compression in the calling thread, never in a pool: the mcap crate's default
    // starts a zstd worker per physical CPU, created here at normal priority on any
    // CPU, and each chunk then ran 2-4.5 ms bursts there, which delayed the plant's
    // ticks (traced with sched_switch; 65-94 controller deadline misses in 15 s at
    // 1 kHz against about 10 without). The recorder thread sets its own priority.
    mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .compression_level(1)
        .chunk_size(Some(CHUNK_BYTES))
        .library("vessel-tlc recorder")
}

/// Where recorded messages go: the file, what was seen, and the 3D panel's state.
pub struct Sink {
    out: Outputs,
    pub summary: RecordSummary,
    visuals: Visuals,
}

impl Sink {
    /// A chunked, zstd-compressed MCAP file at `path`, opened with the mission's
    /// description, the well-known 3D channels and the planned path.
    pub fn create(
        path: &Path,
        names: &ServiceNames,
        mission: &MissionInfo,
        planned_path: &[[f64; 2]],
    ) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let file = File::create(path)
            .with_context(|| format!("cannot create recording {}", path.display()))?;
        let mut writer = write_options().create(BufWriter::new(file))?;
        write_mission(&mut writer, mission)?;
        let mut out = Outputs {
            writer,
            live: None,
            advertised: Vec::new(),
        };
        let visuals = Visuals::open(&mut out, names, planned_path)?;
        Ok(Self {
            out,
            summary: RecordSummary {
                path: path.to_owned(),
                lives: 1,
                ..Default::default()
            },
            visuals,
        })
    }

    /// Serves the live view (docs: `vessel::live`) on `addr`, every channel so far and
    /// from now on in it. Start it from the thread that feeds the sink: the server's
    /// threads inherit its scheduling.
    pub fn serve_live(&mut self, addr: &str) -> Result<u16> {
        let live = crate::live::LiveView::start(addr)?;
        let port = live.port();
        self.out.attach_live(live)?;
        Ok(port)
    }

    /// Closes a chunk and flushes the file: a killed run stays readable up to here.
    pub fn flush(&mut self) -> Result<()> {
        Ok(self.out.writer.flush()?)
    }

    pub fn finish(mut self) -> Result<RecordSummary> {
        self.out.writer.finish()?;
        if let Some(live) = self.out.live.take() {
            self.summary.live_messages = live.sent;
            live.stop();
        }
        Ok(self.summary)
    }
}

/// One channel of the recording, whatever feeds it (the set's shared memory, or the
/// shore link).
pub struct ChannelLog<T: Recorded> {
    id: u16,
    topic: String,
    last_sequence: Option<u64>,
    /// Its samples drive the 3D panel (the truth's do not: the boat shown is the one
    /// the controller sees).
    visual: bool,
    /// The CDR of the message being written, kept between messages (no allocation each).
    cdr: Vec<u8>,
    _sample: std::marker::PhantomData<T>,
}

impl<T: Recorded> ChannelLog<T> {
    /// The channel of `service`, with `T`'s schema.
    pub fn open(sink: &mut Sink, service: &str, visual: bool) -> Result<Self> {
        // Topics are the service names with a leading slash, as viewers' message paths
        // (`/vessel/vessel_state.psi`) expect.
        let topic = format!("/{service}");
        let id = sink.out.add_sample_channel::<T>(&topic)?;
        Ok(Self {
            id,
            topic,
            last_sequence: None,
            visual,
            cdr: Vec::with_capacity(512),
            _sample: std::marker::PhantomData,
        })
    }

    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Counts what a sequence says was lost or restarted (the samples' own, or the
    /// shore link's count).
    pub fn observe(&mut self, summary: &mut RecordSummary, sequence: u64) {
        if let Some(last) = self.last_sequence {
            if sequence > last + 1 {
                *summary.gaps.entry(self.topic.clone()).or_default() += sequence - last - 1;
            } else if sequence <= last {
                *summary.restarts.entry(self.topic.clone()).or_default() += 1;
            }
        }
        self.last_sequence = Some(sequence);
    }

    /// Writes one sample received at `log_time` (ns since the Unix epoch).
    pub fn write(&mut self, sink: &mut Sink, sample: &T, log_time: u64) -> Result<()> {
        let header = sample.header();
        let message = mcap::records::MessageHeader {
            channel_id: self.id,
            sequence: header.sequence as u32,
            log_time,
            publish_time: mission_ns(header.mission_time_s),
        };
        crate::cdr::encode(sample, &mut self.cdr)?;
        sink.out
            .write_sample(&self.topic, message, &self.cdr, sample)?;
        if self.visual {
            sample.visualise(&mut sink.visuals, &mut sink.out, log_time)?;
        }
        match sink.summary.messages.get_mut(&self.topic) {
            Some(count) => *count += 1,
            None => {
                sink.summary.messages.insert(self.topic.clone(), 1);
            }
        }
        Ok(())
    }
}

/// A service of the set, read from shared memory.
struct Channel<T: Recorded> {
    inlet: Inlet<T>,
    log: ChannelLog<T>,
}

type Writer = mcap::Writer<BufWriter<File>>;

/// One recorded service, whatever its sample type.
trait Pump {
    /// Writes what arrived; the number of samples.
    fn pump(&mut self, sink: &mut Sink) -> Result<usize>;
}

impl<T: Recorded> Channel<T> {
    fn open(
        node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
        sink: &mut Sink,
        service: String,
    ) -> Result<Box<dyn Pump>> {
        Ok(Box::new(Self {
            log: ChannelLog::open(sink, &service, true)?,
            inlet: Inlet::with_buffer(node, &service, runtime::ipc::RECORDER_BUFFER)?,
        }))
    }

    /// A channel recorded whole but not drawn.
    fn open_plain(
        node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
        sink: &mut Sink,
        service: String,
    ) -> Result<Box<dyn Pump>> {
        Ok(Box::new(Self {
            log: ChannelLog::open(sink, &service, false)?,
            inlet: Inlet::with_buffer(node, &service, runtime::ipc::RECORDER_BUFFER)?,
        }))
    }
}

impl<T: Recorded> Pump for Channel<T> {
    fn pump(&mut self, sink: &mut Sink) -> Result<usize> {
        let mut batch = Vec::new();
        self.inlet.drain(|s| batch.push(*s))?;
        let log_time = wall_ns();
        for (i, sample) in batch.iter().enumerate() {
            self.log
                .observe(&mut sink.summary, sample.header().sequence);
            self.log.write(sink, sample, log_time)?;
            if i % 32 == 31 {
                std::thread::yield_now();
            }
        }
        Ok(batch.len())
    }
}

/// The one message that describes the mission.
fn write_mission(writer: &mut Writer, mission: &MissionInfo) -> Result<()> {
    let mission_json = serde_json::to_vec(mission)?;
    let schema = writer.add_schema(
        "vessel.MissionInfo",
        "jsonschema",
        crate::foxglove::schema_of::<MissionInfo>("vessel.MissionInfo").as_bytes(),
    )?;
    let channel = writer.add_channel(schema, MISSION_TOPIC, "json", &BTreeMap::new())?;
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: wall_ns(),
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, &mission_json)?;
    Ok(())
}

/// One channel per service of the set.
fn open_channels(
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    sink: &mut Sink,
    names: &ServiceNames,
    mission: &MissionInfo,
) -> Result<Vec<Box<dyn Pump>>> {
    let mut channels = vec![
        Channel::<VesselState>::open(node, sink, names.vessel_state())?,
        Channel::<ReferenceSample>::open(node, sink, names.reference())?,
        Channel::<ActuatorCommand>::open(node, sink, names.actuator_command())?,
        Channel::<ControllerStatus>::open(node, sink, names.controller_status())?,
        Channel::<ControllerTelemetry>::open(node, sink, names.controller_telemetry())?,
        Channel::<PlantStatus>::open(node, sink, names.plant_status())?,
    ];
    if mission.estimated {
        channels.extend([
            Channel::<VesselState>::open_plain(node, sink, names.plant_truth())?,
            Channel::<GnssSample>::open_plain(node, sink, names.gnss())?,
            Channel::<HeadingSample>::open_plain(node, sink, names.heading())?,
        ]);
    }
    if mission.environment {
        channels.push(Channel::<EnvironmentTruth>::open_plain(
            node,
            sink,
            names.environment_truth(),
        )?);
    }
    sink.flush()?;
    Ok(channels)
}

/// The recorder thread's loop: pump every channel until told to stop and drained,
/// closing a chunk every second so a killed run stays readable.
fn record(
    mut sink: Sink,
    mut channels: Vec<Box<dyn Pump>>,
    stop: &AtomicBool,
) -> Result<RecordSummary> {
    let mut last_flush = Instant::now();
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        let mut n = 0;
        for channel in channels.iter_mut() {
            n += channel.pump(&mut sink)?;
        }
        if last_flush.elapsed() > FLUSH_EVERY {
            sink.flush()?;
            last_flush = Instant::now();
        }
        if stopping && n == 0 {
            break;
        }
        // Batches: every subscriber holds seconds of samples, so the recorder wakes
        // 100 times a second whatever the rates, not once per sample.
        std::thread::sleep(PUMP_EVERY);
    }
    let mut summary = sink.finish()?;
    summary.cpu_s = runtime::rt::thread_cpu_seconds();
    Ok(summary)
}

impl Recorder {
    /// Starts recording; returns once every subscription is in place, so no sample
    /// published after this returns is missed.
    /// The recorder's thread runs as `placement` says: in realtime at SCHED_IDLE on the
    /// CPUs the controller does not use, so recording never takes a core from the loop.
    pub fn start(
        names: &ServiceNames,
        path: &Path,
        mission: &MissionInfo,
        planned_path: Vec<[f64; 2]>,
        placement: RecorderPlacement,
        live: Option<String>,
    ) -> Result<Self> {
        let mut sink = Sink::create(path, names, mission, &planned_path)?;
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel::<Result<Option<u16>>>();
        let names = names.clone();
        let mission = mission.clone();
        let stop_flag = Arc::clone(&stop);
        let thread = move || -> Result<RecordSummary> {
            let cpus = placement.cpus.as_deref();
            if placement.idle {
                for w in runtime::rt::background_thread(cpus) {
                    tracing::warn!("recorder: {w}; it competes with the loop for the CPU");
                }
            } else if let Some(Err(e)) = cpus.map(runtime::rt::set_affinity) {
                tracing::warn!("recorder: CPU affinity {cpus:?} refused ({e})");
            }
            let mut setup = || -> Result<_> {
                let node = create_node(&names, "recorder")?;
                let channels = open_channels(&node, &mut sink, &names, &mission)?;
                let port = live.as_deref().map(|a| sink.serve_live(a)).transpose()?;
                Ok((node, channels, port))
            };
            let (node, channels) = match setup() {
                Ok((node, channels, port)) => {
                    let _ = ready_tx.send(Ok(port));
                    (node, channels)
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                    return Err(e);
                }
            };
            let summary = record(sink, channels, &stop_flag);
            drop(node);
            summary
        };
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(thread)?;
        let live_port = ready_rx
            .recv()
            .context("recorder thread ended before it was ready")??;
        Ok(Self {
            stop,
            handle,
            live_port,
        })
    }

    /// Drains what is still waiting, closes the file and returns what was recorded.
    pub fn finish(self) -> Result<RecordSummary> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .join()
            .map_err(|_| anyhow::anyhow!("recorder thread panicked"))?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn utc_stamps_match_known_dates() {
        let at = |s: u64| utc_stamp(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "19700101-000000Z");
        assert_eq!(at(951_782_400), "20000229-000000Z");
        assert_eq!(at(1_700_000_000), "20231114-221320Z");
        assert_eq!(at(1_798_761_599), "20261231-235959Z");
    }
}
