//! MAVLink 2 with an autopilot board (common dialect), both sides of the link.
//!
//! - The bridge's side ([`BridgeSide`]): a heartbeat out every second (an onboard
//!   controller), the rudder and throttle out as PWM (RC_CHANNELS_OVERRIDE or
//!   MAV_CMD_DO_SET_SERVO), the board's heartbeat, GLOBAL_POSITION_INT and ATTITUDE in.
//! - The board's side ([`BoardSide`]), played by the simulated plant in hardware in the
//!   loop: its heartbeat, position and attitude out, the PWM it is told in.
//!
//! Frames are parsed with the `mavlink` crate, CRC checked; a frame that does not parse
//! is counted, never a panic.

use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState, MavType, ATTITUDE_DATA,
    COMMAND_LONG_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, RC_CHANNELS_OVERRIDE_DATA,
};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::io::{self, Read};
use std::rc::Rc;

use mavlink::{MavHeader, MavlinkReader};
use nmea0183::LocalFrame;
use services::sensor_samples::{gnss_flags, heading_flags};
use services::{GnssSample, Header, HeadingSample};

use crate::SensorReading;

/// Our system and component ids: a companion computer on the board's system.
pub const BRIDGE_SYSTEM: u8 = 1;
pub const BRIDGE_COMPONENT: u8 = 191;
/// The board's, as ArduPilot's defaults.
pub const BOARD_SYSTEM: u8 = 1;
pub const BOARD_COMPONENT: u8 = 1;
/// RC override: "leave this channel alone".
const IGNORE: u16 = u16::MAX;

/// Counts of what a side received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameCounts {
    pub parsed: u64,
    /// Bytes that held no frame, or a frame whose CRC or length was wrong.
    pub bad: u64,
    /// Parsed, but not a message this side uses.
    pub ignored: u64,
}

/// Bytes handed over from a link; a read of none says "would block", so the reader
/// keeps a partial frame until the rest comes.
#[derive(Debug, Clone, Default)]
pub struct Pipe(Rc<RefCell<VecDeque<u8>>>);

impl Read for Pipe {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let mut queue = self.0.borrow_mut();
        if queue.is_empty() {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        let n = queue.len().min(buf.len());
        for (slot, byte) in buf.iter_mut().zip(queue.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

/// Turns what a link delivers into frames: a datagram holds whole frames (MAVLink over
/// UDP), a serial stream splits them anywhere.
pub enum Framer {
    Datagrams,
    Stream {
        pipe: Rc<RefCell<VecDeque<u8>>>,
        reader: Box<MavlinkReader<Pipe>>,
    },
}

impl Framer {
    pub fn stream() -> Self {
        let pipe = Pipe::default();
        Self::Stream {
            pipe: pipe.0.clone(),
            reader: Box::new(MavlinkReader::new(pipe)),
        }
    }

    /// The frames `bytes` complete. A datagram without one is counted bad (a frame
    /// whose CRC fails is skipped by the reader, unseen); in a stream, bytes that hold
    /// no frame are counted when a frame's worth of them has gone by.
    pub fn frames(
        &mut self,
        bytes: &[u8],
        counts: &mut FrameCounts,
    ) -> Vec<(MavHeader, MavMessage)> {
        let mut out = Vec::new();
        match self {
            Framer::Datagrams => {
                let mut reader = MavlinkReader::new(bytes);
                read_all(&mut reader, counts, &mut out);
                if out.is_empty() && !bytes.is_empty() {
                    counts.bad += 1;
                }
            }
            Framer::Stream { pipe, reader } => {
                pipe.borrow_mut().extend(bytes);
                read_all(reader, counts, &mut out);
            }
        }
        counts.parsed += out.len() as u64;
        out
    }
}

fn read_all<R: Read>(
    reader: &mut MavlinkReader<R>,
    counts: &mut FrameCounts,
    out: &mut Vec<(MavHeader, MavMessage)>,
) {
    // A parse error consumes the frame it is about; an I/O error ends the input.
    for _ in 0..4096 {
        match reader.read_any_message::<MavMessage>() {
            Ok(frame) => out.push(frame),
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(_) => counts.bad += 1,
        }
    }
}

/// One side's identity on the link and its running sequence number.
#[derive(Debug, Clone, Copy)]
struct Sender {
    system: u8,
    component: u8,
    sequence: u8,
}

impl Sender {
    fn next(&mut self, message: &MavMessage) -> Vec<u8> {
        self.sequence = self.sequence.wrapping_add(1);
        encode(self.system, self.component, self.sequence, message)
    }
}

/// One message as MAVLink 2 bytes.
pub fn encode(system: u8, component: u8, sequence: u8, message: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: system.into(),
        component_id: component,
        sequence,
    };
    let mut bytes = Vec::with_capacity(64);
    // Writing to a Vec cannot fail.
    let _ = mavlink::write_v2_msg(&mut bytes, header, message);
    bytes
}

fn heartbeat(mavtype: MavType, autopilot: MavAutopilot) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// The bridge's end of the link.
pub struct BridgeSide {
    frame: LocalFrame,
    framer: Framer,
    sender: Sender,
    pub counts: FrameCounts,
    /// The board's ids, from its heartbeat.
    pub board: Option<(u8, u8)>,
}

/// What the board said, for the bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FromBoard {
    Heartbeat,
    Sensor(SensorReading),
}

impl BridgeSide {
    /// `framer`: [`Framer::Datagrams`] over UDP, [`Framer::stream`] over serial.
    pub fn new(frame: LocalFrame, framer: Framer) -> Self {
        Self {
            frame,
            framer,
            sender: Sender {
                system: BRIDGE_SYSTEM,
                component: BRIDGE_COMPONENT,
                sequence: 0,
            },
            counts: FrameCounts::default(),
            board: None,
        }
    }

    fn next(&mut self, message: &MavMessage) -> Vec<u8> {
        self.sender.next(message)
    }

    pub fn heartbeat(&mut self) -> Vec<u8> {
        self.next(&heartbeat(
            MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            MavAutopilot::MAV_AUTOPILOT_INVALID,
        ))
    }

    /// The outputs as one RC override, channels 1-8; the others are left alone.
    pub fn rc_override(&mut self, outputs: &[(u8, u16)]) -> Vec<u8> {
        let (system, component) = self.board.unwrap_or((BOARD_SYSTEM, BOARD_COMPONENT));
        let mut ch = [IGNORE; 8];
        for &(channel, pwm) in outputs {
            if let Some(slot) = ch.get_mut(usize::from(channel).wrapping_sub(1)) {
                *slot = pwm;
            }
        }
        let [chan1_raw, chan2_raw, chan3_raw, chan4_raw, chan5_raw, chan6_raw, chan7_raw, chan8_raw] =
            ch;
        self.next(&MavMessage::RC_CHANNELS_OVERRIDE(
            RC_CHANNELS_OVERRIDE_DATA {
                chan1_raw,
                chan2_raw,
                chan3_raw,
                chan4_raw,
                chan5_raw,
                chan6_raw,
                chan7_raw,
                chan8_raw,
                target_system: system,
                target_component: component,
            },
        ))
    }

    /// One MAV_CMD_DO_SET_SERVO per output.
    pub fn set_servo(&mut self, outputs: &[(u8, u16)]) -> Vec<Vec<u8>> {
        let (system, component) = self.board.unwrap_or((BOARD_SYSTEM, BOARD_COMPONENT));
        outputs
            .iter()
            .map(|&(channel, pwm)| {
                self.next(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                    param1: f32::from(channel),
                    param2: f32::from(pwm),
                    command: MavCmd::MAV_CMD_DO_SET_SERVO,
                    target_system: system,
                    target_component: component,
                    ..Default::default()
                }))
            })
            .collect()
    }

    /// What a received datagram holds, at mission time `t`.
    pub fn receive(&mut self, bytes: &[u8], t: f64) -> Vec<FromBoard> {
        let mut counts = self.counts;
        let out = self
            .framer
            .frames(bytes, &mut counts)
            .into_iter()
            .filter_map(|(h, m)| {
                let got = self.read(&h, &m, t);
                if got.is_none() {
                    counts.ignored += 1;
                }
                got
            })
            .collect();
        self.counts = counts;
        out
    }

    fn read(&mut self, h: &MavHeader, m: &MavMessage, t: f64) -> Option<FromBoard> {
        match m {
            MavMessage::HEARTBEAT(hb) if hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID => {
                let system = u8::try_from(h.system_id).unwrap_or(BOARD_SYSTEM);
                self.board = Some((system, h.component_id));
                Some(FromBoard::Heartbeat)
            }
            MavMessage::GLOBAL_POSITION_INT(p) => self.position(p, t).map(FromBoard::Sensor),
            MavMessage::ATTITUDE(a) => attitude(a, t).map(FromBoard::Sensor),
            _ => None,
        }
    }

    fn position(&self, p: &GLOBAL_POSITION_INT_DATA, t: f64) -> Option<SensorReading> {
        let (lat, lon) = (f64::from(p.lat) * 1e-7, f64::from(p.lon) * 1e-7);
        if lat.abs() > 90.0 || lon.abs() > 180.0 || (p.lat == 0 && p.lon == 0) {
            return None;
        }
        let [north, east, _] = self.frame.ned(lat, lon, self.frame.h0);
        let (vn, ve) = (f64::from(p.vx) * 0.01, f64::from(p.vy) * 0.01);
        Some(SensorReading::Gnss(GnssSample {
            header: Header::new(0, t),
            measured_at_s: t,
            north,
            east,
            speed_over_ground: vn.hypot(ve),
            course_over_ground: ve.atan2(vn),
            // The board's own fused solution: quality "estimated" as GGA would say.
            fix_quality: 6,
            flags: gnss_flags::VELOCITY,
            ..Default::default()
        }))
    }
}

fn attitude(a: &ATTITUDE_DATA, t: f64) -> Option<SensorReading> {
    let (yaw, rate) = (f64::from(a.yaw), f64::from(a.yawspeed));
    (yaw.is_finite() && rate.is_finite()).then_some(SensorReading::Heading(HeadingSample {
        header: Header::new(0, t),
        measured_at_s: t,
        heading: yaw,
        yaw_rate: rate,
        flags: heading_flags::HEADING | heading_flags::YAW_RATE,
        _reserved: 0,
    }))
}

/// The board's end: what a simulated autopilot sends and obeys.
pub struct BoardSide {
    frame: LocalFrame,
    framer: Framer,
    sender: Sender,
    pub counts: FrameCounts,
}

impl BoardSide {
    pub fn new(frame: LocalFrame, framer: Framer) -> Self {
        Self {
            frame,
            framer,
            sender: Sender {
                system: BOARD_SYSTEM,
                component: BOARD_COMPONENT,
                sequence: 0,
            },
            counts: FrameCounts::default(),
        }
    }

    fn next(&mut self, message: &MavMessage) -> Vec<u8> {
        self.sender.next(message)
    }

    pub fn heartbeat(&mut self) -> Vec<u8> {
        self.next(&heartbeat(
            MavType::MAV_TYPE_SURFACE_BOAT,
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        ))
    }

    /// Position (NED, m) and velocity over the ground (NED, m/s) at `boot_ms`.
    pub fn position(
        &mut self,
        boot_ms: u32,
        ned: [f64; 2],
        velocity: [f64; 2],
        heading: f64,
    ) -> Vec<u8> {
        let (lat, lon, _) = self.frame.geodetic([ned[0], ned[1], 0.0]);
        let cm = |v: f64| (v * 100.0).round().clamp(-32_767.0, 32_767.0) as i16;
        let hdg = (heading.to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36_000;
        self.next(&MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: boot_ms,
            lat: (lat * 1e7).round() as i32,
            lon: (lon * 1e7).round() as i32,
            vx: cm(velocity[0]),
            vy: cm(velocity[1]),
            hdg,
            ..Default::default()
        }))
    }

    pub fn attitude(&mut self, boot_ms: u32, yaw: f64, yaw_rate: f64) -> Vec<u8> {
        let wrapped =
            (yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        self.next(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: boot_ms,
            yaw: wrapped as f32,
            yawspeed: yaw_rate as f32,
            ..Default::default()
        }))
    }

    /// The (channel, PWM) outputs a datagram commands, and whether the bridge's
    /// heartbeat was in it.
    pub fn receive(&mut self, bytes: &[u8]) -> (Vec<(u8, u16)>, bool) {
        let mut counts = self.counts;
        let mut outputs = Vec::new();
        let mut heartbeat = false;
        for (_, m) in self.framer.frames(bytes, &mut counts) {
            match m {
                MavMessage::RC_CHANNELS_OVERRIDE(o) => {
                    let ch = [
                        o.chan1_raw,
                        o.chan2_raw,
                        o.chan3_raw,
                        o.chan4_raw,
                        o.chan5_raw,
                        o.chan6_raw,
                        o.chan7_raw,
                        o.chan8_raw,
                    ];
                    for (i, pwm) in ch.into_iter().enumerate() {
                        if pwm != IGNORE && pwm != 0 {
                            outputs.push((i as u8 + 1, pwm));
                        }
                    }
                }
                MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_SERVO => {
                    let (channel, pwm) = (c.param1, c.param2);
                    if (1.0..=16.0).contains(&channel) && (0.0..=3000.0).contains(&pwm) {
                        outputs.push((channel as u8, pwm as u16));
                    }
                }
                MavMessage::HEARTBEAT(_) => heartbeat = true,
                _ => counts.ignored += 1,
            }
        }
        self.counts = counts;
        (outputs, heartbeat)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(63.4, 10.4, 0.0)
    }

    #[test]
    fn what_one_side_sends_the_other_reads() {
        let mut bridge = BridgeSide::new(frame(), Framer::Datagrams);
        let mut board = BoardSide::new(frame(), Framer::Datagrams);
        let mut datagram = board.heartbeat();
        datagram.extend(board.position(1000, [3.0, -4.0], [0.1, 0.0], 0.0));
        datagram.extend(board.attitude(1000, 4.0, -0.02));
        let got = bridge.receive(&datagram, 7.0);
        assert_eq!(got.len(), 3, "{got:?}");
        assert_eq!(bridge.board, Some((BOARD_SYSTEM, BOARD_COMPONENT)));
        let FromBoard::Sensor(SensorReading::Gnss(f)) = got[1] else {
            panic!()
        };
        assert!(
            (f.north - 3.0).abs() < 0.02 && (f.east + 4.0).abs() < 0.02,
            "{f:?}"
        );
        assert!((f.speed_over_ground - 0.1).abs() < 1e-9 && f.validate().is_ok());
        let FromBoard::Sensor(SensorReading::Heading(h)) = got[2] else {
            panic!()
        };
        assert!((h.heading - (4.0 - std::f64::consts::TAU)).abs() < 1e-6);

        let mut out = bridge.heartbeat();
        out.extend(bridge.rc_override(&[(1, 1720), (3, 1400)]));
        let (outputs, heartbeat) = board.receive(&out);
        assert!(heartbeat);
        assert_eq!(outputs, [(1, 1720), (3, 1400)]);
        let servo: Vec<u8> = bridge.set_servo(&[(2, 1234)]).concat();
        assert_eq!(board.receive(&servo).0, [(2, 1234)]);
        assert_eq!(board.counts.bad + bridge.counts.bad, 0);
    }

    #[test]
    fn a_corrupted_frame_is_counted_and_dropped() {
        let mut board = BoardSide::new(frame(), Framer::Datagrams);
        let mut bridge = BridgeSide::new(frame(), Framer::Datagrams);
        let mut bytes = bridge.rc_override(&[(1, 1900)]);
        let last = bytes.len() - 3;
        bytes[last] ^= 0x40;
        let (outputs, _) = board.receive(&bytes);
        assert!(outputs.is_empty());
        assert!(board.counts.bad >= 1, "{:?}", board.counts);
    }

    #[test]
    fn a_stream_reassembles_frames_split_anywhere() {
        let mut bridge = BridgeSide::new(frame(), Framer::Datagrams);
        let mut board = BoardSide::new(frame(), Framer::stream());
        let mut bytes = bridge.heartbeat();
        bytes.extend(b"noise");
        bytes.extend(bridge.rc_override(&[(1, 1600)]));
        let mut outputs = Vec::new();
        for chunk in bytes.chunks(7) {
            outputs.extend(board.receive(chunk).0);
        }
        assert_eq!(outputs, [(1, 1600)]);
        assert_eq!(board.counts.parsed, 2);
    }
}
