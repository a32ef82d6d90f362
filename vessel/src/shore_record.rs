//! The shore's recorder (`vessel record --zenoh`, docs/shore.md): subscribes to a
//! vessel's keys over Zenoh and writes the same MCAP recording the vessel's own
//! recorder writes (same topics, schemas and 3D channels), at the rates the link
//! forwards. A payload of another layout, size or an invalid value is refused and
//! counted, never recorded.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, EnvironmentTruth, GnssSample,
    HeadingSample, PlantStatus, ReferenceSample, ServiceNames, VesselState,
};
use shore_link::wire::{self, WireError, WireSample};
use tracing::{info, warn};
use zenoh::Wait;

use crate::recorder::{ChannelLog, MissionInfo, RecordSummary, Recorded, Sink};

/// When the recording ends, and whether it is also served live.
#[derive(Debug, Clone, Default)]
pub struct StopWhen {
    /// No sample for this long, once samples came: the mission is over.
    pub idle: Duration,
    /// At most this long in all.
    pub limit: Option<Duration>,
    /// Serve the live view (`vessel::live`) on this `host:port` as well.
    pub live: Option<String>,
}

/// What the shore saw.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ShoreSummary {
    pub record: RecordSummary,
    /// Payloads refused per key (foreign layout, wrong size, invalid value).
    pub refused: BTreeMap<String, u64>,
}

trait KeyChannel {
    /// Writes one payload received on the key.
    fn take(
        &mut self,
        sink: &mut Sink,
        encoding: &str,
        payload: &[u8],
        link_sequence: Option<u64>,
    ) -> Result<(), KeyError>;
}

enum KeyError {
    Wire(WireError),
    Write(anyhow::Error),
}

struct ZenohChannel<T: Recorded + WireSample> {
    log: ChannelLog<T>,
}

impl<T: Recorded + WireSample> KeyChannel for ZenohChannel<T> {
    fn take(
        &mut self,
        sink: &mut Sink,
        encoding: &str,
        payload: &[u8],
        link_sequence: Option<u64>,
    ) -> Result<(), KeyError> {
        let sample: T = wire::from_bytes(encoding, payload).map_err(KeyError::Wire)?;
        // The link's own count shows what the network lost; the samples' sequence
        // numbers skip by design (decimation).
        if let Some(k) = link_sequence {
            self.log.observe(&mut sink.summary, k);
        }
        self.log
            .write(sink, &sample, wall_ns())
            .map_err(KeyError::Write)
    }
}

fn channel<T: Recorded + WireSample>(
    sink: &mut Sink,
    service: &str,
    visual: bool,
) -> Result<Box<dyn KeyChannel>> {
    Ok(Box::new(ZenohChannel::<T> {
        log: ChannelLog::open(sink, service, visual)?,
    }))
}

/// The channel of a service leaf, on its first sample.
fn open_leaf(
    sink: &mut Sink,
    names: &ServiceNames,
    leaf: &str,
) -> Result<Option<Box<dyn KeyChannel>>> {
    Ok(Some(match leaf {
        "vessel_state" => channel::<VesselState>(sink, &names.vessel_state(), true)?,
        "plant_truth" => channel::<VesselState>(sink, &names.plant_truth(), false)?,
        "environment_truth" => {
            channel::<EnvironmentTruth>(sink, &names.environment_truth(), false)?
        }
        "reference" => channel::<ReferenceSample>(sink, &names.reference(), true)?,
        "actuator_command" => channel::<ActuatorCommand>(sink, &names.actuator_command(), true)?,
        "controller_status" => channel::<ControllerStatus>(sink, &names.controller_status(), true)?,
        "controller_telemetry" => {
            channel::<ControllerTelemetry>(sink, &names.controller_telemetry(), true)?
        }
        "plant_status" => channel::<PlantStatus>(sink, &names.plant_status(), true)?,
        "sensors/gnss" => channel::<GnssSample>(sink, &names.gnss(), false)?,
        "sensors/heading" => channel::<HeadingSample>(sink, &names.heading(), false)?,
        _ => return Ok(None),
    }))
}

fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Records what `session` receives of `names`' keys to `path` until `stop` or `when`.
pub fn record(
    session: &zenoh::Session,
    names: &ServiceNames,
    path: &Path,
    mission: &MissionInfo,
    planned_path: &[[f64; 2]],
    when: StopWhen,
    stop: &runtime::shutdown::Shutdown,
) -> Result<ShoreSummary> {
    let mut sink = Sink::create(path, names, mission, planned_path)?;
    if let Some(addr) = &when.live {
        sink.serve_live(addr)?;
    }
    let keys = wire::key(names.namespace(), "**");
    let subscriber = session
        .declare_subscriber(&keys)
        .with(zenoh::handlers::FifoChannel::new(1 << 16))
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to {keys}: {e}"))?;
    let mut channels: BTreeMap<String, Option<Box<dyn KeyChannel>>> = BTreeMap::new();
    let mut refused = BTreeMap::new();
    let (started, mut last_sample, mut last_flush) =
        (Instant::now(), None::<Instant>, Instant::now());
    while !stop.requested()
        && last_sample.is_none_or(|t| t.elapsed() < when.idle)
        && when.limit.is_none_or(|l| started.elapsed() < l)
    {
        let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let key = sample.key_expr().as_str().to_owned();
        let Some(leaf) = wire::leaf_of(names.namespace(), &key) else {
            continue;
        };
        if !channels.contains_key(leaf) {
            let opened = open_leaf(&mut sink, names, leaf)?;
            channels.insert(leaf.to_owned(), opened);
        }
        // Keys of the link's own (order acknowledgements) are not samples.
        let Some(Some(channel)) = channels.get_mut(leaf) else {
            continue;
        };
        last_sample = Some(Instant::now());
        let encoding = sample.encoding().to_string();
        let attachment = sample.attachment().map(|a| a.to_bytes());
        let link_sequence = wire::link_sequence(attachment.as_deref());
        match channel.take(
            &mut sink,
            &encoding,
            &sample.payload().to_bytes(),
            link_sequence,
        ) {
            Ok(()) => {}
            Err(KeyError::Write(e)) => return Err(e.context(format!("writing {}", path.display()))),
            Err(KeyError::Wire(e)) => {
                let count = refused.entry(key.clone()).or_insert(0u64);
                if *count == 0 {
                    warn!("refused a sample on {key}: {e}");
                }
                *count += 1;
            }
        }
        if last_flush.elapsed() > Duration::from_secs(1) {
            sink.flush()?;
            last_flush = Instant::now();
        }
    }
    drop(subscriber);
    let record = sink.finish().context("closing the recording")?;
    info!("shore recording {} closed", path.display());
    Ok(ShoreSummary { record, refused })
}
