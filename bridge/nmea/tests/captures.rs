//! Real receivers' captures (tests/captures/README.md) through the parser, and 1e5
//! corrupted or random sentences: zero panics, every one counted, no corrupted sentence
//! accepted.

use nmea0183::{parse, Data, Decoder, LatLon, LocalFrame, NmeaError};
use vessel_model::rng::SplitMix64;

fn lines(name: &str) -> Vec<String> {
    let path = format!("{}/tests/captures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_owned)
        .collect()
}

#[test]
fn a_marine_receiver_s_capture_reads_whole() {
    let mut decoder = Decoder::default();
    let mut heading = Vec::new();
    let mut fixes = Vec::new();
    for line in lines("saab-r4.nmea") {
        match decoder.decode(&line).map(|s| s.data) {
            Some(Data::Hdt { heading_deg }) => heading.extend(heading_deg),
            Some(Data::Rot { deg_per_min, valid }) => assert!(valid && deg_per_min == Some(0.0)),
            Some(Data::Gga {
                position, quality, ..
            }) => {
                assert_eq!(quality, 2, "DGPS");
                fixes.extend(position);
            }
            _ => {}
        }
    }
    println!("saab-r4: {decoder:?}");
    assert_eq!((decoder.bad_checksum, decoder.malformed), (0, 0));
    // GGA, VTG, RMC, HDT, ROT four times each; GLL, ZDA, DTM, PFEC and the AIS
    // sentences are not read, and counted.
    assert_eq!((decoder.parsed, decoder.unsupported), (20, 16));
    assert_eq!(decoder.total() as usize, lines("saab-r4.nmea").len());
    assert_eq!(heading.first(), Some(&4.0));
    let first = fixes[0];
    assert!((first.lat - (50.0 + 12.7908 / 60.0)).abs() < 1e-9);
    assert!(
        (first.lon + (8.0 + 6.8796 / 60.0)).abs() < 1e-9,
        "west is negative"
    );
}

#[test]
fn a_multi_constellation_receiver_and_a_compass_without_a_fix() {
    let mut decoder = Decoder::default();
    for line in lines("neo-m8n.nmea") {
        if let Some(s) = decoder.decode(&line) {
            assert_eq!(s.talker, "GN", "{line}");
            if let Data::Rmc {
                valid,
                position,
                cog_deg,
                ..
            } = s.data
            {
                assert!(valid && position.is_some() && cog_deg.is_none(), "{line}");
            }
        }
    }
    assert_eq!(
        (decoder.bad_checksum, decoder.malformed),
        (0, 0),
        "{decoder:?}"
    );
    assert_eq!(decoder.parsed, 12, "RMC, VTG, GGA x4");
    let mut decoder = Decoder::default();
    for line in lines("hemi.nmea") {
        if let Some(s) = decoder.decode(&line) {
            assert_eq!(s.data.true_heading_deg(), None, "no heading before a fix");
            if let Data::Gga {
                position, quality, ..
            } = s.data
            {
                assert!(position.is_none() && quality == 0);
            }
        }
    }
    assert_eq!(
        (decoder.parsed, decoder.unsupported, decoder.malformed),
        (6, 2, 0)
    );
}

#[test]
fn ths_rot_and_hdg_and_a_local_frame() {
    let with_checksum = |body: &str| format!("${body}*{:02X}", nmea0183::checksum(body.as_bytes()));
    let ths = parse(&with_checksum("GPTHS,77.52,E")).unwrap();
    assert_eq!(ths.data.true_heading_deg(), Some(77.52));
    assert_eq!(
        parse(&with_checksum("GPTHS,77.52,V"))
            .unwrap()
            .data
            .true_heading_deg(),
        None
    );
    let rot = parse(&with_checksum("TIROT,-12.5,A")).unwrap().data;
    assert_eq!(
        rot,
        Data::Rot {
            deg_per_min: Some(-12.5),
            valid: true
        }
    );
    // Magnetic 98.3, deviation 0.5 W, variation 3.0 E: true 100.8.
    let hdg = parse(&with_checksum("HCHDG,98.3,0.5,W,3.0,E"))
        .unwrap()
        .data;
    assert!((hdg.true_heading_deg().unwrap() - 100.8).abs() < 1e-9);
    let frame = LocalFrame::new(63.4, 10.4, 0.0);
    let LatLon { lat, lon } = LatLon {
        lat: 63.4,
        lon: 10.4,
    };
    assert_eq!(frame.ned(lat, lon, 0.0), [0.0, 0.0, 0.0]);
}

/// A valid sentence with one byte of its body changed.
fn corrupt(rng: &mut SplitMix64, line: &str) -> String {
    let mut bytes = line.as_bytes().to_vec();
    let star = line.rfind('*').unwrap();
    let i = 1 + (rng.next_u64() as usize) % (star - 1);
    let mut b = bytes[i];
    while b == bytes[i] {
        b = b' ' + (rng.next_u64() % 95) as u8;
    }
    bytes[i] = b;
    String::from_utf8(bytes).unwrap()
}

fn random_line(rng: &mut SplitMix64) -> String {
    let n = (rng.next_u64() % 90) as usize;
    let mut s: String = (0..n)
        .map(|_| (rng.next_u64() % 256) as u8 as char)
        .collect();
    if rng.next_f64() < 0.5 {
        s.insert(0, '$');
    }
    s
}

#[test]
fn a_hundred_thousand_corrupted_or_random_sentences() {
    let good: Vec<String> = ["saab-r4.nmea", "neo-m8n.nmea", "hemi.nmea"]
        .into_iter()
        .flat_map(lines)
        .filter(|l| l.starts_with('$') && parse(l).is_ok())
        .collect();
    let mut rng = SplitMix64::new(12);
    let mut decoder = Decoder::default();
    let (mut corrupted, mut accepted_corrupt) = (0u64, 0u64);
    for k in 0..100_000u64 {
        if k % 2 == 0 {
            let line = corrupt(&mut rng, &good[(k as usize / 2) % good.len()]);
            corrupted += 1;
            // A changed byte between $ and * always changes the XOR.
            match parse(&line) {
                Ok(_) => accepted_corrupt += 1,
                Err(NmeaError::BadChecksum { .. }) | Err(NmeaError::Malformed(_)) => {}
                Err(e) => panic!("{line}: {e}"),
            }
            decoder.decode(&line);
        } else {
            decoder.decode(&random_line(&mut rng));
        }
    }
    println!("1e5 bad inputs: {decoder:?}");
    assert_eq!(accepted_corrupt, 0, "of {corrupted}");
    assert_eq!(decoder.total(), 100_000, "every one counted");
    assert!(decoder.bad_checksum >= 40_000);
}
