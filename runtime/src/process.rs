//! What every process of the set takes on its command line, and how it resolves the
//! mission, the namespace and the mission clock from it.

use std::path::PathBuf;

use clap::Args;

use crate::mission::Overrides;
use crate::shutdown::Shutdown;
use crate::{MissionClock, MissionConfig, Mode};
use services::{ProcessId, ServiceNames};

/// Options common to `reference-proc`, `controller-proc` and `plant-proc`.
#[derive(Debug, Clone, Args)]
pub struct CommonArgs {
    /// Mission file (TOML); without it, the built-in default mission.
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// Service namespace (overrides the mission's); sets on one machine need distinct ones.
    #[arg(long, value_name = "NAME")]
    pub namespace: Option<String>,
    /// lockstep (the plant is the clock) or realtime (overrides the mission's).
    #[arg(long, value_parser = parse_mode, value_name = "MODE")]
    pub mode: Option<Mode>,
    /// Mission seconds per wall second in realtime (overrides the mission's).
    #[arg(long, value_name = "X")]
    pub time_scale: Option<f64>,
    /// Mission length, s (overrides the mission's).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Mission clock epoch, CLOCK_MONOTONIC ns. The launcher passes the same epoch to
    /// every process, so a restarted process rejoins the mission's timeline.
    #[arg(long, value_name = "NS")]
    pub epoch_ns: Option<u64>,
    /// File holding the epoch (for processes started separately, e.g. by systemd): read
    /// if it exists, else created with now + 1 s.
    #[arg(long, value_name = "FILE", conflicts_with = "epoch_ns")]
    pub epoch_file: Option<PathBuf>,
    /// Folder for the process's checkpoints (default: <tmp>/vessel-tlc/<namespace>).
    #[arg(long, value_name = "DIR")]
    pub state_dir: Option<PathBuf>,
    #[command(flatten)]
    pub rt: crate::rt::RtArgs,
}

fn parse_mode(text: &str) -> Result<Mode, String> {
    match text {
        "lockstep" => Ok(Mode::Lockstep),
        "realtime" => Ok(Mode::Realtime),
        _ => Err(format!("unknown mode `{text}`: lockstep or realtime")),
    }
}

/// The mission, names and clock a process runs with.
#[derive(Debug, Clone)]
pub struct Setup {
    pub mission: MissionConfig,
    pub names: ServiceNames,
    pub clock: MissionClock,
    /// Checkpoint folder, created with mode 0700.
    pub state_dir: PathBuf,
    /// Scheduling the process runs with (after `--fifo`, `--cpus`, `--mlockall`).
    pub rt: crate::rt::RtReport,
}

/// The checkpoint folder is not left behind empty, however the process ends (an error
/// at start, a signal before the first checkpoint); one with checkpoints stays.
impl Drop for Setup {
    fn drop(&mut self) {
        remove_empty_dir(&self.state_dir);
    }
}

impl Setup {
    /// How this process's spin waits for `producer`: without yielding only when both
    /// are pinned to CPUs that do not overlap (this process's actual affinity, the
    /// producer's from the mission's `[scheduling]`).
    pub fn spin_relax(&self, producer: ProcessId) -> crate::schedule::Relax {
        let theirs = self.mission.scheduling.of(producer).cpus.as_deref();
        crate::schedule::Relax::for_placement(Some(&self.rt.cpus), theirs)
    }

    /// The writer of `process`'s checkpoint in this mission's folder and epoch; its
    /// thread is a background one in realtime (`CheckpointWriter::new`).
    pub fn checkpoint_writer<T: serde::Serialize + Send + 'static>(
        &self,
        process: ProcessId,
    ) -> crate::checkpoint::CheckpointWriter<T> {
        let file = crate::checkpoint::CheckpointFile::new(
            &self.state_dir,
            process.name(),
            self.clock.epoch_ns,
        );
        crate::checkpoint::CheckpointWriter::new(file, self.mission.mode == Mode::Realtime)
    }
}

/// A process's set-up failed (bad mission, namespace, epoch file or state folder).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SetupError(String);

impl CommonArgs {
    /// Signal handlers first (so a process waiting for its peers still stops on
    /// SIGINT/SIGTERM), then the mission, names, clock and scheduling of `process`.
    pub fn start(&self, process: ProcessId) -> Result<(Setup, Shutdown), SetupError> {
        let shutdown = Shutdown::install()
            .map_err(|e| SetupError(format!("installing signal handlers: {e}")))?;
        let setup = self.resolve(process).map_err(SetupError)?;
        room_in_shared_memory()?;
        Ok((setup, shutdown))
    }

    /// As [`Self::start`], for a process beside the set (the shore link): the mission,
    /// names and clock, and SCHED_IDLE off the controller's CPUs (threads it starts
    /// later inherit both), so it never takes a core from the loop.
    pub fn start_background(&self, name: &str) -> Result<(Setup, Shutdown), SetupError> {
        let shutdown = Shutdown::install()
            .map_err(|e| SetupError(format!("installing signal handlers: {e}")))?;
        let setup = self
            .mission()
            .and_then(|m| self.resolve_with(m, &crate::rt::RtArgs::default()))
            .map_err(SetupError)?;
        room_in_shared_memory()?;
        let controller = setup.mission.scheduling.controller.cpus.as_ref();
        let others: Vec<usize> = crate::rt::current_affinity()
            .into_iter()
            .filter(|c| controller.is_none_or(|list| !list.contains(c)))
            .collect();
        for w in crate::rt::background_thread(Some(&others)) {
            tracing::warn!("{name}: {w}; it competes with the loop for the CPU");
        }
        Ok((setup, shutdown))
    }

    /// The mission, names, clock and scheduling of `process` (whose `[scheduling]`
    /// table applies).
    pub fn resolve(&self, process: ProcessId) -> Result<Setup, String> {
        let mission = self.mission()?;
        let from_mission = mission.scheduling.of(process).to_rt_args();
        self.resolve_with(mission, &from_mission)
    }

    /// The mission file (or the built-in one) with the command line's overrides; no
    /// side effect (no directory made, no scheduling applied).
    pub fn mission(&self) -> Result<MissionConfig, String> {
        let overrides = Overrides {
            namespace: self.namespace.clone(),
            mode: self.mode,
            time_scale: self.time_scale,
            duration: self.duration,
        };
        MissionConfig::open(self.mission.as_deref())
            .and_then(|m| m.edited(|m| overrides.apply(m)))
            .map_err(|e| e.to_string())
    }

    /// The set-up of `mission` with `from_mission` as the scheduling the command line
    /// overrides.
    fn resolve_with(
        &self,
        mission: MissionConfig,
        from_mission: &crate::rt::RtArgs,
    ) -> Result<Setup, String> {
        let names = ServiceNames::new(&mission.namespace).map_err(|e| e.to_string())?;
        let _ = NAMESPACE.set(names.clone());
        let epoch_ns = match (&self.epoch_ns, &self.epoch_file) {
            (Some(ns), _) => *ns,
            (None, Some(file)) => epoch_from_file(file)?,
            (None, None) => crate::clock::monotonic_ns(),
        };
        let state_dir = self
            .state_dir
            .clone()
            .unwrap_or_else(|| default_state_dir(&names));
        create_private_dir(&state_dir)?;
        let rt = self.rt.or(from_mission).apply();
        tracing::info!(
            "scheduling: {}, CPUs {:?}, memory {}",
            rt.policy,
            rt.cpus,
            if rt.memory_locked {
                "locked"
            } else {
                "not locked"
            }
        );
        Ok(Setup {
            rt,
            state_dir,
            clock: MissionClock {
                epoch_ns,
                time_scale: mission.time_scale,
            },
            mission,
            names,
        })
    }
}

/// A process started alone (by systemd, say) checks /dev/shm as the launcher does,
/// before it creates anything there: on a full one it would die of SIGBUS half way
/// through creating its services, leaving them corrupted for the next start.
fn room_in_shared_memory() -> Result<(), SetupError> {
    crate::ipc::check_shared_memory(crate::ipc::SET_SHARED_MEMORY_BYTES)
        .map_err(|e| SetupError(e.to_string()))
}

/// The folder under the system's temporary folder that holds every namespace's default
/// state folder and the launchers' lock files; removed when the last of them goes.
pub fn shared_temp_dir() -> PathBuf {
    std::env::temp_dir().join("vessel-tlc")
}

/// Where a namespace's processes keep their checkpoints unless told otherwise.
pub fn default_state_dir(names: &ServiceNames) -> PathBuf {
    shared_temp_dir().join(names.namespace())
}

/// Removes `dir` if it is empty, and then the shared temporary folder if `dir` sat in
/// it and nothing else does: a process set leaves no empty folders behind. One being
/// created in either meanwhile sees it vanish (NotFound) and makes it again
/// ([`create_private_dir`], the launcher's lock).
pub fn remove_empty_dir(dir: &std::path::Path) {
    remove_empty_dir_within(dir, &shared_temp_dir());
}

fn remove_empty_dir_within(dir: &std::path::Path, shared: &std::path::Path) {
    let _ = std::fs::remove_dir(dir);
    if dir.parent() == Some(shared) {
        let _ = std::fs::remove_dir(shared);
    }
}

/// Removes the checkpoints of a namespace's mission once it has ended: a checkpoint left
/// behind then means a mission that did not end (and the next one says so).
pub fn remove_checkpoints(state_dir: &std::path::Path) {
    for process in [ProcessId::Plant, ProcessId::Controller] {
        remove_checkpoint_of(state_dir, process);
    }
}

/// Removes one process's checkpoint, and the folder once nothing else is in it.
pub fn remove_checkpoint_of(state_dir: &std::path::Path, process: ProcessId) {
    crate::checkpoint::CheckpointFile::new(state_dir, process.name(), 0).remove();
    remove_empty_dir(state_dir);
}

fn epoch_from_file(path: &std::path::Path) -> Result<u64, String> {
    use std::io::Write;
    match std::fs::read_to_string(path) {
        Ok(text) => text
            .trim()
            .parse()
            .map_err(|_| format!("epoch file {} does not hold a number", path.display())),
        Err(_) => {
            let epoch = crate::clock::monotonic_ns() + 1_000_000_000;
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    writeln!(f, "{epoch}").map_err(|e| format!("{}: {e}", path.display()))?;
                    Ok(epoch)
                }
                // Another process created it first: use theirs.
                Err(_) => epoch_from_file(path),
            }
        }
    }
}

/// Creates `dir` (and parents) readable by this user only. A parent that another
/// process removes while empty ([`remove_empty_dir`]) between making it and making `dir`
/// in it is made again.
pub fn create_private_dir(dir: &std::path::Path) -> Result<(), String> {
    use std::os::unix::fs::DirBuilderExt;
    let create = || {
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(dir)
    };
    let mut result = create();
    for _ in 0..100 {
        if !matches!(&result, Err(e) if e.kind() == std::io::ErrorKind::NotFound) {
            break;
        }
        result = create();
    }
    result.map_err(|e| format!("cannot create {}: {e}", dir.display()))
}

/// Logs through `tracing` to stderr, level from `RUST_LOG` (default info); colour only
/// when stderr is a terminal and `NO_COLOR` is unset, so journald and files get plain text.
pub fn init_logging() {
    use std::io::IsTerminal;
    let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(colour)
        .with_writer(std::io::stderr)
        .init();
}

/// The `main` of every process: logs through `tracing` to stderr (level from
/// `RUST_LOG`, default info), runs `run`, and on failure prints one `error:` line with
/// its causes (`{:#}`, as anyhow chains them) and exits 1.
pub fn run_process<E: std::fmt::Display>(
    process: impl std::fmt::Display,
    run: impl FnOnce() -> Result<(), E>,
) {
    init_logging();
    let result = run();
    // Its ports are gone with `run`: the last node of a namespace takes the counter along.
    if let Some(names) = NAMESPACE.get() {
        crate::ipc::release_namespace_if_unused(names);
    }
    if let Err(e) = result {
        eprintln!("{process}: error: {e:#}");
        std::process::exit(1);
    }
}

/// The namespace this process joined, for the clean-up at its exit.
static NAMESPACE: std::sync::OnceLock<ServiceNames> = std::sync::OnceLock::new();

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn an_empty_state_folder_takes_the_empty_shared_folder_with_it() {
        let shared = scratch("shared-folder-test");
        let (mine, theirs) = (shared.join("mine"), shared.join("theirs"));
        create_private_dir(&mine).unwrap();
        create_private_dir(&theirs).unwrap();
        remove_empty_dir_within(&mine, &shared);
        assert!(!mine.exists());
        assert!(
            shared.exists(),
            "removed while another namespace's folder was in it"
        );
        std::fs::write(theirs.join("plant.json"), "{}").unwrap();
        remove_empty_dir_within(&theirs, &shared);
        assert!(
            theirs.exists(),
            "a folder with a checkpoint in it was removed"
        );
        std::fs::remove_file(theirs.join("plant.json")).unwrap();
        remove_empty_dir_within(&theirs, &shared);
        assert!(!shared.exists(), "the empty shared folder is left behind");
    }

    #[test]
    fn a_folder_of_its_own_keeps_its_parent() {
        let parent = scratch("own-state-dir-test");
        let dir = parent.join("state");
        create_private_dir(&dir).unwrap();
        remove_empty_dir_within(&dir, &shared_temp_dir());
        assert!(!dir.exists());
        assert!(
            parent.exists(),
            "a --state-dir's parent is the user's, not ours"
        );
        std::fs::remove_dir(&parent).unwrap();
    }
}
