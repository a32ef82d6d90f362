//! Sensor to actuator through the real process set: `plant-proc`, `controller-proc` and
//! `reference-proc` on a realtime mission at the bench's rate; the plant measures from
//! publishing each state to holding the command that answers it, the controller its own
//! loop. Also the baseline: a plain periodic `clock_nanosleep` loop doing nothing.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use runtime::clock::{monotonic_ns, sleep_until_ns};
use runtime::histogram::{new_ns, record, HistogramDump};
use runtime::loop_timing::TimingDump;
use runtime::plant_timing::PlantTimingDump;
use services::ProcessId;

const PROCESSES: [&str; 3] = ProcessId::ALL_BINARIES;
/// The launcher, for the closed loop through `vessel launch`.
const LAUNCHER: &str = "vessel";
/// The bridge, for NMEA in to the state out.
const BRIDGE: &str = "bridge-proc";

/// Where the process binaries are: beside this one, built on demand when run by cargo.
pub fn process_binaries(bin_dir: Option<&Path>) -> Result<PathBuf> {
    let dir = match bin_dir {
        Some(d) => d.to_path_buf(),
        None => std::env::current_exe()?
            .parent()
            .context("the bench's own folder")?
            .to_path_buf(),
    };
    // Run by `cargo run`: make sure the three binaries exist and match this build.
    if bin_dir.is_none() {
        if let (Ok(cargo), Ok(manifest)) =
            (std::env::var("CARGO"), std::env::var("CARGO_MANIFEST_DIR"))
        {
            let release = dir.file_name().is_some_and(|n| n == "release");
            eprintln!("building {} for the closed-loop runs", PROCESSES.join(", "));
            let mut build = Command::new(cargo);
            build
                .arg("build")
                .arg("--manifest-path")
                .arg(Path::new(&manifest).join("../Cargo.toml"));
            if release {
                build.arg("--release");
            }
            // With latency-bench itself in the set, the shared crates are built once for
            // all of them. That set's features can differ from the one `cargo run -p
            // latency-bench` built, and the bench's own file may then be relinked: it
            // starts its receivers through /proc/self/exe (bench::spawn_self).
            build.args(["-p", "latency-bench"]);
            for p in PROCESSES.iter().chain([&LAUNCHER, &BRIDGE]) {
                build.args(["-p", p]);
            }
            let status = build.status().context("running cargo build")?;
            if !status.success() {
                bail!("cargo build of the process binaries failed");
            }
        }
    }
    for p in PROCESSES.iter().chain([&LAUNCHER, &BRIDGE]) {
        if !dir.join(p).is_file() {
            bail!(
                "{} not found in {}: build the workspace (`cargo build --release --workspace`) \
                 or pass --bin-dir",
                p,
                dir.display()
            );
        }
    }
    Ok(dir)
}

/// One closed-loop run's settings.
pub struct LoopSpec {
    pub rate_hz: f64,
    pub warmup_s: f64,
    pub seconds: f64,
    pub max_wake_lead_us: f64,
    pub spin_past_due_us: f64,
    /// Plant on the first, controller on the second, reference on the first.
    pub cpus: Option<(usize, usize)>,
    pub fifo: Option<u8>,
    pub namespace: String,
    pub work_dir: PathBuf,
}

pub struct LoopResult {
    pub controller: TimingDump,
    pub plant: PlantTimingDump,
    /// Messages a live viewer received, when the live view was on.
    pub viewer_messages: Option<u64>,
    /// Through `vessel launch`: samples recorded, and samples missing by sequence.
    pub recorded: Option<(u64, u64)>,
    /// Deadline misses of each run pooled here.
    pub misses_per_run: Vec<u64>,
}

impl LoopResult {
    /// Pools another run of the same loop: counts add, histograms merge.
    pub fn absorb(&mut self, o: LoopResult) {
        self.controller.absorb(&o.controller);
        self.plant.absorb(&o.plant);
        self.viewer_messages = match (self.viewer_messages, o.viewer_messages) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(0) + b.unwrap_or(0)),
        };
        self.recorded = match (self.recorded, o.recorded) {
            (Some(a), Some(b)) => Some((a.0 + b.0, a.1 + b.1)),
            (a, b) => a.or(b),
        };
        self.misses_per_run.extend(o.misses_per_run);
    }
}

/// The mission of a run, with the `[scheduling]` tables that place the processes (plant
/// and reference on the first CPU of the pair, the controller on the second), so
/// that the bare loop and `vessel launch` place them, and choose their spins
/// (runtime::schedule::Relax), the same way.
fn mission_text(spec: &LoopSpec) -> String {
    let mut text = format!(
        "name = \"latency-bench-{rate}hz\"\nnamespace = \"{ns}\"\nmode = \"realtime\"\n\
         duration = {duration}\ntime_scale = 1.0\n\n[reference]\nscenario = \"circle\"\n\
         rate_hz = 100.0\n\n[controller]\nrate_hz = {rate}\nschedule = \"time-triggered\"\n\
         max_wake_lead_us = {lead}\nspin_past_due_us = {spin}\n\n[plant]\nrate_hz = {rate}\n",
        rate = spec.rate_hz,
        ns = spec.namespace,
        duration = spec.warmup_s + spec.seconds,
        lead = spec.max_wake_lead_us,
        spin = spec.spin_past_due_us,
    );
    let fifo = spec
        .fifo
        .map_or(String::new(), |f| format!("fifo_priority = {f}\n"));
    for (process, cpu) in [("reference", 0), ("controller", 1), ("plant", 0)] {
        text.push_str(&format!("\n[scheduling.{process}]\n{fifo}"));
        if let Some(pair) = spec.cpus {
            let cpu = if cpu == 1 { pair.1 } else { pair.0 };
            text.push_str(&format!("cpus = [{cpu}]\n"));
        }
    }
    text
}

struct Running {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

fn log_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(8)..].join("\n")
}

/// The timing files the controller and the plant write at exit.
struct TimingFiles {
    controller: PathBuf,
    plant: PathBuf,
}

impl TimingFiles {
    /// The two files in `dir`, as the processes (and `vessel launch --timing-dir`) name them.
    fn in_dir(dir: &Path) -> Self {
        Self {
            controller: dir.join("controller-timing.json"),
            plant: dir.join("plant-timing.json"),
        }
    }

    fn read(&self) -> Result<LoopResult> {
        let read = |path: &Path| -> Result<String> {
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
        };
        let controller: runtime::loop_timing::TimingDump =
            serde_json::from_str(&read(&self.controller)?)?;
        Ok(LoopResult {
            misses_per_run: vec![controller.deadline_misses],
            controller,
            plant: serde_json::from_str(&read(&self.plant)?)?,
            viewer_messages: None,
            recorded: None,
        })
    }
}

/// Waits for `running` to end within `slack` s past the run; then its timing files.
fn finish(
    running: &mut [Running],
    spec: &LoopSpec,
    slack: f64,
    files: &TimingFiles,
) -> Result<LoopResult> {
    let deadline = Instant::now() + Duration::from_secs_f64(spec.warmup_s + spec.seconds + slack);
    let failures = wait_all(running, deadline)?;
    if !failures.is_empty() {
        bail!(
            "closed loop at {} Hz failed:\n{}",
            spec.rate_hz,
            failures.join("\n")
        );
    }
    files.read()
}

/// Starts one process of the set on the run's mission, epoch, CPU and timing files.
fn start(
    process: ProcessId,
    bin_dir: &Path,
    spec: &LoopSpec,
    epoch: u64,
    files: &TimingFiles,
) -> Result<Running> {
    let name = process.binary();
    let log = spec.work_dir.join(format!("{name}.log"));
    let mut cmd = Command::new(bin_dir.join(name));
    cmd.arg("--mission")
        .arg(spec.work_dir.join("mission.toml"))
        .arg("--epoch-ns")
        .arg(epoch.to_string())
        .arg("--state-dir")
        .arg(spec.work_dir.join("state"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log)?);
    let timing_out = match process {
        ProcessId::Controller => Some(&files.controller),
        ProcessId::Plant => Some(&files.plant),
        ProcessId::Reference => None,
    };
    if let Some(file) = timing_out {
        cmd.arg("--timing-out").arg(file);
        cmd.args(["--timing-warmup", &spec.warmup_s.to_string()]);
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("starting {}", bin_dir.join(name).display()))?;
    Ok(Running { name, child, log })
}

/// How long a child asked to stop (SIGTERM) gets before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// Asks every child still running to stop, as a signal to the bench asked of it; kills
/// one that has not stopped within [`STOP_GRACE`].
fn stop_all(running: &mut [Running]) {
    for r in running.iter_mut() {
        // Only a child not yet reaped: its pid cannot have been reused.
        if matches!(r.child.try_wait(), Ok(None)) {
            // SAFETY: kill(2) on our own child, still unreaped.
            unsafe { libc::kill(r.child.id() as i32, libc::SIGTERM) };
        }
    }
    let until = Instant::now() + STOP_GRACE;
    for r in running.iter_mut() {
        while matches!(r.child.try_wait(), Ok(None)) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = r.child.kill();
        let _ = r.child.wait();
    }
}

/// Waits for every process to finish (killing one that overruns `deadline`); the
/// failures, if any. A stop asked of the bench stops them all and is an error.
fn wait_all(running: &mut [Running], deadline: Instant) -> Result<Vec<String>> {
    let mut failures = Vec::new();
    for i in 0..running.len() {
        loop {
            if crate::stop::requested() {
                stop_all(running);
                return Err(crate::stop::Interrupted.into());
            }
            let r = &mut running[i];
            match r.child.try_wait()? {
                Some(status) => {
                    if !status.success() {
                        let tail = log_tail(&r.log);
                        failures.push(format!("{} exited with {status}:\n{tail}", r.name));
                    }
                    break;
                }
                None if Instant::now() > deadline => {
                    let _ = r.child.kill();
                    let _ = r.child.wait();
                    failures.push(format!("{} did not finish in time; killed", r.name));
                    break;
                }
                None => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }
    Ok(failures)
}

pub fn run(bin_dir: &Path, spec: &LoopSpec) -> Result<LoopResult> {
    std::fs::create_dir_all(&spec.work_dir)?;
    std::fs::write(spec.work_dir.join("mission.toml"), mission_text(spec))?;
    let epoch = monotonic_ns() + 500_000_000;
    let files = TimingFiles::in_dir(&spec.work_dir);
    let _ = std::fs::remove_file(&files.controller);
    let _ = std::fs::remove_file(&files.plant);
    let mut running = Vec::new();
    for process in ProcessId::ALL {
        running.push(start(process, bin_dir, spec, epoch, &files)?);
    }
    finish(&mut running, spec, 15.0, &files)
}

/// What the shore does while the shore link runs beside a launched loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shore {
    /// `vessel record --zenoh` reads every forwarded sample.
    Watching,
    /// The same shore, SIGSTOPped at the end of the warm-up: connected, reading nothing.
    Stalled,
    /// The same shore, SIGKILLed at the end of the warm-up.
    Killed,
}

/// The same closed loop through `vessel launch` itself: the recorder on, the processes
/// placed by the mission, as a user runs it.
pub fn run_launched(bin_dir: &Path, spec: &LoopSpec, live: bool) -> Result<LoopResult> {
    run_launched_with(bin_dir, spec, None, live)
}

/// The mission's `[zenoh]` table for a shore run: every sample of the six services, so a
/// stalled shore fills the link's buffers within seconds.
fn shore_table(endpoint: &str) -> String {
    let mut text = format!("\n[zenoh]\nlisten = [\"{endpoint}\"]\n[zenoh.forward]\n");
    for (service, _) in runtime::mission_zenoh::DEFAULT_FORWARDED {
        text.push_str(&format!("{service} = 0.0\n"));
    }
    text
}

/// A launched loop, with the shore link and a shore doing `shore` when given, and the
/// live view with a viewer subscribed to every channel when `live`.
pub fn run_launched_with(
    bin_dir: &Path,
    spec: &LoopSpec,
    shore: Option<Shore>,
    live: bool,
) -> Result<LoopResult> {
    std::fs::create_dir_all(&spec.work_dir)?;
    let mission = spec.work_dir.join("mission.toml");
    let endpoint = free_endpoint()?;
    let mut text = mission_text(spec);
    if shore.is_some() {
        text.push_str(&shore_table(&endpoint));
    }
    std::fs::write(&mission, text)?;
    let log = spec.work_dir.join("launch.log");
    let live_port = free_endpoint()?
        .rsplit_once(':')
        .and_then(|(_, p)| p.parse::<u16>().ok())
        .context("a free port")?;
    let live_args = match live {
        true => vec!["--live".to_owned(), format!("127.0.0.1:{live_port}")],
        false => Vec::new(),
    };
    let child = Command::new(bin_dir.join(LAUNCHER))
        .arg("launch")
        .arg(&mission)
        .args(live_args)
        .arg("--bin-dir")
        .arg(bin_dir)
        .arg("--no-plots")
        .arg("--record")
        .arg(spec.work_dir.join("run.mcap"))
        .arg("--timing-dir")
        .arg(&spec.work_dir)
        .args(["--timing-warmup", &spec.warmup_s.to_string()])
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(spec.work_dir.join("launch.out"))?)
        .stderr(std::fs::File::create(&log)?)
        .spawn()
        .with_context(|| format!("starting {}", bin_dir.join(LAUNCHER).display()))?;
    let started = Instant::now();
    let mut running = [Running {
        name: LAUNCHER,
        child,
        log,
    }];
    let viewer = live.then(|| crate::live_client::Viewer::start(live_port));
    let shore_child = match shore {
        Some(mode) => start_shore(bin_dir, spec, &endpoint, mode, started)?,
        None => None,
    };
    let mut result = finish(
        &mut running,
        spec,
        30.0,
        &TimingFiles::in_dir(&spec.work_dir),
    );
    if let (Some(viewer), Ok(result)) = (viewer, result.as_mut()) {
        result.viewer_messages = Some(viewer.finish());
    }
    if let Ok(result) = result.as_mut() {
        let out = std::fs::read_to_string(spec.work_dir.join("launch.out")).unwrap_or_default();
        result.recorded = recording_counts(&out);
    }
    if let Some(mut shore) = shore_child {
        // Continued (if stopped), then asked to stop; what it recorded is not judged.
        // SAFETY: kill(2) on our own child.
        unsafe {
            libc::kill(shore.id() as i32, libc::SIGCONT);
            libc::kill(shore.id() as i32, libc::SIGTERM);
        }
        let _ = shore.wait();
    }
    result
}

/// Samples recorded and missing by sequence, summed over the topics, from what `vessel
/// launch` prints: `recorded <n> samples on <topic> (<m> missing by sequence)`.
fn recording_counts(launch_out: &str) -> Option<(u64, u64)> {
    let mut total = None;
    for line in launch_out.lines() {
        let Some(rest) = line.trim().strip_prefix("recorded ") else {
            continue;
        };
        let n: u64 = rest.split_whitespace().next()?.parse().ok()?;
        let missing: u64 = rest
            .split('(')
            .nth(1)?
            .split_whitespace()
            .next()?
            .parse()
            .ok()?;
        let (a, b) = total.unwrap_or((0, 0));
        total = Some((a + n, b + missing));
    }
    total
}

fn free_endpoint() -> Result<String> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(format!("tcp/{}", listener.local_addr()?))
}

/// Starts `vessel record --zenoh` on the link; stalls or kills it at the end of the
/// warm-up (the launcher's epoch is half a second after its start). The shore still
/// running, if it is.
fn start_shore(
    bin_dir: &Path,
    spec: &LoopSpec,
    endpoint: &str,
    mode: Shore,
    started: Instant,
) -> Result<Option<Child>> {
    let mut command = Command::new(bin_dir.join(LAUNCHER));
    if let Some((plant_cpu, _)) = spec.cpus {
        // A real shore is another computer. Here it shares the vessel's CPUs, and
        // unpinned its Zenoh threads ran on the controller's (traced: `rx-0`, `rx-1`),
        // so it is kept on the plant's side, where the vessel's own helpers run.
        use std::os::unix::process::CommandExt;
        // SAFETY: between fork and exec the closure only makes the sched_setaffinity
        // system call (no allocation, no lock); a refusal leaves the shore unpinned.
        unsafe {
            command.pre_exec(move || {
                let _ = runtime::rt::set_affinity(&[plant_cpu]);
                Ok(())
            });
        }
    }
    let mut child = command
        .args([
            "record",
            "--zenoh",
            endpoint,
            "--namespace",
            &spec.namespace,
        ])
        .arg("--out")
        .arg(spec.work_dir.join("shore"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(spec.work_dir.join("shore.log"))?)
        .spawn()
        .context("starting the shore's vessel record")?;
    let signal = match mode {
        Shore::Watching => return Ok(Some(child)),
        Shore::Stalled => libc::SIGSTOP,
        Shore::Killed => libc::SIGKILL,
    };
    let at = Duration::from_secs_f64(0.5 + spec.warmup_s);
    std::thread::sleep(at.saturating_sub(started.elapsed()));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, signal) };
    if mode == Shore::Killed {
        let _ = child.wait();
        return Ok(None);
    }
    Ok(Some(child))
}

/// The baseline (child role): `count` cycles of a plain absolute-time sleep at `rate`,
/// recording how late each wake-up is; what `cyclictest` measures.
pub fn cyclic_main(rate_hz: f64, count: u64) -> Result<()> {
    let period = (1e9 / rate_hz) as u64;
    let mut lateness = new_ns();
    let mut next = monotonic_ns() + period;
    for _ in 0..count {
        sleep_until_ns(next);
        record(&mut lateness, monotonic_ns().saturating_sub(next));
        next += period;
    }
    println!(
        "result {}",
        serde_json::to_string(&HistogramDump::of(&lateness))?
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_launchers_recording_counts_are_read_and_summed() {
        let out = "mission ...\n  recorded    10001 samples on /ns/vessel_state (0 missing by sequence)\n  recorded     1000 samples on /ns/plant_status (3 missing by sequence)\n";
        assert_eq!(super::recording_counts(out), Some((11001, 3)));
        assert_eq!(super::recording_counts("nothing recorded\n"), None);
    }
}
