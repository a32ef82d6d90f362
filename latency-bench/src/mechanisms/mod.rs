//! The one-way mechanisms, each a sender (in the bench's own process) and a receiver
//! (in a child process): the shared-memory floor, iceoryx2 three ways, UDS and UDP.

mod floor;
mod iceoryx;
mod socket;

use std::io::{BufRead, Write};
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::ValueEnum;
use latency_bench::payload::Payload;
use latency_bench::tracker::{Received, Tracker};
use runtime::clock::{monotonic_ns, sleep_until_ns};
use runtime::schedule::AdaptiveLead;

pub use floor::SharedRing;
pub use iceoryx::IoxSender;

/// The ways a sample goes from one process to another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mechanism {
    /// Samples handed over through shared memory with atomics (a ring indexed by one
    /// cache line); the reader spins.
    Floor,
    /// iceoryx2 publish-subscribe, the subscriber busy-polling.
    IoxPoll,
    /// iceoryx2, the subscriber asleep in a WaitSet until the publisher's event.
    IoxWaitset,
    /// iceoryx2 with the controller's time-triggered wait (sleep, bounded spin, block).
    IoxController,
    /// A Unix datagram socket, blocking receive.
    Uds,
    /// UDP on loopback, blocking receive.
    Udp,
}

impl Mechanism {
    pub const ALL: [Mechanism; 6] = [
        Mechanism::Floor,
        Mechanism::IoxPoll,
        Mechanism::IoxWaitset,
        Mechanism::IoxController,
        Mechanism::Uds,
        Mechanism::Udp,
    ];

    /// The name in the table.
    pub fn label(self) -> &'static str {
        match self {
            Mechanism::Floor => "floor: shared-memory ring",
            Mechanism::IoxPoll => "iceoryx2 busy-poll",
            Mechanism::IoxWaitset => "iceoryx2 WaitSet wake-up",
            Mechanism::IoxController => "iceoryx2 controller's wait",
            Mechanism::Uds => "Unix datagram socket",
            Mechanism::Udp => "UDP loopback",
        }
    }

    /// Whether the receiver spins without bound. Such a receiver is left on
    /// SCHED_OTHER: under SCHED_FIFO the kernel's RT throttling would stop it for 50 ms
    /// a second and it would starve its core's kernel threads.
    pub fn spins_unbounded(self) -> bool {
        matches!(self, Mechanism::Floor | Mechanism::IoxPoll)
    }

    pub fn cli_name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default()
    }
}

/// Which sample type a run carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PayloadKind {
    VesselState,
    ActuatorCommand,
}

impl PayloadKind {
    pub fn name(self) -> &'static str {
        match self {
            PayloadKind::VesselState => services::VesselState::NAME,
            PayloadKind::ActuatorCommand => services::ActuatorCommand::NAME,
        }
    }
    pub fn cli_name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default()
    }
}

/// What both sides of a run agree on.
#[derive(Debug, Clone, clap::Args)]
pub struct RunSpec {
    #[arg(long, value_enum)]
    pub mechanism: Mechanism,
    #[arg(long, value_enum)]
    pub payload: PayloadKind,
    /// Samples sent, warm-up included.
    #[arg(long)]
    pub count: u64,
    #[arg(long)]
    pub warmup: u64,
    #[arg(long)]
    pub rate: f64,
    /// iceoryx2 namespace of the run.
    #[arg(long)]
    pub namespace: String,
    /// The floor's shared-memory file.
    #[arg(long)]
    pub shm: PathBuf,
    /// The Unix socket's path.
    #[arg(long)]
    pub uds: PathBuf,
    /// The controller's wait: lead and spin window, us.
    #[arg(long)]
    pub max_wake_lead_us: f64,
    #[arg(long)]
    pub spin_past_due_us: f64,
    /// The sender's CPU, when pinned: the controller's wait spins without yielding when
    /// the receiver is pinned elsewhere, as the controller does (runtime::schedule::Relax).
    #[arg(long)]
    pub sender_cpu: Option<usize>,
}

impl RunSpec {
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate) as u64
    }
    /// The instant sample `k` is sent.
    pub fn due_ns(&self, start_ns: u64, k: u64) -> u64 {
        start_ns + k * self.period_ns()
    }
    /// The receiver stops waiting for stragglers at this instant.
    pub fn end_ns(&self, start_ns: u64) -> u64 {
        self.due_ns(start_ns, self.count) + 500_000_000
    }
    pub fn args(&self) -> Vec<String> {
        let mut args = vec![
            "--mechanism".into(),
            self.mechanism.cli_name(),
            "--payload".into(),
            self.payload.cli_name(),
            "--count".into(),
            self.count.to_string(),
            "--warmup".into(),
            self.warmup.to_string(),
            "--rate".into(),
            self.rate.to_string(),
            "--namespace".into(),
            self.namespace.clone(),
            "--shm".into(),
            self.shm.display().to_string(),
            "--uds".into(),
            self.uds.display().to_string(),
            "--max-wake-lead-us".into(),
            self.max_wake_lead_us.to_string(),
            "--spin-past-due-us".into(),
            self.spin_past_due_us.to_string(),
        ];
        if let Some(cpu) = self.sender_cpu {
            args.extend(["--sender-cpu".into(), cpu.to_string()]);
        }
        args
    }
}

/// Samples every receiver can hold: a second at 1 kHz, as the floor's ring and the
/// sockets' kernel buffers do, so that a stall of the VM shows as latency, not loss. (The
/// project's control subscribers keep 16: a controller wants the newest state, not a
/// backlog.)
const RECEIVE_BUFFER: usize = 1024;

/// The sending side of one run, set up before the receiver starts.
pub enum Sender<P: Payload> {
    Floor(SharedRing),
    Iox(Box<IoxSender<P>>),
    Uds(UnixDatagram, PathBuf),
    Udp(std::net::UdpSocket),
}

impl<P: Payload> Sender<P> {
    pub fn new(spec: &RunSpec) -> Result<Self> {
        Ok(match spec.mechanism {
            Mechanism::Floor => Sender::Floor(SharedRing::map(&spec.shm, true)?),
            Mechanism::IoxPoll | Mechanism::IoxWaitset | Mechanism::IoxController => {
                Sender::Iox(Box::new(IoxSender::new(spec)?))
            }
            Mechanism::Uds => Sender::Uds(UnixDatagram::unbound()?, spec.uds.clone()),
            Mechanism::Udp => Sender::Udp(std::net::UdpSocket::bind("127.0.0.1:0")?),
        })
    }

    /// Called once the receiver is ready: connects to it.
    pub fn connect(&mut self, port: u16) -> Result<()> {
        match self {
            Sender::Iox(iox) => iox.outlet.refresh(),
            Sender::Udp(socket) => socket.connect(("127.0.0.1", port))?,
            Sender::Uds(socket, path) => socket.connect(&*path)?,
            Sender::Floor(_) => {}
        }
        Ok(())
    }

    /// Sends sample `k`, stamped with the send time.
    pub fn send(&self, k: u64, start_ns: u64) -> Result<()> {
        let stamp = || P::stamped(k, monotonic_ns(), start_ns);
        match self {
            Sender::Floor(slot) => slot.write(k, stamp().as_bytes()),
            Sender::Iox(iox) => {
                // Zero-copy: the sample is loaned first and written in place; the
                // latency runs from the written sample to the reader.
                iox.outlet.publish_with(stamp)?;
                if let Some(w) = &iox.wakeup {
                    w.notify();
                }
            }
            Sender::Uds(socket, _) => {
                socket.send(stamp().as_bytes())?;
            }
            Sender::Udp(socket) => {
                socket.send(stamp().as_bytes())?;
            }
        }
        Ok(())
    }
}

/// Sends every sample of the run on its schedule. Each send instant is hit by waking
/// early and spinning to it, as the plant does its ticks, so the controller's wait sees
/// samples on time; the send time itself is stamped in the sample.
pub fn send_all<P: Payload>(sender: &Sender<P>, spec: &RunSpec, start_ns: u64) -> Result<()> {
    let mut lead = AdaptiveLead::standard(200_000);
    for k in 0..spec.count {
        let due = spec.due_ns(start_ns, k);
        let lead_ns = lead.lead_ns();
        let wake = due.saturating_sub(lead_ns);
        if monotonic_ns() < wake {
            sleep_until_ns(wake);
            lead.observe(monotonic_ns().saturating_sub(wake));
        }
        while monotonic_ns() < due {
            std::hint::spin_loop();
        }
        sender.send(k, start_ns)?;
    }
    Ok(())
}

/// The span a receiver listened over, and what it spun, ns.
pub struct Window {
    pub start_ns: u64,
    pub end_ns: u64,
    pub spin_ns: u64,
}

impl Window {
    fn new(start_ns: u64, end_ns: u64) -> Self {
        Self {
            start_ns,
            end_ns,
            spin_ns: 0,
        }
    }
}

/// The child's side: set up, say "ready <port>", read "start <ns>", receive, print
/// "result <json>".
pub fn receive_main(spec: &RunSpec) -> Result<()> {
    match spec.payload {
        PayloadKind::VesselState => receive::<services::VesselState>(spec),
        PayloadKind::ActuatorCommand => receive::<services::ActuatorCommand>(spec),
    }
}

pub(crate) fn handshake(port: u16) -> Result<u64> {
    println!("ready {port}");
    std::io::stdout().flush()?;
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    line.trim()
        .strip_prefix("start ")
        .and_then(|n| n.parse().ok())
        .with_context(|| format!("expected `start <ns>` from the bench, got {line:?}"))
}

fn receive<P: Payload>(spec: &RunSpec) -> Result<()> {
    let mut tracker = Tracker::new(spec.count, spec.warmup);
    let window = match spec.mechanism {
        Mechanism::Floor => floor::receive::<P>(spec, &mut tracker)?,
        Mechanism::IoxPoll => iceoryx::receive_polling::<P>(spec, &mut tracker)?,
        Mechanism::IoxWaitset => iceoryx::receive_waitset::<P>(spec, &mut tracker)?,
        Mechanism::IoxController => iceoryx::receive_time_triggered::<P>(spec, &mut tracker)?,
        Mechanism::Uds => socket::receive_uds::<P>(spec, &mut tracker)?,
        Mechanism::Udp => socket::receive_udp::<P>(spec, &mut tracker)?,
    };
    let wall = monotonic_ns()
        .min(window.end_ns)
        .saturating_sub(window.start_ns);
    let result: Received = tracker.finish(window.spin_ns, wall);
    println!("result {}", serde_json::to_string(&result)?);
    Ok(())
}
