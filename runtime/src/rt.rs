//! Realtime options every process takes: SCHED_FIFO priority, CPU affinity and
//! `mlockall`. Each is a request: where the system refuses it (no CAP_SYS_NICE, no such
//! CPU, a memlock limit) the process says so in one warning and runs on without it,
//! because a vessel that refuses to start over a scheduling class is worse than one
//! that runs with more jitter.

use clap::Args;

/// Scheduling options (`--fifo`, `--cpus`, `--mlockall`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Args)]
pub struct RtArgs {
    /// Run under SCHED_FIFO at this priority (1-99). Needs root, CAP_SYS_NICE or an
    /// `rtprio` limit; refused, the process warns and stays on SCHED_OTHER.
    #[arg(long, value_name = "PRIO", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub fifo: Option<u8>,
    /// Pin the process to these CPUs: "1", "0,1" or "0-3".
    #[arg(long, value_name = "LIST", value_parser = parse_cpu_list)]
    pub cpus: Option<CpuList>,
    /// Lock all current and future pages in RAM, so the loop never waits on a page fault.
    #[arg(long)]
    pub mlockall: bool,
}

/// A list of CPU numbers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CpuList(pub Vec<usize>);

impl std::fmt::Display for CpuList {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self.0.iter().map(|c| c.to_string()).collect();
        f.write_str(&parts.join(","))
    }
}

/// Parses "1", "0,2" or "0-3" (and mixes: "0,2-3").
pub fn parse_cpu_list(text: &str) -> Result<CpuList, String> {
    let bad = || format!("`{text}` is not a CPU list (examples: 1, 0,1, 0-3)");
    let mut cpus = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (part, part),
        };
        let lo: usize = lo.parse().map_err(|_| bad())?;
        let hi: usize = hi.parse().map_err(|_| bad())?;
        if hi < lo || hi >= libc::CPU_SETSIZE as usize {
            return Err(bad());
        }
        cpus.extend(lo..=hi);
    }
    cpus.sort_unstable();
    cpus.dedup();
    Ok(CpuList(cpus))
}

/// What the process runs with after [`RtArgs::apply`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RtReport {
    /// "SCHED_FIFO 80" or "SCHED_OTHER".
    pub policy: String,
    /// CPUs the process may run on.
    pub cpus: Vec<usize>,
    pub memory_locked: bool,
    /// One line per request the system refused.
    pub warnings: Vec<String>,
}

impl RtArgs {
    /// Applies the requested options to the calling thread (call it before starting
    /// threads, so they inherit them), logs one warning per refusal, and reports.
    pub fn apply(&self) -> RtReport {
        let mut warnings = Vec::new();
        // SCHED_OTHER threads get 50 us of timer slack by default: the kernel may wake an
        // absolute sleep that much late to batch wake-ups. A control loop wants none.
        // SAFETY: plain prctl with a value argument.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
        if let Some(cpus) = &self.cpus {
            if let Err(e) = set_affinity(&cpus.0) {
                warnings.push(format!(
                    "CPU affinity {cpus} refused ({e}); running unpinned"
                ));
            }
        }
        if self.mlockall {
            // SAFETY: plain syscall with constant flags.
            if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
                let e = std::io::Error::last_os_error();
                warnings.push(format!(
                    "mlockall refused ({e}); pages may be swapped out or faulted in the loop \
                     (raise `ulimit -l` or grant CAP_IPC_LOCK)"
                ));
            }
        }
        if let Some(priority) = self.fifo {
            let param = libc::sched_param {
                sched_priority: i32::from(priority),
            };
            // SAFETY: pid 0 is the calling thread; `param` outlives the call.
            if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
                let e = std::io::Error::last_os_error();
                warnings.push(format!(
                    "SCHED_FIFO {priority} refused ({e}); staying on SCHED_OTHER \
                     (run as root, grant CAP_SYS_NICE, or set an rtprio limit)"
                ));
            }
        }
        for w in &warnings {
            tracing::warn!("{w}");
        }
        RtReport {
            policy: current_policy(),
            cpus: current_affinity(),
            memory_locked: self.mlockall && warnings.iter().all(|w| !w.starts_with("mlockall")),
            warnings,
        }
    }

    /// These options, each one not given taken from `fallback` (a mission's table).
    pub fn or(&self, fallback: &RtArgs) -> RtArgs {
        RtArgs {
            fifo: self.fifo.or(fallback.fifo),
            cpus: self.cpus.clone().or_else(|| fallback.cpus.clone()),
            mlockall: self.mlockall || fallback.mlockall,
        }
    }

    /// The same options as command-line arguments, to hand to a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(p) = self.fifo {
            args.extend(["--fifo".to_owned(), p.to_string()]);
        }
        if let Some(c) = &self.cpus {
            args.extend(["--cpus".to_owned(), c.to_string()]);
        }
        if self.mlockall {
            args.push("--mlockall".to_owned());
        }
        args
    }
}

/// Pins the calling thread (and what it starts afterwards) to `cpus`.
pub fn set_affinity(cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET only touch the set we own, with
    // CPU numbers checked against CPU_SETSIZE by the parser.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Makes the calling thread a background one: SCHED_IDLE (it runs only when nothing
/// else wants the CPU, so it never delays the loop) and, if given, pinned to `cpus` (the
/// ones the controller does not use). Returns one line per refusal.
pub fn background_thread(cpus: Option<&[usize]>) -> Vec<String> {
    let mut warnings = Vec::new();
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` outlives the call.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0 {
        let e = std::io::Error::last_os_error();
        warnings.push(format!("SCHED_IDLE refused ({e})"));
    }
    if let Some(cpus) = cpus.filter(|c| !c.is_empty()) {
        if let Err(e) = set_affinity(cpus) {
            warnings.push(format!("CPU affinity {cpus:?} refused ({e})"));
        }
    }
    warnings
}

/// CPU time of the calling thread so far, s.
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: the kernel fills the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// CPU time (user + system) of this whole process so far, s.
pub fn process_cpu_seconds() -> f64 {
    // SAFETY: rusage is plain data that getrusage fills in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: RUSAGE_SELF on a struct we own.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

/// The CPUs the calling thread may run on.
pub fn current_affinity() -> Vec<usize> {
    // SAFETY: as in `set_affinity`; the kernel fills the set we own.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// "SCHED_FIFO 80", "SCHED_OTHER", ... for the calling thread.
pub fn current_policy() -> String {
    // SAFETY: plain syscalls on the calling thread.
    let policy = unsafe { libc::sched_getscheduler(0) };
    let mut param = libc::sched_param { sched_priority: 0 };
    unsafe { libc::sched_getparam(0, &mut param) };
    match policy {
        libc::SCHED_FIFO => format!("SCHED_FIFO {}", param.sched_priority),
        libc::SCHED_RR => format!("SCHED_RR {}", param.sched_priority),
        libc::SCHED_OTHER => "SCHED_OTHER".into(),
        libc::SCHED_BATCH => "SCHED_BATCH".into(),
        libc::SCHED_IDLE => "SCHED_IDLE".into(),
        other => format!("policy {other}"),
    }
}

/// Whether the running kernel is PREEMPT_RT (from `/sys/kernel/realtime` and `uname -v`).
pub fn kernel_is_preempt_rt() -> bool {
    if std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1") {
        return true;
    }
    std::fs::read_to_string("/proc/sys/kernel/version").is_ok_and(|v| v.contains("PREEMPT_RT"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_lists_parse_and_bad_ones_are_named() {
        assert_eq!(parse_cpu_list("1").unwrap().0, vec![1]);
        assert_eq!(parse_cpu_list("0, 2-3,2").unwrap().0, vec![0, 2, 3]);
        for bad in ["", "a", "3-1", "1-", "99999"] {
            let e = parse_cpu_list(bad).unwrap_err();
            assert!(e.contains("is not a CPU list"), "{bad}: {e}");
        }
        assert_eq!(parse_cpu_list("0,1").unwrap().to_string(), "0,1");
    }

    #[test]
    fn nothing_requested_changes_nothing() {
        let before = (current_policy(), current_affinity());
        let report = RtArgs::default().apply();
        assert!(report.warnings.is_empty());
        assert_eq!((report.policy, report.cpus), before);
    }

    #[test]
    fn a_refused_request_warns_and_changes_nothing() {
        let before = current_affinity();
        let report = RtArgs {
            cpus: Some(CpuList(vec![1000])),
            ..RtArgs::default()
        }
        .apply();
        assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
        assert!(report.warnings[0].contains("CPU affinity 1000 refused"));
        assert_eq!(report.cpus, before);
    }

    #[test]
    fn command_line_options_win_over_the_mission() {
        let cli = RtArgs {
            fifo: Some(50),
            ..RtArgs::default()
        };
        let mission = RtArgs {
            fifo: Some(80),
            cpus: Some(CpuList(vec![1])),
            mlockall: true,
        };
        let merged = cli.or(&mission);
        assert_eq!(merged.fifo, Some(50));
        assert_eq!(merged.cpus, Some(CpuList(vec![1])));
        assert!(merged.mlockall);
    }

    #[test]
    fn options_round_trip_as_arguments() {
        let args = RtArgs {
            fifo: Some(80),
            cpus: Some(CpuList(vec![0, 1])),
            mlockall: true,
        };
        assert_eq!(
            args.to_args(),
            ["--fifo", "80", "--cpus", "0,1", "--mlockall"]
        );
    }
}
