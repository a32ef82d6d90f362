//! `vessel record`: records a running set (started by systemd, say) until SIGINT/SIGTERM;
//! with `--zenoh`, a vessel's set from the shore over its shore link (docs/shore.md).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use tracing::info;

#[derive(Args)]
pub struct RecordArgs {
    /// Mission file of the running set (for its namespace and steady window).
    #[arg(long, value_name = "FILE")]
    mission: Option<PathBuf>,
    /// Service namespace (overrides the mission's).
    #[arg(long, value_name = "NAME")]
    namespace: Option<String>,
    /// Folder for the recording; the file is named after the mission and the start time.
    #[arg(long, value_name = "DIR", default_value = "out/records")]
    out: PathBuf,
    /// Record to this file instead of a named one in --out.
    #[arg(long, value_name = "FILE")]
    file: Option<PathBuf>,
    /// lockstep or realtime (overrides the mission's).
    #[arg(long, value_name = "MODE", value_parser = runtime::mission::parse_enum::<runtime::Mode>)]
    mode: Option<runtime::Mode>,
    /// Mission seconds per wall second (overrides the mission's).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    time_scale: Option<f64>,
    /// Mission length, s (overrides the mission's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// The launcher's recorder: at a clean stop, what was recorded goes to this file as
    /// JSON.
    #[arg(long, value_name = "FILE", hide = true)]
    summary: Option<PathBuf>,
    /// The launcher's recorder: says `live <port>` (when serving the live view) and then
    /// `ready` on stdout once every subscription is in place, and nothing else there.
    #[arg(long, hide = true)]
    ready: bool,
    /// Record from the shore: the vessel's shore-link endpoint, e.g. tcp/10.0.0.2:7447.
    #[arg(long, value_name = "ENDPOINT", value_parser = endpoint)]
    zenoh: Option<String>,
    /// Serve the live view (Foxglove's WebSocket protocol) on ADDR too (default
    /// 127.0.0.1:8765).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = vessel::live::DEFAULT_LIVE_ADDR, value_parser = live_addr)]
    live: Option<String>,
    /// With --zenoh: a file with the shore's `user:password` line.
    #[arg(long, value_name = "FILE", requires = "zenoh")]
    credentials: Option<PathBuf>,
    /// With --zenoh: stop once no sample came for this long, s (the mission ended).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 10.0,
        requires = "zenoh"
    )]
    idle_timeout: f64,
}

fn live_addr(text: &str) -> Result<String, String> {
    vessel::live::parse_addr(text).map(|_| text.to_owned())
}

fn endpoint(text: &str) -> Result<String, String> {
    runtime::mission_zenoh::check_endpoint(text).map(|_| text.to_owned())
}

pub fn run(args: RecordArgs) -> Result<()> {
    let shutdown = runtime::shutdown::Shutdown::install().context("installing signal handlers")?;
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: args.mode,
        time_scale: args.time_scale,
        duration: args.duration,
        max_restarts: None,
        bin_dir: None,
        record: None,
        verbose_children: false,
        child_logs: None,
        zenoh: None,
        live: None,
        live_port: None,
        faults: Vec::new(),
        timing: None,
    };
    let mission = vessel::launch::load_mission(&options)?;
    let names = services::ServiceNames::new(&mission.namespace)?;
    let info = vessel::recorder::MissionInfo::of(&mission)?;
    let stamp = vessel::recorder::utc_stamp(std::time::SystemTime::now());
    let path = args
        .file
        .clone()
        .unwrap_or_else(|| args.out.join(format!("{}-{stamp}.mcap", mission.name)));
    let planned = vessel::recorder::planned_path(&mission)?;
    if let Some(endpoint) = &args.zenoh {
        return record_from_shore(&args, endpoint, &names, &path, &info, &planned, &shutdown);
    }
    let placement = vessel::recorder::RecorderPlacement::of(&mission);
    let recorder = vessel::recorder::Recorder::start(
        &names,
        &path,
        &info,
        planned,
        placement,
        args.live.clone(),
    )?;
    if args.ready {
        say_ready(recorder.live_port);
    }
    info!(
        "recording namespace `{}` to {} until SIGINT or SIGTERM",
        mission.namespace,
        path.display()
    );
    // Under systemd (`Type=notify`, `WatchdogSec=`): up, and alive while it loops.
    let mut notifier = runtime::notify::Notifier::from_env();
    notifier.ready();
    while !shutdown.requested() {
        notifier.kick();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    notifier.stopping();
    let summary = recorder.finish()?;
    if let Some(file) = &args.summary {
        let text = serde_json::to_string(&summary)?;
        std::fs::write(file, text).with_context(|| format!("cannot write {}", file.display()))?;
    }
    if !args.ready {
        for (topic, n) in &summary.messages {
            println!("recorded {n} samples on {topic}");
        }
    }
    Ok(())
}

/// The launcher's handshake. Written without println!, which panics on a closed pipe:
/// a launcher that stopped reading must not take its recorder down.
fn say_ready(live_port: Option<u16>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Some(port) = live_port {
        let _ = writeln!(out, "live {port}");
    }
    let _ = writeln!(out, "ready");
    let _ = out.flush();
}

fn record_from_shore(
    args: &RecordArgs,
    endpoint: &str,
    names: &services::ServiceNames,
    path: &std::path::Path,
    info: &vessel::recorder::MissionInfo,
    planned: &[[f64; 2]],
    shutdown: &runtime::shutdown::Shutdown,
) -> Result<()> {
    if !(args.idle_timeout.is_finite() && args.idle_timeout > 0.0) {
        anyhow::bail!("--idle-timeout must be a positive number of seconds");
    }
    let Some(session) = connect(endpoint, args.credentials.as_deref(), shutdown)? else {
        return Ok(());
    };
    info!(
        "recording namespace `{}` from {endpoint} to {} until SIGINT, SIGTERM or {} s without a sample",
        names.namespace(),
        path.display(),
        args.idle_timeout
    );
    let when = vessel::shore_record::StopWhen {
        idle: std::time::Duration::from_secs_f64(args.idle_timeout),
        limit: None,
        live: args.live.clone(),
    };
    let summary =
        vessel::shore_record::record(&session, names, path, info, planned, when, shutdown)?;
    let _ = zenoh::Wait::wait(session.close());
    for (topic, n) in &summary.record.messages {
        let lost = summary.record.gaps.get(topic).copied().unwrap_or(0);
        println!("recorded {n} samples on {topic} ({lost} lost on the link)");
    }
    for (key, n) in &summary.refused {
        println!("refused {n} samples on {key}");
    }
    Ok(())
}

/// Connects to the vessel's link, trying again every second until it answers (the
/// shore may start first) or a stop is asked for (None).
fn connect(
    endpoint: &str,
    credentials: Option<&std::path::Path>,
    shutdown: &runtime::shutdown::Shutdown,
) -> Result<Option<zenoh::Session>> {
    let started = std::time::Instant::now();
    let mut told = std::time::Duration::ZERO;
    while !shutdown.requested() {
        let config = shore_link::session::shore_config(endpoint, credentials)?;
        match shore_link::session::open(config, &format!("connecting to {endpoint}")) {
            Ok(session) => return Ok(Some(session)),
            Err(e) if started.elapsed() >= told => {
                tracing::warn!(
                    "{e}; trying again every second (is the vessel up, are the credentials its?)"
                );
                told += std::time::Duration::from_secs(30);
            }
            Err(_) => {}
        }
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
    Ok(None)
}
