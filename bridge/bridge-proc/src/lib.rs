//! `bridge-proc`: on a real boat, the process in the plant's place (docs/bridge.md). It
//! reads the sensors (NMEA 0183 over UDP or serial; the autopilot board's own position
//! and attitude if asked), runs the observer (docs/observer.md) and publishes the
//! [`VesselState`](services::VesselState) the controller reads, exactly as the simulated
//! plant does; it owns the actuators through the same safety watchdog, and sends what it
//! applies to the board as PWM over MAVLink.

pub mod node;
pub mod ports;
