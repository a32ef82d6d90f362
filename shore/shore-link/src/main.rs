//! `shore-link`: the set's link to the shore over Zenoh (docs/shore.md). Takes the
//! mission's `[zenoh]` table (or its defaults); `--listen` and `--credentials`
//! override it.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use runtime::ipc::create_node;
use runtime::mission_zenoh::{check_endpoint, ZenohSection};
use runtime::process::CommonArgs;
use runtime::Mode;
use shore_link::link::ShoreLink;
use shore_link::session::{self, Endpoints};
use tracing::info;

/// How often the link drains the set's services.
const PUMP_EVERY: Duration = Duration::from_millis(10);

/// Forwards the set's services to the shore over Zenoh; takes its orders.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (overrides [zenoh] listen).
    #[arg(long, value_name = "ENDPOINT", value_parser = endpoint)]
    listen: Option<String>,
    /// user:password file the shore must authenticate against (overrides [zenoh]
    /// credentials); without one no order is taken.
    #[arg(long, value_name = "FILE")]
    credentials: Option<PathBuf>,
}

fn endpoint(text: &str) -> Result<String, String> {
    check_endpoint(text).map(|_| text.to_owned())
}

fn main() {
    runtime::process::run_process("shore-link", || run(Cli::parse()));
}

fn run(cli: Cli) -> Result<()> {
    let (setup, shutdown) = cli.common.start_background("shore-link")?;
    let mission = &setup.mission;
    let mut section = mission.zenoh.clone().unwrap_or_else(ZenohSection::default);
    if let Some(listen) = cli.listen {
        section.listen = vec![listen];
    }
    let credentials = cli
        .credentials
        .or_else(|| section.credentials.as_ref().map(|c| mission.resolve(c)));
    let endpoints = Endpoints {
        listen: section.listen.clone(),
        connect: section.connect.clone(),
    };
    let config = session::vessel_config(&endpoints, credentials.as_deref())?;
    let zenoh = session::open(config, &format!("listening on {:?}", endpoints.listen))?;
    let node = create_node(&setup.names, "shore-link")?;
    let forwarded = section.forwarded();
    let mut link = ShoreLink::open(
        &node,
        &zenoh,
        &setup.names,
        &forwarded,
        credentials.is_some(),
        setup.clock,
    )
    .context("opening the link")?;
    info!(
        "shore-link up: namespace {}, listening on {:?}, forwarding {forwarded:?}, {}",
        setup.names.namespace(),
        endpoints.listen,
        if credentials.is_some() {
            "orders from authenticated peers"
        } else {
            "no orders (no credentials file)"
        }
    );
    let mut notifier = runtime::notify::Notifier::from_env();
    notifier.ready();
    // Realtime: done a second after the mission's end, its last samples forwarded.
    let end = (mission.mode == Mode::Realtime).then_some(mission.duration + 1.0);
    while !shutdown.requested() && end.is_none_or(|end| setup.clock.now() < end) {
        link.pump()?;
        notifier.kick();
        std::thread::sleep(PUMP_EVERY);
    }
    notifier.stopping();
    link.pump()?;
    let c = link.counts;
    info!(
        "shore-link stopping: {} samples forwarded, {} decimated, {} puts failed; orders {} accepted, {} refused",
        c.forwarded, c.decimated, c.put_errors, c.orders_accepted, c.orders_refused
    );
    drop(link);
    drop(node);
    let _ = zenoh::Wait::wait(zenoh.close());
    Ok(())
}
