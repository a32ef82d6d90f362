//! The observer as a stage of the vessel's I/O process (docs/observer.md O6): sensor
//! samples of the contract in, the [`VesselState`] the controller reads out. The
//! simulated plant runs it on its simulated sensors, the bridge on NMEA and MAVLink;
//! both hand it the same samples, so the controller cannot tell the two apart.

use observer::{Observer, ObserverModel, ObserverTuning};
use services::sensor_samples::heading_flags;
use services::{state_flags, GnssSample, Header, HeadingSample, ValidationError, VesselState};
use vessel_model::sensors::{GnssFix, HeadingReading, Readings, SensorProfile};

/// Why a sensor sample did not reach the observer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SampleRefused {
    #[error("invalid sample: {0}")]
    Invalid(ValidationError),
    #[error("a fix without a position solution (quality {0})")]
    NoPosition(u32),
}

// By hand, not `#[from]`: the message already holds the cause, and as a source it would
// be printed twice in an error chain.
impl From<ValidationError> for SampleRefused {
    fn from(e: ValidationError) -> Self {
        Self::Invalid(e)
    }
}

/// Counts of what the stage was offered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StageCounts {
    pub fixes: u64,
    pub headings: u64,
    pub refused: u64,
}

/// The observer behind the contract's sensor samples.
#[derive(Debug, Clone)]
pub struct Estimation {
    model: ObserverModel,
    tuning: ObserverTuning,
    profile: SensorProfile,
    /// None until it has a position and a heading to start from (a blind start).
    observer: Option<Observer>,
    pending: Readings,
    first_position: Option<[f64; 2]>,
    first_heading: Option<f64>,
    pub counts: StageCounts,
}

impl Estimation {
    /// `start` (x, y, psi, u, v, r) where the boat is known to be at `time` (the
    /// simulator's start pose); `None` to start from the first fix and heading.
    pub fn new(
        model: ObserverModel,
        profile: SensorProfile,
        start: Option<([f64; 6], f64)>,
    ) -> Self {
        let tuning = ObserverTuning::default();
        let observer =
            start.map(|(s, time)| Observer::new(model, tuning, profile.clone(), s, time));
        Self {
            model,
            tuning,
            profile,
            observer,
            pending: Readings::default(),
            first_position: None,
            first_heading: None,
            counts: StageCounts::default(),
        }
    }

    /// Starts again at `start` (x, y, psi, u, v, r) at `time`: a resumed simulator.
    pub fn restart_at(&mut self, start: [f64; 6], time: f64) {
        let (model, tuning) = (self.model, self.tuning);
        self.observer = Some(Observer::new(
            model,
            tuning,
            self.profile.clone(),
            start,
            time,
        ));
        self.pending = Readings::default();
    }

    /// A fix, checked; fused at the next [`Self::estimate`].
    pub fn offer_gnss(&mut self, fix: &GnssSample) -> Result<(), SampleRefused> {
        let checked = fix.validate().map_err(SampleRefused::from).and_then(|()| {
            if fix.has_position() {
                Ok(())
            } else {
                Err(SampleRefused::NoPosition(fix.fix_quality))
            }
        });
        if let Err(e) = checked {
            self.counts.refused += 1;
            return Err(e);
        }
        self.counts.fixes += 1;
        self.first_position.get_or_insert([fix.north, fix.east]);
        self.pending.gnss.push(GnssFix {
            time: fix.measured_at_s,
            position: [fix.north, fix.east],
        });
        Ok(())
    }

    /// A heading and/or yaw rate, checked; fused at the next [`Self::estimate`].
    pub fn offer_heading(&mut self, h: &HeadingSample) -> Result<(), SampleRefused> {
        if let Err(e) = h.validate() {
            self.counts.refused += 1;
            return Err(e.into());
        }
        self.counts.headings += 1;
        let psi = (h.flags & heading_flags::HEADING != 0).then_some(h.heading);
        if let Some(psi) = psi {
            self.first_heading.get_or_insert(psi);
        }
        self.pending.heading.push(HeadingReading {
            time: h.measured_at_s,
            psi,
            r: (h.flags & heading_flags::YAW_RATE != 0).then_some(h.yaw_rate),
        });
        Ok(())
    }

    /// The estimate at `header`'s time on the actuators as they are; `None` while a
    /// blind start still waits for its first fix and heading.
    pub fn estimate(
        &mut self,
        header: Header,
        shaft_speed: f64,
        rudder_angle: f64,
        flags: u32,
    ) -> Option<VesselState> {
        let t = header.mission_time_s;
        if self.observer.is_none() {
            let ([x, y], psi) = (self.first_position?, self.first_heading?);
            let start = [x, y, psi, 0.0, 0.0, 0.0];
            let (model, tuning) = (self.model, self.tuning);
            self.observer = Some(Observer::new(model, tuning, self.profile.clone(), start, t));
            // What it started from is not fused again: that would count it twice.
            self.pending.gnss.clear();
            self.pending.heading.clear();
        }
        let observer = self.observer.as_mut()?;
        let e = observer.step(t, &self.pending, shaft_speed, rudder_angle);
        self.pending.gnss.clear();
        self.pending.heading.clear();
        let dead_reckoning = if e.dead_reckoning {
            state_flags::DEAD_RECKONING
        } else {
            0
        };
        Some(VesselState {
            header,
            x: e.x,
            y: e.y,
            psi: e.psi,
            u: e.u,
            v: e.v,
            r: e.r,
            shaft_speed,
            rudder_angle,
            position_sigma: e.position_sigma,
            heading_sigma: e.heading_sigma,
            speed_sigma: e.speed_sigma,
            flags: flags | dead_reckoning,
            _reserved: 0,
        })
    }
}

/// A simulated fix as the contract's sample, arriving at `header`'s time.
pub fn gnss_sample(fix: &GnssFix, header: Header) -> GnssSample {
    GnssSample {
        header,
        measured_at_s: fix.time,
        north: fix.position[0],
        east: fix.position[1],
        fix_quality: 4,
        satellites: 12,
        ..Default::default()
    }
}

/// A simulated compass and gyro reading as the contract's sample.
pub fn heading_sample(h: &HeadingReading, header: Header) -> HeadingSample {
    let mut flags = 0;
    if h.psi.is_some() {
        flags |= heading_flags::HEADING;
    }
    if h.r.is_some() {
        flags |= heading_flags::YAW_RATE;
    }
    HeadingSample {
        header,
        measured_at_s: h.time,
        heading: h.psi.unwrap_or(0.0),
        yaw_rate: h.r.unwrap_or(0.0),
        flags,
        _reserved: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vessel_model::sensors::SensorSet;
    use vessel_model::VesselParams;

    fn model() -> ObserverModel {
        let p = VesselParams::default();
        ObserverModel {
            rigid_body: p.rigid_body,
            damping: p.damping,
            propeller_rudder: p.propeller_rudder,
        }
    }

    fn fix(t: f64, north: f64) -> GnssSample {
        gnss_sample(
            &GnssFix {
                time: t,
                position: [north, 2.0],
            },
            Header::new(0, t),
        )
    }

    fn heading(t: f64, psi: f64) -> HeadingSample {
        let h = HeadingReading {
            time: t,
            psi: Some(psi),
            r: None,
        };
        heading_sample(&h, Header::new(0, t))
    }

    #[test]
    fn a_blind_start_waits_for_a_fix_and_a_heading_then_starts_there() {
        let profile = SensorSet::Rtk.profile().unwrap();
        let mut stage = Estimation::new(model(), profile, None);
        assert!(stage.estimate(Header::new(0, 0.0), 0.0, 0.0, 0).is_none());
        stage.offer_gnss(&fix(0.1, 5.0)).unwrap();
        assert!(stage.estimate(Header::new(1, 0.1), 0.0, 0.0, 0).is_none());
        stage.offer_heading(&heading(0.2, 1.0)).unwrap();
        let s = stage.estimate(Header::new(2, 0.2), 0.0, 0.0, 0).unwrap();
        assert!(
            (s.x - 5.0).abs() < 1e-9 && (s.y - 2.0).abs() < 1e-9,
            "{s:?}"
        );
        assert!((s.psi - 1.0).abs() < 1e-9);
        assert_eq!(s.validate(), Ok(()));
        // Started on one 2 cm fix: the position is as uncertain as that fix.
        assert!(
            (s.position_sigma - 0.02).abs() < 0.005,
            "{}",
            s.position_sigma
        );
    }

    #[test]
    fn bad_samples_never_reach_the_observer() {
        let profile = SensorSet::Rtk.profile().unwrap();
        let start = ([0.0; 6], 0.0);
        let mut stage = Estimation::new(model(), profile, Some(start));
        let mut nan = fix(0.1, f64::NAN);
        assert!(matches!(
            stage.offer_gnss(&nan),
            Err(SampleRefused::Invalid(_))
        ));
        nan = fix(0.1, 1.0);
        nan.fix_quality = 0;
        assert!(matches!(
            stage.offer_gnss(&nan),
            Err(SampleRefused::NoPosition(0))
        ));
        assert!(stage.offer_heading(&heading(0.1, f64::INFINITY)).is_err());
        assert_eq!(stage.counts.refused, 3);
        let s = stage.estimate(Header::new(1, 0.1), 0.0, 0.0, 0).unwrap();
        assert_eq!((s.x, s.y, s.psi), (0.0, 0.0, 0.0));
    }
}
