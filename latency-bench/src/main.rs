//! `latency-bench`: one-way latency between two processes for the project's samples,
//! over the shared-memory floor, iceoryx2 (busy-poll, WaitSet, the controller's wait),
//! a Unix datagram socket and UDP; then sensor to actuator through the real process
//! set, and the plain `clock_nanosleep` baseline the controller's wake-ups are held to.
//! Every timestamp is CLOCK_MONOTONIC; warm-up samples are left out of the figures;
//! lost and reordered samples are counted from sequence numbers.

mod bench;
mod closed_loop;
mod live_client;
mod mechanisms;
mod nmea_in;
mod stop;
mod targets;

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use mechanisms::{Mechanism, PayloadKind, RunSpec};
use runtime::rt::{CpuList, RtArgs};

/// Latency of the vessel's IPC, side by side with the machine's floor, UDS and UDP.
#[derive(Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    role: Option<Role>,
    #[command(flatten)]
    bench: BenchArgs,
}

#[derive(Subcommand)]
enum Role {
    /// (internal) the receiving process of a one-way run.
    #[command(hide = true)]
    Receive {
        #[command(flatten)]
        spec: RunSpec,
        #[command(flatten)]
        rt: RtArgs,
    },
    /// (internal) the plain clock_nanosleep baseline loop.
    #[command(hide = true)]
    Cyclic {
        #[arg(long)]
        rate: f64,
        #[arg(long)]
        count: u64,
        #[command(flatten)]
        rt: RtArgs,
    },
}

#[derive(clap::Args, Clone)]
pub(crate) struct BenchArgs {
    /// Samples measured per mechanism and payload (after the warm-up).
    #[arg(long, default_value_t = 4000)]
    samples: u64,
    /// Samples sent first and left out of the figures.
    #[arg(long, default_value_t = 400)]
    warmup: u64,
    /// Send rate of the one-way runs, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Payloads to carry (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [PayloadKind::VesselState, PayloadKind::ActuatorCommand])]
    payload: Vec<PayloadKind>,
    /// Mechanisms to measure (comma-separated; the floor is always measured).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = Mechanism::ALL)]
    mechanisms: Vec<Mechanism>,
    /// Closed-loop rates through the real process set, Hz (comma-separated; 0 = none).
    #[arg(long, value_delimiter = ',', default_values_t = [100.0, 1000.0])]
    closed_loop: Vec<f64>,
    /// Seconds measured per closed-loop run (after its warm-up).
    #[arg(long, default_value_t = 5.0)]
    closed_loop_seconds: f64,
    /// Runs of each closed loop (baseline, bare, launched, interleaved), their figures
    /// pooled, so that one noisy stretch of a shared machine does not decide a target.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    repeat: u64,
    /// Seconds of each closed-loop run left out of the figures.
    #[arg(long, default_value_t = 1.0)]
    closed_loop_warmup: f64,
    /// Seconds of NMEA fixes sent through bridge-proc (datagram in to VesselState out);
    /// 0 skips it.
    #[arg(long, default_value_t = 10.0)]
    nmea_seconds: f64,
    /// Skip the closed loops through `vessel launch` itself (recorder on, processes placed
    /// by the mission), run after each bare closed loop.
    #[arg(long)]
    no_launched: bool,
    /// Also run the 100 Hz loop through `vessel launch` with the shore link forwarding
    /// every sample of six services to a shore that watches, is stalled, or is killed
    /// (docs/shore.md); reports the controller's lateness of each.
    #[arg(long)]
    shore_link: bool,
    /// The loops through `vessel launch` also serve the live view, with a viewer
    /// subscribed to every channel (Foxglove's WebSocket protocol).
    #[arg(long)]
    live_view: bool,
    /// Two CPUs, sender/plant first and receiver/controller second; default the first
    /// two this process may use (no pinning with one).
    #[arg(long, value_parser = runtime::rt::parse_cpu_list)]
    cpus: Option<CpuList>,
    /// Do not pin anything.
    #[arg(long, conflicts_with = "cpus")]
    no_pin: bool,
    /// SCHED_FIFO priority for the senders, the blocking and time-triggered receivers,
    /// the process set and the baseline (spinning-only receivers stay on SCHED_OTHER).
    #[arg(long, value_name = "PRIO", value_parser = clap::value_parser!(u8).range(1..=99))]
    fifo: Option<u8>,
    /// The controller's wait: longest lead before the sample is due, us (the lead follows
    /// the measured wake-up lateness up to this).
    #[arg(long, default_value_t = 200.0)]
    max_wake_lead_us: f64,
    /// The controller's wait: longest spin past the due instant before blocking, us.
    #[arg(long, default_value_t = 50.0)]
    spin_past_due_us: f64,
    /// Write the whole result (options, machine, every histogram) as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Draw the latency distributions into this PNG.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Folder of plant-proc, controller-proc and reference-proc (default: beside this
    /// binary, built first when run through cargo).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
}

fn main() {
    runtime::process::run_process("latency-bench", || {
        let cli = Cli::parse();
        match cli.role {
            Some(Role::Receive { spec, rt }) => {
                apply_child_rt(&rt);
                mechanisms::receive_main(&spec)
            }
            Some(Role::Cyclic { rate, count, rt }) => {
                apply_child_rt(&rt);
                closed_loop::cyclic_main(rate, count)
            }
            None => bench::bench(cli.bench),
        }
        .map_err(|e| format!("{e:#}"))
    });
}

/// A child takes exactly the policy it is given: SCHED_OTHER unless told otherwise, even
/// when the bench itself runs under SCHED_FIFO.
fn apply_child_rt(rt: &RtArgs) {
    if rt.fifo.is_none() {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: plain syscall on the calling thread.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
    }
    rt.apply();
}
