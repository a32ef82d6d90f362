//! The iceoryx2 plumbing every process needs, written once: the node, opening services
//! with the set's limits (and retrying while a crashed predecessor is cleaned up),
//! typed zero-copy publishers and subscribers, and wake-up events.
//!
//! Service limits, the same for every service of the set ([`SERVICE_LIMITS`]):
//! - history 1: a subscriber that (re)connects gets the newest sample at once;
//! - max_publishers 2: a restarted publisher may meet its dead predecessor before the
//!   predecessor is cleaned up;
//! - control-path subscribers buffer a few periods ([`CONTROL_BUFFER`]); the recorder
//!   buffers [`RECORDER_BUFFER`] samples, so it can fall behind by about a second in
//!   lockstep without losing one. Overflow is "safe" (the oldest sample is dropped, a
//!   publisher never blocks on a slow reader), and sequence numbers make any drop visible.

use std::fmt::Debug;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use thiserror::Error;

use services::ServiceNames;

#[derive(Debug, Error)]
pub enum IpcError {
    #[error("cannot create iceoryx2 node `{name}`: {reason}")]
    Node { name: String, reason: String },
    #[error(
        "service `{service}` carries a different sample layout than this build's `{type_name}` ({size} bytes, alignment {align}): the processes were built from different versions of the `services` contract; rebuild and redeploy them together"
    )]
    IncompatibleLayout {
        service: String,
        type_name: &'static str,
        size: usize,
        align: usize,
    },
    #[error("cannot open service `{service}`: {reason}")]
    Service { service: String, reason: String },
    #[error("cannot create a port on `{service}`: {reason}")]
    Port { service: String, reason: String },
    #[error("cannot send on `{service}`: {reason}")]
    Send { service: String, reason: String },
    #[error("cannot receive on `{service}`: {reason}")]
    Receive { service: String, reason: String },
    #[error(
        "/dev/shm has {free} bytes free and a process set needs about {needed}: nothing was started; free it (a set that was not stopped cleanly leaves vtlc_* files there) or enlarge it (mount -o remount,size=256M /dev/shm)"
    )]
    SharedMemoryFull { free: u64, needed: u64 },
    #[error("cannot read the free space of /dev/shm: {0}")]
    SharedMemoryUnknown(String),
}

/// Shared memory a whole set (three processes, the recorder, the shore link) maps, with
/// a margin: docs/architecture.md, "Shared memory".
pub const SET_SHARED_MEMORY_BYTES: u64 = 16 << 20;

/// Refuses to start a set on a /dev/shm without room for it: on a full tmpfs the
/// segments are created (sparse: their size is not reserved) and the first write into
/// one kills the process with SIGBUS half way through creating its services, which are
/// then left corrupted (seen: docs/architecture.md, "Shared memory").
pub fn check_shared_memory(needed: u64) -> Result<(), IpcError> {
    let path = c"/dev/shm";
    // SAFETY: statvfs writes into the struct we own; the path is a valid C string.
    let (rc, stat) = unsafe {
        let mut stat: libc::statvfs = std::mem::zeroed();
        (libc::statvfs(path.as_ptr(), &mut stat), stat)
    };
    if rc != 0 {
        let e = std::io::Error::last_os_error();
        return Err(IpcError::SharedMemoryUnknown(e.to_string()));
    }
    let free = stat.f_bavail * stat.f_frsize;
    if free < needed {
        return Err(IpcError::SharedMemoryFull { free, needed });
    }
    Ok(())
}

/// The iceoryx2 configuration of one namespace: its own file prefix, so that the set's
/// shared memory and files are its alone (and a leak check can find them by prefix).
pub fn iceoryx_config(names: &ServiceNames) -> Config {
    let mut config = Config::default();
    config.global.prefix = FileName::new(iceoryx_prefix(names).as_bytes())
        .expect("namespace characters are valid in a file name");
    config
}

/// The iceoryx2 configuration file iceoryx2's own tools need to see a namespace's set
/// (`config/iceoryx2.toml` holds the default namespace's).
pub fn iceoryx_config_file(names: &ServiceNames) -> String {
    format!(
        "# iceoryx2's tools (the `iox2` CLI) see namespace `{}` with this file as\n\
         # config/iceoryx2.toml in their working directory.\n[global]\nprefix = \"{}\"\n",
        names.namespace(),
        iceoryx_prefix(names)
    )
}

/// File prefix of a namespace's iceoryx2 resources (under /dev/shm and iceoryx2's folder).
pub fn iceoryx_prefix(names: &ServiceNames) -> String {
    format!("vtlc_{}_", names.namespace())
}

/// Files of a namespace's iceoryx2 resources still on disk: shared memory under
/// /dev/shm and iceoryx2's folder. Empty once a set has stopped cleanly.
pub fn leftover_files(names: &ServiceNames) -> Vec<std::path::PathBuf> {
    let prefix = iceoryx_prefix(names);
    let config = iceoryx_config(names);
    let root = std::path::PathBuf::from(config.global.root_path().to_string());
    let mut found = Vec::new();
    let mut stack = vec![std::path::PathBuf::from("/dev/shm"), root];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if entry.file_name().to_string_lossy().starts_with(&prefix) {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

/// Removes the namespace's global management segment (a 16-byte node counter iceoryx2
/// keeps in /dev/shm for ever, world-writable by design). Call only when no process of
/// the namespace runs: the launcher does, holding the namespace lock, after its set
/// has stopped.
pub fn remove_namespace_segment(names: &ServiceNames) {
    let config = iceoryx_config(names);
    // SAFETY: the caller guarantees that no process uses this namespace's iceoryx2
    // domain (our prefix) any more; that is the function's only requirement.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
}

/// Removes the namespace's node counter when no node of the namespace is alive any more:
/// a process run on its own (by hand, or under systemd) then leaves nothing in /dev/shm.
/// A process of a launched set finds the launcher's recorder alive and leaves it to the
/// launcher. Call after the process's own node is gone. True if it was removed.
pub fn release_namespace_if_unused(names: &ServiceNames) -> bool {
    let config = iceoryx_config(names);
    let mut alive = 0usize;
    let listed = Node::<ipc::Service>::list(&config, |state| {
        if matches!(state, NodeState::Alive(_)) {
            alive += 1;
        }
        CallbackProgression::Continue
    });
    if listed.is_err() || alive > 0 {
        return false;
    }
    remove_namespace_segment(names);
    true
}

/// Removes the resources of this namespace's nodes whose processes died without cleaning
/// up (killed outright); how many were removed.
pub fn remove_dead_nodes(names: &ServiceNames) -> usize {
    let config = iceoryx_config(names);
    let mut removed = 0;
    let _ = Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                removed += 1;
            }
        }
        CallbackProgression::Continue
    });
    removed
}

/// A process's iceoryx2 node, as [`create_node`] makes it.
pub type IpcNode = Node<ipc::Service>;

/// A node of the set. Signal handling stays with the process (see [`crate::shutdown`]),
/// so iceoryx2 installs no handlers of its own. Creating the node also removes the
/// resources of dead nodes of this namespace (iceoryx2's default, kept on purpose).
pub fn create_node(names: &ServiceNames, node_name: &str) -> Result<IpcNode, IpcError> {
    set_log_level_from_env_or(LogLevel::Warn);
    let fail = |reason: String| IpcError::Node {
        name: node_name.to_owned(),
        reason,
    };
    let name = NodeName::new(node_name).map_err(|e| fail(format!("{e:?}")))?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(&iceoryx_config(names))
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| fail(format!("{e:?}")))?;
    close_node_counter(names);
    Ok(node)
}

/// iceoryx2 creates the namespace's node counter world-writable; only this user's
/// processes join the set, so it is closed to everyone else (under systemd too, where
/// no launcher runs). A counter of another user's is left as it is.
fn close_node_counter(names: &ServiceNames) {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let prefix = iceoryx_prefix(names);
    let Ok(entries) = std::fs::read_dir("/dev/shm") else {
        return;
    };
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        if !(file.starts_with(&prefix) && file.ends_with(".global_mgmt")) {
            continue;
        }
        let path = entry.path();
        if std::fs::metadata(&path).is_ok_and(|m| m.uid() == me && m.mode() & 0o077 != 0) {
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
        }
    }
}

/// Capacity settings of one publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceLimits {
    pub history: usize,
    pub buffer: usize,
    pub publishers: usize,
    pub subscribers: usize,
    pub nodes: usize,
}

/// Limits of the set's services. Every opener uses the same values: iceoryx2 takes them
/// as minimum requirements when it opens an existing service.
pub const SERVICE_LIMITS: ServiceLimits = ServiceLimits {
    history: 1,
    buffer: RECORDER_BUFFER,
    publishers: 2,
    subscribers: 6,
    nodes: 12,
};

/// Buffer of a control-path subscriber: a few periods; it only wants the newest sample.
pub const CONTROL_BUFFER: usize = 16;
/// Buffer of a recording subscriber: seconds of data at lockstep speed (about 10 kHz),
/// so a recorder that falls behind loses nothing. It is also the services' maximum.
pub const RECORDER_BUFFER: usize = 8192;

/// How long to keep retrying a service that is being created or cleaned up.
const OPEN_RETRY: Duration = Duration::from_secs(3);

/// Opens (or creates) a publish-subscribe service for `T`, retrying while another
/// process is creating it or cleaning up a crashed owner.
pub fn open_pubsub<T: ZeroCopySend + Debug>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, IpcError> {
    let fail = |reason: String| IpcError::Service {
        service: service.to_owned(),
        reason,
    };
    let name = ServiceName::new(service).map_err(|e| fail(format!("{e:?}")))?;
    let limits = SERVICE_LIMITS;
    let started = Instant::now();
    loop {
        let result = node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(limits.history)
            .subscriber_max_buffer_size(limits.buffer)
            .max_publishers(limits.publishers)
            .max_subscribers(limits.subscribers)
            .max_nodes(limits.nodes)
            .enable_safe_overflow(true)
            .open_or_create();
        match result {
            Ok(factory) => return Ok(factory),
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleTypes,
            )) => {
                return Err(IpcError::IncompatibleLayout {
                    service: service.to_owned(),
                    // SAFETY: type_name only returns the literal of the derive.
                    type_name: unsafe { <T as ZeroCopySend>::type_name() },
                    size: std::mem::size_of::<T>(),
                    align: std::mem::align_of::<T>(),
                });
            }
            Err(e) if is_transient(&e) && started.elapsed() < OPEN_RETRY => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => return Err(fail(format!("{e}"))),
        }
    }
}

fn is_transient(e: &PublishSubscribeOpenOrCreateError) -> bool {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::SystemInFlux => true,
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(o) => matches!(
            o,
            O::IsMarkedForDestruction
                | O::HangsInCreation
                | O::ServiceInCorruptedState
                | O::InternalFailure
        ),
        PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(_) => true,
    }
}

/// Opens (or creates) an event service.
pub fn open_event(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<event::PortFactory<ipc::Service>, IpcError> {
    let fail = |reason: String| IpcError::Service {
        service: service.to_owned(),
        reason,
    };
    let name = ServiceName::new(service).map_err(|e| fail(format!("{e:?}")))?;
    let started = Instant::now();
    loop {
        match node.service_builder(&name).event().open_or_create() {
            Ok(factory) => return Ok(factory),
            Err(e) if started.elapsed() < OPEN_RETRY => {
                tracing::debug!("retrying event service {service}: {e:?}");
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => return Err(fail(format!("{e:?}"))),
        }
    }
}

fn port_error(service: &str) -> impl Fn(String) -> IpcError + '_ {
    move |reason| IpcError::Port {
        service: service.to_owned(),
        reason,
    }
}

/// A typed zero-copy publisher: each sample is loaned from shared memory, written in
/// place and sent; nothing is serialised or copied by the IPC layer.
pub struct Outlet<T: ZeroCopySend + Debug + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    service: String,
    /// A sample loaned ahead of the publish that will fill it ([`Outlet::loan_ahead`]).
    spare: std::cell::RefCell<Option<Spare<T>>>,
}

type Spare<T> =
    iceoryx2::sample_mut_uninit::SampleMutUninit<ipc::Service, std::mem::MaybeUninit<T>, ()>;

impl<T: ZeroCopySend + Debug + Copy + 'static> Outlet<T> {
    pub fn new(node: &Node<ipc::Service>, service: &str) -> Result<Self, IpcError> {
        let factory = open_pubsub::<T>(node, service)?;
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(|e| port_error(service)(format!("{e:?}")))?;
        Ok(Self {
            publisher,
            service: service.to_owned(),
            spare: std::cell::RefCell::new(None),
        })
    }

    /// Loans the next sample now, off the path of the publish that will fill it: a loan
    /// takes back what the subscribers released and finds a free slot, cache lines the
    /// other processes wrote since the last publish (measured: docs/latency.md).
    ///
    /// The loaned payload is zeroed at once: its cache lines were last read by the
    /// subscribers' CPUs, and writing them here takes them over before the publish.
    pub fn loan_ahead(&self) {
        let mut spare = self.spare.borrow_mut();
        if spare.is_none() {
            *spare = self.publisher.loan_uninit().ok().map(|mut sample| {
                *sample.payload_mut() = std::mem::MaybeUninit::zeroed();
                sample
            });
        }
    }

    /// Loans a sample, writes `value` into shared memory, sends it.
    pub fn publish(&self, value: T) -> Result<(), IpcError> {
        self.publish_with(|| value)
    }

    /// Loans a sample first and only then asks `make` for the value, so what `make`
    /// stamps (a send time, a fresh reading) is as late as it can be.
    pub fn publish_with(&self, make: impl FnOnce() -> T) -> Result<(), IpcError> {
        let fail = |reason: String| IpcError::Send {
            service: self.service.clone(),
            reason,
        };
        let spare = self.spare.borrow_mut().take();
        let sample = match spare {
            Some(sample) => sample,
            None => self
                .publisher
                .loan_uninit()
                .map_err(|e| fail(format!("{e:?}")))?,
        };
        let sample = sample.write_payload(make());
        sample.send().map_err(|e| fail(format!("{e:?}")))?;
        Ok(())
    }

    /// Connects subscribers that joined since the last send and hands them the history.
    pub fn refresh(&self) {
        let _ = self.publisher.update_connections();
    }
}

/// A typed subscriber; samples are read in place and copied out of the loan only as the
/// fixed-size value the caller keeps.
pub struct Inlet<T: ZeroCopySend + Debug + Copy + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    service: String,
    /// The newest sample of a [`Inlet::drain_held`], still borrowed from its publisher.
    held: std::cell::RefCell<Option<Sample<ipc::Service, T, ()>>>,
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Inlet<T> {
    /// A control-path subscriber ([`CONTROL_BUFFER`]).
    pub fn new(node: &Node<ipc::Service>, service: &str) -> Result<Self, IpcError> {
        Self::with_buffer(node, service, CONTROL_BUFFER)
    }

    pub fn with_buffer(
        node: &Node<ipc::Service>,
        service: &str,
        buffer: usize,
    ) -> Result<Self, IpcError> {
        let factory = open_pubsub::<T>(node, service)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| port_error(service)(format!("{e:?}")))?;
        Ok(Self {
            subscriber,
            service: service.to_owned(),
            held: std::cell::RefCell::new(None),
        })
    }

    /// Like [`Inlet::drain`], but the newest sample stays borrowed until
    /// [`Inlet::release_held`] or the next drain: handing a sample back writes to a
    /// queue the publisher reads (a cache line of the other CPU), and a loop with a
    /// deadline does that after it has answered, not before (docs/latency.md). At most
    /// one sample is held between calls, two during a receive: within iceoryx2's
    /// default of two borrowed samples per subscriber.
    pub fn drain_held(&self, f: impl FnMut(&T)) -> Result<usize, IpcError> {
        self.receive_until(never_stop(f), true)
    }

    /// Like [`Inlet::drain_held`], but stops at the first sample for which `f` returns
    /// true, without the empty receive that ends a drain: on a loop's path that receive
    /// costs as much as the one that found the sample (docs/latency.md, "The receive
    /// that finds nothing"). What came after that sample waits for the next call.
    pub fn drain_held_until(&self, f: impl FnMut(&T) -> bool) -> Result<usize, IpcError> {
        self.receive_until(f, true)
    }

    /// Hands the sample kept by [`Inlet::drain_held`] back to its publisher.
    pub fn release_held(&self) {
        drop(self.held.borrow_mut().take());
    }

    fn receive_error(&self, e: impl Debug) -> IpcError {
        IpcError::Receive {
            service: self.service.clone(),
            reason: format!("{e:?}"),
        }
    }

    /// Hands every waiting sample, oldest first, to `f`.
    pub fn drain(&self, f: impl FnMut(&T)) -> Result<usize, IpcError> {
        self.receive_until(never_stop(f), false)
    }

    /// Every waiting sample to `f`, oldest first, until `f` returns true or none is
    /// left; with `hold_newest`, the newest received stays borrowed.
    fn receive_until(
        &self,
        mut f: impl FnMut(&T) -> bool,
        hold_newest: bool,
    ) -> Result<usize, IpcError> {
        let mut count = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let stop = f(sample.payload());
                    count += 1;
                    if hold_newest {
                        drop(self.held.borrow_mut().replace(sample));
                    }
                    if stop {
                        return Ok(count);
                    }
                }
                Ok(None) => return Ok(count),
                Err(e) => return Err(self.receive_error(e)),
            }
        }
    }

    pub fn service(&self) -> &str {
        &self.service
    }
}

/// `f` as a callback of [`Inlet::receive_until`] that never stops it: a whole drain.
fn never_stop<T>(mut f: impl FnMut(&T)) -> impl FnMut(&T) -> bool {
    move |x| {
        f(x);
        false
    }
}

/// Wakes a process whose input has new data (the notifier side of its inbox).
pub struct Wakeup {
    notifier: Notifier<ipc::Service>,
}

impl Wakeup {
    pub fn new(node: &Node<ipc::Service>, service: &str) -> Result<Self, IpcError> {
        let factory = open_event(node, service)?;
        let notifier = factory
            .notifier_builder()
            .create()
            .map_err(|e| port_error(service)(format!("{e:?}")))?;
        Ok(Self { notifier })
    }

    pub fn notify(&self) {
        // A missing listener is normal (the process may be restarting).
        let _ = self.notifier.notify();
    }
}

/// A process's inbox: sleeps until a [`Wakeup`] fires or a timeout passes.
pub struct Inbox {
    listener: Listener<ipc::Service>,
}

impl Inbox {
    pub fn new(node: &Node<ipc::Service>, service: &str) -> Result<Self, IpcError> {
        let factory = open_event(node, service)?;
        let listener = factory
            .listener_builder()
            .create()
            .map_err(|e| port_error(service)(format!("{e:?}")))?;
        Ok(Self { listener })
    }

    /// Sleeps until woken or `timeout`; true if woken.
    pub fn wait(&self, timeout: Duration) -> bool {
        let mut woken = false;
        let _ = self.listener.timed_wait(|_| woken = true, timeout);
        // Collect further wake-ups that arrived meanwhile so they do not spin the loop.
        let _ = self.listener.try_wait(|_| woken = true);
        woken
    }
}

#[cfg(test)]
mod config_file_tests {
    use super::*;

    fn loaded(path: &std::path::Path) -> Config {
        let path = iceoryx2::prelude::FilePath::new(path.to_str().unwrap().as_bytes()).unwrap();
        Config::from_file(&path).unwrap()
    }

    #[test]
    fn the_shipped_config_is_the_default_namespace_s() {
        let shipped =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/iceoryx2.toml");
        assert_eq!(loaded(&shipped), iceoryx_config(&ServiceNames::default()));
    }

    #[test]
    fn a_written_config_is_its_namespace_s() {
        let names = ServiceNames::new("boat2").unwrap();
        let path = std::env::temp_dir().join(format!("iox2-{}.toml", std::process::id()));
        std::fs::write(&path, iceoryx_config_file(&names)).unwrap();
        assert_eq!(loaded(&path), iceoryx_config(&names));
        std::fs::remove_file(&path).unwrap();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use services::VesselState;

    #[repr(C)]
    #[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
    #[type_name("vessel.VesselState.v0")]
    struct OldVesselState {
        sequence: u64,
        x: f64,
    }

    /// A test's namespace; declared before the test's node, it is dropped after it and
    /// removes the node counter iceoryx2 would otherwise leave in /dev/shm.
    struct TestNamespace(ServiceNames);

    impl std::ops::Deref for TestNamespace {
        type Target = ServiceNames;
        fn deref(&self) -> &ServiceNames {
            &self.0
        }
    }

    impl Drop for TestNamespace {
        fn drop(&mut self) {
            remove_namespace_segment(&self.0);
        }
    }

    fn test_names(tag: &str) -> TestNamespace {
        TestNamespace(ServiceNames::new(&format!("test-{tag}-{}", std::process::id())).unwrap())
    }

    #[test]
    fn samples_cross_a_service_unchanged() {
        let names = test_names("roundtrip");
        let node = create_node(&names, "test").unwrap();
        let outlet = Outlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let inlet = Inlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let state = VesselState {
            x: 1.5,
            r: -0.25,
            ..Default::default()
        };
        outlet.publish(state).unwrap();
        let mut got = Vec::new();
        inlet.drain(|s| got.push(*s)).unwrap();
        assert_eq!(got, vec![state]);
    }

    /// A held sample goes back at the next drain: held samples never pile up to the
    /// subscriber's borrow limit (a receive would then fail), even without
    /// `release_held`, and a loaned-ahead sample is sent with the value given.
    #[test]
    fn held_samples_go_back_and_never_pile_up() {
        let names = test_names("held");
        let node = create_node(&names, "test").unwrap();
        let outlet = Outlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let inlet = Inlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let mut got = Vec::new();
        for k in 0..50 {
            outlet.loan_ahead();
            let state = VesselState {
                x: k as f64,
                ..Default::default()
            };
            outlet.publish(state).unwrap();
            if k % 10 == 0 {
                outlet.publish(state).unwrap();
            }
            inlet.drain_held(|s| got.push(s.x)).unwrap();
            if k % 2 == 0 {
                inlet.release_held();
            }
        }
        assert_eq!(got.len(), 55);
        assert_eq!(got.last(), Some(&49.0));
        assert!(got.windows(2).all(|w| w[0] <= w[1]), "{got:?}");
    }

    /// A drain until a sample stops at it and leaves what came after it for the next
    /// call, in order, nothing lost; the sample it stopped at stays held.
    #[test]
    fn a_drain_until_a_sample_leaves_the_rest_for_the_next_call() {
        let names = test_names("until");
        let node = create_node(&names, "test").unwrap();
        let outlet = Outlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let inlet = Inlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        for k in 0..4 {
            let state = VesselState {
                x: k as f64,
                ..Default::default()
            };
            outlet.publish(state).unwrap();
        }
        let mut got = Vec::new();
        let taken = inlet
            .drain_held_until(|s| {
                got.push(s.x);
                s.x == 1.0
            })
            .unwrap();
        assert_eq!((taken, &got[..]), (2, &[0.0, 1.0][..]));
        assert_eq!(inlet.held.borrow().as_ref().map(|s| s.x), Some(1.0));
        let taken = inlet.drain_held_until(|s| {
            got.push(s.x);
            false
        });
        assert_eq!(taken.unwrap(), 2);
        assert_eq!(got, vec![0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn another_layout_is_refused_with_a_clear_error() {
        let names = test_names("layout");
        let node = create_node(&names, "test").unwrap();
        let _current = Outlet::<VesselState>::new(&node, &names.vessel_state()).unwrap();
        let err = Inlet::<OldVesselState>::new(&node, &names.vessel_state())
            .err()
            .expect("an old layout must not connect");
        let text = err.to_string();
        assert!(matches!(err, IpcError::IncompatibleLayout { .. }), "{text}");
        assert!(
            text.contains("vessel_state") && text.contains("vessel.VesselState.v0"),
            "{text}"
        );
    }

    #[test]
    fn inbox_wakes_on_notify_and_times_out_otherwise() {
        let names = test_names("inbox");
        let node = create_node(&names, "test").unwrap();
        let inbox = Inbox::new(&node, &names.event("p")).unwrap();
        let wakeup = Wakeup::new(&node, &names.event("p")).unwrap();
        assert!(!inbox.wait(Duration::from_millis(5)));
        wakeup.notify();
        assert!(inbox.wait(Duration::from_secs(1)));
    }
}

#[cfg(test)]
mod access {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    /// iceoryx2's shared memory of a namespace is this user's alone; its files carry no
    /// permission for others, the global node counter (`*.global_mgmt`, created
    /// world-writable by iceoryx2) included once a node of the set has closed it.
    #[test]
    fn the_namespace_files_are_private_to_this_user() {
        let names = ServiceNames::new(&format!("test-access-{}", std::process::id())).unwrap();
        let node = create_node(&names, "test").unwrap();
        let _outlet = Outlet::<services::VesselState>::new(&node, &names.vessel_state()).unwrap();
        let _inbox = Inbox::new(&node, &names.event("p")).unwrap();
        let files = leftover_files(&names);
        assert!(files.len() > 3, "{files:?}");
        let mut checked = 0;
        for file in &files {
            let mode = std::fs::metadata(file).unwrap().permissions().mode() & 0o777;
            let name = file.display().to_string();
            if name.starts_with("/dev/shm/") {
                assert_eq!(mode & 0o077, 0, "{name}: mode {mode:o}");
            } else {
                assert_eq!(mode & 0o007, 0, "{name}: mode {mode:o}");
            }
            checked += 1;
        }
        assert!(checked > 2);
        drop(_outlet);
        drop(_inbox);
        drop(node);
        remove_namespace_segment(&names);
        assert!(
            leftover_files(&names).is_empty(),
            "{:?}",
            leftover_files(&names)
        );
    }
}
