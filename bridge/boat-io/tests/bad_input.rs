//! 1e5 corrupted and random NMEA sentences and 1e5 corrupted and random MAVLink frames
//! through the bridge's parsers: no panic, every one counted, and nothing whose
//! checksum or CRC fails reaches the observer. Seeded, so a failure replays.

use boat_io::mavlink_link::{BoardSide, BridgeSide, Framer};
use boat_io::nmea_link::NmeaAssembler;
use boat_io::SensorReading;
use nmea0183::{checksum, write, LatLon, LocalFrame};
use runtime::rng::SplitMix64;

const CASES: usize = 100_000;

fn frame() -> LocalFrame {
    LocalFrame::new(63.43, 10.39, 0.0)
}

/// A valid sentence of a random kind with random values.
fn sentence(rng: &mut SplitMix64) -> String {
    let u = |rng: &mut SplitMix64, a: f64, b: f64| a + (b - a) * rng.next_f64();
    let p = LatLon {
        lat: u(rng, -89.0, 89.0),
        lon: u(rng, -179.0, 179.0),
    };
    match rng.next_u64() % 5 {
        0 => write::gga(
            "GN",
            u(rng, 0.0, 86_399.0),
            p,
            (rng.next_u64() % 9) as u8,
            12,
            0.8,
        ),
        1 => write::rmc(
            "GP",
            u(rng, 0.0, 86_399.0),
            p,
            u(rng, 0.0, 30.0),
            u(rng, -720.0, 720.0),
        ),
        2 => write::hdt("HE", u(rng, -1e4, 1e4)),
        3 => write::ths("HE", u(rng, 0.0, 360.0)),
        _ => write::rot("TI", u(rng, -1e5, 1e5)),
    }
}

/// The sentence spoiled one of several ways, or plain noise.
fn spoil(rng: &mut SplitMix64, line: &str) -> Vec<u8> {
    let mut b = line.trim_end().as_bytes().to_vec();
    let i = (rng.next_u64() as usize) % b.len().max(1);
    match rng.next_u64() % 7 {
        0 => b[i] ^= 1 << (rng.next_u64() % 8),
        1 => {
            b.remove(i);
        }
        2 => b.insert(i, rng.next_u64() as u8),
        3 => b.truncate(i),
        4 => {
            b = (0..rng.next_u64() % 120)
                .map(|_| rng.next_u64() as u8)
                .collect()
        }
        5 => {
            // Fields shuffled with the checksum recomputed: a sentence that passes its
            // checksum and must still be judged on its fields.
            let body: String = String::from_utf8_lossy(&b[1..b.len().saturating_sub(3)]).into();
            let mut fields: Vec<&str> = body.split(',').collect();
            let n = fields.len();
            fields[1..].rotate_left(1 % n.max(1));
            let body = fields.join(",");
            b = format!("${body}*{:02X}", checksum(body.as_bytes())).into_bytes();
        }
        _ => {}
    }
    b
}

/// Whether the checksum a line states matches its body (what a reader must verify).
fn checksum_holds(line: &str) -> bool {
    let Some(rest) = line.strip_prefix('$').or_else(|| line.strip_prefix('!')) else {
        return false;
    };
    let Some((body, given)) = rest.rsplit_once('*') else {
        return false;
    };
    u8::from_str_radix(given.trim(), 16).is_ok_and(|g| g == checksum(body.as_bytes()))
}

#[test]
fn corrupted_nmea_is_counted_never_a_panic_and_a_bad_checksum_never_reaches_the_observer() {
    let mut rng = SplitMix64::new(12);
    let mut a = NmeaAssembler::new(frame());
    let (mut readings, mut refused_by_stage) = (0u64, 0u64);
    for _ in 0..CASES {
        let clean = sentence(&mut rng);
        let bytes = spoil(&mut rng, &clean);
        let line = String::from_utf8_lossy(&bytes);
        let got = a.line(&line, 10.0, 100.0);
        if let Some(reading) = got {
            assert!(
                checksum_holds(&line),
                "a bad checksum came through: {line:?}"
            );
            readings += 1;
            let valid = match reading {
                SensorReading::Gnss(f) => f.validate().is_ok(),
                SensorReading::Heading(h) => h.validate().is_ok(),
            };
            refused_by_stage += u64::from(!valid);
        }
    }
    let d = &a.decoder;
    assert_eq!(d.total(), CASES as u64, "every line counted: {d:?}");
    assert!(d.bad_checksum > 20_000 && d.parsed > 10_000, "{d:?}");
    println!(
        "NMEA {CASES}: parsed {}, bad checksum {}, malformed {}, unsupported {}; readings {readings}, of them out of the contract's range {refused_by_stage} (refused by the observer stage)",
        d.parsed, d.bad_checksum, d.malformed, d.unsupported
    );
}

/// A valid frame of what the two sides exchange.
fn mavlink_frame(rng: &mut SplitMix64, bridge: &mut BridgeSide, board: &mut BoardSide) -> Vec<u8> {
    let pwm = 800 + (rng.next_u64() % 1400) as u16;
    let x = rng.next_f64() * 200.0 - 100.0;
    match rng.next_u64() % 5 {
        0 => bridge.heartbeat(),
        1 => bridge.rc_override(&[((rng.next_u64() % 10) as u8, pwm), (3, pwm)]),
        2 => bridge
            .set_servo(&[((rng.next_u64() % 20) as u8, pwm)])
            .concat(),
        3 => board.position(1000, [x, -x], [0.1, 0.2], x),
        _ => board.attitude(1000, x, x / 100.0),
    }
}

#[test]
fn corrupted_mavlink_is_counted_never_a_panic_and_no_bad_frame_commands_the_board() {
    let mut rng = SplitMix64::new(34);
    let mut bridge = BridgeSide::new(frame(), Framer::Datagrams);
    let mut board = BoardSide::new(frame(), Framer::Datagrams);
    let mut reader = BridgeSide::new(frame(), Framer::Datagrams);
    let mut stream = BoardSide::new(frame(), Framer::stream());
    let (mut intact, mut commanded) = (0u64, 0u64);
    for k in 0..CASES {
        let clean = mavlink_frame(&mut rng, &mut bridge, &mut board);
        let mut bytes = clean.clone();
        let i = (rng.next_u64() as usize) % bytes.len();
        match rng.next_u64() % 5 {
            0 => bytes[i] ^= 1 << (rng.next_u64() % 8),
            1 => bytes.truncate(i),
            2 => {
                bytes = (0..rng.next_u64() % 300)
                    .map(|_| rng.next_u64() as u8)
                    .collect()
            }
            3 => bytes.insert(i, rng.next_u64() as u8),
            _ => {}
        }
        intact += u64::from(bytes == clean);
        let before = (board.counts, reader.counts);
        let (outputs, _) = board.receive(&bytes);
        let _ = reader.receive(&bytes, k as f64);
        for &(channel, pwm) in &outputs {
            assert!(
                (1..=16).contains(&channel) && pwm <= 3000,
                "{channel} {pwm}"
            );
        }
        if !outputs.is_empty() {
            commanded += 1;
            // A datagram that commands must be one the bridge wrote: a flipped bit in
            // a frame never passes its CRC as a command.
            assert!(
                bytes.windows(clean.len()).any(|w| w == clean.as_slice()),
                "case {k}"
            );
        }
        let counted = |b: boat_io::mavlink_link::FrameCounts,
                       a: boat_io::mavlink_link::FrameCounts| {
            b.parsed + b.bad > a.parsed + a.bad || bytes.is_empty()
        };
        assert!(
            counted(board.counts, before.0) && counted(reader.counts, before.1),
            "case {k} not counted"
        );
        stream.receive(&bytes);
    }
    println!(
        "MAVLink {CASES}: intact {intact}, board side parsed {} / bad {} / not used {}, commanded {commanded}; bridge side parsed {} / bad {}; serial stream parsed {} / bad {}",
        board.counts.parsed, board.counts.bad, board.counts.ignored, reader.counts.parsed, reader.counts.bad, stream.counts.parsed, stream.counts.bad
    );
}
