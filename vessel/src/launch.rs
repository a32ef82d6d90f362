//! `vessel launch`: starts the three processes and a recorder, supervises them (restart
//! with bounded back-off, like systemd's `Restart=on-failure` or a ROS 2 launch
//! `respawn`), stops everything cleanly on Ctrl-C or SIGTERM, and judges the run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use iceoryx2::prelude::ZeroCopySend;
use runtime::mission::Overrides;
use runtime::shutdown::Shutdown;
use runtime::{MissionConfig, Mode};
use services::{ProcessId, ServiceNames};
use tracing::{info, warn};

use crate::lock::NamespaceLock;
use crate::recorder::RecordSummary;
use crate::resume::ResumeFile;
use crate::segments::{segment, summary_file};
use crate::watch::{Heartbeats, Watch};

/// A lockstep set silent this long is stuck.
const NO_PROGRESS: Duration = Duration::from_secs(30);

/// A process that ran this long before dying restarts with the shortest back-off.
const STABLE_RUN: Duration = Duration::from_secs(10);

/// What to launch (default: the built-in mission as it is).
#[derive(Debug, Clone, Default)]
pub struct LaunchOptions {
    /// Mission file; none: the built-in default.
    pub mission_file: Option<PathBuf>,
    pub namespace: Option<String>,
    pub mode: Option<Mode>,
    pub time_scale: Option<f64>,
    /// Mission length, s (overrides the mission's).
    pub duration: Option<f64>,
    /// Restarts allowed per process (overrides the mission's `[supervisor]`).
    pub max_restarts: Option<u32>,
    /// Folder with the process binaries (default: beside this executable).
    pub bin_dir: Option<PathBuf>,
    /// Recording path (default: the mission's).
    pub record: Option<PathBuf>,
    /// Let the children's log lines through (off: only warnings and errors).
    pub verbose_children: bool,
    /// Append each child's log (stderr) to `<dir>/<binary>.log` instead of the
    /// launcher's stderr.
    pub child_logs: Option<PathBuf>,
    /// Faults to inject, at mission times (the kill campaign and its tests).
    pub faults: Vec<Fault>,
    /// The controller's and the plant's loop timing to files at exit (latency-bench).
    pub timing: Option<TimingOut>,
    /// The shore link's Zenoh endpoint (overrides or adds the mission's `[zenoh]`).
    pub zenoh: Option<String>,
    /// Serve the live view (Foxglove's WebSocket protocol) on this `host:port`.
    pub live: Option<String>,
    /// Told the live view's port once it listens (port 0 picks one).
    pub live_port: Option<std::sync::mpsc::Sender<u16>>,
}

/// Where the controller and the plant write their timing at exit, and the start-up they
/// leave out of it.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingOut {
    pub dir: PathBuf,
    pub warmup_s: f64,
}

impl TimingOut {
    /// The timing file of `process`, if it writes one.
    pub fn file(&self, process: ProcessId) -> Option<PathBuf> {
        (process != ProcessId::Reference)
            .then(|| self.dir.join(format!("{}-timing.json", process.name())))
    }

    fn args(&self, process: ProcessId) -> Vec<String> {
        self.file(process).map_or_else(Vec::new, |file| {
            vec![
                "--timing-out".into(),
                file.display().to_string(),
                "--timing-warmup".into(),
                self.warmup_s.to_string(),
            ]
        })
    }
}

/// A sample of no build of this project: what a publisher built from another layout
/// brings to a service.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("vessel.ForeignLayout.v0")]
struct ForeignLayout {
    header: services::Header,
    extra: [f64; 3],
}

/// Opens a publisher of [`ForeignLayout`] on the service `process` publishes: the
/// refusal's text, or why it was not the refusal expected.
fn foreign_publisher(namespace: &str, process: ProcessId) -> Result<String, String> {
    let names = ServiceNames::new(namespace).map_err(|e| e.to_string())?;
    let node = runtime::ipc::create_node(&names, "foreign-layout").map_err(|e| e.to_string())?;
    let service = match process {
        ProcessId::Reference => names.reference(),
        ProcessId::Controller => names.actuator_command(),
        ProcessId::Plant => names.vessel_state(),
    };
    match runtime::ipc::Outlet::<ForeignLayout>::new(&node, &service) {
        Err(e @ runtime::ipc::IpcError::IncompatibleLayout { .. }) => {
            info!("foreign layout refused: {e}");
            Ok(e.to_string())
        }
        Err(e) => Err(format!("refused, but not for its layout: {e}")),
        Ok(_) => Err(format!("a foreign layout was let onto {service}")),
    }
}

/// What a fault does to a process.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FaultKind {
    /// SIGKILL: a crash.
    Kill,
    /// SIGSTOP for this many wall seconds, then SIGCONT: a hang. One longer than the
    /// hang timeout is caught by the launcher and ends in a restart.
    Stop { wall_s: f64 },
    /// A busy thread on the process's CPUs (its `[scheduling]` table's) for this many
    /// wall seconds, at the same priority: a runaway neighbour.
    Hog { wall_s: f64 },
    /// Its checkpoint spoiled, then SIGKILL: the restarted process must refuse the file
    /// (garbage, or a valid one of another mission's epoch if `foreign`) and start
    /// without it.
    Checkpoint { foreign: bool },
    /// A publisher opened on the process's output service with another build's sample
    /// layout, as a process built from another version would: it must be refused, with
    /// the service and the layout named, and the set go on untouched.
    ForeignLayout,
    /// SIGKILL of the recorder (the fault's process is the plant, whose recorded states
    /// show the recording's gap): the recording so far must stay readable, the mission
    /// go on, and a restarted recorder record the rest.
    RecorderKill,
}

impl FaultKind {
    /// The process dies of it (and is restarted).
    pub fn kills(&self) -> bool {
        matches!(self, Self::Kill | Self::Checkpoint { .. })
    }

    /// The process stops running (dies, or hangs): the only kinds whose failsafe and
    /// hang detection are the fault's own. In another kind's slot either is the
    /// machine's doing (a stall), counted apart.
    pub fn silences(&self) -> bool {
        matches!(
            self,
            Self::Kill | Self::Stop { .. } | Self::Checkpoint { .. }
        )
    }

    /// Its name in tables.
    pub fn label(&self) -> &'static str {
        match self {
            Self::Kill => "kill",
            Self::Stop { .. } => "hang",
            Self::Hog { .. } => "cpu hog",
            Self::Checkpoint { foreign: false } => "corrupt checkpoint",
            Self::Checkpoint { foreign: true } => "foreign checkpoint",
            Self::ForeignLayout => "foreign layout",
            Self::RecorderKill => "recorder kill",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fault {
    /// Mission time of the fault, s.
    pub at: f64,
    pub process: ProcessId,
    pub kind: FaultKind,
}

/// A fault as it was carried out.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct InjectedFault {
    pub fault: Fault,
    /// Mission time at which the signal was sent, s.
    pub injected_at: f64,
    /// The launcher found the process hung and killed it.
    pub hang_detected: bool,
    /// A foreign-layout fault: iceoryx2's refusal as the set reports it, or None if
    /// the publisher was let in (or the fault is of another kind).
    pub refusal: Option<String>,
}

/// How one process fared.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ProcessReport {
    pub name: String,
    pub restarts: u32,
    pub exit_ok: bool,
    /// CPU time (user + system) over all its lives, s (from wait4 for finished lives).
    pub cpu_s: f64,
    /// cpu_s over the launch's wall time, % of one core.
    pub cpu_percent: f64,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LaunchOutcome {
    pub success: bool,
    pub reason: String,
    pub mission: String,
    pub namespace: String,
    pub wall_s: f64,
    pub processes: Vec<ProcessReport>,
    /// CPU of the launcher itself (supervisor), and of its recorder thread, s.
    pub launcher_cpu_s: f64,
    pub recorder_cpu_s: f64,
    pub record: RecordSummary,
    pub leftover_files: Vec<PathBuf>,
    pub faults: Vec<InjectedFault>,
    /// Processes the launcher found hung (silent beyond the hang timeout) and restarted.
    pub hangs_detected: u32,
}

struct Supervised {
    process: ProcessId,
    binary: PathBuf,
    args: Vec<String>,
    child: Option<Child>,
    restarts: u32,
    restart_at: Option<Instant>,
    done: bool,
    /// CPU seconds of finished lives, and the last reading of the current one.
    cpu_past: f64,
    cpu_now: f64,
    spawned_at: Instant,
    /// Deaths since the process last ran for [`STABLE_RUN`]; sets the back-off.
    quick_deaths: u32,
    /// A SIGSTOPped process to be continued at this instant.
    resume_at: Option<Instant>,
    /// Beside the set (the shore link, the recorder): restarted when it dies, never
    /// hang-checked, and the mission neither waits for it nor fails with it.
    auxiliary: bool,
    /// The recorder: the recording it writes, and how many lives it has had (each
    /// writes a segment of its own).
    recorder: Option<(PathBuf, u32)>,
    /// Spoil its checkpoint (foreign or garbage) before the next start: a fault.
    spoil_checkpoint: Option<bool>,
    /// The recorder's stdout, line by line, from its latest start.
    said: Option<mpsc::Receiver<String>>,
}

/// Reaps a child that has exited, with its exit status and exact CPU time (wait4's
/// rusage); None while it runs.
fn reap(pid: u32) -> Option<(ExitStatus, f64)> {
    use std::os::unix::process::ExitStatusExt;
    let mut status = 0;
    // SAFETY: rusage is plain data that wait4 fills in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on our own child's pid, non-blocking.
    let rc = unsafe { libc::wait4(pid as i32, &mut status, libc::WNOHANG, &mut usage) };
    if rc != pid as i32 {
        return None;
    }
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some((
        ExitStatus::from_raw(status),
        seconds(usage.ru_utime) + seconds(usage.ru_stime),
    ))
}

/// utime + stime of a running process, s, from /proc/<pid>/stat.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    Some(ticks / hz)
}

impl Supervised {
    fn binary_name(&self) -> String {
        if self.recorder.is_some() {
            return "recorder".into();
        }
        self.binary.file_name().map_or_else(
            || self.process.binary().into(),
            |n| n.to_string_lossy().into_owned(),
        )
    }

    fn new(process: ProcessId, binary: PathBuf, args: Vec<String>) -> Self {
        Self {
            process,
            binary,
            args,
            child: None,
            restarts: 0,
            restart_at: None,
            done: false,
            cpu_past: 0.0,
            cpu_now: 0.0,
            spawned_at: Instant::now(),
            quick_deaths: 0,
            resume_at: None,
            auxiliary: false,
            recorder: None,
            spoil_checkpoint: None,
            said: None,
        }
    }

    fn spawn(&mut self, verbose: bool, logs: Option<&Path>) -> Result<()> {
        let mut command = Command::new(&self.binary);
        command.args(&self.args).stdin(Stdio::null());
        if let Some((base, lives)) = &mut self.recorder {
            let (file, summary) = (segment(base, *lives), summary_file(base, *lives));
            command
                .arg("--file")
                .arg(file)
                .arg("--summary")
                .arg(summary);
            command.stdout(Stdio::piped());
            *lives += 1;
        }
        let launcher = std::process::id();
        // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid,
        // _exit), no allocation. A launcher that dies takes its set down cleanly: each
        // child gets SIGTERM (its clean stop), so none is orphaned; one whose launcher
        // died before the prctl took effect exits at once.
        unsafe {
            use std::os::unix::process::CommandExt;
            command.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                if libc::getppid() as u32 != launcher {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        if let Some(dir) = logs {
            let path = dir.join(format!("{}.log", self.binary_name()));
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .with_context(|| format!("cannot open {}", path.display()))?;
            command.stderr(file);
        }
        if !verbose {
            command.env(
                "RUST_LOG",
                std::env::var("RUST_LOG").unwrap_or_else(|_| "warn".into()),
            );
        }
        let mut child = command
            .spawn()
            .with_context(|| format!("cannot start {}", self.binary.display()))?;
        info!("started {} (pid {})", self.binary_name(), child.id());
        self.said = child.stdout.take().map(read_lines);
        self.child = Some(child);
        self.spawned_at = Instant::now();
        self.resume_at = None;
        Ok(())
    }

    fn signal(&self, signal: i32) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(child.id() as i32, signal) };
        }
    }
}

/// The lines a child writes to its stdout, read by a thread of their own until it
/// closes (a reader that stopped would leave the child blocked on a full pipe).
fn read_lines(stdout: std::process::ChildStdout) -> mpsc::Receiver<String> {
    use std::io::BufRead;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// How long a recorder may take to subscribe to every service.
const RECORDER_START: Duration = Duration::from_secs(30);

/// Waits for a just started recorder's `ready`: every subscription in place, so no
/// sample the set publishes from now on is missed. Its live view's port, if it serves
/// one; a later life serves it on the same port.
fn await_recorder(c: &mut Supervised) -> Result<Option<u16>> {
    let said = c
        .said
        .take()
        .context("the recorder's output is not connected")?;
    let deadline = Instant::now() + RECORDER_START;
    let mut port = None;
    loop {
        match said.recv_timeout(Duration::from_millis(50)) {
            Ok(line) if line == "ready" => break,
            Ok(line) => port = line.strip_prefix("live ").and_then(|p| p.parse().ok()),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let status = c.child.as_mut().map(|ch| ch.wait()).transpose()?;
                bail!(
                    "the recorder stopped before it was ready ({})",
                    status.map_or_else(|| "not running".into(), describe)
                );
            }
            Err(_) if Instant::now() > deadline => {
                bail!("the recorder was not ready after {RECORDER_START:?}")
            }
            Err(_) => {}
        }
    }
    if let (Some(port), Some(i)) = (port, c.args.iter().position(|a| a == "--live")) {
        let host = c.args[i + 1].rsplit_once(':').map_or("127.0.0.1", |h| h.0);
        c.args[i + 1] = format!("{host}:{port}");
    }
    Ok(port)
}

/// Where the process binaries are: beside this executable (cargo puts every workspace
/// binary in one target folder), or `VESSEL_BIN_DIR`.
pub fn default_bin_dir() -> Result<PathBuf> {
    if let Ok(dir) = std::env::var("VESSEL_BIN_DIR") {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let mut dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    // Test binaries live in target/<profile>/deps.
    if dir.ends_with("deps") {
        dir.pop();
    }
    Ok(dir)
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal}"),
        _ => "unknown status".into(),
    }
}

pub fn load_mission(options: &LaunchOptions) -> Result<MissionConfig> {
    let overrides = Overrides {
        namespace: options.namespace.clone(),
        mode: options.mode,
        time_scale: options.time_scale,
        duration: options.duration,
    };
    let mission = MissionConfig::open(options.mission_file.as_deref())?.edited(|m| {
        overrides.apply(m);
        if let Some(n) = options.max_restarts {
            m.supervisor.max_restarts = n;
        }
        if let Some(endpoint) = &options.zenoh {
            m.zenoh.get_or_insert_with(Default::default).listen = vec![endpoint.clone()];
        }
    })?;
    Ok(mission)
}

/// The launch's view of its processes, the faults still to inject and the failure, if
/// any, that ends the mission.
struct Supervisor<'a> {
    mission: &'a MissionConfig,
    options: &'a LaunchOptions,
    clock: runtime::MissionClock,
    children: Vec<Supervised>,
    /// Faults still to come, the next one last.
    pending_faults: Vec<Fault>,
    injected: Vec<InjectedFault>,
    hangs_detected: u32,
    started: Instant,
    failure: Option<String>,
}

impl Supervisor<'_> {
    fn child(&mut self, process: ProcessId) -> &mut Supervised {
        &mut self.children[process.index()]
    }

    fn recorder(&mut self) -> Option<&mut Supervised> {
        self.children.iter_mut().find(|c| c.recorder.is_some())
    }

    fn sample_cpu(&mut self) {
        for c in self.children.iter_mut() {
            if let Some(cpu) = c.child.as_ref().and_then(|ch| cpu_seconds(ch.id())) {
                c.cpu_now = cpu;
            }
        }
    }

    fn inject_due_faults(&mut self) {
        let now = self.clock.now();
        while self.pending_faults.last().is_some_and(|f| f.at <= now) {
            let fault = self.pending_faults.pop().expect("checked");
            let c = match fault.kind {
                FaultKind::RecorderKill => self.recorder(),
                _ => Some(self.child(fault.process)),
            };
            let Some(c) = c else {
                warn!(
                    "fault at {:.1} s skipped: this launch has no recorder",
                    fault.at
                );
                continue;
            };
            if c.child.is_none() || c.resume_at.is_some() {
                warn!(
                    "fault at {:.1} s skipped: {} is not running",
                    fault.at,
                    c.binary_name()
                );
                continue;
            }
            match fault.kind {
                FaultKind::Kill => c.signal(libc::SIGKILL),
                FaultKind::Stop { wall_s } => {
                    c.signal(libc::SIGSTOP);
                    c.resume_at = Some(Instant::now() + Duration::from_secs_f64(wall_s));
                }
                FaultKind::Checkpoint { foreign } => {
                    // Spoiled between its death and its restart, so that no save of
                    // its own can overwrite the spoiled file first.
                    c.spoil_checkpoint = Some(foreign);
                    c.signal(libc::SIGKILL);
                }
                FaultKind::Hog { wall_s } => {
                    let cpus = self.mission.scheduling.of(fault.process).cpus.clone();
                    hog(cpus, Duration::from_secs_f64(wall_s));
                }
                FaultKind::ForeignLayout => {}
                FaultKind::RecorderKill => c.signal(libc::SIGKILL),
            }
            let refusal = (fault.kind == FaultKind::ForeignLayout)
                .then(|| foreign_publisher(&self.mission.namespace, fault.process))
                .and_then(|r| r.inspect_err(|e| warn!("foreign layout: {e}")).ok());
            let target = match fault.kind {
                FaultKind::RecorderKill => "the recorder".to_owned(),
                _ => fault.process.to_string(),
            };
            info!(
                "fault: {:?} {target} at mission time {now:.2} s",
                fault.kind
            );
            self.injected.push(InjectedFault {
                fault,
                injected_at: now,
                hang_detected: false,
                refusal,
            });
        }
    }

    /// Lockstep has no clock to miss: a set that makes no progress at all for
    /// [`NO_PROGRESS`] is stuck, and the mission fails instead of hanging for ever.
    fn lockstep_stuck(&self, heartbeats: &Heartbeats) -> bool {
        self.mission.mode == Mode::Lockstep
            && self.started.elapsed() > NO_PROGRESS
            && ProcessId::ALL.iter().all(|&p| {
                self.children[p.index()].done
                    || heartbeats.silent_for(p).is_none_or(|s| s > NO_PROGRESS)
            })
    }

    /// Continues the processes whose hang is over; kills (for a restart) the ones silent
    /// beyond the hang timeout, in realtime, where each publishes on its own clock.
    fn handle_hangs(&mut self, heartbeats: &Heartbeats) {
        let hang_timeout = Duration::from_secs_f64(self.mission.supervisor.hang_timeout);
        let realtime = self.mission.mode == Mode::Realtime && self.clock.now() > 0.0;
        for c in self.children.iter_mut() {
            if c.child.is_none() || c.done {
                continue;
            }
            if c.resume_at.is_some_and(|at| Instant::now() >= at) {
                c.resume_at = None;
                c.signal(libc::SIGCONT);
            }
            if c.auxiliary {
                continue;
            }
            // Give a new process time to come up.
            let silent = heartbeats.silent_for(c.process);
            if realtime
                && c.spawned_at.elapsed() > 2 * hang_timeout
                && silent.is_none_or(|s| s > hang_timeout)
            {
                warn!(
                    "{} silent for over {hang_timeout:?}: hung; killing it for a restart",
                    c.binary_name()
                );
                c.signal(libc::SIGKILL);
                self.hangs_detected += 1;
                let process = c.process;
                if let Some(f) = self
                    .injected
                    .iter_mut()
                    .rev()
                    .find(|f| f.fault.process == process)
                {
                    f.hang_detected = true;
                }
                // Not again before the kill is reaped.
                c.spawned_at = Instant::now();
            }
        }
    }

    /// Reaps the processes that exited; restarts the ones that failed, with a back-off
    /// that doubles with each quick death and starts over once a process has run for a
    /// while (systemd's restart interval, in kind).
    fn reap_and_restart(&mut self) {
        let supervisor = &self.mission.supervisor;
        let verbose = self.options.verbose_children;
        let logs = self.options.child_logs.as_deref();
        let (namespace, epoch_ns) = (&self.mission.namespace, self.clock.epoch_ns);
        for c in self.children.iter_mut().filter(|c| !c.done) {
            if let Some(at) = c.restart_at {
                if Instant::now() >= at {
                    c.restart_at = None;
                    if let Some(foreign) = c.spoil_checkpoint.take() {
                        spoil_checkpoint(namespace, c.process, epoch_ns, foreign);
                    }
                    if let Err(e) = c.spawn(verbose, logs) {
                        self.failure = Some(format!("{e:#}"));
                    }
                }
                continue;
            }
            let Some((status, cpu)) = c.child.as_ref().and_then(|child| reap(child.id())) else {
                continue;
            };
            c.child = None;
            c.resume_at = None;
            c.cpu_past += cpu;
            c.cpu_now = 0.0;
            if status.success() {
                info!("{} finished", c.binary_name());
                c.done = true;
            } else if c.restarts < supervisor.max_restarts {
                if c.spawned_at.elapsed() > STABLE_RUN {
                    c.quick_deaths = 0;
                }
                let backoff = (supervisor.backoff_initial * 2f64.powi(c.quick_deaths as i32))
                    .min(supervisor.backoff_max);
                c.quick_deaths += 1;
                c.restarts += 1;
                warn!(
                    "{} died ({}); restart {} of {} in {backoff:.2} s",
                    c.binary_name(),
                    describe(status),
                    c.restarts,
                    supervisor.max_restarts
                );
                c.restart_at = Some(Instant::now() + Duration::from_secs_f64(backoff));
            } else if c.auxiliary {
                warn!(
                    "{} died ({}) after {} restarts; the mission goes on without it",
                    c.binary_name(),
                    describe(status),
                    c.restarts
                );
                c.done = true;
            } else {
                let why = format!(
                    "{} died ({}) after {} restarts",
                    c.binary_name(),
                    describe(status),
                    c.restarts
                );
                self.failure = Some(why);
            }
        }
    }

    /// Starts the recorder and waits until it is ready (`await_recorder`), telling the
    /// launch's caller the live view's port.
    fn start_recorder(&mut self) -> Result<()> {
        let (verbose, logs) = (
            self.options.verbose_children,
            self.options.child_logs.clone(),
        );
        let tell = self.options.live_port.clone();
        let recorder = self.recorder().context("no recorder")?;
        recorder.spawn(verbose, logs.as_deref())?;
        let port = await_recorder(recorder)?;
        if let (Some(port), Some(tell)) = (port, tell) {
            let _ = tell.send(port);
        }
        Ok(())
    }

    /// Supervises until every process finished, one failed for good, or a stop request.
    fn supervise(&mut self, watch: &Watch, shutdown: &Shutdown) {
        let mut last_cpu_sample = Instant::now();
        let set_done = |children: &[Supervised]| children.iter().all(|c| c.done || c.auxiliary);
        while self.failure.is_none() && !set_done(&self.children) {
            if last_cpu_sample.elapsed() >= Duration::from_millis(250) {
                last_cpu_sample = Instant::now();
                self.sample_cpu();
            }
            if shutdown.requested() {
                self.failure = Some("stopped by a signal before the mission ended".into());
                break;
            }
            self.inject_due_faults();
            watch.poll();
            if self.lockstep_stuck(&watch.beats) {
                self.failure = Some(format!(
                    "no progress for {NO_PROGRESS:?}: the lockstep set is stuck"
                ));
                break;
            }
            self.handle_hangs(&watch.beats);
            self.reap_and_restart();
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn reports(&self, wall_s: f64) -> Vec<ProcessReport> {
        self.children
            .iter()
            .map(|c| {
                let cpu_s = c.cpu_past + c.cpu_now;
                ProcessReport {
                    name: c.binary_name(),
                    restarts: c.restarts,
                    exit_ok: c.done,
                    cpu_s,
                    cpu_percent: 100.0 * cpu_s / wall_s.max(1e-9),
                }
            })
            .collect()
    }
}

/// The binaries of the set in `bin_dir`, each checked to exist.
fn binaries(options: &LaunchOptions, mission: &MissionConfig) -> Result<PathBuf> {
    let bin_dir = match &options.bin_dir {
        Some(dir) => dir.clone(),
        None => default_bin_dir()?,
    };
    for name in mission.binaries().into_iter().chain([RECORDER_BINARY]) {
        let binary = bin_dir.join(name);
        if !binary.exists() {
            bail!(
                "process binary {} not found; build the workspace first (cargo build --release --workspace) or set VESSEL_BIN_DIR",
                binary.display()
            );
        }
    }
    Ok(bin_dir)
}

/// The command line every process of the set gets: the mission, its overrides and the
/// mission clock's epoch.
fn common_args(
    mission: &MissionConfig,
    options: &LaunchOptions,
    epoch_ns: u64,
) -> Result<Vec<String>> {
    let mode = match mission.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let mut args: Vec<String> = [
        "--namespace",
        &mission.namespace,
        "--epoch-ns",
        &epoch_ns.to_string(),
        "--mode",
        mode,
        "--time-scale",
        &mission.time_scale.to_string(),
        "--duration",
        &mission.duration.to_string(),
    ]
    .map(str::to_owned)
    .into();
    if let Some(file) = &options.mission_file {
        let absolute = std::fs::canonicalize(file)
            .with_context(|| format!("cannot resolve {}", file.display()))?;
        args.extend(["--mission".to_owned(), absolute.display().to_string()]);
    }
    Ok(args)
}

/// The recorder is `vessel record`, run by the launcher as a process of its own.
const RECORDER_BINARY: &str = "vessel";

/// The recorder's command line: the mission and the launch's overrides of it.
fn recorder_args(options: &LaunchOptions) -> Result<Vec<String>> {
    let mut args = vec!["record".to_owned(), "--ready".to_owned()];
    if let Some(file) = &options.mission_file {
        let absolute = std::fs::canonicalize(file)
            .with_context(|| format!("cannot resolve {}", file.display()))?;
        args.extend(["--mission".to_owned(), absolute.display().to_string()]);
    }
    let mode = options.mode.map(|m| match m {
        Mode::Lockstep => "lockstep".to_owned(),
        Mode::Realtime => "realtime".to_owned(),
    });
    let overrides = [
        ("--namespace", options.namespace.clone()),
        ("--mode", mode),
        ("--time-scale", options.time_scale.map(|x| x.to_string())),
        ("--duration", options.duration.map(|x| x.to_string())),
        ("--live", options.live.clone()),
    ];
    for (flag, value) in overrides {
        if let Some(value) = value {
            args.extend([flag.to_owned(), value]);
        }
    }
    Ok(args)
}

/// In lockstep the set is one chain: a process computes while the other two poll for
/// its output. Unless the mission places them, all three go on one CPU (the last the
/// launcher may use), where their hand-offs are yields on one run queue, and the
/// recorder and the launcher keep to the others. The 2000 s paper circle on 2 CPUs
/// took 3.1-3.5 s, against 3.4-4.2 s spread over both (docs/latency.md, "Lockstep
/// speed"). The chosen CPU, if any.
fn place_lockstep_set(mission: &mut MissionConfig) -> Option<usize> {
    let s = &mission.scheduling;
    let placed = [&s.reference, &s.controller, &s.plant]
        .iter()
        .any(|p| p.cpus.is_some());
    let cpus = runtime::rt::current_affinity();
    if mission.mode != Mode::Lockstep || placed || cpus.len() < 2 {
        return None;
    }
    let cpu = *cpus.last()?;
    let s = &mut mission.scheduling;
    for p in [&mut s.reference, &mut s.controller, &mut s.plant] {
        p.cpus = Some(vec![cpu]);
    }
    Some(cpu)
}

/// The calling thread's CPUs, given back when a launch ends: a program that launches
/// again (the lockstep bench, a test) must not find itself still off the set's CPU,
/// nor start its next set there.
struct RestoreAffinity(Vec<usize>);

impl Drop for RestoreAffinity {
    fn drop(&mut self) {
        if !self.0.is_empty() {
            let _ = runtime::rt::set_affinity(&self.0);
        }
    }
}

/// The launcher (and what it starts without a placement of its own) stays off the
/// controller's CPUs, on `cpus`.
fn keep_off_the_controller(cpus: Option<&[usize]>) {
    if let Some(cpus) = cpus {
        if let Err(e) = runtime::rt::set_affinity(cpus) {
            warn!("launcher: CPU affinity {cpus:?} refused ({e})");
        }
    }
}

impl<'a> Supervisor<'a> {
    /// The set's three processes on `cpu` ([`place_lockstep_set`]), if one was chosen.
    fn pin_set(&mut self, cpu: Option<usize>) {
        let Some(cpu) = cpu else { return };
        for p in ProcessId::ALL {
            let args = &mut self.children[p.index()].args;
            args.extend(["--cpus".to_owned(), cpu.to_string()]);
        }
    }

    /// The set's three processes, not yet started, on the mission clock of `epoch_ns`.
    fn new(
        mission: &'a MissionConfig,
        options: &'a LaunchOptions,
        bin_dir: &Path,
        record_path: &Path,
        epoch_ns: u64,
    ) -> Result<Self> {
        let args = common_args(mission, options, epoch_ns)?;
        let mut pending_faults = options.faults.clone();
        pending_faults.sort_by(|a, b| b.at.total_cmp(&a.at));
        let child = |p: ProcessId| {
            let mut args = args.clone();
            args.extend(
                options
                    .timing
                    .as_ref()
                    .map(|t| t.args(p))
                    .unwrap_or_default(),
            );
            Supervised::new(p, bin_dir.join(mission.binary_of(p)), args)
        };
        let mut children: Vec<_> = ProcessId::ALL.map(child).into();
        if mission.plant.hil {
            // The simulated boat behind the bridge: supervised as the plant's role.
            let plant = ProcessId::Plant;
            children.push(Supervised::new(
                plant,
                bin_dir.join(plant.binary()),
                args.clone(),
            ));
        }
        if mission.zenoh.is_some() {
            let mut link_args = args.clone();
            if let Some(endpoint) = &options.zenoh {
                link_args.extend(["--listen".to_owned(), endpoint.clone()]);
            }
            let binary = bin_dir.join(runtime::mission_bridge::SHORE_LINK_BINARY);
            // Its role is nobody's: no fault, heartbeat or hang check addresses it.
            let mut link = Supervised::new(ProcessId::Plant, binary, link_args);
            link.auxiliary = true;
            children.push(link);
        }
        // Last: it is started first and stopped last (`launch`).
        let binary = bin_dir.join(RECORDER_BINARY);
        let mut recorder = Supervised::new(ProcessId::Plant, binary, recorder_args(options)?);
        recorder.auxiliary = true;
        recorder.recorder = Some((record_path.to_owned(), 0));
        children.push(recorder);
        Ok(Self {
            mission,
            options,
            clock: runtime::MissionClock {
                epoch_ns,
                time_scale: mission.time_scale,
            },
            children,
            pending_faults,
            injected: Vec::new(),
            hangs_detected: 0,
            started: Instant::now(),
            failure: None,
        })
    }
}

/// The mission clock's epoch: that of the same mission if its launcher died before its
/// end (the processes then resume from their checkpoints), else mission time 0 a moment
/// from now, so every process is up before the first tick.
fn mission_epoch(mission: &MissionConfig, resume: &ResumeFile) -> Result<u64> {
    let now = runtime::clock::monotonic_ns();
    if let Some(epoch_ns) = resume.unfinished(mission, now) {
        let at = (now - epoch_ns) as f64 * 1e-9 * mission.time_scale;
        warn!(
            "mission `{}` was left unfinished at about {at:.1} s of mission time by a launcher that died; resuming it from the checkpoints",
            mission.name
        );
        return Ok(epoch_ns);
    }
    let names = ServiceNames::new(&mission.namespace)?;
    // What another mission left is refused by the processes anyway; not kept either.
    runtime::process::remove_checkpoints(&runtime::process::default_state_dir(&names));
    let epoch_ns = match mission.mode {
        Mode::Lockstep => now,
        Mode::Realtime => {
            let epoch_ns = now + 500_000_000;
            resume.write(mission, epoch_ns)?;
            epoch_ns
        }
    };
    Ok(epoch_ns)
}

/// Runs a mission to its end (or to a stop request) and reports how it went.
pub fn launch(options: &LaunchOptions, shutdown: &Shutdown) -> Result<LaunchOutcome> {
    let mut mission = load_mission(options)?;
    let set_cpu = place_lockstep_set(&mut mission);
    let names = ServiceNames::new(&mission.namespace)?;
    let _lock = NamespaceLock::acquire(&mission.namespace)?;
    runtime::ipc::check_shared_memory(runtime::ipc::SET_SHARED_MEMORY_BYTES)?;
    let bin_dir = binaries(options, &mission)?;
    let record_path = options
        .record
        .clone()
        .unwrap_or_else(|| mission.record_path());
    // The recorder's own check, before anything starts: a mission it cannot describe.
    crate::recorder::MissionInfo::of(&mission)?;
    if let Some(timing) = &options.timing {
        // Made here: a process finding no folder at its exit would fail and be restarted.
        std::fs::create_dir_all(&timing.dir)
            .with_context(|| format!("cannot create {}", timing.dir.display()))?;
    }
    if let Some(dir) = &options.child_logs {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let _restore = RestoreAffinity(runtime::rt::current_affinity());
    keep_off_the_controller(
        crate::recorder::RecorderPlacement::of(&mission)
            .cpus
            .as_deref(),
    );
    let watch = Watch::open(&names)?;
    let resume = ResumeFile::of(&names);
    let epoch_ns = mission_epoch(&mission, &resume)?;
    let mut supervisor = Supervisor::new(&mission, options, &bin_dir, &record_path, epoch_ns)?;
    supervisor.pin_set(set_cpu);
    supervisor.start_recorder()?;
    // The mission's wall time starts with the set, as it did when the recorder was a
    // thread started before the supervisor.
    supervisor.started = Instant::now();
    info!(
        "launching mission `{}` ({:?}, {} s, time scale {}) in namespace `{}`",
        mission.name, mission.mode, mission.duration, mission.time_scale, mission.namespace
    );
    for child in supervisor.children.iter_mut().filter(|c| c.child.is_none()) {
        if let Err(e) = child.spawn(options.verbose_children, options.child_logs.as_deref()) {
            supervisor.failure = Some(format!("{e:#}"));
            break;
        }
    }
    supervisor.supervise(&watch, shutdown);
    drop(watch);
    // The set first, then the recorder: it records the set's last samples.
    let set = supervisor.children.len() - 1;
    stop_all(&mut supervisor.children[..set]);
    stop_all(&mut supervisor.children[set..]);
    resume.remove();
    runtime::process::remove_checkpoints(&runtime::process::default_state_dir(&names));
    let recorder = &supervisor.children[set];
    let lives = recorder.recorder.as_ref().map_or(0, |r| r.1);
    let mut record = crate::segments::finish(&record_path, lives)?;
    record.cpu_s = recorder.cpu_past + recorder.cpu_now;
    let leftover_files = settle_leftovers(&names);
    let wall_s = supervisor.started.elapsed().as_secs_f64();
    let recorder_cpu_s = record.cpu_s;
    let launcher_cpu_s = runtime::rt::process_cpu_seconds();
    Ok(LaunchOutcome {
        success: supervisor.failure.is_none(),
        processes: supervisor.reports(wall_s),
        reason: supervisor
            .failure
            .take()
            .unwrap_or_else(|| "mission completed".into()),
        mission: mission.name.clone(),
        namespace: mission.namespace.clone(),
        wall_s,
        launcher_cpu_s,
        recorder_cpu_s,
        record,
        leftover_files,
        faults: supervisor.injected,
        hangs_detected: supervisor.hangs_detected,
    })
}

/// A busy thread on `cpus` (anywhere, if None) for `length`: the CPU-hog fault.
fn hog(cpus: Option<Vec<usize>>, length: Duration) {
    let spawned = std::thread::Builder::new()
        .name("fault-hog".into())
        .spawn(move || {
            if let Some(cpus) = &cpus {
                if let Err(e) = runtime::rt::set_affinity(cpus) {
                    warn!("CPU hog: affinity {cpus:?} refused ({e}); it runs anywhere");
                }
            }
            let end = Instant::now() + length;
            while Instant::now() < end {
                std::hint::spin_loop();
            }
        });
    if let Err(e) = spawned {
        warn!("CPU hog not started: {e}");
    }
}

/// Overwrites `process`'s checkpoint: with bytes that do not parse, or (`foreign`) with
/// the same checkpoint carrying another mission's epoch.
fn spoil_checkpoint(namespace: &str, process: ProcessId, epoch_ns: u64, foreign: bool) {
    let Ok(names) = ServiceNames::new(namespace) else {
        return;
    };
    let dir = runtime::process::default_state_dir(&names);
    let file = runtime::checkpoint::CheckpointFile::new(&dir, process.name(), epoch_ns);
    let text = if foreign {
        let mut envelope = std::fs::read_to_string(file.path())
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or_else(|| serde_json::json!({"mission_time": 0.0, "data": {}}));
        envelope["epoch_ns"] = (epoch_ns ^ 0x5a5a).into();
        envelope.to_string()
    } else {
        "{\"epoch_ns\": 12, \"mission_ti\u{0}".to_owned()
    };
    match std::fs::write(file.path(), text) {
        Ok(()) => info!("fault: {} spoiled", file.path().display()),
        Err(e) => warn!("fault: cannot spoil {}: {e}", file.path().display()),
    }
}

/// SIGTERM, a grace period, then SIGKILL for any process still running.
fn stop_all(children: &mut [Supervised]) {
    for c in children.iter() {
        c.signal(libc::SIGTERM);
    }
    let deadline = Instant::now() + Duration::from_secs(3);
    for c in children.iter_mut() {
        let name = c.binary_name();
        let Some(child) = c.child.as_mut() else {
            continue;
        };
        loop {
            match child.try_wait() {
                // Stopped, it exited as asked: clean (the shore link ends this way).
                Ok(Some(status)) => {
                    c.done |= status.success();
                    break;
                }
                Err(_) => break,
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(10))
                }
                Ok(None) => {
                    warn!("{name} ignored SIGTERM; killing it");
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
            }
        }
        c.child = None;
    }
}

/// Once the set is down, clears what iceoryx2 keeps of a namespace after its last node
/// (and the resources of any process that died), then lists what is left.
fn settle_leftovers(names: &ServiceNames) -> Vec<PathBuf> {
    // Creating and dropping a node cleans up dead nodes' resources.
    if let Ok(node) = runtime::ipc::create_node(names, "launcher-cleanup") {
        drop(node);
    }
    runtime::ipc::remove_namespace_segment(names);
    runtime::ipc::leftover_files(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_puts_an_unplaced_set_on_one_cpu_and_leaves_the_rest_alone() {
        let cpus = runtime::rt::current_affinity();
        let mut lockstep = MissionConfig::builtin_default();
        lockstep.mode = Mode::Lockstep;
        let placed = place_lockstep_set(&mut lockstep);
        if cpus.len() < 2 {
            assert_eq!(placed, None, "one CPU: nothing to choose");
            return;
        }
        let last = *cpus.last().unwrap();
        assert_eq!(placed, Some(last));
        for p in ProcessId::ALL {
            assert_eq!(lockstep.scheduling.of(p).cpus, Some(vec![last]), "{p}");
        }
        let mut realtime = MissionConfig::builtin_default();
        realtime.mode = Mode::Realtime;
        assert_eq!(place_lockstep_set(&mut realtime), None);
        assert_eq!(realtime.scheduling.controller.cpus, None);
        let mut own = MissionConfig::builtin_default();
        own.mode = Mode::Lockstep;
        own.scheduling.plant.cpus = Some(vec![cpus[0]]);
        assert_eq!(
            place_lockstep_set(&mut own),
            None,
            "the mission's placement wins"
        );
        assert_eq!(own.scheduling.controller.cpus, None);
    }
}
