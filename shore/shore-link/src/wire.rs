//! What goes over Zenoh (docs/shore.md): each forwarded service on the key
//! `vessel/<namespace>/<service>`, each sample as its fixed `#[repr(C)]` layout
//! (little-endian, the bytes the set has in shared memory), with the encoding
//! `application/x-vessel-sample;<type name>` (the type name carries the layout version)
//! and an attachment of 8 bytes: the link's own count of what it forwarded on that key,
//! so a receiver counts what the network lost.

use iceoryx2::prelude::ZeroCopySend;
use services::{
    ActuatorCommand, ControllerStatus, ControllerTelemetry, EnvironmentTruth, GnssSample, Header,
    HeadingSample, PlantStatus, ReferenceSample, ValidationError, VesselState,
};

/// Every key of the link starts with this.
pub const KEY_ROOT: &str = "vessel";
/// The encoding's MIME part; its schema is the sample's type name.
pub const SAMPLE_ENCODING: &str = "application/x-vessel-sample";
/// Leaf of the key the shore sends orders on.
pub const COMMAND_LEAF: &str = "command";
/// Leaf of the key the link answers orders on (text: `accepted <order>` or `refused: why`).
pub const COMMAND_ACK_LEAF: &str = "command_ack";

/// The key of a service leaf (`vessel_state`, `sensors/gnss`) of a namespace.
pub fn key(namespace: &str, leaf: &str) -> String {
    format!("{KEY_ROOT}/{namespace}/{leaf}")
}

/// The service leaf of a key of `namespace`, if it is one of its keys.
pub fn leaf_of<'a>(namespace: &str, key: &'a str) -> Option<&'a str> {
    key.strip_prefix(KEY_ROOT)?
        .strip_prefix('/')?
        .strip_prefix(namespace)?
        .strip_prefix('/')
}

/// Why a received payload is not a sample.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("encoding `{found}`, expected `{expected}`: a link built from another sample layout (rebuild both sides from one version)")]
    Layout { expected: String, found: String },
    #[error("{found} bytes, a {type_name} is {expected}")]
    Size {
        type_name: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("invalid sample: {0}")]
    Invalid(ValidationError),
}

// By hand, not `#[from]`: the message already holds the cause, and as a source it would
// be printed twice in an error chain.
impl From<ValidationError> for WireError {
    fn from(e: ValidationError) -> Self {
        Self::Invalid(e)
    }
}

/// A sample that crosses the link. Implemented only for the set's samples: `#[repr(C)]`,
/// no padding (their layouts are pinned in `services`), and made of integers and
/// floats only, so any bytes of the right length are some value, which `check` then
/// judges.
pub trait WireSample: ZeroCopySend + Copy + Default + std::fmt::Debug + 'static {
    /// The sample's own validation.
    fn check(&self) -> Result<(), ValidationError>;
    fn header(&self) -> Header;
}

macro_rules! wire_sample {
    ($($t:ty),*) => {$(impl WireSample for $t {
        fn check(&self) -> Result<(), ValidationError> { self.validate() }
        fn header(&self) -> Header { self.header }
    })*};
}
wire_sample!(
    VesselState,
    ReferenceSample,
    ActuatorCommand,
    ControllerStatus,
    ControllerTelemetry,
    PlantStatus,
    EnvironmentTruth,
    GnssSample,
    HeadingSample
);

pub fn type_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: type_name only returns the literal given to the derive.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The encoding string of `T`'s samples.
pub fn encoding_of<T: WireSample>() -> String {
    format!("{SAMPLE_ENCODING};{}", type_name::<T>())
}

/// The sample's bytes as they are in memory.
pub fn to_bytes<T: WireSample>(sample: &T) -> Vec<u8> {
    // SAFETY: T is a padding-free repr(C) plain-data sample (see WireSample): every one
    // of its size_of bytes is initialised.
    unsafe {
        std::slice::from_raw_parts((sample as *const T).cast::<u8>(), std::mem::size_of::<T>())
    }
    .to_vec()
}

/// A sample from its bytes, refused unless the encoding names `T`'s layout, the size
/// is `T`'s and the value is valid.
pub fn from_bytes<T: WireSample>(encoding: &str, bytes: &[u8]) -> Result<T, WireError> {
    let expected = encoding_of::<T>();
    if encoding != expected {
        return Err(WireError::Layout {
            expected,
            found: encoding.to_owned(),
        });
    }
    if bytes.len() != std::mem::size_of::<T>() {
        return Err(WireError::Size {
            type_name: type_name::<T>(),
            expected: std::mem::size_of::<T>(),
            found: bytes.len(),
        });
    }
    // SAFETY: the length is T's, and any bytes are a value of T (see WireSample).
    let sample: T = unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) };
    sample.check()?;
    Ok(sample)
}

/// The link's per-key count, as the attachment carries it.
pub fn link_sequence(attachment: Option<&[u8]>) -> Option<u64> {
    Some(u64::from_le_bytes(attachment?.try_into().ok()?))
}

/// Forwards the first sample of each period of mission time: exactly one per period
/// while the source publishes faster, so a receiver knows what it should have.
#[derive(Debug, Clone, Copy)]
pub struct Decimation {
    period_s: f64,
    last_slot: Option<i64>,
}

impl Decimation {
    /// At `rate_hz` of mission time; 0: every sample.
    pub fn new(rate_hz: f64) -> Self {
        Self {
            period_s: if rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 },
            last_slot: None,
        }
    }

    /// Whether the sample stamped `t` goes out.
    pub fn pass(&mut self, t: f64) -> bool {
        if self.period_s == 0.0 {
            return true;
        }
        // A microsecond of slack: tick times are sums of periods, not exact in binary.
        let slot = (t / self.period_s + 1e-6).floor() as i64;
        if self.last_slot.is_some_and(|last| slot <= last) {
            return false;
        }
        self.last_slot = Some(slot);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_round_trip_and_foreign_layouts_are_refused() {
        let state = VesselState {
            header: Header::new(7, 1.5),
            x: 1.0,
            psi: 0.25,
            u: 0.13,
            ..Default::default()
        };
        let bytes = to_bytes(&state);
        assert_eq!(bytes.len(), 112);
        let back: VesselState = from_bytes(&encoding_of::<VesselState>(), &bytes).unwrap();
        assert_eq!(back, state);
        let old = "application/x-vessel-sample;vessel.VesselState.v5";
        assert!(matches!(
            from_bytes::<VesselState>(old, &bytes),
            Err(WireError::Layout { .. })
        ));
        assert!(matches!(
            from_bytes::<VesselState>(&encoding_of::<VesselState>(), &bytes[..100]),
            Err(WireError::Size { .. })
        ));
        let mut bad = state;
        bad.u = f64::NAN;
        assert!(matches!(
            from_bytes::<VesselState>(&encoding_of::<VesselState>(), &to_bytes(&bad)),
            Err(WireError::Invalid(_))
        ));
    }

    #[test]
    fn keys_name_the_namespace_and_the_service() {
        assert_eq!(key("boat1", "sensors/gnss"), "vessel/boat1/sensors/gnss");
        assert_eq!(
            leaf_of("boat1", "vessel/boat1/sensors/gnss"),
            Some("sensors/gnss")
        );
        assert_eq!(leaf_of("boat1", "vessel/boat10/x"), None);
        assert_eq!(link_sequence(Some(&5u64.to_le_bytes())), Some(5));
        assert_eq!(link_sequence(Some(&[1, 2])), None);
    }

    #[test]
    fn decimation_keeps_one_sample_per_period() {
        let mut d = Decimation::new(10.0);
        let passed = (0..1000).filter(|k| d.pass(*k as f64 * 0.001)).count();
        assert_eq!(passed, 10, "1 s of a 1 kHz stream at 10 Hz");
        let mut every = Decimation::new(0.0);
        assert!((0..5).all(|k| every.pass(k as f64)));
    }
}
