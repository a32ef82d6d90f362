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
use serde::Serialize;
use services::ipc::{create_node, Inlet};
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, Header, PlantStatus, ReferenceSample,
    ServiceNames, VesselState,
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
    pub fn of(mission: &services::MissionConfig) -> Result<Self> {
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
    fn beat(&self, index: usize) {
        self.last_ms[index].store(self.started.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    /// How long process `index` (order of [`crate::launch::PROCESSES`]) has been
    /// silent; None if it never spoke.
    pub fn silent_for(&self, index: usize) -> Option<Duration> {
        let last = self.last_ms[index].load(Ordering::Relaxed);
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
}

impl<T: ZeroCopySend + std::fmt::Debug + Copy + Serialize + 'static> Channel<T> {
    fn open(
        node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
        writer: &mut mcap::Writer<BufWriter<File>>,
        service: String,
        header: fn(&T) -> Header,
    ) -> Result<Self> {
        // SAFETY: type_name only returns the literal of the derive.
        let type_name = unsafe { <T as ZeroCopySend>::type_name() };
        let schema = format!(r#"{{"type": "object", "title": "{type_name}"}}"#);
        let schema_id = writer.add_schema(type_name, "jsonschema", schema.as_bytes())?;
        let id = writer.add_channel(schema_id, &service, "json", &BTreeMap::new())?;
        Ok(Self {
            inlet: Inlet::with_buffer(node, &service, services::ipc::RECORDER_BUFFER)?,
            id,
            topic: service,
            last_sequence: None,
            header,
        })
    }

    fn pump(
        &mut self,
        writer: &mut mcap::Writer<BufWriter<File>>,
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
        let heartbeats = Arc::new(Heartbeats {
            started: Instant::now(),
            last_ms: std::array::from_fn(|_| std::sync::atomic::AtomicU64::new(u64::MAX)),
        });
        let (ready_tx, ready_rx) = mpsc::channel::<Result<()>>();
        let names = names.clone();
        let path = path.to_owned();
        let mission_json = serde_json::to_vec(mission)?;
        let stop_flag = Arc::clone(&stop);
        let beats = Arc::clone(&heartbeats);
        let handle = std::thread::Builder::new().name("recorder".into()).spawn(
            move || -> Result<RecordSummary> {
                let setup = || -> Result<_> {
                    let node = create_node(&names, "recorder")?;
                    let options = mcap::WriteOptions::new()
                        .use_chunks(false)
                        .library("vessel-tlc recorder");
                    let mut writer = options.create(BufWriter::new(file))?;
                    let schema = writer.add_schema(
                        "vessel.MissionInfo",
                        "jsonschema",
                        br#"{"type": "object"}"#,
                    )?;
                    let channel =
                        writer.add_channel(schema, MISSION_TOPIC, "json", &BTreeMap::new())?;
                    writer.write_to_known_channel(
                        &mcap::records::MessageHeader {
                            channel_id: channel,
                            sequence: 0,
                            log_time: 0,
                            publish_time: 0,
                        },
                        &mission_json,
                    )?;
                    let state = Channel::<VesselState>::open(
                        &node,
                        &mut writer,
                        names.vessel_state(),
                        |s| s.header,
                    )?;
                    let reference = Channel::<ReferenceSample>::open(
                        &node,
                        &mut writer,
                        names.reference(),
                        |s| s.header,
                    )?;
                    let command = Channel::<ActuatorCommand>::open(
                        &node,
                        &mut writer,
                        names.actuator_command(),
                        |s| s.header,
                    )?;
                    let status = Channel::<ControllerStatus>::open(
                        &node,
                        &mut writer,
                        names.controller_status(),
                        |s| s.header,
                    )?;
                    let telemetry = Channel::<ControllerTelemetry>::open(
                        &node,
                        &mut writer,
                        names.controller_telemetry(),
                        |s| s.header,
                    )?;
                    let plant_status = Channel::<PlantStatus>::open(
                        &node,
                        &mut writer,
                        names.plant_status(),
                        |s| s.header,
                    )?;
                    writer.flush()?;
                    Ok((
                        node,
                        writer,
                        state,
                        reference,
                        command,
                        status,
                        telemetry,
                        plant_status,
                    ))
                };
                let (
                    node,
                    mut writer,
                    mut state,
                    mut reference,
                    mut command,
                    mut status,
                    mut telemetry,
                    mut plant_status,
                ) = match setup() {
                    Ok(all) => {
                        let _ = ready_tx.send(Ok(()));
                        all
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                        return Err(e);
                    }
                };
                let started = Instant::now();
                let mut summary = RecordSummary {
                    path,
                    ..Default::default()
                };
                let mut last_flush = Instant::now();
                loop {
                    let stopping = stop_flag.load(Ordering::Relaxed);
                    let mut n = 0;
                    for (index, count) in [
                        (0, reference.pump(&mut writer, &mut summary, started)?),
                        (1, command.pump(&mut writer, &mut summary, started)?),
                        (2, state.pump(&mut writer, &mut summary, started)?),
                    ] {
                        if count > 0 {
                            beats.beat(index);
                        }
                        n += count;
                    }
                    n += status.pump(&mut writer, &mut summary, started)?;
                    n += telemetry.pump(&mut writer, &mut summary, started)?;
                    n += plant_status.pump(&mut writer, &mut summary, started)?;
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
                drop(node);
                Ok(summary)
            },
        )?;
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
