//! NMEA 0183 lines into sensor samples: GGA for the fix (RMC's position only from a
//! receiver that sends no GGA), RMC and VTG for speed and course over ground, HDT, THS
//! and HDG for heading, ROT for the yaw rate.
//!
//! Time of a fix: GGA and RMC carry the UTC of the fix, so its age is the UTC now less
//! that (within [`MAX_FIX_AGE_S`]; else the arrival time is used). Heading and rate
//! sentences carry no time: they are stamped on arrival.

use nmea0183::{Data, Decoder, LatLon, LocalFrame};
use services::sensor_samples::{gnss_flags, heading_flags};
use services::{GnssSample, Header, HeadingSample};

use crate::SensorReading;

/// A fix older than this by its UTC stamp is taken as stamped on arrival (a receiver
/// whose clock is off, or a replayed log).
pub const MAX_FIX_AGE_S: f64 = 2.0;
const KNOT_M_S: f64 = 1852.0 / 3600.0;
/// Velocity over the ground older than this is not attached to a fix, s.
const VELOCITY_FRESH_S: f64 = 1.0;
/// No GGA for this long and RMC positions are used, s.
const GGA_SILENT_S: f64 = 2.0;

/// Turns lines into samples; counts what it could not use (in `decoder`).
#[derive(Debug, Clone)]
pub struct NmeaAssembler {
    pub decoder: Decoder,
    frame: LocalFrame,
    /// Speed (m/s) and course (rad) over the ground, and when they came (mission s).
    velocity: Option<(f64, f64, f64)>,
    last_gga: Option<f64>,
    /// Sentences parsed but not turned into a sample (an invalid fix, a V status).
    pub unused: u64,
}

impl NmeaAssembler {
    pub fn new(frame: LocalFrame) -> Self {
        Self {
            decoder: Decoder::default(),
            frame,
            velocity: None,
            last_gga: None,
            unused: 0,
        }
    }

    /// One line that arrived at mission time `t`, `utc_day_s` seconds into the UTC day.
    pub fn line(&mut self, line: &str, t: f64, utc_day_s: f64) -> Option<SensorReading> {
        let sentence = self.decoder.decode(line)?;
        let reading = self.reading(sentence.data, t, utc_day_s);
        if reading.is_none() {
            self.unused += 1;
        }
        reading
    }

    fn reading(&mut self, data: Data, t: f64, utc_day_s: f64) -> Option<SensorReading> {
        match data {
            Data::Gga {
                utc_s,
                position: Some(p),
                quality,
                satellites,
                hdop,
            } if quality > 0 => {
                self.last_gga = Some(t);
                let extra = (quality, satellites.unwrap_or(0), hdop.unwrap_or(0.0));
                Some(self.fix(p, measured_at(utc_s, t, utc_day_s), t, extra))
            }
            Data::Rmc {
                utc_s,
                valid: true,
                position,
                sog_knots,
                cog_deg,
            } => {
                self.velocity_over_ground(sog_knots, cog_deg, t);
                let gga_recent = self.last_gga.is_some_and(|g| t - g < GGA_SILENT_S);
                let p = position.filter(|_| !gga_recent)?;
                Some(self.fix(p, measured_at(utc_s, t, utc_day_s), t, (1, 0, 0.0)))
            }
            Data::Vtg { cog_deg, sog_knots } => {
                self.velocity_over_ground(sog_knots, cog_deg, t);
                None
            }
            Data::Rot {
                deg_per_min: Some(rate),
                valid: true,
            } => Some(heading(t, None, Some((rate / 60.0).to_radians()))),
            other => other
                .true_heading_deg()
                .map(|h| heading(t, Some(h.to_radians()), None)),
        }
    }

    fn velocity_over_ground(&mut self, sog_knots: Option<f64>, cog_deg: Option<f64>, t: f64) {
        if let (Some(s), Some(c)) = (sog_knots, cog_deg) {
            self.velocity = Some((s * KNOT_M_S, c.to_radians(), t));
        }
    }

    fn fix(&self, p: LatLon, measured_at_s: f64, t: f64, extra: (u8, u8, f64)) -> SensorReading {
        let [north, east, _] = self.frame.ned(p.lat, p.lon, self.frame.h0);
        let (quality, satellites, hdop) = extra;
        let mut fix = GnssSample {
            header: Header::new(0, t),
            measured_at_s,
            north,
            east,
            hdop,
            fix_quality: u32::from(quality),
            satellites: u32::from(satellites),
            ..Default::default()
        };
        if let Some((sog, cog, when)) = self.velocity {
            if t - when < VELOCITY_FRESH_S {
                fix.speed_over_ground = sog;
                fix.course_over_ground = cog;
                fix.flags |= gnss_flags::VELOCITY;
            }
        }
        SensorReading::Gnss(fix)
    }
}

/// Mission time of a fix stamped `utc_s` (UTC of the day), arriving at `t`.
fn measured_at(utc_s: Option<f64>, t: f64, utc_day_s: f64) -> f64 {
    let Some(fix_utc) = utc_s else { return t };
    let age = (utc_day_s - fix_utc).rem_euclid(86_400.0);
    if age <= MAX_FIX_AGE_S {
        t - age
    } else {
        t
    }
}

fn heading(t: f64, psi: Option<f64>, rate: Option<f64>) -> SensorReading {
    let mut flags = 0;
    if psi.is_some() {
        flags |= heading_flags::HEADING;
    }
    if rate.is_some() {
        flags |= heading_flags::YAW_RATE;
    }
    SensorReading::Heading(HeadingSample {
        header: Header::new(0, t),
        measured_at_s: t,
        heading: psi.unwrap_or(0.0),
        yaw_rate: rate.unwrap_or(0.0),
        flags,
        _reserved: 0,
    })
}

/// Splits a byte stream into lines, keeping an unfinished one for the next bytes; a
/// line longer than NMEA's 82 characters (with slack) is dropped and counted.
#[derive(Debug, Clone, Default)]
pub struct LineSplitter {
    partial: Vec<u8>,
    pub overlong: u64,
}

/// Longest line kept, bytes: NMEA allows 82; some receivers exceed it a little.
const MAX_LINE: usize = 256;

impl LineSplitter {
    pub fn push(&mut self, bytes: &[u8], mut each: impl FnMut(&str)) {
        for &b in bytes {
            if b == b'\n' || b == b'\r' {
                if !self.partial.is_empty() {
                    // Bytes that are not UTF-8 cannot be a sentence: the decoder counts
                    // them malformed through the lossy text.
                    each(&String::from_utf8_lossy(&self.partial));
                    self.partial.clear();
                }
            } else if self.partial.len() < MAX_LINE {
                self.partial.push(b);
            } else {
                self.overlong += 1;
                self.partial.clear();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nmea0183::write;

    fn assembler() -> (NmeaAssembler, LocalFrame) {
        let frame = LocalFrame::new(63.4, 10.4, 0.0);
        (NmeaAssembler::new(frame), frame)
    }

    #[test]
    fn a_gga_becomes_a_fix_where_it_was_and_when_it_was_taken() {
        let (mut a, frame) = assembler();
        let (lat, lon, _) = frame.geodetic([12.0, -7.5, 0.0]);
        let p = LatLon { lat, lon };
        let gga = write::gga("GN", 100.0, p, 4, 14, 0.6);
        assert!(a.line(gga.trim_end(), 49.9, 99.95).is_some());
        let rmc = write::rmc("GN", 100.0, p, 0.2, 90.0);
        let from_rmc = a.line(rmc.trim_end(), 50.0, 100.05);
        assert_eq!(from_rmc, None, "a GGA receiver's RMC");
        let Some(SensorReading::Gnss(f)) = a.line(gga.trim_end(), 50.0, 100.05) else {
            panic!()
        };
        assert!(
            (f.north - 12.0).abs() < 1e-3 && (f.east + 7.5).abs() < 1e-3,
            "{f:?}"
        );
        assert!((f.measured_at_s - 49.95).abs() < 1e-9);
        assert_eq!((f.fix_quality, f.satellites), (4, 14));
        assert!(f.flags & gnss_flags::VELOCITY != 0);
        assert!((f.speed_over_ground - 0.2 * KNOT_M_S).abs() < 1e-9);
        assert_eq!(f.validate(), Ok(()));
    }

    #[test]
    fn heading_and_rate_come_apart_and_a_bad_checksum_gives_nothing() {
        let (mut a, _) = assembler();
        let Some(SensorReading::Heading(h)) = a.line(write::hdt("HE", 90.0).trim_end(), 1.0, 0.0)
        else {
            panic!()
        };
        assert!((h.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(h.flags, heading_flags::HEADING);
        let Some(SensorReading::Heading(r)) = a.line(write::rot("TI", 60.0).trim_end(), 1.0, 0.0)
        else {
            panic!()
        };
        assert!((r.yaw_rate - 1f64.to_radians()).abs() < 1e-12);
        let mut bad = write::hdt("HE", 90.0);
        bad.replace_range(7..8, "8");
        assert_eq!(a.line(bad.trim_end(), 1.0, 0.0), None);
        assert_eq!(a.decoder.bad_checksum, 1);
    }

    #[test]
    fn lines_split_across_reads_and_overlong_ones_are_dropped() {
        let mut s = LineSplitter::default();
        let mut lines = Vec::new();
        s.push(b"$GPHDT,1", |l| lines.push(l.to_owned()));
        s.push(b"0.0,T*0B\r\n$X", |l| lines.push(l.to_owned()));
        assert_eq!(lines, ["$GPHDT,10.0,T*0B"]);
        s.push(&[b'a'; 300], |_| panic!("no line"));
        assert_eq!(s.overlong, 1);
    }
}
