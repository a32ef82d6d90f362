//! The bench run: every one-way mechanism with every payload, then the closed loops and
//! their baselines, the table, the plot and the JSON.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use latency_bench::payload::Payload;
use latency_bench::report::{
    fill_floor_ratios, table, BenchResult, LoopFigures, Machine, Percentiles, Row, Target,
    HOPS_BESIDE_LOOP,
};
use latency_bench::tracker::Received;
use runtime::clock::monotonic_ns;
use runtime::histogram::HistogramDump;
use runtime::rt::{CpuList, RtArgs};

use crate::mechanisms::{Mechanism, PayloadKind, RunSpec, Sender};
use crate::{closed_loop, targets::judge, BenchArgs};

fn machine(policy: &str, pinned: &[usize]) -> Machine {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let cpu_model = read("/proc/cpuinfo")
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, m)| m.trim().to_owned())
        .unwrap_or_default();
    // SAFETY: sysconf with a constant name.
    let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1) as usize;
    Machine {
        cpus_online: online,
        kernel: format!(
            "{} {}",
            read("/proc/sys/kernel/osrelease").trim(),
            read("/proc/sys/kernel/version").trim()
        ),
        preempt_rt: runtime::rt::kernel_is_preempt_rt(),
        policy: policy.to_owned(),
        pinned_cpus: pinned.to_vec(),
        cpu_model,
    }
}

/// Spawns this binary in a child role; returns the child and its stdout lines.
fn spawn_self(
    args: &[String],
) -> Result<(
    std::process::Child,
    std::io::Lines<BufReader<std::process::ChildStdout>>,
)> {
    // The running binary itself, even if a build has since replaced the file at its
    // path (the `cargo run` check of the process binaries can relink it).
    let exe = std::path::Path::new("/proc/self/exe");
    let exe = match exe.exists() {
        true => exe.to_path_buf(),
        false => std::env::current_exe()?,
    };
    let mut child = Command::new(exe)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .context("starting the receiving process")?;
    let lines = BufReader::new(child.stdout.take().context("child stdout")?).lines();
    Ok((child, lines))
}

fn next_line(
    lines: &mut std::io::Lines<BufReader<std::process::ChildStdout>>,
    prefix: &str,
) -> Result<String> {
    for line in lines.by_ref() {
        let line = line?;
        if let Some(rest) = line.strip_prefix(prefix) {
            return Ok(rest.trim().to_owned());
        }
    }
    bail!("the child process ended before it said `{prefix}`")
}

struct Plan {
    pair: Option<(usize, usize)>,
    fifo: Option<u8>,
}

impl Plan {
    fn rt(&self, cpu: Option<usize>, fifo: bool) -> RtArgs {
        RtArgs {
            fifo: if fifo { self.fifo } else { None },
            cpus: cpu.map(|c| CpuList(vec![c])),
            mlockall: false,
        }
    }
}

fn one_way<P: Payload>(spec: &RunSpec, plan: &Plan) -> Result<Received> {
    let mut sender = Sender::<P>::new(spec)?;
    let receiver_rt = plan.rt(plan.pair.map(|p| p.1), !spec.mechanism.spins_unbounded());
    let mut args = vec!["receive".to_owned()];
    args.extend(spec.args());
    args.extend(receiver_rt.to_args());
    let (mut child, mut lines) = spawn_self(&args)?;
    let waited_on = crate::stop::WaitedOn::new(&child);
    let port: u16 = next_line(&mut lines, "ready")?.parse().unwrap_or(0);
    sender.connect(port)?;
    // A moment for the connection to settle; then the schedule starts.
    let start = monotonic_ns() + 20_000_000;
    {
        let stdin = child.stdin.as_mut().context("child stdin")?;
        writeln!(stdin, "start {start}")?;
        stdin.flush()?;
    }
    crate::mechanisms::send_all(&sender, spec, start)?;
    let result = next_line(&mut lines, "result");
    drop(waited_on);
    let status = child.wait()?;
    crate::stop::check()?;
    let result = result?;
    if !status.success() {
        bail!("the receiver exited with {status}");
    }
    Ok(serde_json::from_str(&result)?)
}

fn baseline(rate: f64, count: u64, plan: &Plan) -> Result<HistogramDump> {
    let mut args = vec![
        "cyclic".to_owned(),
        "--rate".into(),
        rate.to_string(),
        "--count".into(),
        count.to_string(),
    ];
    args.extend(plan.rt(plan.pair.map(|p| p.1), true).to_args());
    let (mut child, mut lines) = spawn_self(&args)?;
    let waited_on = crate::stop::WaitedOn::new(&child);
    let result = next_line(&mut lines, "result");
    drop(waited_on);
    child.wait()?;
    crate::stop::check()?;
    Ok(serde_json::from_str(&result?)?)
}

/// One line error for options that cannot be run.
fn check(args: &BenchArgs) -> Result<()> {
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 100_000.0) {
        bail!("--rate must be in (0, 100000] Hz, got {}", args.rate);
    }
    if args.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let seconds = args.closed_loop_seconds;
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--closed-loop-seconds must be positive, got {seconds}");
    }
    let warmup = args.closed_loop_warmup;
    if !(warmup.is_finite() && warmup >= 0.0) {
        bail!("--closed-loop-warmup must be >= 0, got {warmup}");
    }
    let bad_rate = |r: &&f64| !r.is_finite() || **r < 0.0 || **r > 10_000.0;
    if let Some(r) = args.closed_loop.iter().find(bad_rate) {
        bail!("--closed-loop rates must be in (0, 10000] Hz (0 for none), got {r}");
    }
    Ok(())
}

/// The sender's and the receiver's CPU: `--cpus`, or the first two this process may use.
fn cpu_pair(args: &BenchArgs) -> Result<Option<(usize, usize)>> {
    if args.no_pin {
        return Ok(None);
    }
    if let Some(c) = &args.cpus {
        return match c.0.as_slice() {
            [a, b, ..] => Ok(Some((*a, *b))),
            _ => bail!("--cpus needs two CPUs (sender, receiver), got {c}"),
        };
    }
    match runtime::rt::current_affinity().as_slice() {
        [a, b, ..] => Ok(Some((*a, *b))),
        _ => {
            eprintln!("warning: fewer than two CPUs; nothing pinned");
            Ok(None)
        }
    }
}

/// A whole bench run: where its files go, its progress, what it leaked.
struct Run<'a> {
    args: &'a BenchArgs,
    plan: Plan,
    tmp: PathBuf,
    shm_dir: PathBuf,
    done: usize,
    total: usize,
    leaked: Vec<String>,
}

impl Run<'_> {
    /// Every run the options ask for, in order: one-way, NMEA, closed loops, shore.
    fn all(
        &mut self,
        mechanisms: &[Mechanism],
        closed_rates: &[f64],
        bin_dir: Option<&std::path::Path>,
    ) -> Result<(Vec<Row>, Vec<LoopFigures>, Vec<LoopFigures>)> {
        let mut rows = self.one_way_rows(mechanisms)?;
        if self.args.nmea_seconds > 0.0 {
            rows.extend(self.nmea_rows(bin_dir.context("bridge-proc")?)?);
        }
        let (loop_rows, loops, launched) = self.closed_loops(closed_rates, bin_dir)?;
        rows.extend(loop_rows);
        if self.args.shore_link {
            rows.extend(self.shore_rows(bin_dir.context("vessel")?)?);
        }
        Ok((rows, loops, launched))
    }

    /// Announces the next run; Err once a stop was asked for, so none starts after it.
    fn progress(&mut self, what: std::fmt::Arguments) -> Result<()> {
        crate::stop::check()?;
        self.done += 1;
        eprintln!("[{}/{}] {what}", self.done, self.total);
        Ok(())
    }

    /// Every mechanism with every payload, one way.
    fn one_way_rows(&mut self, mechanisms: &[Mechanism]) -> Result<Vec<Row>> {
        let args = self.args;
        let count = args.samples + args.warmup;
        let mut rows = Vec::new();
        for &payload in &args.payload {
            for &mechanism in mechanisms {
                let (label, name) = (mechanism.label(), payload.name());
                let secs = count as f64 / args.rate;
                self.progress(format_args!(
                    "{label}, {name}: {count} samples at {} Hz ({secs:.1} s)",
                    args.rate
                ))?;
                rows.push(self.one_way_row(mechanism, payload, count)?);
            }
        }
        fill_floor_ratios(&mut rows, Mechanism::Floor.label());
        Ok(rows)
    }

    fn one_way_row(
        &mut self,
        mechanism: Mechanism,
        payload: PayloadKind,
        count: u64,
    ) -> Result<Row> {
        let args = self.args;
        let pid = std::process::id();
        let spec = RunSpec {
            mechanism,
            payload,
            count,
            warmup: args.warmup,
            rate: args.rate,
            namespace: format!("lb{pid}{}", self.done),
            shm: self.shm_dir.join(format!("vtlc-latency-bench-{pid}")),
            uds: self.tmp.join("uds.sock"),
            max_wake_lead_us: args.max_wake_lead_us,
            spin_past_due_us: args.spin_past_due_us,
            sender_cpu: self.plan.pair.map(|p| p.0),
        };
        let received = match payload {
            PayloadKind::VesselState => one_way::<services::VesselState>(&spec, &self.plan),
            PayloadKind::ActuatorCommand => one_way::<services::ActuatorCommand>(&spec, &self.plan),
        }
        .with_context(|| format!("{} with {}", mechanism.label(), payload.name()));
        // Cleaned up whether or not the run went through.
        let _ = std::fs::remove_file(&spec.shm);
        self.leaked.extend(release_namespace(&spec.namespace));
        let received = received?;
        let h = received.latency.to_histogram();
        let mut row = Row::new(mechanism.label(), payload.name(), "one-way", args.rate, &h);
        row.sent = received.sent;
        row.lost = received.lost;
        row.reordered = received.reordered;
        row.duplicates = received.duplicates;
        if mechanism == Mechanism::IoxController && received.wall_ns > 0 {
            row.spin_share = Some(received.spin_ns as f64 / received.wall_ns as f64);
        }
        Ok(row)
    }

    /// NMEA datagram in to VesselState out through bridge-proc, beside the UDP rows.
    fn nmea_rows(&mut self, bin_dir: &std::path::Path) -> Result<Vec<Row>> {
        let seconds = self.args.nmea_seconds;
        self.progress(format_args!(
            "bridge-proc: NMEA over UDP to VesselState ({:.1} s)",
            seconds + 1.5
        ))?;
        let namespace = format!("lb{}nmea", std::process::id());
        let work_dir = self.tmp.join("nmea");
        let result = crate::nmea_in::run(bin_dir, &work_dir, &namespace, seconds, 1.0);
        self.leaked.extend(release_namespace(&namespace));
        let r = result?;
        let label = format!("bridge-proc at {:.0} Hz: NMEA sent to state", r.tick_hz);
        let what = "datagram sent to state received";
        let mut row = Row::new(
            &label,
            "GGA -> VesselState",
            what,
            r.fix_rate_hz,
            &r.latency,
        );
        row.sent = r.sent;
        row.lost = r.lost;
        let label = "bridge-proc: fix drained to state";
        let what = "bridge drained the fix to state received";
        let inside = Row::new(label, "GGA -> VesselState", what, r.fix_rate_hz, &r.inside);
        Ok(vec![row, inside])
    }

    /// A closed loop at `rate` as the options say, in namespace `lb<pid><tag>` and the
    /// run's folder `dir`.
    fn loop_spec(&self, rate: f64, warmup_s: f64, tag: &str, dir: &str) -> closed_loop::LoopSpec {
        let args = self.args;
        closed_loop::LoopSpec {
            rate_hz: rate,
            warmup_s,
            seconds: args.closed_loop_seconds,
            max_wake_lead_us: args.max_wake_lead_us,
            spin_past_due_us: args.spin_past_due_us,
            cpus: self.plan.pair,
            fifo: args.fifo,
            namespace: format!("lb{}{tag}", std::process::id()),
            work_dir: self.tmp.join(dir),
        }
    }

    /// Every closed loop: rows, the bare loops' figures and the launched ones'.
    fn closed_loops(
        &mut self,
        rates: &[f64],
        bin_dir: Option<&std::path::Path>,
    ) -> Result<(Vec<Row>, Vec<LoopFigures>, Vec<LoopFigures>)> {
        let (mut rows, mut loops, mut launched) = (Vec::new(), Vec::new(), Vec::new());
        for &rate in rates {
            let bin_dir = bin_dir.context("process binaries")?;
            let (loop_rows, figures, through_launch) = self.closed_loop(rate, bin_dir)?;
            rows.extend(loop_rows);
            loops.push(figures);
            launched.extend(through_launch);
        }
        Ok((rows, loops, launched))
    }

    /// The 100 Hz loop through `vessel launch` with the shore link forwarding every
    /// sample, its shore watching, stalled and killed: the controller's wake-up lateness
    /// and sensor to actuator of each, and each p99 lateness over the watching one's.
    fn shore_rows(&mut self, bin_dir: &std::path::Path) -> Result<Vec<Row>> {
        use closed_loop::Shore;
        let (args, rate) = (self.args, 100.0);
        let shores = [Shore::Watching, Shore::Stalled, Shore::Killed];
        let mut pooled: [Option<closed_loop::LoopResult>; 3] = Default::default();
        // Each round's p99 per shore: a ratio within a round compares runs a minute apart.
        let mut rounds: Vec<[f64; 3]> = Vec::new();
        // Interleaved, so that a noisy stretch of the machine falls on every shore alike.
        for k in 1..=args.repeat {
            let mut round = [0.0; 3];
            for ((shore, pool), p99) in shores.into_iter().zip(pooled.iter_mut()).zip(&mut round) {
                let run = self.shore_run(bin_dir, shore, k)?;
                *p99 = run
                    .controller
                    .lateness
                    .to_histogram()
                    .value_at_quantile(0.99) as f64
                    / 1e3;
                Pooled::add(pool, run);
            }
            rounds.push(round);
        }
        print_shore_rounds(&rounds);
        let cycles = (rate * args.closed_loop_seconds).round() as u64 * args.repeat;
        let base = runtime::histogram::new_ns();
        let (mut rows, mut p99) = (Vec::new(), Vec::new());
        for (shore, pool) in shores.into_iter().zip(pooled) {
            let what = format!("{shore:?}").to_lowercase();
            let (loop_rows, figures) =
                closed_loop_rows(rate, &pool.context("no shore run")?, &base, cycles);
            p99.push((what.clone(), figures.wakeup_lateness.p99_ns as f64 / 1e3));
            for mut row in loop_rows.into_iter().take(2) {
                row.mechanism = format!("launched, shore link, shore {what}: {}", row.mechanism);
                rows.push(row);
            }
        }
        let watching = p99[0].1.max(1.0);
        for (what, us) in &p99 {
            eprintln!(
                "shore {what}: controller wake-up lateness p99 {us:.1} us, {:.2}x the watching shore's",
                us / watching
            );
        }
        Ok(rows)
    }

    /// Run `k` of the 100 Hz launched loop with the shore link and a shore doing `shore`.
    fn shore_run(
        &mut self,
        bin_dir: &std::path::Path,
        shore: closed_loop::Shore,
        k: u64,
    ) -> Result<closed_loop::LoopResult> {
        let (args, rate) = (self.args, 100.0);
        // Long enough a warm-up for the shore to connect before it stalls or dies.
        let warmup_s = args.closed_loop_warmup.max(3.0);
        let what = format!("{shore:?}").to_lowercase();
        self.progress(format_args!(
            "vessel launch at {rate} Hz with the shore link, the shore {what} ({:.1} s, run {k} of {})",
            warmup_s + args.closed_loop_seconds + 0.5,
            args.repeat
        ))?;
        let spec = self.loop_spec(
            rate,
            warmup_s,
            &format!("s{what}{k}"),
            &format!("shore-{what}-{k}"),
        );
        let result = closed_loop::run_launched_with(bin_dir, &spec, Some(shore), false);
        self.leaked.extend(release_namespace(&spec.namespace));
        result
    }

    /// The baseline and the closed loop through the process set at `rate` (and through
    /// `vessel launch`), `--repeat` times interleaved, each pooled over its runs; at the
    /// one-way rate also the busy-poll hops, beside each run (see `HOPS_BESIDE_LOOP`).
    fn closed_loop(
        &mut self,
        rate: f64,
        bin_dir: &std::path::Path,
    ) -> Result<(Vec<Row>, LoopFigures, Option<LoopFigures>)> {
        let args = self.args;
        let mut pooled = Pooled::default();
        for k in 1..=args.repeat {
            self.closed_loop_once(rate, bin_dir, k, &mut pooled)?;
        }
        let cycles = (rate * args.closed_loop_seconds).round().max(1.0) as u64 * args.repeat;
        let base = pooled.base.to_histogram();
        let bare = pooled.bare.context("no bare closed loop ran")?;
        let (mut rows, bare) = closed_loop_rows(rate, &bare, &base, cycles);
        rows.extend(pooled.hops);
        let Some(launched) = pooled.launched else {
            return Ok((rows, bare, None));
        };
        if let Some(n) = launched.viewer_messages {
            eprintln!("live viewer at {rate} Hz: {n} messages received");
        }
        let (launched_rows, launched) = closed_loop_rows(rate, &launched, &base, cycles);
        eprintln!(
            "deadline misses at {rate} Hz, run by run: bare {:?}, launched {:?}",
            bare.misses_per_run, launched.misses_per_run
        );
        // Sensor to actuator and the controller's lateness; the baseline is the bare one's.
        for mut row in launched_rows.into_iter().take(2) {
            row.mechanism = format!("launched: {}", row.mechanism);
            rows.push(row);
        }
        Ok((rows, bare, Some(launched)))
    }

    /// Run `k` of the loop at `rate`: the baseline, the bare loop, the launched loop.
    fn closed_loop_once(
        &mut self,
        rate: f64,
        bin_dir: &std::path::Path,
        k: u64,
        pooled: &mut Pooled,
    ) -> Result<()> {
        let args = self.args;
        let seconds = args.closed_loop_seconds;
        let of = format!("run {k} of {}", args.repeat);
        self.progress(format_args!(
            "clock_nanosleep baseline at {rate} Hz ({seconds:.1} s, {of})"
        ))?;
        let cycles = (rate * seconds).round().max(1.0) as u64;
        pooled.base.absorb(&baseline(rate, cycles, &self.plan)?);
        let total_s = args.closed_loop_warmup + seconds + 0.5;
        self.progress(format_args!(
            "closed loop through the process set at {rate} Hz ({total_s:.1} s, {of})"
        ))?;
        let spec = self.loop_spec(
            rate,
            args.closed_loop_warmup,
            &format!("c{}r{k}", rate as u64),
            &format!("closed-loop-{rate}-{k}"),
        );
        let result = closed_loop::run(bin_dir, &spec);
        self.leaked.extend(release_namespace(&spec.namespace));
        Pooled::add(&mut pooled.bare, result?);
        // Right after the bare loop, before the launched one (whose recording the
        // kernel may still be writing back a while after it ends).
        if wants_hops_beside_loop(args, rate) {
            self.hops_beside_loop(&of, &mut pooled.hops)?;
        }
        if args.no_launched {
            return Ok(());
        }
        self.progress(format_args!(
            "the same loop through vessel launch, recorder on, at {rate} Hz ({total_s:.1} s, {of})"
        ))?;
        let launched_spec = closed_loop::LoopSpec {
            namespace: format!("lb{}l{}r{k}", std::process::id(), rate as u64),
            work_dir: self.tmp.join(format!("launched-{rate}-{k}")),
            ..spec
        };
        let result = closed_loop::run_launched(bin_dir, &launched_spec, args.live_view);
        self.leaked
            .extend(release_namespace(&launched_spec.namespace));
        Pooled::add(&mut pooled.launched, result?);
        Ok(())
    }
}

/// Whether the closed loop at `rate` gets its hops measured beside it: at the one-way
/// rate, when busy-poll is among the mechanisms.
fn wants_hops_beside_loop(args: &BenchArgs, rate: f64) -> bool {
    (rate - args.rate).abs() < 1e-9 && args.mechanisms.contains(&Mechanism::IoxPoll)
}

impl Run<'_> {
    /// The busy-poll hop of each payload, once more, pooled into `hops`.
    fn hops_beside_loop(&mut self, of: &str, hops: &mut Vec<Row>) -> Result<()> {
        let count = self.args.samples + self.args.warmup;
        for (i, payload) in [PayloadKind::VesselState, PayloadKind::ActuatorCommand]
            .into_iter()
            .enumerate()
        {
            self.progress(format_args!(
                "iceoryx2 busy-poll beside the loop, {}: {count} samples ({of})",
                payload.name()
            ))?;
            let mut row = self.one_way_row(Mechanism::IoxPoll, payload, count)?;
            row.mechanism = HOPS_BESIDE_LOOP.into();
            match hops.get_mut(i) {
                Some(pool) => pool_row(pool, &row),
                None => hops.push(row),
            }
        }
        Ok(())
    }
}

/// Adds `run`'s samples and counts to `pool` (the same mechanism and payload).
fn pool_row(pool: &mut Row, run: &Row) {
    pool.histogram.absorb(&run.histogram);
    pool.latency = Percentiles::of(&pool.histogram.to_histogram());
    pool.sent += run.sent;
    pool.lost += run.lost;
    pool.reordered += run.reordered;
    pool.duplicates += run.duplicates;
}

/// The runs of one closed-loop rate, pooled.
#[derive(Default)]
struct Pooled {
    /// The hops beside the loop, one row per payload.
    hops: Vec<Row>,
    base: runtime::histogram::HistogramDump,
    bare: Option<closed_loop::LoopResult>,
    launched: Option<closed_loop::LoopResult>,
}

/// Each round's controller p99 lateness per shore, each over its round's watching shore,
/// and the median and range of those ratios over the rounds.
fn print_shore_rounds(rounds: &[[f64; 3]]) {
    let mut ratios = [Vec::new(), Vec::new()];
    for (k, [watching, stalled, killed]) in rounds.iter().enumerate() {
        let w = watching.max(1e-3);
        eprintln!(
            "shore round {}: controller p99 lateness watching {watching:.1} us, stalled {stalled:.1} us ({:.2}x), killed {killed:.1} us ({:.2}x)",
            k + 1,
            stalled / w,
            killed / w
        );
        ratios[0].push(stalled / w);
        ratios[1].push(killed / w);
    }
    for (what, mut r) in ["stalled", "killed"].into_iter().zip(ratios) {
        r.sort_by(f64::total_cmp);
        if let (Some(lo), Some(hi)) = (r.first(), r.last()) {
            eprintln!(
                "shore {what} over watching, per round: median {:.2}x, range {lo:.2}-{hi:.2}x ({} rounds)",
                (r[(r.len() - 1) / 2] + r[r.len() / 2]) / 2.0,
                r.len()
            );
        }
    }
}

impl Pooled {
    fn add(into: &mut Option<closed_loop::LoopResult>, run: closed_loop::LoopResult) {
        match into {
            Some(pool) => pool.absorb(run),
            None => *into = Some(run),
        }
    }
}

/// The table rows and the controller's figures of one closed loop and its baseline.
fn closed_loop_rows(
    rate: f64,
    result: &closed_loop::LoopResult,
    base: &hdrhistogram::Histogram<u64>,
    cycles: u64,
) -> (Vec<Row>, LoopFigures) {
    let (c, p) = (&result.controller, &result.plant);
    let mut s2a = Row::new(
        &format!("closed loop {rate} Hz"),
        "State -> Command",
        "sensor to actuator",
        rate,
        &p.sensor_to_actuator.to_histogram(),
    );
    s2a.sent = p.ticks;
    s2a.lost = p.command_gaps + c.input_gaps;
    s2a.late = p.unanswered;
    let controller_spin = if c.running_ns > 0 {
        c.spin_ns_total as f64 / c.running_ns as f64
    } else {
        0.0
    };
    s2a.spin_share = Some(controller_spin);
    let lateness = c.lateness.to_histogram();
    let row = |name: String, what: &str, h: &hdrhistogram::Histogram<u64>, sent: u64| {
        let mut row = Row::new(&name, "-", what, rate, h);
        row.sent = sent;
        row
    };
    let rows = vec![
        s2a,
        row(
            format!("controller {rate} Hz"),
            "wake-up lateness",
            &lateness,
            c.cycles,
        ),
        row(
            format!("controller {rate} Hz, its sleep alone"),
            "sleep lateness",
            &c.sleep_lateness.to_histogram(),
            c.cycles,
        ),
        row(
            format!("clock_nanosleep baseline {rate} Hz"),
            "wake-up lateness",
            base,
            cycles,
        ),
        row(
            format!("controller {rate} Hz: state seen to command sent"),
            "turnaround (sensor to actuator's middle part)",
            &c.turnaround.to_histogram(),
            c.cycles,
        ),
        row(
            format!("controller {rate} Hz: state seen to step"),
            "turnaround's first part",
            &c.pre_step.to_histogram(),
            c.cycles,
        ),
        row(
            format!("controller {rate} Hz: step done to command sent"),
            "turnaround's last part",
            &c.post_step.to_histogram(),
            c.cycles,
        ),
        row(
            format!("plant {rate} Hz: state sent, controller's wake-up called"),
            "hand-off (sensor to actuator's first part)",
            &p.handoff.to_histogram(),
            p.ticks,
        ),
    ];
    (rows, loop_figures(rate, result, base, controller_spin))
}

/// The controller's figures of one closed loop, against its baseline.
fn loop_figures(
    rate: f64,
    result: &closed_loop::LoopResult,
    base: &hdrhistogram::Histogram<u64>,
    controller_spin: f64,
) -> LoopFigures {
    let (c, p) = (&result.controller, &result.plant);
    let plant_running = (p.ticks as f64 / rate * 1e9).max(1.0);
    LoopFigures {
        rate_hz: rate,
        cycles: c.cycles,
        deadline_misses: c.deadline_misses,
        blocked_waits: c.blocked_waits,
        wakeup_lateness: Percentiles::of(&c.lateness.to_histogram()),
        baseline_lateness: Some(Percentiles::of(base)),
        spin_time: Percentiles::of(&c.spin.to_histogram()),
        compute_time: Percentiles::of(&c.compute.to_histogram()),
        controller_spin_share: controller_spin,
        plant_spin_share: p.spin_ns_total as f64 / plant_running,
        unanswered_states: p.unanswered,
        recorded: result.recorded,
        misses_per_run: result.misses_per_run.clone(),
    }
}

/// The table, the controller's loops against their baselines, and the targets.
fn print_results(
    args: &BenchArgs,
    rows: &[Row],
    loops: &[LoopFigures],
    targets: &[Target],
    policy: &str,
    pinned: &[usize],
) {
    println!("{}", table(rows));
    println!(
        "one-way runs at {} Hz; policy {policy}; CPUs {pinned:?}",
        args.rate
    );
    let us = |ns: u64| ns as f64 / 1e3;
    for l in loops {
        let (w, b) = (&l.wakeup_lateness, l.baseline_lateness.unwrap_or_default());
        println!(
            "controller at {} Hz: {} cycles, {} deadline misses, {} blocked waits, spin {:.2} % of a core (plant {:.2} %), wake-up lateness p50/p99/p99.9 {:.1}/{:.1}/{:.1} us vs baseline {:.1}/{:.1}/{:.1} us (ratios {:.2}/{:.2}/{:.2})",
            l.rate_hz,
            l.cycles,
            l.deadline_misses,
            l.blocked_waits,
            100.0 * l.controller_spin_share,
            100.0 * l.plant_spin_share,
            us(w.p50_ns),
            us(w.p99_ns),
            us(w.p999_ns),
            us(b.p50_ns),
            us(b.p99_ns),
            us(b.p999_ns),
            ratio(w.p50_ns, b.p50_ns),
            ratio(w.p99_ns, b.p99_ns),
            ratio(w.p999_ns, b.p999_ns),
        );
    }
    println!("\ntargets (ratios within this run):");
    for t in targets {
        let verdict = if t.met { "met" } else { "NOT met" };
        println!("  [{verdict}] {}: {}", t.what, t.measured);
    }
}

/// The options of the run, for its JSON.
fn options_json(args: &BenchArgs, closed_rates: &[f64]) -> serde_json::Value {
    serde_json::json!({
        "samples": args.samples,
        "warmup": args.warmup,
        "rate_hz": args.rate,
        "payloads": args.payload.iter().map(|p| p.name()).collect::<Vec<_>>(),
        "closed_loop_hz": closed_rates,
        "closed_loop_seconds": args.closed_loop_seconds,
        "closed_loop_warmup_s": args.closed_loop_warmup,
        "closed_loop_repeat": args.repeat,
        "fifo": args.fifo,
        "max_wake_lead_us": args.max_wake_lead_us,
        "spin_past_due_us": args.spin_past_due_us,
    })
}

/// The CPUs and policy of the run; the bench process (the sender of every one-way run)
/// takes its own. Returns the plan, the policy it got and the CPUs pinned.
fn sender_setup(args: &BenchArgs) -> Result<(Plan, String, Vec<usize>)> {
    let pair = cpu_pair(args)?;
    let plan = Plan {
        pair,
        fifo: args.fifo,
    };
    let own = plan.rt(pair.map(|p| p.0), true).apply();
    for w in &own.warnings {
        eprintln!("warning: {w}");
    }
    let pinned: Vec<usize> = pair.map_or_else(Vec::new, |(a, b)| vec![a, b]);
    Ok((plan, own.policy.clone(), pinned))
}

/// What benches killed outright (SIGKILL) left: their work folders and shared-memory
/// rings, named by their pid.
fn sweep_dead_benches() {
    let mut removed = crate::stop::sweep_dead(&std::env::temp_dir(), "latency-bench-");
    removed.extend(crate::stop::sweep_dead(
        std::path::Path::new("/dev/shm"),
        "vtlc-latency-bench-",
    ));
    for path in removed {
        eprintln!(
            "removed {} (left by a bench no longer running)",
            path.display()
        );
    }
}

pub(crate) fn bench(args: BenchArgs) -> Result<()> {
    check(&args)?;
    let (plan, policy, pinned) = sender_setup(&args)?;
    let mut mechanisms = vec![Mechanism::Floor];
    mechanisms.extend(
        args.mechanisms
            .iter()
            .copied()
            .filter(|m| *m != Mechanism::Floor),
    );
    let closed_rates: Vec<f64> = args
        .closed_loop
        .iter()
        .copied()
        .filter(|r| *r > 0.0)
        .collect();
    let bin_dir = match closed_rates.is_empty() && args.nmea_seconds <= 0.0 && !args.shore_link {
        true => None,
        false => Some(closed_loop::process_binaries(args.bin_dir.as_deref())?),
    };
    crate::stop::install().context("installing the SIGINT/SIGTERM handlers")?;
    sweep_dead_benches();
    // Timed from here: building the process binaries is not part of the run.
    let began = Instant::now();
    let tmp = std::env::temp_dir().join(format!("latency-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let shm = std::path::Path::new("/dev/shm");
    let mut run = Run {
        args: &args,
        plan,
        shm_dir: if shm.is_dir() {
            shm.to_owned()
        } else {
            tmp.clone()
        },
        tmp: tmp.clone(),
        done: 0,
        total: runs_planned(&args, mechanisms.len(), &closed_rates),
        leaked: Vec::new(),
    };
    let measured = run.all(&mechanisms, &closed_rates, bin_dir.as_deref());
    // Removed whether the runs went through, failed or were interrupted.
    let _ = std::fs::remove_dir_all(&tmp);
    let leaked = std::mem::take(&mut run.leaked);
    if leaked.is_empty() {
        eprintln!("iceoryx2 files left behind: none");
    } else {
        eprintln!("warning: iceoryx2 files left behind: {leaked:?}");
    }
    let (rows, loops, launched) = measured?;
    let mut targets = judge(&rows, &loops);
    targets.extend(crate::targets::launched_targets(&rows, &loops, &launched));
    print_results(&args, &rows, &loops, &targets, &policy, &pinned);
    write_png(args.png.as_deref(), &rows);
    let wall_s = began.elapsed().as_secs_f64();
    if let Some(path) = &args.json {
        let result = BenchResult {
            machine: machine(&policy, &pinned),
            options: options_json(&args, &closed_rates),
            rows,
            controller: loops,
            launched,
            targets,
            leftover_ipc_files: leaked,
            wall_s,
        };
        write_json(path, &result)?;
    }
    eprintln!("finished in {wall_s:.1} s");
    Ok(())
}

/// The runs the progress counts: one-way runs, closed loops (baseline, bare, launched),
/// NMEA, and the shore's three.
fn runs_planned(args: &BenchArgs, mechanisms: usize, closed_rates: &[f64]) -> usize {
    let with_hops = closed_rates
        .iter()
        .filter(|r| wants_hops_beside_loop(args, **r))
        .count();
    mechanisms * args.payload.len()
        + (if args.no_launched { 2 } else { 3 }) * closed_rates.len() * args.repeat as usize
        + 2 * with_hops * args.repeat as usize
        + usize::from(args.nmea_seconds > 0.0)
        + if args.shore_link {
            3 * args.repeat as usize
        } else {
            0
        }
}

fn write_png(path: Option<&std::path::Path>, rows: &[Row]) {
    let Some(path) = path else {
        return;
    };
    match latency_bench::plot::distributions(path, rows) {
        Ok(()) => eprintln!("wrote {}", path.display()),
        Err(e) => eprintln!("warning: plot not written: {e}"),
    }
}

fn write_json(path: &std::path::Path, result: &BenchResult) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(result)?)
        .with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// After a run: removes the namespace's node counter (iceoryx2 keeps it for ever) and
/// returns whatever else of the namespace is still on disk (nothing, when all went well).
fn release_namespace(namespace: &str) -> Vec<String> {
    let Ok(names) = services::ServiceNames::new(namespace) else {
        return Vec::new();
    };
    // A child stopped by a signal to the bench may have died before it cleaned up.
    runtime::ipc::remove_dead_nodes(&names);
    runtime::ipc::remove_namespace_segment(&names);
    runtime::ipc::leftover_files(&names)
        .into_iter()
        .map(|p| p.display().to_string())
        .collect()
}

pub(crate) fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}
