//! Samples as they could arrive from shared memory or the wire: random bytes, fields
//! set to NaN, infinities and extremes, sequence numbers and time stamps out of order.

use proptest::prelude::*;

/// The special values a corrupted or hostile f64 field takes, and ordinary ones.
pub fn nasty_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(-f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(-5e-324),
        Just(-0.0),
        Just(1e300),
        Just(-1e9),
        Just(1e9),
        any::<f64>(),
        -100.0..100.0f64,
    ]
}

pub fn nasty_u64() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(0u64),
        Just(1),
        Just(u64::MAX),
        Just(u64::MAX - 1),
        Just(1 << 63),
        any::<u64>(),
        0..1000u64,
    ]
}

pub fn nasty_u32() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(0u32),
        Just(u32::MAX),
        Just(1 << 31),
        0..16u32,
        any::<u32>()
    ]
}

/// One overwrite of a sample's bytes: an 8-byte word as f64 or u64, a 4-byte word, a byte.
#[derive(Debug, Clone)]
pub enum Patch {
    F64(usize, f64),
    U64(usize, u64),
    U32(usize, u32),
    Byte(usize, u8),
}

/// A whole sample of noise, or a good sample with a few words overwritten.
#[derive(Debug, Clone)]
pub enum Corruption {
    Noise(Vec<u8>),
    Patches(Vec<Patch>),
}

fn patch(size: usize) -> impl Strategy<Value = Patch> {
    let (words, halves) = (size / 8, size / 4);
    prop_oneof![
        4 => (0..words, nasty_f64()).prop_map(|(i, v)| Patch::F64(8 * i, v)),
        2 => (0..words, nasty_u64()).prop_map(|(i, v)| Patch::U64(8 * i, v)),
        2 => (0..halves, nasty_u32()).prop_map(|(i, v)| Patch::U32(4 * i, v)),
        1 => (0..size, any::<u8>()).prop_map(|(i, v)| Patch::Byte(i, v)),
    ]
}

pub fn corruption(size: usize) -> impl Strategy<Value = Corruption> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), size).prop_map(Corruption::Noise),
        4 => prop::collection::vec(patch(size), 1..4).prop_map(Corruption::Patches),
    ]
}

/// The bytes of a plain-data sample.
fn bytes_of<T: Copy>(value: &mut T) -> &mut [u8] {
    // SAFETY: T is a repr(C) sample of plain numbers (the contract of services): every
    // bit pattern is a value, so any bytes written here make a T.
    unsafe { std::slice::from_raw_parts_mut(value as *mut T as *mut u8, std::mem::size_of::<T>()) }
}

/// `good` with `corruption` applied.
pub fn corrupt<T: Copy>(good: T, corruption: &Corruption) -> T {
    let mut value = good;
    let view = bytes_of(&mut value);
    match corruption {
        Corruption::Noise(noise) => view.copy_from_slice(noise),
        Corruption::Patches(patches) => {
            for p in patches {
                match *p {
                    Patch::F64(at, v) => view[at..at + 8].copy_from_slice(&v.to_le_bytes()),
                    Patch::U64(at, v) => view[at..at + 8].copy_from_slice(&v.to_le_bytes()),
                    Patch::U32(at, v) => view[at..at + 4].copy_from_slice(&v.to_le_bytes()),
                    Patch::Byte(at, v) => view[at] = v,
                }
            }
        }
    }
    value
}

/// How a sample's sequence number follows the previous one.
#[derive(Debug, Clone, Copy)]
pub enum SequenceStep {
    Next,
    Same,
    Back(u64),
    Jump(u64),
}

/// How a sample's time stamp follows the previous one.
#[derive(Debug, Clone, Copy)]
pub enum TimeStep {
    Next,
    Same,
    Back(f64),
    Ahead(f64),
    Set(f64),
}

pub fn sequence_step() -> impl Strategy<Value = SequenceStep> {
    prop_oneof![
        6 => Just(SequenceStep::Next),
        1 => Just(SequenceStep::Same),
        1 => (1..100u64).prop_map(SequenceStep::Back),
        1 => nasty_u64().prop_map(SequenceStep::Jump),
    ]
}

pub fn time_step() -> impl Strategy<Value = TimeStep> {
    prop_oneof![
        6 => Just(TimeStep::Next),
        1 => Just(TimeStep::Same),
        1 => (0.0..10.0f64).prop_map(TimeStep::Back),
        1 => (0.0..1e3f64).prop_map(TimeStep::Ahead),
        1 => nasty_f64().prop_map(TimeStep::Set),
    ]
}

impl SequenceStep {
    pub fn apply(self, previous: u64) -> u64 {
        match self {
            Self::Next => previous.wrapping_add(1),
            Self::Same => previous,
            Self::Back(n) => previous.saturating_sub(n),
            Self::Jump(to) => to,
        }
    }
}

impl TimeStep {
    /// The stamp after `previous`, with `period` the stream's own.
    pub fn apply(self, previous: f64, period: f64) -> f64 {
        match self {
            Self::Next => previous + period,
            Self::Same => previous,
            Self::Back(s) => previous - s,
            Self::Ahead(s) => previous + s,
            Self::Set(t) => t,
        }
    }
}

/// One sample of a stream: how its header moves on, and what spoils its body (if anything).
pub fn stream_item(
    size: usize,
) -> impl Strategy<Value = (SequenceStep, TimeStep, Option<Corruption>)> {
    (
        sequence_step(),
        time_step(),
        prop::option::weighted(0.6, corruption(size)),
    )
}
