//! Hardware in the loop on one machine (docs/bridge.md): the simulated boat plays its
//! own hardware. Its sensors go out as NMEA 0183 datagrams to the bridge's NMEA port,
//! and it is the autopilot board at the other end of the bridge's MAVLink link: its
//! heartbeat, position and attitude out, the PWM it is told in, turned back into rudder
//! angle and shaft speed through the mission's own maps. The truth goes out over
//! iceoryx2 for the recording only.

use boat_io::mavlink_link::{BoardSide, Framer};
use boat_io::transport::ByteLink;
use boat_io::utc_day_now;
use nmea0183::{write, LatLon, LocalFrame};
use runtime::clock::MissionClock;
use runtime::driver::{Ports, Release, StepTimes, Tick};
use runtime::ipc::{create_node, Outlet};
use runtime::mission_bridge::{BridgeSection, Endpoint, ServoMap};
use runtime::process::Setup;
use services::sensor_samples::heading_flags;
use services::{
    ActuatorCommand, ControllerMode, EnvironmentTruth, GnssSample, Header, HeadingSample,
    VesselState,
};
use tracing::info;
use vessel_model::ModelError;

use crate::node::{PlantNode, PlantOutput};
use crate::ports::PlantError;

/// A board drops an RC override it has not heard again for this long (ArduPilot's
/// RC_OVERRIDE_TIME is 3 s by default; a boat at model scale wants less), s.
pub const BOARD_OVERRIDE_TIMEOUT_S: f64 = 0.5;
/// The board's position and attitude reports, s apart.
const BOARD_REPORT_PERIOD_S: f64 = 0.1;

pub struct HilPorts {
    truth: Outlet<VesselState>,
    environment: Option<Outlet<EnvironmentTruth>>,
    nmea: ByteLink,
    board_link: ByteLink,
    board: BoardSide,
    frame: LocalFrame,
    clock: MissionClock,
    /// Seconds of the UTC day at mission time 0.
    utc_at_zero: f64,
    maps: (ServoMap, ServoMap),
    /// The newest pulses of the rudder and the throttle.
    pulses: (Option<u16>, Option<u16>),
    commands: u64,
    next_heartbeat: f64,
    next_report: f64,
    last_fix: Option<GnssSample>,
    last_heading: Option<HeadingSample>,
}

/// Where the board sends: the bridge listens (udpin) at an address we send to, or sends
/// (udpout) to one we listen on.
fn board_link(endpoint: &str) -> Result<ByteLink, String> {
    let loopback = |a: &str| a.replacen("0.0.0.0", "127.0.0.1", 1);
    let link = match Endpoint::parse(endpoint)? {
        Endpoint::UdpIn(addr) => {
            let peer = loopback(&addr)
                .parse()
                .map_err(|e| format!("{addr}: {e}"))?;
            ByteLink::udp("127.0.0.1:0", Some(peer))
        }
        Endpoint::UdpOut(addr) => ByteLink::udp(&addr, None),
        Endpoint::Serial { .. } => {
            return Err("hardware in the loop runs over UDP, not serial".into())
        }
    };
    link.map_err(|e| format!("{endpoint}: {e}"))
}

impl HilPorts {
    pub fn open(setup: &Setup, bridge: &BridgeSection) -> Result<Self, PlantError> {
        let names = &setup.names;
        let node = create_node(names, "plant-proc-hil")?;
        let io = |e: String| PlantError::Hil(e);
        let nmea_addr = bridge
            .nmea_udp()
            .ok_or_else(|| io("no bridge.nmea_udp".into()))?;
        let nmea_peer = nmea_addr.replacen("0.0.0.0", "127.0.0.1", 1);
        let nmea_peer = nmea_peer
            .parse()
            .map_err(|e| io(format!("{nmea_addr}: {e}")))?;
        let nmea = ByteLink::udp("127.0.0.1:0", Some(nmea_peer)).map_err(|e| io(e.to_string()))?;
        let mavlink = bridge
            .mavlink
            .as_deref()
            .ok_or_else(|| io("no bridge.mavlink".into()))?;
        let frame = LocalFrame::new(
            bridge.origin_lat_deg,
            bridge.origin_lon_deg,
            bridge.origin_height_m,
        );
        info!("hardware in the loop: NMEA to {nmea_peer}, the board's side of {mavlink}");
        Ok(Self {
            truth: Outlet::new(&node, &names.plant_truth())?,
            environment: crate::ports::environment_outlet(&node, setup)?,
            nmea,
            board_link: board_link(mavlink).map_err(io)?,
            board: BoardSide::new(frame, Framer::Datagrams),
            frame,
            clock: setup.clock,
            utc_at_zero: utc_day_now() - setup.clock.now(),
            maps: (bridge.rudder, bridge.throttle),
            pulses: (None, None),
            commands: 0,
            next_heartbeat: f64::NEG_INFINITY,
            next_report: f64::NEG_INFINITY,
            last_fix: None,
            last_heading: None,
        })
    }

    /// The PWM the bridge sent, as the command the board's outputs stand for.
    fn take_pwm(&mut self, node: &mut PlantNode) -> Result<(), PlantError> {
        let (board, pulses, maps) = (&mut self.board, &mut self.pulses, self.maps);
        let mut heard = false;
        self.board_link
            .drain(|bytes| {
                for (channel, pwm) in board.receive(bytes).0 {
                    heard = true;
                    if channel == maps.0.channel {
                        pulses.0 = Some(pwm);
                    } else if channel == maps.1.channel {
                        pulses.1 = Some(pwm);
                    }
                }
            })
            .map_err(|e| PlantError::Hil(format!("reading MAVLink: {e}")))?;
        if !heard {
            return Ok(());
        }
        let (rudder, throttle) = maps;
        let command = ActuatorCommand {
            header: Header::new(self.commands, self.clock.now()),
            state_sequence: node.newest_state(),
            shaft_speed: self.pulses.1.map_or(0.0, |p| throttle.value(p)),
            rudder_angle: self.pulses.0.map_or(0.0, |p| rudder.value(p)),
            mode: ControllerMode::Tracking as u32,
            _reserved: 0,
        };
        self.commands += 1;
        // The maps clamp to their full throw, so a refusal is a stale time stamp only.
        let _ = node.offer_command(&command);
        Ok(())
    }

    fn send_nmea(&mut self, out: &PlantOutput) -> Result<(), PlantError> {
        let mut lines = Vec::new();
        for fix in &out.gnss {
            let (lat, lon, _) = self.frame.geodetic([fix.north, fix.east, 0.0]);
            let p = LatLon { lat, lon };
            let utc = self.utc_at_zero + fix.measured_at_s;
            lines.push(write::gga("GN", utc, p, 4, 14, 0.6));
            if let Some(truth) = &out.truth {
                let (sog, cog) = over_ground(truth);
                lines.push(write::rmc(
                    "GN",
                    utc,
                    p,
                    sog / (1852.0 / 3600.0),
                    cog.to_degrees(),
                ));
            }
            self.last_fix = Some(*fix);
        }
        for h in &out.heading {
            if h.flags & heading_flags::HEADING != 0 {
                lines.push(write::hdt("HE", h.heading.to_degrees()));
            }
            if h.flags & heading_flags::YAW_RATE != 0 {
                lines.push(write::rot("TI", h.yaw_rate.to_degrees() * 60.0));
            }
            self.last_heading = Some(*h);
        }
        for line in lines {
            self.nmea
                .send(line.as_bytes())
                .map_err(|e| PlantError::Hil(format!("sending NMEA: {e}")))?;
        }
        Ok(())
    }

    /// Heartbeat every second; position and attitude (of the boat's own sensors) at 10 Hz.
    fn send_board(&mut self, t: f64) -> Result<(), PlantError> {
        let mut datagram = Vec::new();
        if t >= self.next_heartbeat {
            self.next_heartbeat = t + 1.0;
            datagram.extend(self.board.heartbeat());
        }
        if t >= self.next_report {
            self.next_report = t + BOARD_REPORT_PERIOD_S;
            let boot_ms = (t * 1000.0) as u32;
            if let Some(f) = self.last_fix {
                let v = [
                    f.speed_over_ground * f.course_over_ground.cos(),
                    f.speed_over_ground * f.course_over_ground.sin(),
                ];
                let heading = self.last_heading.map_or(0.0, |h| h.heading);
                datagram.extend(self.board.position(boot_ms, [f.north, f.east], v, heading));
            }
            if let Some(h) = self.last_heading {
                datagram.extend(self.board.attitude(boot_ms, h.heading, h.yaw_rate));
            }
        }
        if !datagram.is_empty() {
            self.board_link
                .send(&datagram)
                .map_err(|e| PlantError::Hil(format!("sending MAVLink: {e}")))?;
        }
        Ok(())
    }

    pub fn finish(&self, node: &PlantNode) {
        let w = &node.watchdog;
        let c = self.board.counts;
        info!(
            "plant-proc (hardware in the loop) stopping: {} PWM commands applied, {} failsafe entries; MAVLink {} frames parsed, {} bad",
            w.commands_applied, w.failsafe_entries, c.parsed, c.bad
        );
    }
}

/// Speed (m/s) and course (rad) over the ground of the boat.
fn over_ground(s: &VesselState) -> (f64, f64) {
    let (c, sn) = (s.psi.cos(), s.psi.sin());
    let (vn, ve) = (c * s.u - sn * s.v, sn * s.u + c * s.v);
    (vn.hypot(ve), ve.atan2(vn))
}

impl Ports<PlantNode> for HilPorts {
    type Error = PlantError;

    fn take(&mut self, node: &mut PlantNode) -> Result<(), PlantError> {
        self.take_pwm(node)
    }

    fn publish(
        &mut self,
        _node: &mut PlantNode,
        _tick: &Tick,
        out: &Result<PlantOutput, ModelError>,
    ) -> Result<(), PlantError> {
        let out = out.as_ref().map_err(|e| e.clone())?;
        self.send_nmea(out)
    }

    fn after_step(
        &mut self,
        _node: &mut PlantNode,
        tick: &Tick,
        _times: &StepTimes,
        out: &Result<PlantOutput, ModelError>,
    ) -> Result<(), PlantError> {
        if let Ok(out) = out {
            self.truth.publish(out.truth.unwrap_or(out.state))?;
            if let (Some(outlet), Some(e)) = (&self.environment, out.environment) {
                outlet.publish(e)?;
            }
        }
        self.send_board(tick.t)
    }

    fn release(
        &mut self,
        node: &mut PlantNode,
        _tick: &Tick,
        tick_ns: u64,
    ) -> Result<Release, PlantError> {
        let release = Release::sleep_to(tick_ns);
        self.take_pwm(node)?;
        Ok(release)
    }
}
