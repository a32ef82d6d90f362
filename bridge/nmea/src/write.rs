//! Writing the sentences this crate reads: what a simulated receiver and compass send in
//! the hardware-in-the-loop mission (docs/bridge.md), checksum and CR LF included.

use crate::{checksum, LatLon};

/// `$<talker><kind>,<fields>*HH\r\n`.
pub fn sentence(talker: &str, kind: &str, fields: &[String]) -> String {
    let body = format!("{talker}{kind},{}", fields.join(","));
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

/// Seconds of the UTC day as `hhmmss.ss`.
fn utc(seconds_of_day: f64) -> String {
    let cs = (seconds_of_day.rem_euclid(86_400.0) * 100.0).round() as u64 % 8_640_000;
    let (h, m, s) = (cs / 360_000, cs / 6000 % 60, cs % 6000);
    format!("{h:02}{m:02}{:02}.{:02}", s / 100, s % 100)
}

/// Degrees as `ddmm.mmmmmmm` (`dddmm...` for longitude) and its hemisphere letter; seven
/// decimals of a minute are 0.2 mm.
fn angle(value: f64, degree_digits: usize, positive: char, negative: char) -> [String; 2] {
    let a = value.abs();
    let mut degrees = a.trunc();
    let mut minutes = ((a - degrees) * 60.0 * 1e7).round() / 1e7;
    if minutes >= 60.0 {
        degrees += 1.0;
        minutes -= 60.0;
    }
    let hemisphere = if value < 0.0 { negative } else { positive };
    [
        format!("{:0w$}{minutes:010.7}", degrees as u32, w = degree_digits),
        hemisphere.to_string(),
    ]
}

fn position(p: LatLon) -> Vec<String> {
    let [lat, ns] = angle(p.lat, 2, 'N', 'S');
    let [lon, ew] = angle(p.lon, 3, 'E', 'W');
    vec![lat, ns, lon, ew]
}

/// GGA: a fix of `quality` (4 = RTK fixed) taken at `utc_s` of the UTC day.
pub fn gga(talker: &str, utc_s: f64, p: LatLon, quality: u8, satellites: u8, hdop: f64) -> String {
    let mut f = vec![utc(utc_s)];
    f.extend(position(p));
    f.extend([
        quality.to_string(),
        format!("{satellites:02}"),
        format!("{hdop:.1}"),
        "0.0".into(),
        "M".into(),
        "0.0".into(),
        "M".into(),
        String::new(),
        String::new(),
    ]);
    sentence(talker, "GGA", &f)
}

/// RMC with speed (knots) and course over ground; the date is left empty.
pub fn rmc(talker: &str, utc_s: f64, p: LatLon, sog_knots: f64, cog_deg: f64) -> String {
    let mut f = vec![utc(utc_s), "A".into()];
    f.extend(position(p));
    f.extend([
        format!("{sog_knots:.3}"),
        format!("{:.2}", cog_deg.rem_euclid(360.0)),
        String::new(),
        String::new(),
        String::new(),
        "D".into(),
    ]);
    sentence(talker, "RMC", &f)
}

/// Degrees in [0, 360) to three decimals, 359.9996 written as 0.000.
fn bearing(deg: f64) -> String {
    format!("{:.3}", ((deg * 1000.0).round() / 1000.0).rem_euclid(360.0))
}

/// HDT: true heading, degrees.
pub fn hdt(talker: &str, heading_deg: f64) -> String {
    let f = [bearing(heading_deg), "T".into()];
    sentence(talker, "HDT", &f)
}

/// THS: true heading with mode A (autonomous).
pub fn ths(talker: &str, heading_deg: f64) -> String {
    let f = [bearing(heading_deg), "A".into()];
    sentence(talker, "THS", &f)
}

/// ROT: rate of turn, degrees per minute, positive to starboard.
pub fn rot(talker: &str, deg_per_min: f64) -> String {
    sentence(talker, "ROT", &[format!("{deg_per_min:.3}"), "A".into()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{parse, Data};

    #[test]
    fn what_is_written_reads_back() {
        let p = LatLon {
            lat: -63.4305123,
            lon: 10.3951234,
        };
        let s = parse(gga("GN", 45_296.25, p, 4, 12, 0.7).trim_end()).unwrap();
        let Data::Gga {
            utc_s,
            position: Some(q),
            quality: 4,
            satellites: Some(12),
            ..
        } = s.data
        else {
            panic!("{s:?}")
        };
        assert_eq!(utc_s, Some(45_296.25));
        assert!(
            (q.lat - p.lat).abs() < 2e-9 && (q.lon - p.lon).abs() < 2e-9,
            "{q:?}"
        );
        let s = parse(hdt("HE", 359.9996).trim_end()).unwrap();
        assert_eq!(s.data.true_heading_deg(), Some(0.0));
        let s = parse(rot("TI", -12.5).trim_end()).unwrap();
        assert_eq!(
            s.data,
            Data::Rot {
                deg_per_min: Some(-12.5),
                valid: true
            }
        );
        let s = parse(rmc("GP", 10.0, p, 0.25, 370.0).trim_end()).unwrap();
        assert!(
            matches!(s.data, Data::Rmc { valid: true, cog_deg: Some(c), .. } if (c - 10.0).abs() < 1e-9)
        );
        assert!(parse(ths("HE", 12.0).trim_end()).is_ok());
    }

    #[test]
    fn a_minute_that_rounds_up_carries_into_the_degree() {
        let [lat, _] = angle(10.999_999_999_9, 2, 'N', 'S');
        assert_eq!(lat, "1100.0000000");
    }
}
