//! The plant's safety watchdog. It owns the actuators: a command is applied only if it
//! is valid, newer than the newest one applied, and answers a state the plant has
//! published. When no valid command newer than `timeout` (mission time) has arrived, the
//! actuators go to failsafe: rudder to zero, shaft speed ramped to zero. Fresh valid
//! commands end the failsafe. A stop ordered from the shore (docs/shore.md) holds the
//! same failsafe, whatever the controller commands, until the shore resumes.

use services::sequence::SequenceMonitor;
use services::{ActuatorCommand, PlantStatus, ValidationError};

use vessel_model::ActuatorInput;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogConfig {
    /// Longest silence of the command stream before failsafe, s of mission time.
    pub timeout: f64,
    /// Rate at which failsafe brings the shaft speed to zero, rad/s per s.
    pub shaft_ramp_rate: f64,
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    Invalid(ValidationError),
    /// Not newer than the newest command already applied.
    Stale,
    /// Answers a state the plant has not published.
    Future,
}

impl WatchdogConfig {
    /// The mission's watchdog timeout and failsafe ramp.
    pub fn of(mission: &runtime::MissionConfig) -> Self {
        Self {
            timeout: mission.watchdog_timeout(),
            shaft_ramp_rate: mission.plant.failsafe_shaft_ramp,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Watchdog {
    config: WatchdogConfig,
    /// Accepted, not yet applied.
    pending: Option<ActuatorCommand>,
    /// Newest command applied.
    applied: Option<ActuatorCommand>,
    failsafe: bool,
    failsafe_shaft: f64,
    shore_stop: bool,
    monitor: SequenceMonitor,
    pub commands_applied: u64,
    pub rejected_invalid: u64,
    pub rejected_stale: u64,
    pub rejected_future: u64,
    pub failsafe_entries: u64,
}

impl Watchdog {
    pub fn new(config: WatchdogConfig) -> Self {
        Self {
            config,
            pending: None,
            applied: None,
            failsafe: true,
            failsafe_shaft: 0.0,
            shore_stop: false,
            monitor: SequenceMonitor::default(),
            commands_applied: 0,
            rejected_invalid: 0,
            rejected_stale: 0,
            rejected_future: 0,
            failsafe_entries: 0,
        }
    }

    pub fn in_failsafe(&self) -> bool {
        self.failsafe
    }

    /// The shore's stop is in force.
    pub fn shore_stopped(&self) -> bool {
        self.shore_stop
    }

    /// An order from the shore: stop and resume are the watchdog's; hold and return are
    /// the reference's, and leave the actuators to the controller.
    pub fn shore_order(&mut self, order: services::ShoreOrder) {
        use services::ShoreOrder;
        match order {
            ShoreOrder::Stop => self.shore_stop = true,
            ShoreOrder::Resume => self.shore_stop = false,
            ShoreOrder::Hold | ShoreOrder::ReturnToStart => {}
        }
    }

    /// Mission time of the newest command accepted (applied or about to be).
    pub fn last_command_time(&self) -> Option<f64> {
        self.pending
            .or(self.applied)
            .map(|c| c.header.mission_time_s)
    }

    /// Offers a received command; `newest_state` is the sequence of the newest state the
    /// plant has published.
    pub fn offer(&mut self, command: &ActuatorCommand, newest_state: u64) -> Result<(), Rejection> {
        self.monitor.observe(command.header.sequence);
        if let Err(e) = command.validate() {
            self.rejected_invalid += 1;
            return Err(Rejection::Invalid(e));
        }
        let newest = self
            .pending
            .or(self.applied)
            .map(|c| c.header.mission_time_s);
        if matches!(newest, Some(t) if command.header.mission_time_s <= t) {
            self.rejected_stale += 1;
            return Err(Rejection::Stale);
        }
        if command.state_sequence > newest_state {
            self.rejected_future += 1;
            return Err(Rejection::Future);
        }
        self.pending = Some(*command);
        Ok(())
    }

    /// The actuator input for the tick at mission time `now` lasting `dt`: the newest
    /// accepted command, or failsafe when the stream has been silent beyond the timeout.
    pub fn actuate(&mut self, now: f64, dt: f64) -> ActuatorInput {
        if let Some(command) = self.pending.take() {
            self.applied = Some(command);
            self.commands_applied += 1;
        }
        // A nanosecond of slack: tick times are sums of periods and not exact in binary.
        let fresh = !self.shore_stop
            && matches!(self.applied, Some(c) if now - c.header.mission_time_s <= self.config.timeout + 1e-9);
        match (fresh, self.applied) {
            (true, Some(command)) => {
                self.failsafe = false;
                self.failsafe_shaft = command.shaft_speed;
                ActuatorInput {
                    shaft_speed: command.shaft_speed,
                    rudder_angle: command.rudder_angle,
                }
            }
            _ => {
                if !self.failsafe {
                    self.failsafe = true;
                    self.failsafe_entries += 1;
                }
                let step = self.config.shaft_ramp_rate * dt;
                self.failsafe_shaft -= self.failsafe_shaft.clamp(-step, step);
                ActuatorInput {
                    shaft_speed: self.failsafe_shaft,
                    rudder_angle: 0.0,
                }
            }
        }
    }

    pub fn status(&self, header: services::Header, flags: u32) -> PlantStatus {
        PlantStatus {
            header,
            commands_applied: self.commands_applied,
            rejected_invalid: self.rejected_invalid,
            rejected_stale: self.rejected_stale,
            rejected_future: self.rejected_future,
            failsafe_entries: self.failsafe_entries,
            sequence_gaps: self.monitor.gaps,
            duplicates: self.monitor.duplicates,
            publisher_restarts: self.monitor.restarts,
            flags,
            ..PlantStatus::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use services::{ControllerMode, Header};

    fn command(seq: u64, t: f64, state: u64, shaft: f64, rudder: f64) -> ActuatorCommand {
        ActuatorCommand {
            header: Header::new(seq, t),
            state_sequence: state,
            shaft_speed: shaft,
            rudder_angle: rudder,
            mode: ControllerMode::Tracking as u32,
            _reserved: 0,
        }
    }

    fn watchdog() -> Watchdog {
        Watchdog::new(WatchdogConfig {
            timeout: 0.03,
            shaft_ramp_rate: 4.0,
        })
    }

    #[test]
    fn applies_fresh_commands_and_fails_safe_after_the_timeout() {
        let mut w = watchdog();
        assert!(w.in_failsafe(), "no command yet: failsafe");
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), 10).unwrap();
        let input = w.actuate(1.00, 0.01);
        assert_eq!((input.shaft_speed, input.rudder_angle), (8.0, 0.1));
        assert!(!w.in_failsafe());
        // Silence: still the last command up to the timeout, then failsafe.
        assert_eq!(w.actuate(1.03, 0.01).shaft_speed, 8.0);
        let input = w.actuate(1.04, 0.01);
        assert!(w.in_failsafe());
        assert_eq!(input.rudder_angle, 0.0);
        assert!(
            (input.shaft_speed - 7.96).abs() < 1e-12,
            "ramped down by 4 rad/s^2"
        );
        let mut t = 1.05;
        while t < 5.0 {
            let i = w.actuate(t, 0.01);
            assert!(i.shaft_speed >= 0.0 && i.rudder_angle == 0.0);
            t += 0.01;
        }
        assert_eq!(w.actuate(5.0, 0.01).shaft_speed, 0.0);
        assert_eq!(w.failsafe_entries, 1);
        // A fresh command ends the failsafe.
        w.offer(&command(1, 5.0, 400, 6.0, -0.05), 400).unwrap();
        assert_eq!(w.actuate(5.0, 0.01).shaft_speed, 6.0);
        assert!(!w.in_failsafe());
    }

    #[test]
    fn a_shore_stop_holds_failsafe_over_fresh_commands_until_resumed() {
        use services::ShoreOrder;
        let mut w = watchdog();
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), 10).unwrap();
        assert_eq!(w.actuate(1.00, 0.01).shaft_speed, 8.0);
        w.shore_order(ShoreOrder::Stop);
        w.offer(&command(1, 1.01, 11, 8.0, 0.1), 11).unwrap();
        let input = w.actuate(1.01, 0.01);
        assert!(w.in_failsafe() && w.shore_stopped());
        assert_eq!(input.rudder_angle, 0.0);
        assert!(input.shaft_speed < 8.0, "ramping down");
        w.shore_order(ShoreOrder::Hold);
        assert!(w.shore_stopped(), "hold is the reference's, not a resume");
        w.shore_order(ShoreOrder::Resume);
        w.offer(&command(2, 1.02, 12, 7.0, 0.05), 12).unwrap();
        assert_eq!(w.actuate(1.02, 0.01).shaft_speed, 7.0);
        assert!(!w.in_failsafe());
    }

    #[test]
    fn rejects_invalid_stale_and_future_commands() {
        let mut w = watchdog();
        w.offer(&command(0, 1.0, 10, 8.0, 0.1), 10).unwrap();
        w.actuate(1.0, 0.01);
        assert!(matches!(
            w.offer(&command(1, f64::NAN, 10, 8.0, 0.1), 10),
            Err(Rejection::Invalid(_))
        ));
        assert!(matches!(
            w.offer(&command(1, 1.1, 10, 99.0, 0.1), 10),
            Err(Rejection::Invalid(_))
        ));
        assert_eq!(
            w.offer(&command(1, 0.9, 10, 8.0, 0.1), 10),
            Err(Rejection::Stale)
        );
        assert_eq!(
            w.offer(&command(1, 1.0, 10, 8.0, 0.1), 10),
            Err(Rejection::Stale)
        );
        assert_eq!(
            w.offer(&command(1, 1.1, 11, 8.0, 0.1), 10),
            Err(Rejection::Future)
        );
        assert_eq!(
            (w.rejected_invalid, w.rejected_stale, w.rejected_future),
            (2, 2, 1)
        );
        // None of them reached the actuators.
        let input = w.actuate(1.01, 0.01);
        assert_eq!((input.shaft_speed, input.rudder_angle), (8.0, 0.1));
    }
}
