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
    pub last_status: Option<ControllerStatus>,
    /// The file ended without MCAP's footer (the recorder was killed): read up to there.
    pub truncated: bool,
    pub messages: u64,
    pub mission: Option<MissionInfo>,
}

pub fn read(path: &Path) -> Result<Recording> {
    let data =
        std::fs::read(path).with_context(|| format!("cannot read recording {}", path.display()))?;
    let options = enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic);
    let stream = mcap::MessageStream::new_with_options(&data, options)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let mut rows = Vec::new();
    let mut last_status = None;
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
        } else if topic == MISSION_TOPIC {
            mission = serde_json::from_slice(&message.data).ok();
        } else if topic.ends_with("/controller_status") {
            last_status = serde_json::from_slice(&message.data).ok();
        }
    }
    if rows.is_empty() {
        bail!("{} holds no controller telemetry", path.display());
    }
    Ok(Recording {
        rows,
        last_status,
        truncated,
        messages,
        mission,
    })
}
