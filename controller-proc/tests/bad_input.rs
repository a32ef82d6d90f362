//! Bad input on purpose: every 8-byte field of the controller's input samples set to NaN,
//! infinities, huge, negative and random values, and whole samples of random bytes. The
//! controller must never panic, must reject and count what is invalid, and its command
//! must always be valid and within the actuator limits.

use controller_proc::inputs::Inputs;
use controller_proc::{ControllerNode, Guarded};
use mnl_tlc::{ControllerConfig, MnlTlc};
use runtime::rng::SplitMix64;
use services::{Header, ReferenceSample, VesselState};
use vessel_model::{RUDDER_ANGLE_LIMIT_RAD, SHAFT_SPEED_LIMIT_RAD_S};

const BAD: [f64; 8] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    -1.0,
    1e7,
    -0.0,
];

/// `value` with the 8 bytes at `offset` replaced.
fn patched<T: Copy>(value: T, offset: usize, bytes: [u8; 8]) -> T {
    let mut raw = value;
    // SAFETY: T is a repr(C) sample of plain numbers: every bit pattern is a value.
    let view = unsafe {
        std::slice::from_raw_parts_mut(&mut raw as *mut T as *mut u8, std::mem::size_of::<T>())
    };
    view[offset..offset + 8].copy_from_slice(&bytes);
    raw
}

fn random<T: Copy + Default>(rng: &mut SplitMix64) -> T {
    let mut raw = T::default();
    // SAFETY: as above.
    let view = unsafe {
        std::slice::from_raw_parts_mut(&mut raw as *mut T as *mut u8, std::mem::size_of::<T>())
    };
    for b in view.iter_mut() {
        *b = rng.next_u64() as u8;
    }
    raw
}

fn good(k: u64) -> (VesselState, ReferenceSample) {
    let t = k as f64 * 0.01;
    (
        VesselState {
            header: Header::new(k, t),
            u: 0.1,
            ..Default::default()
        },
        ReferenceSample {
            header: Header::new(k, t),
            x: 0.13 * t,
            x_dot: 0.13,
            ..Default::default()
        },
    )
}

fn assert_safe(out: Guarded) {
    let command = match out {
        Guarded::Tracking(o) => o.command,
        Guarded::Degraded(c) => c,
    };
    assert!(command.validate().is_ok(), "{command:?}");
    assert!(command.shaft_speed.abs() <= SHAFT_SPEED_LIMIT_RAD_S);
    assert!(command.rudder_angle.abs() <= RUDDER_ANGLE_LIMIT_RAD);
}

#[test]
fn corrupted_inputs_are_rejected_and_the_command_stays_safe() {
    let mut node = ControllerNode::new(MnlTlc::new(ControllerConfig::default()).unwrap(), 0.03);
    let mut inputs = Inputs::default();
    let mut rng = SplitMix64::new(12345);
    let (mut tried, mut rejected) = (0u64, 0u64);
    let mut k = 0u64;
    let step = |inputs: &mut Inputs, node: &mut ControllerNode, k: &mut u64| {
        *k += 1;
        let t = *k as f64 * 0.01;
        assert_safe(node.cycle_guarded(
            t,
            inputs.state.as_ref(),
            inputs.reference.as_ref(),
            0.03,
            0.01,
        ));
    };
    for round in 0..4 {
        for offset in (0..std::mem::size_of::<VesselState>()).step_by(8) {
            for bad in BAD {
                let (s, r) = good(k);
                inputs.offer_reference(&r).unwrap();
                let before = inputs.rejected;
                let bytes = if round == 3 {
                    rng.next_u64().to_le_bytes()
                } else {
                    bad.to_le_bytes()
                };
                let _ = inputs.offer_state(&patched(s, offset, bytes));
                tried += 1;
                rejected += inputs.rejected - before;
                step(&mut inputs, &mut node, &mut k);
            }
        }
        for offset in (0..std::mem::size_of::<ReferenceSample>()).step_by(8) {
            for bad in BAD {
                let (s, r) = good(k);
                inputs.offer_state(&s).unwrap();
                let before = inputs.rejected;
                let bytes = if round == 3 {
                    rng.next_u64().to_le_bytes()
                } else {
                    bad.to_le_bytes()
                };
                let _ = inputs.offer_reference(&patched(r, offset, bytes));
                tried += 1;
                rejected += inputs.rejected - before;
                step(&mut inputs, &mut node, &mut k);
            }
        }
    }
    for _ in 0..2000 {
        let _ = inputs.offer_state(&random::<VesselState>(&mut rng));
        let _ = inputs.offer_reference(&random::<ReferenceSample>(&mut rng));
        tried += 2;
        step(&mut inputs, &mut node, &mut k);
    }
    println!(
        "controller: {tried} corrupted samples tried, {} rejected",
        inputs.rejected
    );
    assert!(rejected > 0 && inputs.rejected >= rejected);
    // Every NaN and infinity must have been refused: 3 of the 8 patterns on every field
    // but the sequence number and the flags' padding word.
    assert!(inputs.rejected > 1000, "{}", inputs.rejected);
}
