//! The recorder: subscribes to every service of a set and writes the run to an MCAP file
//! (the format Foxglove and other robotics tools open). Messages are JSON, one channel
//! per service, log time = mission time. The file is written without chunks and flushed
//! every 200 ms, so a killed run stays readable up to its last flush.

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
    ActuatorCommand, ControllerStatus, ControllerTelemetry, Header, PlantStatus, ProcessId,
    ReferenceSample, ServiceNames, VesselState,
};

/// Topic of the one message that describes the recorded mission.
pub const MISSION_TOPIC: &str = "vessel/mission";

/// What a report needs to know of the mission beyond the samples.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct MissionInfo {
    pub name: String,
    pub namespace: String,
    pub mode: String,
    pub duration_s: f64,
    /// Window of the steady-sideslip mean: the last lap or period, s.
    pub steady_window_s: f64,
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

/// What the recorder saw, per service.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub messages: BTreeMap<String, u64>,
    /// Samples missing from sequence numbers (lost, or a publisher restarted ahead).
    pub gaps: BTreeMap<String, u64>,
    /// Times a publisher's sequence went backwards (it restarted).
    pub restarts: BTreeMap<String, u64>,
}

pub struct Recorder {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<RecordSummary>>,
    pub heartbeats: Arc<Heartbeats>,
}

/// When each process's output was last seen, for hang detection: the reference's
/// samples, the controller's commands, the plant's states.
pub struct Heartbeats {
    started: Instant,
    last_ms: [std::sync::atomic::AtomicU64; 3],
}

impl Heartbeats {
    fn new() -> Self {
        Self {
            started: Instant::now(),
            last_ms: std::array::from_fn(|_| std::sync::atomic::AtomicU64::new(u64::MAX)),
        }
    }

    fn beat(&self, process: ProcessId) {
        let now = self.started.elapsed().as_millis() as u64;
        self.last_ms[process.index()].store(now, Ordering::Relaxed);
    }

    /// How long `process` has been silent; None if it never spoke.
    pub fn silent_for(&self, process: ProcessId) -> Option<Duration> {
        let last = self.last_ms[process.index()].load(Ordering::Relaxed);
        if last == u64::MAX {
            return None;
        }
        Some(
            self.started
                .elapsed()
                .saturating_sub(Duration::from_millis(last)),
        )
    }
}

struct Channel<T: ZeroCopySend + std::fmt::Debug + Copy + Serialize + 'static> {
    inlet: Inlet<T>,
    id: u16,
    topic: String,
    last_sequence: Option<u64>,
    header: fn(&T) -> Header,
    /// The process whose liveness this channel shows.
    heartbeat: Option<ProcessId>,
}

type Writer = mcap::Writer<BufWriter<File>>;

/// One recorded service, whatever its sample type.
trait Pump {
    /// Writes what arrived; the number of samples.
    fn pump(
        &mut self,
        writer: &mut Writer,
        summary: &mut RecordSummary,
        started: Instant,
    ) -> Result<usize>;
    fn heartbeat(&self) -> Option<ProcessId>;
}

impl<T: ZeroCopySend + std::fmt::Debug + Copy + Serialize + 'static> Channel<T> {
    fn open(
        node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
        writer: &mut Writer,
        service: String,
        header: fn(&T) -> Header,
        heartbeat: Option<ProcessId>,
    ) -> Result<Box<dyn Pump>> {
        // SAFETY: type_name only returns the literal of the derive.
        let type_name = unsafe { <T as ZeroCopySend>::type_name() };
        let schema = format!(r#"{{"type": "object", "title": "{type_name}"}}"#);
        let schema_id = writer.add_schema(type_name, "jsonschema", schema.as_bytes())?;
        let id = writer.add_channel(schema_id, &service, "json", &BTreeMap::new())?;
        Ok(Box::new(Self {
            inlet: Inlet::with_buffer(node, &service, runtime::ipc::RECORDER_BUFFER)?,
            id,
            topic: service,
            last_sequence: None,
            header,
            heartbeat,
        }))
    }
}

impl<T: ZeroCopySend + std::fmt::Debug + Copy + Serialize + 'static> Pump for Channel<T> {
    fn heartbeat(&self) -> Option<ProcessId> {
        self.heartbeat
    }

    fn pump(
        &mut self,
        writer: &mut Writer,
        summary: &mut RecordSummary,
        started: Instant,
    ) -> Result<usize> {
        let mut batch = Vec::new();
        self.inlet.drain(|s| batch.push(*s))?;
        for sample in &batch {
            let header = (self.header)(sample);
            if let Some(last) = self.last_sequence {
                if header.sequence > last + 1 {
                    *summary.gaps.entry(self.topic.clone()).or_default() +=
                        header.sequence - last - 1;
                } else if header.sequence <= last {
                    *summary.restarts.entry(self.topic.clone()).or_default() += 1;
                }
            }
            self.last_sequence = Some(header.sequence);
            let data = serde_json::to_vec(sample)?;
            writer.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: self.id,
                    sequence: header.sequence as u32,
                    log_time: (header.mission_time_s.max(0.0) * 1e9) as u64,
                    publish_time: started.elapsed().as_nanos() as u64,
                },
                &data,
            )?;
            *summary.messages.entry(self.topic.clone()).or_default() += 1;
        }
        Ok(batch.len())
    }
}

/// The mission description, then one channel per service of the set.
fn open_channels(
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    writer: &mut Writer,
    names: &ServiceNames,
    mission_json: &[u8],
) -> Result<Vec<Box<dyn Pump>>> {
    let schema = writer.add_schema("vessel.MissionInfo", "jsonschema", br#"{"type": "object"}"#)?;
    let channel = writer.add_channel(schema, MISSION_TOPIC, "json", &BTreeMap::new())?;
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, mission_json)?;
    let (reference, controller, plant) = (
        Some(ProcessId::Reference),
        Some(ProcessId::Controller),
        Some(ProcessId::Plant),
    );
    let channels = vec![
        Channel::<VesselState>::open(node, writer, names.vessel_state(), |s| s.header, plant)?,
        Channel::<ReferenceSample>::open(node, writer, names.reference(), |s| s.header, reference)?,
        Channel::<ActuatorCommand>::open(
            node,
            writer,
            names.actuator_command(),
            |s| s.header,
            controller,
        )?,
        Channel::<ControllerStatus>::open(
            node,
            writer,
            names.controller_status(),
            |s| s.header,
            None,
        )?,
        Channel::<ControllerTelemetry>::open(
            node,
            writer,
            names.controller_telemetry(),
            |s| s.header,
            None,
        )?,
        Channel::<PlantStatus>::open(node, writer, names.plant_status(), |s| s.header, None)?,
    ];
    writer.flush()?;
    Ok(channels)
}

/// The recorder thread's loop: pump every channel until told to stop and drained,
/// flushing every 200 ms so a killed run stays readable.
fn record(
    mut writer: Writer,
    mut channels: Vec<Box<dyn Pump>>,
    path: PathBuf,
    stop: &AtomicBool,
    beats: &Heartbeats,
) -> Result<RecordSummary> {
    let started = Instant::now();
    let mut summary = RecordSummary {
        path,
        ..Default::default()
    };
    let mut last_flush = Instant::now();
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        let mut n = 0;
        for channel in channels.iter_mut() {
            let count = channel.pump(&mut writer, &mut summary, started)?;
            if let (true, Some(p)) = (count > 0, channel.heartbeat()) {
                beats.beat(p);
            }
            n += count;
        }
        if last_flush.elapsed() > Duration::from_millis(200) {
            writer.flush()?;
            last_flush = Instant::now();
        }
        if stopping && n == 0 {
            break;
        }
        if n == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    writer.finish()?;
    Ok(summary)
}

impl Recorder {
    /// Starts recording; returns once every subscription is in place, so no sample
    /// published after this returns is missed.
    pub fn start(names: &ServiceNames, path: &Path, mission: &MissionInfo) -> Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let file = File::create(path)
            .with_context(|| format!("cannot create recording {}", path.display()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let heartbeats = Arc::new(Heartbeats::new());
        let (ready_tx, ready_rx) = mpsc::channel::<Result<()>>();
        let (names, path) = (names.clone(), path.to_owned());
        let mission_json = serde_json::to_vec(mission)?;
        let (stop_flag, beats) = (Arc::clone(&stop), Arc::clone(&heartbeats));
        let thread = move || -> Result<RecordSummary> {
            let setup = || -> Result<_> {
                let node = create_node(&names, "recorder")?;
                let options = mcap::WriteOptions::new()
                    .use_chunks(false)
                    .library("vessel-tlc recorder");
                let mut writer = options.create(BufWriter::new(file))?;
                let channels = open_channels(&node, &mut writer, &names, &mission_json)?;
                Ok((node, writer, channels))
            };
            let (node, writer, channels) = match setup() {
                Ok(all) => {
                    let _ = ready_tx.send(Ok(()));
                    all
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                    return Err(e);
                }
            };
            let summary = record(writer, channels, path, &stop_flag, &beats);
            drop(node);
            summary
        };
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(thread)?;
        ready_rx
            .recv()
            .context("recorder thread ended before it was ready")??;
        Ok(Self {
            stop,
            handle,
            heartbeats,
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
