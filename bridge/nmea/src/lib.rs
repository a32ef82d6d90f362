//! NMEA 0183 input for the boat's bridge (docs/bridge.md): the sentences a GNSS receiver,
//! a heading sensor and a rate-of-turn sensor send, with the checksum verified, any
//! talker ID, and every sentence that is not understood counted, never a panic. Pure: the
//! UDP and serial transports live in the bridge process.
//!
//! A hand-written parser rather than the `nmea` crate: that crate reads GGA, RMC and VTG
//! but not THS, ROT or HDG, and a boat's heading sensors speak those.

use thiserror::Error;

mod frame;
pub mod write;

pub use frame::{LocalFrame, WGS84_A, WGS84_F};

#[derive(Debug, Clone, PartialEq, Error)]
pub enum NmeaError {
    #[error("not a sentence: {0}")]
    Malformed(&'static str),
    #[error("checksum {given:02X} given, {computed:02X} computed")]
    BadChecksum { given: u8, computed: u8 },
    #[error("{0} sentences are not read")]
    Unsupported(String),
    #[error("field {index} of {kind}: {problem}")]
    BadField {
        kind: &'static str,
        index: usize,
        problem: &'static str,
    },
}

/// A latitude and longitude, degrees, north and east positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLon {
    pub lat: f64,
    pub lon: f64,
}

/// What a sentence says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Data {
    /// GGA: the fix; `quality` 0 is no fix, and then `position` is None.
    Gga {
        utc_s: Option<f64>,
        position: Option<LatLon>,
        quality: u8,
        satellites: Option<u8>,
        hdop: Option<f64>,
    },
    /// RMC: `valid` is status A; speed over ground in knots, course over ground in degrees.
    Rmc {
        utc_s: Option<f64>,
        valid: bool,
        position: Option<LatLon>,
        sog_knots: Option<f64>,
        cog_deg: Option<f64>,
    },
    /// VTG: course over ground (true) and speed over ground.
    Vtg {
        cog_deg: Option<f64>,
        sog_knots: Option<f64>,
    },
    /// HDT: true heading, degrees.
    Hdt { heading_deg: Option<f64> },
    /// THS: true heading and its mode (A autonomous, E estimated, M manual, S simulator,
    /// V not valid).
    Ths {
        heading_deg: Option<f64>,
        mode: char,
    },
    /// ROT: rate of turn, degrees per minute, positive to starboard; `valid` is status A.
    Rot {
        deg_per_min: Option<f64>,
        valid: bool,
    },
    /// HDG: magnetic sensor heading with deviation and variation (east positive).
    Hdg {
        sensor_deg: Option<f64>,
        deviation_deg: Option<f64>,
        variation_deg: Option<f64>,
    },
}

impl Data {
    /// True heading where the sentence gives one (HDG: sensor + deviation + variation).
    pub fn true_heading_deg(&self) -> Option<f64> {
        match *self {
            Data::Hdt { heading_deg } => heading_deg,
            Data::Ths { heading_deg, mode } if mode != 'V' => heading_deg,
            Data::Hdg {
                sensor_deg: Some(h),
                deviation_deg,
                variation_deg: Some(v),
            } => Some((h + deviation_deg.unwrap_or(0.0) + v).rem_euclid(360.0)),
            _ => None,
        }
    }
}

/// One sentence: its talker (e.g. "GP", "GN", "HE", "TI") and its data.
#[derive(Debug, Clone, PartialEq)]
pub struct Sentence {
    pub talker: String,
    pub data: Data,
}

/// The XOR of the bytes between `$` and `*`.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

/// Splits `$TTSSS,...*hh` into its body's fields, after checking the checksum.
fn fields(line: &str) -> Result<Vec<&str>, NmeaError> {
    let line = line.trim_end_matches(['\r', '\n']);
    if line.starts_with('!') {
        return Err(NmeaError::Unsupported("encapsulated (AIS)".into()));
    }
    let rest = line
        .strip_prefix('$')
        .ok_or(NmeaError::Malformed("does not start with $"))?;
    let (body, given) = rest
        .rsplit_once('*')
        .ok_or(NmeaError::Malformed("no checksum"))?;
    if given.len() != 2 || !given.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(NmeaError::Malformed("checksum is not two hex digits"));
    }
    let given =
        u8::from_str_radix(given, 16).map_err(|_| NmeaError::Malformed("checksum is not hex"))?;
    if !body.is_ascii() {
        return Err(NmeaError::Malformed("not ASCII"));
    }
    let computed = checksum(body.as_bytes());
    if given != computed {
        return Err(NmeaError::BadChecksum { given, computed });
    }
    Ok(body.split(',').collect())
}

/// Parses one line.
pub fn parse(line: &str) -> Result<Sentence, NmeaError> {
    let f = fields(line)?;
    let address = f[0];
    if address.starts_with('P') {
        return Err(NmeaError::Unsupported(format!("proprietary {address}")));
    }
    if address.len() != 5 || !address.bytes().all(|b| b.is_ascii_alphanumeric()) {
        return Err(NmeaError::Malformed("address is not a talker and a type"));
    }
    let (talker, kind) = address.split_at(2);
    let data = match kind {
        "GGA" => gga(&f)?,
        "RMC" => rmc(&f)?,
        "VTG" => vtg(&f)?,
        "HDT" => Data::Hdt {
            heading_deg: number(&f, 1, "HDT")?,
        },
        "THS" => Data::Ths {
            heading_deg: number(&f, 1, "THS")?,
            mode: letter(&f, 2).unwrap_or('V'),
        },
        "ROT" => Data::Rot {
            deg_per_min: number(&f, 1, "ROT")?,
            valid: letter(&f, 2) == Some('A'),
        },
        "HDG" => Data::Hdg {
            sensor_deg: number(&f, 1, "HDG")?,
            deviation_deg: signed(&f, 2, 3, "HDG")?,
            variation_deg: signed(&f, 4, 5, "HDG")?,
        },
        other => return Err(NmeaError::Unsupported(other.into())),
    };
    Ok(Sentence {
        talker: talker.into(),
        data,
    })
}

/// Field `i` as a number; empty (or absent) is None.
fn number(f: &[&str], i: usize, kind: &'static str) -> Result<Option<f64>, NmeaError> {
    match f.get(i).copied().unwrap_or("") {
        "" => Ok(None),
        s => s
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or(NmeaError::BadField {
                kind,
                index: i,
                problem: "not a number",
            }),
    }
}

fn letter(f: &[&str], i: usize) -> Option<char> {
    f.get(i).and_then(|s| s.chars().next())
}

/// A magnitude in field `i` with its E/W in field `sign_at` (west negative).
fn signed(
    f: &[&str],
    i: usize,
    sign_at: usize,
    kind: &'static str,
) -> Result<Option<f64>, NmeaError> {
    let value = number(f, i, kind)?;
    Ok(value.map(|v| {
        if letter(f, sign_at) == Some('W') {
            -v
        } else {
            v
        }
    }))
}

/// `ddmm.mmmm`,`N` or `dddmm.mmmm`,`E` to degrees; both fields empty is None.
fn angle(f: &[&str], i: usize, kind: &'static str) -> Result<Option<f64>, NmeaError> {
    let Some(raw) = number(f, i, kind)? else {
        return Ok(None);
    };
    let bad = |problem| NmeaError::BadField {
        kind,
        index: i,
        problem,
    };
    let degrees = (raw / 100.0).trunc();
    let minutes = raw - 100.0 * degrees;
    if !(0.0..60.0).contains(&minutes) {
        return Err(bad("minutes beyond 60"));
    }
    let value = degrees + minutes / 60.0;
    match letter(f, i + 1) {
        Some('N') | Some('E') => Ok(Some(value)),
        Some('S') | Some('W') => Ok(Some(-value)),
        _ => Err(bad("no hemisphere")),
    }
}

fn position(f: &[&str], i: usize, kind: &'static str) -> Result<Option<LatLon>, NmeaError> {
    match (angle(f, i, kind)?, angle(f, i + 2, kind)?) {
        (Some(lat), Some(lon)) if lat.abs() <= 90.0 && lon.abs() <= 180.0 => {
            Ok(Some(LatLon { lat, lon }))
        }
        (None, None) => Ok(None),
        _ => Err(NmeaError::BadField {
            kind,
            index: i,
            problem: "latitude or longitude missing or out of range",
        }),
    }
}

/// `hhmmss.ss` to seconds of the UTC day.
fn utc(f: &[&str], kind: &'static str) -> Result<Option<f64>, NmeaError> {
    Ok(number(f, 1, kind)?.map(|t| {
        let (h, rest) = ((t / 10_000.0).trunc(), t % 10_000.0);
        let (m, s) = ((rest / 100.0).trunc(), rest % 100.0);
        3600.0 * h + 60.0 * m + s
    }))
}

fn gga(f: &[&str]) -> Result<Data, NmeaError> {
    let quality = number(f, 6, "GGA")?.unwrap_or(0.0);
    if !(0.0..=9.0).contains(&quality) {
        return Err(NmeaError::BadField {
            kind: "GGA",
            index: 6,
            problem: "fix quality beyond 0-9",
        });
    }
    let quality = quality as u8;
    Ok(Data::Gga {
        utc_s: utc(f, "GGA")?,
        position: if quality == 0 {
            None
        } else {
            position(f, 2, "GGA")?
        },
        quality,
        satellites: number(f, 7, "GGA")?.map(|n| n.clamp(0.0, 255.0) as u8),
        hdop: number(f, 8, "GGA")?,
    })
}

fn rmc(f: &[&str]) -> Result<Data, NmeaError> {
    let valid = letter(f, 2) == Some('A');
    Ok(Data::Rmc {
        utc_s: utc(f, "RMC")?,
        valid,
        position: if valid { position(f, 3, "RMC")? } else { None },
        sog_knots: number(f, 7, "RMC")?,
        cog_deg: number(f, 8, "RMC")?,
    })
}

fn vtg(f: &[&str]) -> Result<Data, NmeaError> {
    Ok(Data::Vtg {
        cog_deg: number(f, 1, "VTG")?,
        sog_knots: number(f, 5, "VTG")?,
    })
}

/// Reads lines, counting what it could not use; never panics.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Decoder {
    pub parsed: u64,
    pub bad_checksum: u64,
    pub malformed: u64,
    pub unsupported: u64,
}

impl Decoder {
    pub fn decode(&mut self, line: &str) -> Option<Sentence> {
        match parse(line) {
            Ok(s) => {
                self.parsed += 1;
                Some(s)
            }
            Err(NmeaError::BadChecksum { .. }) => {
                self.bad_checksum += 1;
                None
            }
            Err(NmeaError::Unsupported(_)) => {
                self.unsupported += 1;
                None
            }
            Err(_) => {
                self.malformed += 1;
                None
            }
        }
    }

    pub fn total(&self) -> u64 {
        self.parsed + self.bad_checksum + self.malformed + self.unsupported
    }
}
