//! Reading a recorded run back: the controller telemetry of an MCAP file becomes the
//! same trace rows `vessel sim` produces, so any run is judged the same way.

use std::path::Path;

use anyhow::{bail, Context, Result};
use services::{ControllerStatus, ControllerTelemetry, EnvironmentTruth};

use crate::recorder::{MissionInfo, MISSION_TOPIC};
use crate::trace::TraceRow;

/// What a recording holds.
pub struct Recording {
    pub rows: Vec<TraceRow>,
    /// (mission time, sequence, flags) of every vessel state.
    pub states: Vec<(f64, u64, u32)>,
    /// (mission time, sequence, mode, sequence of the state it answers) of every
    /// actuator command.
    pub commands: Vec<(f64, u64, u32, u64)>,
    /// (mission time, sequence) of every reference sample.
    pub references: Vec<(f64, u64)>,
    pub last_status: Option<ControllerStatus>,
    pub last_plant_status: Option<services::PlantStatus>,
    /// The file ended without MCAP's footer (the recorder was killed): read up to there.
    pub truncated: bool,
    pub messages: u64,
    pub mission: Option<MissionInfo>,
    /// The rows carry the true boat beside the estimate (a recording with sensors
    /// simulated holds `plant_truth`).
    pub with_truth: bool,
}

impl Recording {
    /// Every stream in mission-time order. The sort is stable: samples stamped alike keep
    /// the order they were recorded in, and a recording already in order is unchanged.
    pub fn sort_by_time(&mut self) {
        self.rows.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.states.sort_by(|a, b| a.0.total_cmp(&b.0));
        self.commands.sort_by(|a, b| a.0.total_cmp(&b.0));
        self.references.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
}

/// What the judging keeps of a command: (mission time, sequence, mode, state answered).
fn command_row(c: &services::ActuatorCommand) -> (f64, u64, u32, u64) {
    let h = &c.header;
    (h.mission_time_s, h.sequence, c.mode, c.state_sequence)
}

/// The first bytes of every MCAP file.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A sample of the set from a message: CDR (recordings since the recorder wrote CDR) or
/// JSON (earlier ones), as its channel says.
fn decode_sample<T: serde::de::DeserializeOwned>(message: &mcap::Message) -> Result<T> {
    match message.channel.message_encoding.as_str() {
        "cdr" => Ok(crate::cdr::decode(&message.data)?),
        "json" => Ok(serde_json::from_slice(&message.data)?),
        other => bail!("message encoding `{other}` is not one the recorder writes"),
    }
}

/// The streams of a recording as they are read, before the rows are judged.
#[derive(Default)]
struct Streams {
    rows: Vec<TraceRow>,
    states: Vec<(f64, u64, u32)>,
    commands: Vec<(f64, u64, u32, u64)>,
    references: Vec<(f64, u64)>,
    last_status: Option<ControllerStatus>,
    last_plant_status: Option<services::PlantStatus>,
    mission: Option<MissionInfo>,
    truth: Vec<services::VesselState>,
    environment: Vec<EnvironmentTruth>,
}

impl Streams {
    /// Files one message under its stream. Only bad telemetry is an error: the rows are
    /// what the run is judged by.
    fn take(&mut self, message: &mcap::Message, path: &Path) -> Result<()> {
        let topic = &message.channel.topic;
        if topic.ends_with("/controller_telemetry") {
            let telemetry: ControllerTelemetry = decode_sample(message)
                .with_context(|| format!("bad telemetry message in {}", path.display()))?;
            self.rows.push(TraceRow::from(&telemetry));
        } else if topic.ends_with("/plant_truth") {
            self.truth
                .extend(decode_sample::<services::VesselState>(message).ok());
        } else if topic.ends_with("/environment_truth") {
            self.environment
                .extend(decode_sample::<EnvironmentTruth>(message).ok());
        } else if topic.ends_with("/vessel_state") {
            if let Ok(s) = decode_sample::<services::VesselState>(message) {
                self.states
                    .push((s.header.mission_time_s, s.header.sequence, s.flags));
            }
        } else if topic.ends_with("/actuator_command") {
            if let Ok(c) = decode_sample::<services::ActuatorCommand>(message) {
                self.commands.push(command_row(&c));
            }
        } else if topic.ends_with("/reference") && !topic.contains("/foxglove/") {
            if let Ok(r) = decode_sample::<services::ReferenceSample>(message) {
                self.references
                    .push((r.header.mission_time_s, r.header.sequence));
            }
        } else if topic == MISSION_TOPIC {
            self.mission = serde_json::from_slice(&message.data).ok();
        } else if topic.ends_with("/controller_status") {
            self.last_status = decode_sample(message).ok();
        } else if topic.ends_with("/plant_status") {
            self.last_plant_status = decode_sample(message).ok();
        }
        Ok(())
    }
}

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
    let mut streams = Streams::default();
    let (mut truncated, mut messages) = (false, 0);
    for message in stream {
        let Ok(message) = message else {
            truncated = true;
            break;
        };
        messages += 1;
        streams.take(&message, path)?;
    }
    let mut s = streams;
    if s.rows.is_empty() {
        bail!("{} holds no controller telemetry", path.display());
    }
    let with_truth = !s.truth.is_empty();
    if with_truth {
        s.rows = judged_on_truth(s.rows, s.truth, &s.states);
    }
    if !s.environment.is_empty() {
        s.rows = with_environment(s.rows, s.environment);
    }
    Ok(Recording {
        with_truth,
        rows: s.rows,
        states: s.states,
        commands: s.commands,
        references: s.references,
        last_status: s.last_status,
        last_plant_status: s.last_plant_status,
        truncated,
        messages,
        mission: s.mission,
    })
}

/// Rows with the water and air the boat was in nearest in mission time, as `vessel sim`
/// gives them: the plots then draw the velocity through the water and the disturbances.
fn with_environment(rows: Vec<TraceRow>, mut environment: Vec<EnvironmentTruth>) -> Vec<TraceRow> {
    environment.sort_by(|a, b| a.header.mission_time_s.total_cmp(&b.header.mission_time_s));
    let times: Vec<f64> = environment
        .iter()
        .map(|e| e.header.mission_time_s)
        .collect();
    rows.into_iter()
        .map(|row| {
            let e = nearest(&times, row.t).map(|i| environment[i]);
            crate::sim::with_environment(row, e)
        })
        .collect()
}

/// Rows of what the controller saw, re-judged on the true boat nearest in mission time,
/// with the estimate's error beside, as `vessel sim --sensors` reports them.
fn judged_on_truth(
    rows: Vec<TraceRow>,
    mut truth: Vec<services::VesselState>,
    states: &[(f64, u64, u32)],
) -> Vec<TraceRow> {
    truth.sort_by(|a, b| a.header.mission_time_s.total_cmp(&b.header.mission_time_s));
    let truth_times: Vec<f64> = truth.iter().map(|s| s.header.mission_time_s).collect();
    let mut state_times: Vec<(f64, u32)> = states.iter().map(|&(t, _, f)| (t, f)).collect();
    state_times.sort_by(|a, b| a.0.total_cmp(&b.0));
    let flag_times: Vec<f64> = state_times.iter().map(|s| s.0).collect();
    rows.into_iter()
        .map(|row| {
            let flags = nearest(&flag_times, row.t).map_or(0, |i| state_times[i].1);
            let seen = services::VesselState {
                x: row.x,
                y: row.y,
                psi: row.psi,
                u: row.u,
                v: row.v,
                r: row.r,
                flags,
                ..Default::default()
            };
            let i = nearest(&truth_times, row.t).unwrap_or(0);
            crate::sim::with_truth(row, &truth[i], &seen)
        })
        .collect()
}

/// Index of the time in sorted `times` nearest to `t`.
fn nearest(times: &[f64], t: f64) -> Option<usize> {
    let i = times.partition_point(|&x| x < t);
    match (i.checked_sub(1), times.get(i)) {
        (Some(a), Some(&b)) => Some(if t - times[a] <= b - t { a } else { i }),
        (Some(a), None) => Some(a),
        (None, Some(_)) => Some(i),
        (None, None) => None,
    }
}
