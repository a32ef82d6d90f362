//! The mission's `[bridge]` table (docs/bridge.md): where the boat's sensors and its
//! autopilot board are, the mission's geodetic origin, and the mapping of rudder angle
//! and shaft speed to the board's PWM outputs. Read by `bridge-proc`, and by the
//! simulated plant in hardware-in-the-loop (`[plant] hil = true`), which plays the
//! receiver, the compass and the board on the other side of the same links.

use serde::{Deserialize, Serialize};
use vessel_model::sensors::SensorSet;

/// How commands reach the board's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OutputMessage {
    /// RC_CHANNELS_OVERRIDE: one message with every channel's PWM (ArduPilot Rover in
    /// MANUAL, PX4 with RC override allowed).
    #[default]
    RcOverride,
    /// COMMAND_LONG MAV_CMD_DO_SET_SERVO, one per output (outputs with no function).
    SetServo,
}

/// One PWM output: its channel and its pulse widths, us.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoMap {
    /// Channel (1-based) of the output or the RC override.
    pub channel: u8,
    pub min_us: u16,
    pub trim_us: u16,
    pub max_us: u16,
    /// A positive value drives the pulse below trim instead of above.
    #[serde(default)]
    pub reversed: bool,
    /// The value at full throw from trim (rudder: rad; throttle: shaft speed rad/s).
    pub full_throw: f64,
}

impl ServoMap {
    /// The pulse for `value`, clamped to [min_us, max_us].
    pub fn pulse(&self, value: f64) -> u16 {
        if !value.is_finite() {
            return self.trim_us;
        }
        let x = (value / self.full_throw).clamp(-1.0, 1.0);
        let x = if self.reversed { -x } else { x };
        let (trim, min, max) = (self.trim_us as f64, self.min_us as f64, self.max_us as f64);
        let us = if x >= 0.0 {
            trim + x * (max - trim)
        } else {
            trim + x * (trim - min)
        };
        us.round().clamp(min, max) as u16
    }

    /// The value a pulse stands for (the board's side of [`Self::pulse`]).
    pub fn value(&self, pulse_us: u16) -> f64 {
        let (trim, min, max) = (self.trim_us as f64, self.min_us as f64, self.max_us as f64);
        let us = (pulse_us as f64).clamp(min, max);
        let x = if us >= trim {
            (us - trim) / (max - trim)
        } else {
            (us - trim) / (trim - min)
        };
        let x = if self.reversed { -x } else { x };
        x * self.full_throw
    }

    fn check(&self, what: &'static str) -> Result<(), (&'static str, String)> {
        let ok = (1..=18).contains(&self.channel)
            && (800..=2200).contains(&self.min_us)
            && self.min_us < self.trim_us
            && self.trim_us < self.max_us
            && self.max_us <= 2200
            && self.full_throw.is_finite()
            && self.full_throw > 0.0;
        if ok {
            Ok(())
        } else {
            Err((
                what,
                format!(
                    "needs channel 1-18, 800 <= min_us < trim_us < max_us <= 2200 and a positive full_throw; got {self:?}"
                ),
            ))
        }
    }
}

fn rudder_map() -> ServoMap {
    ServoMap {
        channel: 1,
        min_us: 1100,
        trim_us: 1500,
        max_us: 1900,
        reversed: false,
        full_throw: 30f64.to_radians(),
    }
}

fn throttle_map() -> ServoMap {
    ServoMap {
        channel: 3,
        min_us: 1100,
        trim_us: 1500,
        max_us: 1900,
        reversed: false,
        full_throw: services::SHAFT_SPEED_LIMIT_RAD_S,
    }
}

fn default_nmea_udp() -> Option<String> {
    Some("0.0.0.0:10110".into())
}
fn default_baud() -> u32 {
    4800
}
fn default_board_timeout() -> f64 {
    3.0
}
fn default_sensor_model() -> SensorSet {
    SensorSet::Rtk
}

/// The `[bridge]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSection {
    /// NMEA 0183 datagrams are read on this UDP address (10110 is NMEA-over-UDP's
    /// usual port); `""` for none.
    #[serde(default = "default_nmea_udp")]
    pub nmea_udp: Option<String>,
    /// A serial NMEA source (`/dev/ttyUSB0`), and its baud rate.
    pub nmea_serial: Option<String>,
    #[serde(default = "default_baud")]
    pub nmea_baud: u32,
    /// The autopilot board: `udpin:ADDR` (listen; answer whoever sends),
    /// `udpout:ADDR` (send there) or `serial:PATH:BAUD`; none for a boat without one.
    pub mavlink: Option<String>,
    #[serde(default)]
    pub output: OutputMessage,
    /// The board's heartbeat silent this long (s): failsafe.
    #[serde(default = "default_board_timeout")]
    pub board_timeout_s: f64,
    /// The sensors' noise the observer assumes (a profile of docs/observer.md).
    #[serde(default = "default_sensor_model")]
    pub sensor_model: SensorSet,
    /// Fuse the board's own position and attitude (GLOBAL_POSITION_INT, ATTITUDE) as
    /// sensors; off when NMEA sensors are wired, so one motion is not fused twice.
    #[serde(default)]
    pub board_sensors: bool,
    /// The mission's origin: NED (0, 0) is here. Degrees, m above the ellipsoid.
    pub origin_lat_deg: f64,
    pub origin_lon_deg: f64,
    #[serde(default)]
    pub origin_height_m: f64,
    #[serde(default = "rudder_map")]
    pub rudder: ServoMap,
    #[serde(default = "throttle_map")]
    pub throttle: ServoMap,
}

impl BridgeSection {
    /// The NMEA UDP address, if one is configured.
    pub fn nmea_udp(&self) -> Option<&str> {
        self.nmea_udp.as_deref().filter(|a| !a.is_empty())
    }

    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.origin_lat_deg.abs() <= 90.0 && self.origin_lon_deg.abs() <= 180.0) {
            return Err((
                "bridge.origin_lat_deg",
                "latitude within +-90 and longitude within +-180 deg".into(),
            ));
        }
        if !(self.board_timeout_s.is_finite() && self.board_timeout_s > 0.0) {
            return Err((
                "bridge.board_timeout_s",
                "must be a positive number of seconds".into(),
            ));
        }
        if self.sensor_model == SensorSet::Truth {
            return Err((
                "bridge.sensor_model",
                "must be a sensor profile (lab, rtk, gnss), not truth".into(),
            ));
        }
        if !(1200..=921_600).contains(&self.nmea_baud) {
            return Err(("bridge.nmea_baud", "must be between 1200 and 921600".into()));
        }
        if let Some(link) = &self.mavlink {
            crate::mission_bridge::Endpoint::parse(link).map_err(|e| ("bridge.mavlink", e))?;
        }
        self.rudder.check("bridge.rudder")?;
        self.throttle.check("bridge.throttle")?;
        if self.rudder.channel == self.throttle.channel {
            return Err((
                "bridge.throttle",
                "must use another channel than the rudder".into(),
            ));
        }
        Ok(())
    }
}

impl crate::MissionConfig {
    /// The binary in `process`'s place: the bridge takes the plant's on a boat.
    pub fn binary_of(&self, process: services::ProcessId) -> &'static str {
        match (process, &self.bridge) {
            (services::ProcessId::Plant, Some(_)) => "bridge-proc",
            _ => process.binary(),
        }
    }

    /// Every binary the mission runs, in start-up order: the set's three, and the
    /// simulated boat behind the bridge in hardware in the loop, and the shore link.
    pub fn binaries(&self) -> Vec<&'static str> {
        let mut all: Vec<_> = services::ProcessId::ALL.map(|p| self.binary_of(p)).into();
        if self.plant.hil {
            all.push(services::ProcessId::Plant.binary());
        }
        if self.zenoh.is_some() {
            all.push(SHORE_LINK_BINARY);
        }
        all
    }
}

/// The binary of the shore link (docs/shore.md).
pub const SHORE_LINK_BINARY: &str = "shore-link";

/// Where a MAVLink link goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// Listen on the address; send to whoever sent last.
    UdpIn(String),
    /// Send to the address (from an ephemeral port) and read its answers.
    UdpOut(String),
    Serial {
        path: String,
        baud: u32,
    },
}

impl Endpoint {
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad =
            || format!("`{text}`: expected udpin:HOST:PORT, udpout:HOST:PORT or serial:PATH:BAUD");
        let (kind, rest) = text.split_once(':').ok_or_else(bad)?;
        let has_port = |a: &str| {
            a.rsplit_once(':')
                .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
        };
        match kind {
            "udpin" if has_port(rest) => Ok(Self::UdpIn(rest.into())),
            "udpout" if has_port(rest) => Ok(Self::UdpOut(rest.into())),
            "serial" => {
                let (path, baud) = rest.rsplit_once(':').ok_or_else(bad)?;
                let baud = baud.parse().map_err(|_| bad())?;
                Ok(Self::Serial {
                    path: path.into(),
                    baud,
                })
            }
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pulses_map_both_ways_with_limits_and_reversal() {
        let mut m = rudder_map();
        let full = m.full_throw;
        assert_eq!(m.pulse(0.0), 1500);
        assert_eq!(m.pulse(full), 1900);
        assert_eq!(m.pulse(-full / 2.0), 1300);
        assert_eq!(m.pulse(3.0 * full), 1900, "clamped");
        assert_eq!(m.pulse(f64::NAN), 1500, "a NaN is trim");
        m.reversed = true;
        assert_eq!(m.pulse(full), 1100);
        assert!((m.value(1100) - full).abs() < 1e-12);
        m.trim_us = 1400;
        for v in [-0.4, -0.1, 0.0, 0.2, 0.5] {
            assert!((m.value(m.pulse(v)) - v).abs() < full / 400.0, "{v}");
        }
        assert_eq!(m.value(3000), -full);
    }

    #[test]
    fn endpoints_parse_or_say_what_is_expected() {
        assert_eq!(
            Endpoint::parse("udpin:0.0.0.0:14550"),
            Ok(Endpoint::UdpIn("0.0.0.0:14550".into()))
        );
        assert_eq!(
            Endpoint::parse("serial:/dev/ttyACM0:57600"),
            Ok(Endpoint::Serial {
                path: "/dev/ttyACM0".into(),
                baud: 57600
            })
        );
        for bad in ["udp:1.2.3.4:5", "udpin:nowhere", "serial:/dev/x", "tcp"] {
            assert!(
                Endpoint::parse(bad).unwrap_err().contains("expected"),
                "{bad}"
            );
        }
    }
}

#[cfg(test)]
mod mission_tests {
    use crate::MissionConfig;
    use std::path::Path;

    const BASE: &str =
        "name = \"t\"\nmode = \"realtime\"\nduration = 10.0\n[reference]\n[controller]\n";
    const BRIDGE: &str = "[bridge]\norigin_lat_deg = 63.4\norigin_lon_deg = 10.4\nmavlink = \"udpin:127.0.0.1:14551\"\n";

    fn parse(text: &str) -> Result<MissionConfig, String> {
        MissionConfig::parse(text, Path::new("t.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn shipped_boat_and_hil_missions_parse_and_name_their_binaries() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/missions");
        let boat = MissionConfig::load(&dir.join("boat.toml")).unwrap();
        assert_eq!(
            boat.binaries(),
            ["reference-proc", "controller-proc", "bridge-proc"]
        );
        let hil = MissionConfig::load(&dir.join("hil-circle.toml")).unwrap();
        assert_eq!(
            hil.binaries(),
            [
                "reference-proc",
                "controller-proc",
                "bridge-proc",
                "plant-proc"
            ]
        );
    }

    #[test]
    fn a_bridge_or_hil_that_cannot_run_is_refused_with_the_field_named() {
        let ok = format!("{BASE}[plant]\n{BRIDGE}");
        assert!(parse(&ok).is_ok(), "{:?}", parse(&ok).err());
        let cases = [
            (ok.replace("realtime", "lockstep"), "needs mode = \"realtime\""),
            (format!("{BASE}[plant]\nhil = true\n"), "plant.hil"),
            (format!("{BASE}[plant]\nhil = true\n{BRIDGE}"), "plant.sensors"),
            (ok.replace("63.4", "95.0"), "bridge.origin_lat_deg"),
            (ok.replace("udpin:127.0.0.1:14551", "udp:x"), "bridge.mavlink"),
            (format!("{ok}[bridge.rudder]\nchannel = 3\nmin_us = 1100\ntrim_us = 1500\nmax_us = 1900\nfull_throw = 0.5\n"), "another channel"),
        ];
        for (text, want) in cases {
            let e = parse(&text).expect_err(want);
            assert!(e.contains(want), "{want}: {e}");
        }
    }
}
