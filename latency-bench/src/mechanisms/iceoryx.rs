//! iceoryx2 three ways: the subscriber busy-polling, asleep in a WaitSet, or in the
//! controller's own time-triggered wait (the same code, `runtime::schedule`).

use std::time::Duration;

use anyhow::Result;
use iceoryx2::prelude::*;
use latency_bench::payload::Payload;
use latency_bench::tracker::Tracker;
use runtime::clock::monotonic_ns;
use runtime::ipc::{create_node, open_event, Inbox, Inlet, Outlet, Wakeup};
use runtime::schedule::{AdaptiveLead, Relax, TimeTriggered, WaitHooks};
use services::ServiceNames;

use super::{handshake, Mechanism, RunSpec, Window, RECEIVE_BUFFER};

/// iceoryx2's sending side: the node must outlive its ports.
pub struct IoxSender<P: Payload> {
    pub outlet: Outlet<P>,
    pub wakeup: Option<Wakeup>,
    _node: Node<ipc::Service>,
}

pub fn wakeup_service(names: &ServiceNames) -> String {
    names.event("bench-receiver")
}

impl<P: Payload> IoxSender<P> {
    pub fn new(spec: &RunSpec) -> Result<Self> {
        let names = ServiceNames::new(&spec.namespace)?;
        let node = create_node(&names, "latency-bench-sender")?;
        let outlet = Outlet::<P>::new(&node, &P::service(&names))?;
        let wakeup = (spec.mechanism != Mechanism::IoxPoll)
            .then(|| Wakeup::new(&node, &wakeup_service(&names)))
            .transpose()?;
        Ok(Self {
            outlet,
            wakeup,
            _node: node,
        })
    }
}

/// Busy-poll: the subscriber spins on `receive()`.
pub fn receive_polling<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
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
    Ok(Window::new(start, end))
}

/// WaitSet: the subscriber sleeps until the publisher's event.
pub fn receive_waitset<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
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
    Ok(Window::new(start, end))
}

/// The controller's wait: sleep until just before each sample is due, spin a bounded
/// window, block on the event if it is later.
pub fn receive_time_triggered<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
    let mut spin_ns = 0u64;
    let (names, node, inlet) = iox_receiver::<P>(spec)?;
    let inbox = Inbox::new(&node, &wakeup_service(&names))?;
    let mut lead = AdaptiveLead::standard((spec.max_wake_lead_us * 1e3) as u64);
    let spin_past_due = (spec.spin_past_due_us * 1e3) as u64;
    let relax = Relax::for_placement(
        Some(&runtime::rt::current_affinity()),
        spec.sender_cpu.as_ref().map(std::slice::from_ref),
    );
    let start = handshake(0)?;
    let end = spec.end_ns(start);
    for k in 0..spec.count {
        let due = spec.due_ns(start, k);
        let mut hooks = ControllerWait {
            inlet: &inlet,
            inbox: &inbox,
            tracker,
            start_ns: start,
            want: k,
            error: None,
        };
        let lead_ns = lead.lead_ns();
        let wait = TimeTriggered {
            lead_ns,
            spin_window_ns: lead_ns + spin_past_due,
            relax,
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
    Ok(Window {
        spin_ns,
        ..Window::new(start, end)
    })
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
