//! Reading a recorded run back: the controller telemetry of an MCAP file becomes the
//! same trace rows `vessel sim` produces, so any run is judged the same way.

use std::path::Path;

use anyhow::{bail, Context, Result};
use services::{ControllerStatus, ControllerTelemetry};

use crate::recorder::{MissionInfo, MISSION_TOPIC};
use crate::trace::TraceRow;

/// What a recording holds.
pub struct Recording {
    pub rows: Vec<TraceRow>,
    /// (mission time, sequence, flags) of every vessel state.
    pub states: Vec<(f64, u64, u32)>,
    /// (mission time, sequence, mode) of every actuator command.
    pub commands: Vec<(f64, u64, u32)>,
    /// (mission time, sequence) of every reference sample.
    pub references: Vec<(f64, u64)>,
    pub last_status: Option<ControllerStatus>,
    pub last_plant_status: Option<services::PlantStatus>,
    /// The file ended without MCAP's footer (the recorder was killed): read up to there.
    pub truncated: bool,
    pub messages: u64,
    pub mission: Option<MissionInfo>,
}

/// The first bytes of every MCAP file.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

pub fn read(path: &Path) -> Result<Recording> {
    let data =
        std::fs::read(path).with_context(|| format!("cannot read recording {}", path.display()))?;
    if !data.starts_with(MCAP_MAGIC) {
        bail!(
            "{} is not an MCAP recording (it does not begin with the MCAP magic)",
            path.display()
        );
    }
    let options = enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic);
    let stream = mcap::MessageStream::new_with_options(&data, options)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let mut rows = Vec::new();
    let mut states = Vec::new();
    let mut commands = Vec::new();
    let mut references = Vec::new();
    let mut last_status = None;
    let mut last_plant_status = None;
    let mut truncated = false;
    let mut messages = 0;
    let mut mission = None;
    for message in stream {
        let message = match message {
            Ok(m) => m,
            Err(_) => {
                truncated = true;
                break;
            }
        };
        messages += 1;
        let topic = &message.channel.topic;
        if topic.ends_with("/controller_telemetry") {
            let telemetry: ControllerTelemetry = serde_json::from_slice(&message.data)
                .with_context(|| format!("bad telemetry message in {}", path.display()))?;
            rows.push(TraceRow::from(&telemetry));
        } else if topic.ends_with("/vessel_state") {
            if let Ok(s) = serde_json::from_slice::<services::VesselState>(&message.data) {
                states.push((s.header.mission_time_s, s.header.sequence, s.flags));
            }
        } else if topic.ends_with("/actuator_command") {
            if let Ok(c) = serde_json::from_slice::<services::ActuatorCommand>(&message.data) {
                commands.push((c.header.mission_time_s, c.header.sequence, c.mode));
            }
        } else if topic.ends_with("/reference") {
            if let Ok(r) = serde_json::from_slice::<services::ReferenceSample>(&message.data) {
                references.push((r.header.mission_time_s, r.header.sequence));
            }
        } else if topic == MISSION_TOPIC {
            mission = serde_json::from_slice(&message.data).ok();
        } else if topic.ends_with("/controller_status") {
            last_status = serde_json::from_slice(&message.data).ok();
        } else if topic.ends_with("/plant_status") {
            last_plant_status = serde_json::from_slice(&message.data).ok();
        }
    }
    if rows.is_empty() {
        bail!("{} holds no controller telemetry", path.display());
    }
    Ok(Recording {
        rows,
        states,
        commands,
        references,
        last_status,
        last_plant_status,
        truncated,
        messages,
        mission,
    })
}
