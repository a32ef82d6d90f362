//! The vessel's side of the shore link (docs/shore.md): drains the chosen services of
//! the set, forwards each at its rate to Zenoh, and hands the shore's orders to the set
//! when the shore authenticated. Nothing of the loop waits on it: the link is a
//! process of its own, reads the services as a late subscriber does, and its Zenoh
//! publishers drop what a slow shore cannot take.

use iceoryx2::prelude::ipc;
use iceoryx2::prelude::Node;
use runtime::ipc::{Inlet, IpcError, Outlet, RECORDER_BUFFER};
use runtime::MissionClock;
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, EnvironmentTruth, GnssSample, Header,
    HeadingSample, PlantStatus, ReferenceSample, ServiceNames, ShoreCommand, ShoreOrder,
    VesselState,
};
use tracing::{info, warn};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::wire::{self, Decimation, WireSample};

/// The longest order word accepted, bytes.
const MAX_ORDER_BYTES: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("`{0}` is not a service the link can forward")]
    UnknownService(String),
}

fn zenoh_error(e: zenoh::Error) -> LinkError {
    LinkError::Zenoh(e.to_string())
}

/// What the link did, for its log at exit and the tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounts {
    pub forwarded: u64,
    /// Drained but not due at the key's rate.
    pub decimated: u64,
    /// Zenoh refused a put (a closed session).
    pub put_errors: u64,
    pub orders_accepted: u64,
    pub orders_refused: u64,
}

trait Forward {
    fn pump(&mut self, counts: &mut LinkCounts) -> Result<(), LinkError>;
}

struct Forwarder<T: WireSample> {
    inlet: Inlet<T>,
    publisher: Publisher<'static>,
    decimation: Decimation,
    sent: u64,
}

impl<T: WireSample> Forward for Forwarder<T> {
    fn pump(&mut self, counts: &mut LinkCounts) -> Result<(), LinkError> {
        let (publisher, decimation, sent) = (&self.publisher, &mut self.decimation, &mut self.sent);
        self.inlet.drain(|sample| {
            if !decimation.pass(sample.header().mission_time_s) {
                counts.decimated += 1;
                return;
            }
            let put = publisher
                .put(wire::to_bytes(sample))
                .attachment(sent.to_le_bytes().to_vec())
                .wait();
            match put {
                Ok(()) => {
                    *sent += 1;
                    counts.forwarded += 1;
                }
                Err(_) => counts.put_errors += 1,
            }
        })?;
        Ok(())
    }
}

fn forwarder<T: WireSample>(
    node: &Node<ipc::Service>,
    session: &Session,
    service: String,
    key: String,
    rate_hz: f64,
) -> Result<Box<dyn Forward>, LinkError> {
    let publisher = session
        .declare_publisher(key)
        .encoding(wire::encoding_of::<T>())
        // A slow or dead shore loses samples; the vessel never waits for it.
        .congestion_control(CongestionControl::Drop)
        .wait()
        .map_err(zenoh_error)?;
    Ok(Box::new(Forwarder::<T> {
        inlet: Inlet::with_buffer(node, &service, RECORDER_BUFFER)?,
        publisher,
        decimation: Decimation::new(rate_hz),
        sent: 0,
    }))
}

/// The forwarder of one service leaf of the set.
fn forward_leaf(
    node: &Node<ipc::Service>,
    session: &Session,
    names: &ServiceNames,
    leaf: &str,
    rate_hz: f64,
) -> Result<Box<dyn Forward>, LinkError> {
    let key = wire::key(names.namespace(), leaf);
    let (n, s) = (node, session);
    match leaf {
        "vessel_state" => forwarder::<VesselState>(n, s, names.vessel_state(), key, rate_hz),
        "plant_truth" => forwarder::<VesselState>(n, s, names.plant_truth(), key, rate_hz),
        "environment_truth" => {
            forwarder::<EnvironmentTruth>(n, s, names.environment_truth(), key, rate_hz)
        }
        "reference" => forwarder::<ReferenceSample>(n, s, names.reference(), key, rate_hz),
        "actuator_command" => {
            forwarder::<ActuatorCommand>(n, s, names.actuator_command(), key, rate_hz)
        }
        "controller_status" => {
            forwarder::<ControllerStatus>(n, s, names.controller_status(), key, rate_hz)
        }
        "controller_telemetry" => {
            forwarder::<ControllerTelemetry>(n, s, names.controller_telemetry(), key, rate_hz)
        }
        "plant_status" => forwarder::<PlantStatus>(n, s, names.plant_status(), key, rate_hz),
        "sensors/gnss" => forwarder::<GnssSample>(n, s, names.gnss(), key, rate_hz),
        "sensors/heading" => forwarder::<HeadingSample>(n, s, names.heading(), key, rate_hz),
        other => Err(LinkError::UnknownService(other.into())),
    }
}

/// The shore link of one set.
pub struct ShoreLink {
    forwards: Vec<Box<dyn Forward>>,
    orders: Subscriber<FifoChannelHandler<Sample>>,
    acks: Publisher<'static>,
    order_out: Outlet<ShoreCommand>,
    /// Only a link whose peers must authenticate takes orders.
    takes_orders: bool,
    clock: MissionClock,
    pub counts: LinkCounts,
}

impl ShoreLink {
    /// Subscribes to `forwarded` (service leaf, rate Hz) of the set and declares their
    /// keys on `session`; `takes_orders` when the session authenticates its peers.
    pub fn open(
        node: &Node<ipc::Service>,
        session: &Session,
        names: &ServiceNames,
        forwarded: &[(String, f64)],
        takes_orders: bool,
        clock: MissionClock,
    ) -> Result<Self, LinkError> {
        let forwards = forwarded
            .iter()
            .map(|(leaf, rate)| forward_leaf(node, session, names, leaf, *rate))
            .collect::<Result<_, _>>()?;
        let ns = names.namespace();
        let orders = session
            .declare_subscriber(wire::key(ns, wire::COMMAND_LEAF))
            .wait()
            .map_err(zenoh_error)?;
        let acks = session
            .declare_publisher(wire::key(ns, wire::COMMAND_ACK_LEAF))
            .wait()
            .map_err(zenoh_error)?;
        Ok(Self {
            forwards,
            orders,
            acks,
            order_out: Outlet::new(node, &names.shore_command())?,
            takes_orders,
            clock,
            counts: LinkCounts::default(),
        })
    }

    /// Forwards what arrived and takes the orders that came.
    pub fn pump(&mut self) -> Result<(), LinkError> {
        for forward in &mut self.forwards {
            forward.pump(&mut self.counts)?;
        }
        while let Ok(Some(sample)) = self.orders.try_recv() {
            let payload = sample.payload().to_bytes();
            let answer = match self.judge(&payload) {
                Ok(order) => {
                    let t = self.clock.now().max(0.0);
                    let header = Header::new(self.counts.orders_accepted, t);
                    self.order_out.publish(ShoreCommand::new(header, order))?;
                    self.counts.orders_accepted += 1;
                    info!(
                        "shore order `{}` accepted at mission time {t:.2} s",
                        order.word()
                    );
                    format!("accepted {}", order.word())
                }
                Err(why) => {
                    self.counts.orders_refused += 1;
                    warn!("shore order refused: {why}");
                    format!("refused: {why}")
                }
            };
            let _ = self.acks.put(answer).wait();
        }
        Ok(())
    }

    fn judge(&self, payload: &[u8]) -> Result<ShoreOrder, String> {
        if !self.takes_orders {
            return Err("this link has no credentials file ([zenoh] credentials), so it takes no orders from anyone".into());
        }
        if payload.len() > MAX_ORDER_BYTES {
            return Err(format!("{} bytes, longer than any order", payload.len()));
        }
        let word = std::str::from_utf8(payload).map_err(|_| "not UTF-8 text".to_string())?;
        ShoreOrder::parse(word).ok_or_else(|| {
            format!(
                "`{}` is not an order: stop, resume, hold or return",
                word.escape_debug()
            )
        })
    }
}
