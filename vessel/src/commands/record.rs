//! `vessel record`: records a running set (started by systemd, say) until SIGINT/SIGTERM.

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
}

pub fn run(args: RecordArgs) -> Result<()> {
    let shutdown = runtime::shutdown::Shutdown::install().context("installing signal handlers")?;
    let options = vessel::launch::LaunchOptions {
        mission_file: args.mission.clone(),
        namespace: args.namespace.clone(),
        mode: None,
        time_scale: None,
        duration: None,
        max_restarts: None,
        bin_dir: None,
        record: None,
        verbose_children: false,
        faults: Vec::new(),
        timing: None,
    };
    let mission = vessel::launch::load_mission(&options)?;
    let names = services::ServiceNames::new(&mission.namespace)?;
    let info = vessel::recorder::MissionInfo::of(&mission)?;
    let stamp = vessel::recorder::utc_stamp(std::time::SystemTime::now());
    let path = args.out.join(format!("{}-{stamp}.mcap", mission.name));
    let planned = vessel::recorder::planned_path(&mission)?;
    let cpus = vessel::recorder::recorder_cpus(&mission);
    let recorder = vessel::recorder::Recorder::start(&names, &path, &info, planned, cpus)?;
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
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    notifier.stopping();
    let summary = recorder.finish()?;
    for (topic, n) in &summary.messages {
        println!("recorded {n} samples on {topic}");
    }
    Ok(())
}
