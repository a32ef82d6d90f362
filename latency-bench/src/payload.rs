//! The project's real samples as bench payloads: the sequence number and the send time
//! ride in the sample's own header, so every mechanism carries the same bytes.

use std::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;
use services::{ActuatorCommand, Header, ServiceNames, VesselState};

/// A sample type the bench sends.
pub trait Payload: Copy + Debug + Default + ZeroCopySend + 'static {
    /// Its name in tables and files.
    const NAME: &'static str;
    /// The project's service that carries it.
    fn service(names: &ServiceNames) -> String;
    fn header(&self) -> &Header;
    fn header_mut(&mut self) -> &mut Header;

    /// Sample `sequence`, sent at `sent_ns` (CLOCK_MONOTONIC), stamped relative to
    /// `epoch_ns` so the f64 carries it to well under a nanosecond.
    fn stamped(sequence: u64, sent_ns: u64, epoch_ns: u64) -> Self {
        let mut p = Self::default();
        *p.header_mut() = Header::new(sequence, (sent_ns - epoch_ns) as f64 * 1e-9);
        p
    }

    /// (sequence, send time in ns) of a sample stamped by [`Payload::stamped`].
    fn stamp(&self, epoch_ns: u64) -> (u64, u64) {
        let h = self.header();
        (
            h.sequence,
            epoch_ns + (h.mission_time_s * 1e9).round() as u64,
        )
    }

    /// The sample's bytes, as a socket sends them.
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: both payload types are #[repr(C)] structs of u64/f64/u32 fields with no
        // padding (their layout tests pin it), so every byte is initialised.
        unsafe {
            std::slice::from_raw_parts(
                (self as *const Self).cast::<u8>(),
                std::mem::size_of::<Self>(),
            )
        }
    }

    /// A sample from received bytes; None unless the length is exact.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != std::mem::size_of::<Self>() {
            return None;
        }
        // SAFETY: the length matches, the read is unaligned-safe, and every bit pattern
        // is a valid value of these all-number structs.
        Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
    }
}

impl Payload for VesselState {
    const NAME: &'static str = "VesselState";
    fn service(names: &ServiceNames) -> String {
        names.vessel_state()
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

impl Payload for ActuatorCommand {
    const NAME: &'static str = "ActuatorCommand";
    fn service(names: &ServiceNames) -> String {
        names.actuator_command()
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<P: Payload>() {
        let epoch = 5_000_000_000_000;
        let sent = epoch + 123_456_789_012;
        let p = P::stamped(42, sent, epoch);
        assert_eq!(p.stamp(epoch), (42, sent));
        let back = P::from_bytes(p.as_bytes()).unwrap();
        assert_eq!(back.stamp(epoch), (42, sent));
        assert!(P::from_bytes(&p.as_bytes()[1..]).is_none());
    }

    #[test]
    fn stamps_survive_bytes_to_the_nanosecond() {
        round_trip::<VesselState>();
        round_trip::<ActuatorCommand>();
        assert_eq!(VesselState::default().as_bytes().len(), 112);
        assert_eq!(ActuatorCommand::default().as_bytes().len(), 48);
    }
}
