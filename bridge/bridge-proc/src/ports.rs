//! The bridge's IPC and links: states, sensor samples and status out and commands in
//! over iceoryx2, as the plant's; NMEA 0183 (UDP, serial) and MAVLink (UDP, serial) to
//! the boat. Every link is drained without blocking at each tick.

use boat_io::mavlink_link::{BridgeSide, Framer, FromBoard};
use boat_io::nmea_link::{LineSplitter, NmeaAssembler};
use boat_io::transport::ByteLink;
use boat_io::utc_day_now;
use nmea0183::LocalFrame;
use runtime::clock::MissionClock;
use runtime::driver::{Ports, Release, StepTimes, Tick};
use runtime::ipc::{create_node, Inbox, Inlet, IpcError, Outlet, Wakeup};
use runtime::mission_bridge::{BridgeSection, Endpoint, OutputMessage};
use runtime::process::Setup;
use services::{
    ActuatorCommand, GnssSample, Header, HeadingSample, PlantStatus, ProcessId, ShoreCommand,
    VesselState,
};
use tracing::{info, warn};

use crate::node::{BridgeNode, BridgeOutput};

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("{what}: {error}")]
    Link { what: String, error: std::io::Error },
}

fn link_error(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> BridgeError {
    let what = what.into();
    move |error| BridgeError::Link { what, error }
}

/// The NMEA sources and what reads them.
pub struct NmeaInput {
    links: Vec<(ByteLink, LineSplitter)>,
    pub assembler: NmeaAssembler,
}

/// The board's link and our side of its protocol.
pub struct BoardLink {
    link: ByteLink,
    pub side: BridgeSide,
    output: OutputMessage,
    fuse_sensors: bool,
    next_heartbeat: f64,
    next_output: f64,
}

/// Heartbeat to the board every second (MAVLink's convention).
const HEARTBEAT_PERIOD_S: f64 = 1.0;
/// Outputs to the board at most this often: a 57 600 baud telemetry link carries about
/// 5.7 kB/s, and an override is 30 bytes.
const OUTPUT_PERIOD_S: f64 = 0.02;
/// Status every this many ticks.
const STATUS_EVERY: u64 = 10;

pub struct BridgePorts {
    states: Outlet<VesselState>,
    status: Outlet<PlantStatus>,
    gnss: Outlet<GnssSample>,
    heading: Outlet<HeadingSample>,
    commands: Inlet<ActuatorCommand>,
    shore: Inlet<ShoreCommand>,
    wake_controller: Wakeup,
    _inbox: Inbox,
    clock: MissionClock,
    pub nmea: NmeaInput,
    pub board: Option<BoardLink>,
    reports: u64,
    rejections: plant_proc::ports::RejectionLog,
}

impl NmeaInput {
    pub fn open(bridge: &BridgeSection, frame: LocalFrame) -> Result<Self, BridgeError> {
        let mut links = Vec::new();
        if let Some(addr) = bridge.nmea_udp() {
            let link = ByteLink::udp(addr, None).map_err(link_error(format!("NMEA UDP {addr}")))?;
            info!("NMEA 0183 on UDP {addr}");
            links.push((link, LineSplitter::default()));
        }
        if let Some(path) = &bridge.nmea_serial {
            let link = ByteLink::serial(path, bridge.nmea_baud)
                .map_err(link_error(format!("NMEA serial {path}")))?;
            info!("NMEA 0183 on {path} at {} baud", bridge.nmea_baud);
            links.push((link, LineSplitter::default()));
        }
        Ok(Self {
            links,
            assembler: NmeaAssembler::new(frame),
        })
    }

    /// Every line waiting, to the node.
    fn drain(&mut self, node: &mut BridgeNode, t: f64) -> Result<(), BridgeError> {
        let utc = utc_day_now();
        let assembler = &mut self.assembler;
        for (link, splitter) in &mut self.links {
            link.drain(|bytes| {
                splitter.push(bytes, |line| {
                    if let Some(reading) = assembler.line(line, t, utc) {
                        if let Err(e) = node.offer_reading(reading) {
                            warn!("NMEA `{line}` refused: {e}");
                        }
                    }
                })
            })
            .map_err(link_error("reading NMEA"))?;
        }
        Ok(())
    }
}

impl BoardLink {
    pub fn open(bridge: &BridgeSection, frame: LocalFrame) -> Result<Option<Self>, BridgeError> {
        let Some(text) = &bridge.mavlink else {
            return Ok(None);
        };
        let endpoint =
            Endpoint::parse(text).map_err(|e| link_error("MAVLink")(std::io::Error::other(e)))?;
        let link = ByteLink::open(&endpoint).map_err(link_error(format!("MAVLink {text}")))?;
        let framer = match endpoint {
            Endpoint::Serial { .. } => Framer::stream(),
            _ => Framer::Datagrams,
        };
        info!("autopilot board on {text} ({:?})", bridge.output);
        Ok(Some(Self {
            link,
            side: BridgeSide::new(frame, framer),
            output: bridge.output,
            fuse_sensors: bridge.board_sensors,
            next_heartbeat: f64::NEG_INFINITY,
            next_output: f64::NEG_INFINITY,
        }))
    }

    fn drain(&mut self, node: &mut BridgeNode, t: f64) -> Result<(), BridgeError> {
        let (side, fuse) = (&mut self.side, self.fuse_sensors);
        self.link
            .drain(|bytes| {
                for got in side.receive(bytes, t) {
                    match got {
                        FromBoard::Heartbeat => node.board_heartbeat(t),
                        FromBoard::Sensor(reading) if fuse => {
                            if let Err(e) = node.offer_reading(reading) {
                                warn!("board reading refused: {e}");
                            }
                        }
                        FromBoard::Sensor(_) => {}
                    }
                }
            })
            .map_err(link_error("reading MAVLink"))?;
        Ok(())
    }

    /// The heartbeat when due, and the outputs at most every [`OUTPUT_PERIOD_S`].
    fn send(&mut self, t: f64, outputs: &[(u8, u16)]) -> Result<(), BridgeError> {
        let mut datagram = Vec::new();
        if t >= self.next_heartbeat {
            self.next_heartbeat = t + HEARTBEAT_PERIOD_S;
            datagram.extend(self.side.heartbeat());
        }
        if t >= self.next_output {
            self.next_output = t + OUTPUT_PERIOD_S;
            match self.output {
                OutputMessage::RcOverride => datagram.extend(self.side.rc_override(outputs)),
                OutputMessage::SetServo => datagram.extend(self.side.set_servo(outputs).concat()),
            }
        }
        if !datagram.is_empty() {
            self.link
                .send(&datagram)
                .map_err(link_error("sending MAVLink"))?;
        }
        Ok(())
    }
}

impl BridgePorts {
    pub fn open(setup: &Setup, bridge: &BridgeSection) -> Result<Self, BridgeError> {
        let names = &setup.names;
        let node = create_node(names, "bridge-proc")?;
        let frame = LocalFrame::new(
            bridge.origin_lat_deg,
            bridge.origin_lon_deg,
            bridge.origin_height_m,
        );
        Ok(Self {
            states: Outlet::new(&node, &names.vessel_state())?,
            status: Outlet::new(&node, &names.plant_status())?,
            gnss: Outlet::new(&node, &names.gnss())?,
            heading: Outlet::new(&node, &names.heading())?,
            commands: Inlet::new(&node, &names.actuator_command())?,
            shore: Inlet::new(&node, &names.shore_command())?,
            wake_controller: Wakeup::new(&node, &names.wakeup(ProcessId::Controller))?,
            _inbox: Inbox::new(&node, &names.wakeup(ProcessId::Plant))?,
            clock: setup.clock,
            nmea: NmeaInput::open(bridge, frame)?,
            board: BoardLink::open(bridge, frame)?,
            reports: 0,
            rejections: Default::default(),
        })
    }

    fn take_commands(&mut self, node: &mut BridgeNode) -> Result<(), IpcError> {
        plant_proc::ports::take_shore_orders(&self.shore, &mut node.watchdog)?;
        let log = &mut self.rejections;
        self.commands.drain(|c| match node.offer_command(c) {
            Ok(()) => log.applied(c.header.sequence),
            Err(why) => log.rejected(c.header.sequence, &why),
        })?;
        Ok(())
    }

    /// What the bridge logs when it stops.
    pub fn finish(&self, node: &BridgeNode) {
        let d = &self.nmea.assembler.decoder;
        info!(
            "bridge-proc stopping: NMEA {} sentences ({} parsed, {} bad checksum, {} malformed, {} unsupported, {} unused); readings refused {}; {} commands applied, {} failsafe entries, board lost {} times",
            d.total(), d.parsed, d.bad_checksum, d.malformed, d.unsupported, self.nmea.assembler.unused,
            node.refused, node.watchdog.commands_applied, node.watchdog.failsafe_entries, node.board.losses
        );
        if let Some(b) = &self.board {
            let c = b.side.counts;
            info!(
                "MAVLink: {} frames parsed, {} bad, {} not used",
                c.parsed, c.bad, c.ignored
            );
        }
    }
}

impl Ports<BridgeNode> for BridgePorts {
    type Error = BridgeError;

    fn take(&mut self, node: &mut BridgeNode) -> Result<(), BridgeError> {
        let t = self.clock.now();
        self.take_commands(node)?;
        self.nmea.drain(node, t)?;
        if let Some(board) = &mut self.board {
            board.drain(node, t)?;
        }
        Ok(())
    }

    fn publish(
        &mut self,
        _node: &mut BridgeNode,
        _tick: &Tick,
        out: &BridgeOutput,
    ) -> Result<(), BridgeError> {
        if let Some(state) = out.state {
            self.states.publish(state)?;
            self.wake_controller.notify();
        }
        Ok(())
    }

    fn after_step(
        &mut self,
        node: &mut BridgeNode,
        tick: &Tick,
        _times: &StepTimes,
        out: &BridgeOutput,
    ) -> Result<(), BridgeError> {
        for fix in &out.gnss {
            self.gnss.publish(*fix)?;
        }
        for h in &out.heading {
            self.heading.publish(*h)?;
        }
        if let Some(board) = &mut self.board {
            board.send(tick.t, &out.outputs)?;
        }
        if tick.sequence.is_multiple_of(STATUS_EVERY) {
            self.status
                .publish(node.status(Header::new(self.reports, tick.t)))?;
            self.reports += 1;
        }
        Ok(())
    }

    /// Sleeps to the tick, then drains every link.
    fn release(
        &mut self,
        node: &mut BridgeNode,
        _tick: &Tick,
        tick_ns: u64,
    ) -> Result<Release, BridgeError> {
        let release = Release::sleep_to(tick_ns);
        self.take(node)?;
        Ok(release)
    }
}
