//! The links between the vessel computer and a boat's hardware (docs/bridge.md):
//!
//! - [`nmea_link`]: NMEA 0183 lines (GNSS, compass, rate of turn) into the contract's
//!   [`GnssSample`](services::GnssSample) and [`HeadingSample`](services::HeadingSample);
//! - [`mavlink_link`]: MAVLink 2 to an autopilot board, both sides: the bridge's
//!   (heartbeat, servo outputs out; the board's heartbeat, position, attitude in) and
//!   the board's, which the simulated plant plays in hardware in the loop;
//! - [`transport`]: non-blocking UDP and serial byte links under both.
//!
//! Nothing here panics on what arrives: every line and frame is parsed, or counted and
//! dropped.

pub mod mavlink_link;
pub mod nmea_link;
pub mod transport;

/// What a sensor link produced, without its publisher's sequence number yet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorReading {
    Gnss(services::GnssSample),
    Heading(services::HeadingSample),
}

/// Seconds of the UTC day now, from the system clock (NMEA's time of a fix is UTC).
pub fn utc_day_now() -> f64 {
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    since.as_secs_f64().rem_euclid(86_400.0)
}
