//! The one-way mechanisms, each a sender (in the bench's own process) and a receiver
//! (in a child process): the shared-memory floor, iceoryx2 three ways, UDS and UDP.

use std::io::{BufRead, Write};
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use iceoryx2::prelude::*;
use latency_bench::payload::Payload;
use latency_bench::tracker::{Received, Tracker};
use runtime::clock::{monotonic_ns, sleep_until_ns};
use runtime::ipc::{create_node, open_event, Inbox, Inlet, Outlet, Wakeup};
use runtime::schedule::{AdaptiveLead, TimeTriggered, WaitHooks};
use services::ServiceNames;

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
        vec![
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
        ]
    }
}

// ---------------------------------------------------------------------------------
// The floor: a single-producer single-consumer ring in shared memory. The write index
// sits alone on its cache line; the payloads follow in 128-byte slots. Handing one
// sample over is one payload write, one release store, and the reader's acquire load:
// what any shared-memory IPC costs at least. A ring rather than one slot, so that a
// reader descheduled for a moment reads late instead of losing samples.

/// Samples every receiver can hold: a second at 1 kHz, as the floor's ring and the
/// sockets' kernel buffers do, so that a stall of the VM shows as latency, not loss. (The
/// project's control subscribers keep 16: a controller wants the newest state, not a
/// backlog.)
const RECEIVE_BUFFER: usize = 1024;

/// 1024 slots ride out a reader stalled for a second at 1 kHz (this VM has stalled one
/// for 63 ms, which lapped a 64-slot ring).
const RING_SLOTS: u64 = 1024;
const SLOT_STRIDE: usize = 128;
const RING_OFFSET: usize = 64;
const RING_BYTES: usize = RING_OFFSET + RING_SLOTS as usize * SLOT_STRIDE;

pub struct SharedRing {
    ptr: *mut u8,
}

impl SharedRing {
    /// Maps `path`, creating it (zeroed) when `create`.
    pub fn map(path: &Path, create: bool) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(create)
            .truncate(create)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        if create {
            file.set_len(RING_BYTES as u64)?;
        }
        use std::os::fd::AsRawFd;
        // SAFETY: a shared mapping of a file we hold open, of the length we set; it
        // stays valid after the file is closed.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                RING_BYTES,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            bail!(
                "mmap {}: {}",
                path.display(),
                std::io::Error::last_os_error()
            );
        }
        Ok(Self { ptr: ptr.cast() })
    }

    /// Samples written so far.
    fn head(&self) -> &AtomicU64 {
        // SAFETY: the mapping is page-aligned and outlives &self; an AtomicU64 may alias
        // memory another process accesses atomically.
        unsafe { &*self.ptr.cast::<AtomicU64>() }
    }

    fn slot(&self, k: u64) -> *mut u8 {
        // SAFETY: the slot index is below RING_SLOTS, so the slot ends within RING_BYTES.
        unsafe {
            self.ptr
                .add(RING_OFFSET + (k % RING_SLOTS) as usize * SLOT_STRIDE)
        }
    }

    /// Writer: sample k into its slot, then publish it.
    pub fn write(&self, k: u64, bytes: &[u8]) {
        let slot = self.slot(k);
        for (i, b) in bytes.iter().take(SLOT_STRIDE).enumerate() {
            // SAFETY: within the slot; volatile, because another process reads it.
            unsafe { slot.add(i).write_volatile(*b) };
        }
        self.head().store(k + 1, Ordering::Release);
    }

    /// Reader: the next sample after `tail` into `out`, advancing `tail`. A reader more
    /// than the ring behind skips what was overwritten (counted lost by sequence).
    pub fn try_read(&self, tail: &mut u64, out: &mut [u8]) -> bool {
        let head = self.head().load(Ordering::Acquire);
        if head == *tail {
            return false;
        }
        if head - *tail > RING_SLOTS {
            *tail = head - RING_SLOTS;
        }
        let slot = self.slot(*tail);
        for (i, b) in out.iter_mut().take(SLOT_STRIDE).enumerate() {
            // SAFETY: as in `write`.
            *b = unsafe { slot.add(i).read_volatile() };
        }
        fence(Ordering::Acquire);
        // Overwritten while being read: drop it.
        let intact = self.head().load(Ordering::Relaxed) - *tail <= RING_SLOTS;
        *tail += 1;
        intact
    }
}

impl Drop for SharedRing {
    fn drop(&mut self) {
        // SAFETY: unmapping the mapping made in `map`.
        unsafe { libc::munmap(self.ptr.cast(), RING_BYTES) };
    }
}

// ---------------------------------------------------------------------------------
// Senders (the bench's process).

/// The sending side of one run, set up before the receiver starts.
pub enum Sender<P: Payload> {
    Floor(SharedRing),
    Iox(Box<IoxSender<P>>),
    Uds(UnixDatagram, PathBuf),
    Udp(std::net::UdpSocket),
}

/// iceoryx2's sending side: the node must outlive its ports.
pub struct IoxSender<P: Payload> {
    outlet: Outlet<P>,
    wakeup: Option<Wakeup>,
    _node: Node<ipc::Service>,
}

pub fn wakeup_service(names: &ServiceNames) -> String {
    names.event("bench-receiver")
}

impl<P: Payload> Sender<P> {
    pub fn new(spec: &RunSpec) -> Result<Self> {
        Ok(match spec.mechanism {
            Mechanism::Floor => Sender::Floor(SharedRing::map(&spec.shm, true)?),
            Mechanism::IoxPoll | Mechanism::IoxWaitset | Mechanism::IoxController => {
                let names = ServiceNames::new(&spec.namespace)?;
                let node = create_node(&names, "latency-bench-sender")?;
                let outlet = Outlet::<P>::new(&node, &P::service(&names))?;
                let wakeup = (spec.mechanism != Mechanism::IoxPoll)
                    .then(|| Wakeup::new(&node, &wakeup_service(&names)))
                    .transpose()?;
                Sender::Iox(Box::new(IoxSender {
                    outlet,
                    wakeup,
                    _node: node,
                }))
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

// ---------------------------------------------------------------------------------
// Receivers (the child process).

/// The child's side: set up, say "ready <port>", read "start <ns>", receive, print
/// "result <json>".
pub fn receive_main(spec: &RunSpec) -> Result<()> {
    match spec.payload {
        PayloadKind::VesselState => receive::<services::VesselState>(spec),
        PayloadKind::ActuatorCommand => receive::<services::ActuatorCommand>(spec),
    }
}

fn handshake(port: u16) -> Result<u64> {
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
    let size = std::mem::size_of::<P>();
    let mut spin_ns = 0u64;
    let (start_ns, end_ns) = match spec.mechanism {
        Mechanism::Floor => {
            let ring = SharedRing::map(&spec.shm, false)?;
            let start = handshake(0)?;
            let end = spec.end_ns(start);
            let mut bytes = vec![0u8; size];
            let mut tail = 0;
            let mut polls = 0u32;
            while !tracker.complete() {
                if ring.try_read(&mut tail, &mut bytes) {
                    let now = monotonic_ns();
                    if let Some(p) = P::from_bytes(&bytes) {
                        let (seq, sent) = p.stamp(start);
                        tracker.on_sample(seq, now.saturating_sub(sent));
                    }
                }
                polls = polls.wrapping_add(1);
                if polls.is_multiple_of(4096) && monotonic_ns() > end {
                    break;
                }
                std::hint::spin_loop();
            }
            (start, end)
        }
        Mechanism::IoxPoll => {
            let (_names, _node, inlet) = iox_receiver::<P>(spec)?;
            let start = handshake(0)?;
            let end = spec.end_ns(start);
            let mut polls = 0u32;
            while !tracker.complete() {
                inlet.drain(|p| {
                    let now = monotonic_ns();
                    let (seq, sent) = p.stamp(start);
                    tracker.on_sample(seq, now.saturating_sub(sent));
                })?;
                polls = polls.wrapping_add(1);
                if polls.is_multiple_of(4096) && monotonic_ns() > end {
                    break;
                }
                std::hint::spin_loop();
            }
            (start, end)
        }
        Mechanism::IoxWaitset => {
            let (names, node, inlet) = iox_receiver::<P>(spec)?;
            let listener = open_event(&node, &wakeup_service(&names))?
                .listener_builder()
                .create()
                .map_err(|e| anyhow::anyhow!("listener: {e:?}"))?;
            let waitset = WaitSetBuilder::new()
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()
                .map_err(|e| anyhow::anyhow!("waitset: {e:?}"))?;
            let _guard = waitset
                .attach_notification(&listener)
                .map_err(|e| anyhow::anyhow!("waitset attach: {e:?}"))?;
            let start = handshake(0)?;
            let end = spec.end_ns(start);
            let mut failure = None;
            while !tracker.complete() && monotonic_ns() < end {
                waitset
                    .wait_and_process_once_with_timeout(
                        |_| {
                            let _ = listener.try_wait(|_| {});
                            if let Err(e) = inlet.drain(|p| {
                                let now = monotonic_ns();
                                let (seq, sent) = p.stamp(start);
                                tracker.on_sample(seq, now.saturating_sub(sent));
                            }) {
                                failure = Some(e);
                            }
                            CallbackProgression::Continue
                        },
                        Duration::from_millis(100),
                    )
                    .map_err(|e| anyhow::anyhow!("waitset: {e:?}"))?;
                if let Some(e) = failure.take() {
                    return Err(e.into());
                }
            }
            (start, end)
        }
        Mechanism::IoxController => {
            let (names, node, inlet) = iox_receiver::<P>(spec)?;
            let inbox = Inbox::new(&node, &wakeup_service(&names))?;
            let mut lead = AdaptiveLead::standard((spec.max_wake_lead_us * 1e3) as u64);
            let spin_past_due = (spec.spin_past_due_us * 1e3) as u64;
            let start = handshake(0)?;
            let end = spec.end_ns(start);
            for k in 0..spec.count {
                let due = spec.due_ns(start, k);
                let mut hooks = ControllerWait {
                    inlet: &inlet,
                    inbox: &inbox,
                    tracker: &mut tracker,
                    start_ns: start,
                    want: k,
                    error: None,
                };
                let lead_ns = lead.lead_ns();
                let wait = TimeTriggered {
                    lead_ns,
                    spin_window_ns: lead_ns + spin_past_due,
                };
                let out = wait.wait(due, due + spec.period_ns() / 2, &mut hooks);
                if let Some(e) = hooks.error {
                    return Err(e);
                }
                lead.observe_wait(&out);
                spin_ns += out.spin_ns;
            }
            // Stragglers.
            while !tracker.complete() && monotonic_ns() < end {
                inbox.wait(Duration::from_millis(10));
                inlet.drain(|p| {
                    let (seq, sent) = p.stamp(start);
                    tracker.on_sample(seq, monotonic_ns().saturating_sub(sent));
                })?;
            }
            (start, end)
        }
        Mechanism::Uds => {
            let _ = std::fs::remove_file(&spec.uds);
            let socket = UnixDatagram::bind(&spec.uds)
                .with_context(|| format!("binding {}", spec.uds.display()))?;
            socket.set_read_timeout(Some(Duration::from_millis(100)))?;
            let start = handshake(0)?;
            let end = spec.end_ns(start);
            receive_datagrams::<P>(&mut tracker, start, end, |buf| socket.recv(buf))?;
            let _ = std::fs::remove_file(&spec.uds);
            (start, end)
        }
        Mechanism::Udp => {
            let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
            socket.set_read_timeout(Some(Duration::from_millis(100)))?;
            let start = handshake(socket.local_addr()?.port())?;
            let end = spec.end_ns(start);
            receive_datagrams::<P>(&mut tracker, start, end, |buf| socket.recv(buf))?;
            (start, end)
        }
    };
    let wall = monotonic_ns().min(end_ns).saturating_sub(start_ns);
    let result: Received = tracker.finish(spin_ns, wall);
    println!("result {}", serde_json::to_string(&result)?);
    Ok(())
}

/// A socket's blocking receive loop (`recv` times out every 100 ms, so the end is seen).
fn receive_datagrams<P: Payload>(
    tracker: &mut Tracker,
    start: u64,
    end: u64,
    mut recv: impl FnMut(&mut [u8]) -> std::io::Result<usize>,
) -> Result<()> {
    let mut buf = vec![0u8; 2 * std::mem::size_of::<P>()];
    while !tracker.complete() && monotonic_ns() < end {
        match recv(&mut buf) {
            Ok(n) => {
                let now = monotonic_ns();
                if let Some(p) = P::from_bytes(&buf[..n]) {
                    let (seq, sent) = p.stamp(start);
                    tracker.on_sample(seq, now.saturating_sub(sent));
                }
            }
            Err(e) if is_timeout(&e) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    )
}

/// The receiving side of an iceoryx2 run: its names, node and subscriber.
fn iox_receiver<P: Payload>(
    spec: &RunSpec,
) -> Result<(ServiceNames, Node<ipc::Service>, Inlet<P>)> {
    let names = ServiceNames::new(&spec.namespace)?;
    let node = create_node(&names, "latency-bench-receiver")?;
    let inlet = Inlet::<P>::with_buffer(&node, &P::service(&names), RECEIVE_BUFFER)?;
    Ok((names, node, inlet))
}

/// The controller's wait over the bench's ports: the due sample is number `want`.
struct ControllerWait<'a, P: Payload> {
    inlet: &'a Inlet<P>,
    inbox: &'a Inbox,
    tracker: &'a mut Tracker,
    start_ns: u64,
    want: u64,
    error: Option<anyhow::Error>,
}

impl<P: Payload> WaitHooks for ControllerWait<'_, P> {
    fn poll(&mut self) -> bool {
        let (tracker, start) = (&mut *self.tracker, self.start_ns);
        if let Err(e) = self.inlet.drain(|p| {
            let now = monotonic_ns();
            let (seq, sent) = p.stamp(start);
            tracker.on_sample(seq, now.saturating_sub(sent));
        }) {
            self.error = Some(e.into());
            return true;
        }
        self.tracker.has(self.want)
    }
    fn block_until_ns(&mut self, deadline_ns: u64) {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        self.inbox.wait(Duration::from_nanos(left));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_ring_hands_over_in_order_and_skips_what_a_slow_reader_lost() {
        let path = std::env::temp_dir().join(format!("vtlc-ring-test-{}", std::process::id()));
        let writer = SharedRing::map(&path, true).unwrap();
        let reader = SharedRing::map(&path, false).unwrap();
        let (mut tail, mut out) = (0u64, [0u8; 8]);
        assert!(!reader.try_read(&mut tail, &mut out));
        for k in 0..3u64 {
            writer.write(k, &k.to_le_bytes());
        }
        for k in 0..3u64 {
            assert!(reader.try_read(&mut tail, &mut out));
            assert_eq!(u64::from_le_bytes(out), k);
        }
        // Lapped: more than a ring written, the reader resumes at the oldest still there.
        let last = 3 + RING_SLOTS + 7;
        for k in 3..last {
            writer.write(k, &k.to_le_bytes());
        }
        assert!(reader.try_read(&mut tail, &mut out));
        assert_eq!(u64::from_le_bytes(out), last - RING_SLOTS);
        drop((writer, reader));
        std::fs::remove_file(path).unwrap();
    }
}
