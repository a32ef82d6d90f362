//! What the vessel's sensors report, as samples of the contract: a GNSS fix, heading and
//! yaw rate from a compass or IMU, and a speed log. The simulated plant publishes them
//! from its true state, the bridge from NMEA 0183 and MAVLink; the observer
//! (docs/observer.md) turns them into the [`VesselState`](crate::VesselState) the
//! controller reads. Positions are NED around the mission's origin, angles in radians.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::error::ValidationError;
use crate::samples::{
    check, check_flags, Header, MAX_HEADING_RAD, MAX_MISSION_TIME_S, MAX_POSITION_M, MAX_SPEED_M_S,
    MAX_YAW_RATE_RAD_S,
};

/// A measurement may be stamped this much after the sample that carries it (clock
/// offsets between a receiver and the vessel computer), s.
pub const MAX_MEASUREMENT_LEAD_S: f64 = 0.5;
/// Largest horizontal dilution of precision accepted.
pub const MAX_HDOP: f64 = 100.0;

/// Flags of a [`GnssSample`].
pub mod gnss_flags {
    /// `speed_over_ground` and `course_over_ground` hold a measurement.
    pub const VELOCITY: u32 = 1 << 0;
    pub const ALL: u32 = VELOCITY;
}

/// GGA fix quality: 0 no fix, 1 GPS, 2 differential, 4 RTK fixed, 5 RTK float, 6
/// dead reckoning, 7 manual, 8 simulator.
pub const MAX_FIX_QUALITY: u32 = 8;

/// A position fix of a GNSS receiver.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.GnssSample.v7")]
pub struct GnssSample {
    /// Sequence and the mission time the fix arrived.
    pub header: Header,
    /// Mission time the fix was taken, s: earlier than the header's by the latency.
    pub measured_at_s: f64,
    /// Antenna position, NED around the mission origin, m.
    pub north: f64,
    pub east: f64,
    /// Over the ground, m/s and rad (from north, clockwise); valid with
    /// [`gnss_flags::VELOCITY`].
    pub speed_over_ground: f64,
    pub course_over_ground: f64,
    /// Horizontal dilution of precision; 0 when the receiver does not say.
    pub hdop: f64,
    /// GGA fix quality (see [`MAX_FIX_QUALITY`]).
    pub fix_quality: u32,
    pub satellites: u32,
    /// Bit set of [`gnss_flags`].
    pub flags: u32,
    pub _reserved: u32,
}

impl GnssSample {
    pub fn validate(&self) -> Result<(), ValidationError> {
        check_measurement_time(&self.header, self.measured_at_s)?;
        check("north", self.north, -MAX_POSITION_M, MAX_POSITION_M)?;
        check("east", self.east, -MAX_POSITION_M, MAX_POSITION_M)?;
        check(
            "speed_over_ground",
            self.speed_over_ground,
            0.0,
            MAX_SPEED_M_S,
        )?;
        check(
            "course_over_ground",
            self.course_over_ground,
            -MAX_HEADING_RAD,
            MAX_HEADING_RAD,
        )?;
        check("hdop", self.hdop, 0.0, MAX_HDOP)?;
        if self.fix_quality > MAX_FIX_QUALITY {
            return Err(ValidationError::UnknownEnum {
                field: "fix_quality",
                value: self.fix_quality,
            });
        }
        check_flags("flags", self.flags, gnss_flags::ALL)
    }

    /// A fix the observer may use: a position solution (not "no fix", not manual).
    pub fn has_position(&self) -> bool {
        matches!(self.fix_quality, 1..=6 | 8)
    }
}

/// Flags of a [`HeadingSample`].
pub mod heading_flags {
    /// `heading` holds a measurement.
    pub const HEADING: u32 = 1 << 0;
    /// `yaw_rate` holds a measurement.
    pub const YAW_RATE: u32 = 1 << 1;
    pub const ALL: u32 = HEADING | YAW_RATE;
}

/// Heading and yaw rate of a compass, gyro compass or IMU.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.HeadingSample.v7")]
pub struct HeadingSample {
    pub header: Header,
    /// Mission time of the measurement, s.
    pub measured_at_s: f64,
    /// True heading, rad (from north, clockwise), with [`heading_flags::HEADING`].
    pub heading: f64,
    /// Yaw rate, rad/s (positive turning to starboard), with [`heading_flags::YAW_RATE`].
    pub yaw_rate: f64,
    /// Bit set of [`heading_flags`]; at least one.
    pub flags: u32,
    pub _reserved: u32,
}

impl HeadingSample {
    pub fn validate(&self) -> Result<(), ValidationError> {
        check_measurement_time(&self.header, self.measured_at_s)?;
        check("heading", self.heading, -MAX_HEADING_RAD, MAX_HEADING_RAD)?;
        let r = MAX_YAW_RATE_RAD_S;
        check("yaw_rate", self.yaw_rate, -r, r)?;
        check_flags("flags", self.flags, heading_flags::ALL)?;
        if self.flags == 0 {
            return Err(ValidationError::UnknownFlags {
                field: "flags (none set)",
                flags: 0,
            });
        }
        Ok(())
    }
}

/// Speed through the water of a log (paddle wheel, Doppler), m/s, along the bow.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.SpeedLogSample.v7")]
pub struct SpeedLogSample {
    pub header: Header,
    pub measured_at_s: f64,
    pub speed_through_water: f64,
}

impl SpeedLogSample {
    pub fn validate(&self) -> Result<(), ValidationError> {
        check_measurement_time(&self.header, self.measured_at_s)?;
        let s = MAX_SPEED_M_S;
        check("speed_through_water", self.speed_through_water, -s, s)
    }
}

fn check_measurement_time(header: &Header, measured_at_s: f64) -> Result<(), ValidationError> {
    check(
        "mission_time_s",
        header.mission_time_s,
        0.0,
        MAX_MISSION_TIME_S,
    )?;
    let latest = header.mission_time_s + MAX_MEASUREMENT_LEAD_S;
    check("measured_at_s", measured_at_s, -MAX_MISSION_TIME_S, latest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    // Pinned like the other layouts: a change must bump SAMPLE_LAYOUT_VERSION.
    #[test]
    fn layouts_are_pinned() {
        assert_eq!((size_of::<GnssSample>(), align_of::<GnssSample>()), (80, 8));
        assert_eq!(offset_of!(GnssSample, measured_at_s), 16);
        assert_eq!(offset_of!(GnssSample, hdop), 56);
        assert_eq!(offset_of!(GnssSample, fix_quality), 64);
        assert_eq!(offset_of!(GnssSample, flags), 72);
        assert_eq!(size_of::<HeadingSample>(), 48);
        assert_eq!(offset_of!(HeadingSample, flags), 40);
        assert_eq!(size_of::<SpeedLogSample>(), 32);
    }

    fn fix() -> GnssSample {
        GnssSample {
            header: Header::new(1, 10.0),
            measured_at_s: 9.95,
            north: 3.0,
            east: -2.0,
            fix_quality: 4,
            satellites: 12,
            ..Default::default()
        }
    }

    #[test]
    fn a_good_fix_passes_and_each_bad_field_is_named() {
        assert_eq!(fix().validate(), Ok(()));
        type Spoil = fn(&mut GnssSample);
        let cases: [(&str, Spoil); 6] = [
            ("north", |f| f.north = f64::NAN),
            ("east", |f| f.east = f64::INFINITY),
            ("measured_at_s", |f| f.measured_at_s = 11.0),
            ("fix_quality", |f| f.fix_quality = 9),
            ("hdop", |f| f.hdop = -1.0),
            ("flags", |f| f.flags = 1 << 7),
        ];
        for (field, spoil) in cases {
            let mut f = fix();
            spoil(&mut f);
            let e = f.validate().expect_err(field);
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn a_heading_sample_must_say_what_it_holds() {
        let mut h = HeadingSample {
            header: Header::new(0, 1.0),
            measured_at_s: 1.0,
            heading: 0.5,
            flags: heading_flags::HEADING,
            ..Default::default()
        };
        assert_eq!(h.validate(), Ok(()));
        h.flags = 0;
        assert!(h.validate().is_err());
        h.flags = heading_flags::YAW_RATE;
        h.yaw_rate = 11.0;
        assert!(h.validate().is_err());
    }
}
