//! Bad commands on purpose: every field of ActuatorCommand set to NaN, infinities, huge,
//! negative and random values, and random-byte commands. The watchdog must reject and
//! count them, never panic, and the actuators must stay within their limits.

use plant_proc::watchdog::{Watchdog, WatchdogConfig};
use runtime::rng::SplitMix64;
use services::{ActuatorCommand, ControllerMode, Header};
use vessel_model::{PlantState, Vessel, VesselParams};

const BAD: [f64; 7] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    -1.0,
    17.0,
];

fn patched(value: ActuatorCommand, offset: usize, bytes: &[u8]) -> ActuatorCommand {
    let mut raw = value;
    // SAFETY: a repr(C) sample of plain numbers: every bit pattern is a value.
    let view = unsafe {
        std::slice::from_raw_parts_mut(
            &mut raw as *mut _ as *mut u8,
            std::mem::size_of::<ActuatorCommand>(),
        )
    };
    view[offset..offset + bytes.len()].copy_from_slice(bytes);
    raw
}

#[test]
fn corrupted_commands_never_reach_the_actuators_out_of_limits() {
    let params = VesselParams::default();
    let mut vessel = Vessel::new(params, PlantState::default()).unwrap();
    let mut watchdog = Watchdog::new(WatchdogConfig {
        timeout: 0.03,
        shaft_ramp_rate: 4.0,
    });
    let mut rng = SplitMix64::new(99);
    let mut tried = 0u64;
    let mut k = 0u64;
    let tick = |watchdog: &mut Watchdog, vessel: &mut Vessel, k: u64| {
        let input = watchdog.actuate(k as f64 * 0.01, 0.01);
        let s = vessel.step(input, 0.01).unwrap();
        assert!(
            s.shaft.position.abs() <= params.shaft.limit
                && s.rudder.position.abs() <= params.rudder.limit
        );
        assert!(input.shaft_speed.abs() <= 16.0 && input.rudder_angle.abs() <= params.rudder.limit);
    };
    for round in 0..3 {
        for offset in (0..std::mem::size_of::<ActuatorCommand>()).step_by(8) {
            for bad in BAD {
                k += 1;
                let good = ActuatorCommand {
                    header: Header::new(k, k as f64 * 0.01),
                    state_sequence: k,
                    shaft_speed: 8.0,
                    rudder_angle: 0.1,
                    mode: ControllerMode::Tracking as u32,
                    _reserved: 0,
                };
                let bytes = if round == 2 {
                    rng.next_u64().to_le_bytes()
                } else {
                    bad.to_le_bytes()
                };
                let _ = watchdog.offer(&patched(good, offset, &bytes), Some((k, k as f64 * 0.01)));
                tried += 1;
                tick(&mut watchdog, &mut vessel, k);
            }
        }
    }
    for _ in 0..3000 {
        k += 1;
        let mut bytes = [0u8; std::mem::size_of::<ActuatorCommand>()];
        for b in bytes.iter_mut() {
            *b = rng.next_u64() as u8;
        }
        let _ = watchdog.offer(
            &patched(ActuatorCommand::default(), 0, &bytes),
            Some((k, k as f64 * 0.01)),
        );
        tried += 1;
        tick(&mut watchdog, &mut vessel, k);
    }
    let rejected = watchdog.rejected_invalid
        + watchdog.rejected_stale
        + watchdog.rejected_future
        + watchdog.superseded;
    println!(
        "plant: {tried} corrupted commands tried: {} invalid, {} stale, {} from the future, {} applied",
        watchdog.rejected_invalid, watchdog.rejected_stale, watchdog.rejected_future, watchdog.commands_applied
    );
    assert!(rejected + watchdog.commands_applied >= tried - 1);
    assert!(
        watchdog.rejected_invalid > 3000,
        "random bytes are nearly always invalid"
    );
}
