//! Real receivers' captures (gpsd's regression logs, bridge/nmea/tests/captures) through
//! the bridge's whole NMEA path: lines to the contract's samples, every one valid.

use boat_io::nmea_link::{LineSplitter, NmeaAssembler};
use boat_io::SensorReading;
use nmea0183::LocalFrame;

fn through_the_bridge(
    file: &str,
    origin: (f64, f64),
) -> (
    Vec<services::GnssSample>,
    Vec<services::HeadingSample>,
    NmeaAssembler,
) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../nmea/tests/captures")
        .join(file);
    // The capture files' own `#` header lines are not serial data.
    let text = std::fs::read_to_string(&path).unwrap();
    let bytes: Vec<u8> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .flat_map(|l| format!("{l}\r\n").into_bytes())
        .collect();
    let mut assembler = NmeaAssembler::new(LocalFrame::new(origin.0, origin.1, 0.0));
    let (mut fixes, mut headings) = (Vec::new(), Vec::new());
    // Fed in 37-byte pieces, as a serial port hands them over.
    let mut splitter = LineSplitter::default();
    for (i, chunk) in bytes.chunks(37).enumerate() {
        splitter.push(chunk, |line| {
            match assembler.line(line, i as f64 * 0.01, 0.0) {
                Some(SensorReading::Gnss(f)) => fixes.push(f),
                Some(SensorReading::Heading(h)) => headings.push(h),
                None => {}
            }
        });
    }
    (fixes, headings, assembler)
}

/// The mission origin at the capture's first GGA position.
fn origin_of(file: &str) -> (f64, f64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../nmea/tests/captures")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    text.lines()
        .filter_map(|l| nmea0183::parse(l).ok())
        .find_map(|s| match s.data {
            nmea0183::Data::Gga {
                position: Some(p), ..
            } => Some((p.lat, p.lon)),
            _ => None,
        })
        .expect("a GGA with a position")
}

#[test]
fn a_marine_receivers_capture_gives_fixes_and_headings() {
    let origin = origin_of("saab-r4.nmea");
    let (fixes, headings, a) = through_the_bridge("saab-r4.nmea", origin);
    println!(
        "saab-r4 at {origin:?}: {} fixes, {} headings, {:?}, unused {}",
        fixes.len(),
        headings.len(),
        a.decoder,
        a.unused
    );
    assert!(!fixes.is_empty() && !headings.is_empty());
    for f in &fixes {
        assert_eq!(f.validate(), Ok(()), "{f:?}");
        assert!(f.north.abs() < 10_000.0 && f.east.abs() < 10_000.0, "{f:?}");
    }
    for h in &headings {
        assert_eq!(h.validate(), Ok(()), "{h:?}");
    }
    assert_eq!(
        a.decoder.bad_checksum + a.decoder.malformed,
        0,
        "{:?}",
        a.decoder
    );
}

#[test]
fn a_u_blox_capture_gives_valid_fixes() {
    let origin = origin_of("neo-m8n.nmea");
    let (fixes, _, a) = through_the_bridge("neo-m8n.nmea", origin);
    println!(
        "neo-m8n at {origin:?}: {} fixes, {:?}",
        fixes.len(),
        a.decoder
    );
    assert!(!fixes.is_empty(), "{:?}", a.decoder);
    for f in &fixes {
        assert_eq!(f.validate(), Ok(()), "{f:?}");
        assert!(f.north.abs() < 10_000.0 && f.east.abs() < 10_000.0, "{f:?}");
    }
    assert_eq!(
        a.decoder.bad_checksum + a.decoder.malformed,
        0,
        "{:?}",
        a.decoder
    );
}
