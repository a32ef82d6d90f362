//! The plant's safety watchdog. It owns the actuators: a command is applied only if it
//! is valid, newer than the newest one applied, answers a state the plant has
//! published, and is stamped no more than the timeout after that newest state. When no valid command newer than `timeout` (mission time) has arrived, the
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
    /// Stamped more than the timeout after the newest state the plant has published.
    /// Applied, it would count as fresh until its stamp plus the timeout: a corrupted
    /// stamp could hold the actuators on one command long after its sender died.
    Ahead,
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
    /// Accepted, then replaced by a newer command before a tick applied it.
    pub superseded: u64,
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
            superseded: 0,
            failsafe_entries: 0,
        }
    }

    pub fn in_failsafe(&self) -> bool {
        self.failsafe
    }

    /// A command accepted and waiting for the tick of its stamp.
    pub fn holds_pending(&self) -> bool {
        self.pending.is_some()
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

    /// Offers a received command; `newest_state` is the sequence and mission time of the
    /// newest state the plant has published (None before its first).
    pub fn offer(
        &mut self,
        command: &ActuatorCommand,
        newest_state: Option<(u64, f64)>,
    ) -> Result<(), Rejection> {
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
        let (newest_sequence, newest_time) = newest_state.unwrap_or((0, f64::INFINITY));
        if command.state_sequence > newest_sequence {
            self.rejected_future += 1;
            return Err(Rejection::Future);
        }
        // A nanosecond of slack, as in `actuate`.
        if command.header.mission_time_s > newest_time + self.config.timeout + 1e-9 {
            self.rejected_future += 1;
            return Err(Rejection::Ahead);
        }
        if self.pending.replace(*command).is_some() {
            self.superseded += 1;
        }
        Ok(())
    }

    /// The actuator input for the tick at mission time `now` lasting `dt`: the newest
    /// accepted command, or failsafe when the stream has been silent beyond the timeout.
    /// A command stamped after `now` did not exist at the tick's instant, so it waits
    /// for the first tick at or after its stamp: a plant computing a tick late (the
    /// machine held it) does what it would have done in time, failsafe included.
    pub fn actuate(&mut self, now: f64, dt: f64) -> ActuatorInput {
        // A nanosecond of slack: tick times are sums of periods and not exact in binary.
        if self
            .pending
            .is_some_and(|c| c.header.mission_time_s <= now + 1e-9)
        {
            self.applied = self.pending.take();
            self.commands_applied += 1;
        }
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
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), Some((10, 1.00)))
            .unwrap();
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
        w.offer(&command(1, 5.0, 400, 6.0, -0.05), Some((400, 5.0)))
            .unwrap();
        assert_eq!(w.actuate(5.0, 0.01).shaft_speed, 6.0);
        assert!(!w.in_failsafe());
    }

    #[test]
    fn a_shore_stop_holds_failsafe_over_fresh_commands_until_resumed() {
        use services::ShoreOrder;
        let mut w = watchdog();
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), Some((10, 1.00)))
            .unwrap();
        assert_eq!(w.actuate(1.00, 0.01).shaft_speed, 8.0);
        w.shore_order(ShoreOrder::Stop);
        w.offer(&command(1, 1.01, 11, 8.0, 0.1), Some((11, 1.01)))
            .unwrap();
        let input = w.actuate(1.01, 0.01);
        assert!(w.in_failsafe() && w.shore_stopped());
        assert_eq!(input.rudder_angle, 0.0);
        assert!(input.shaft_speed < 8.0, "ramping down");
        w.shore_order(ShoreOrder::Hold);
        assert!(w.shore_stopped(), "hold is the reference's, not a resume");
        w.shore_order(ShoreOrder::Resume);
        w.offer(&command(2, 1.02, 12, 7.0, 0.05), Some((12, 1.02)))
            .unwrap();
        assert_eq!(w.actuate(1.02, 0.01).shaft_speed, 7.0);
        assert!(!w.in_failsafe());
    }

    #[test]
    fn rejects_invalid_stale_and_future_commands() {
        let mut w = watchdog();
        w.offer(&command(0, 1.0, 10, 8.0, 0.1), Some((10, 1.0)))
            .unwrap();
        w.actuate(1.0, 0.01);
        assert!(matches!(
            w.offer(&command(1, f64::NAN, 10, 8.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Invalid(_))
        ));
        assert!(matches!(
            w.offer(&command(1, 1.1, 10, 99.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Invalid(_))
        ));
        assert_eq!(
            w.offer(&command(1, 0.9, 10, 8.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Stale)
        );
        assert_eq!(
            w.offer(&command(1, 1.0, 10, 8.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Stale)
        );
        assert_eq!(
            w.offer(&command(1, 1.1, 11, 8.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Future)
        );
        assert_eq!(
            w.offer(&command(1, 1.04, 10, 8.0, 0.1), Some((10, 1.0))),
            Err(Rejection::Ahead),
            "stamped beyond the newest state plus the 0.03 s timeout"
        );
        assert_eq!(
            (w.rejected_invalid, w.rejected_stale, w.rejected_future),
            (2, 2, 2)
        );
        // None of them reached the actuators.
        let input = w.actuate(1.01, 0.01);
        assert_eq!((input.shaft_speed, input.rudder_angle), (8.0, 0.1));
    }

    /// A corrupted stamp far ahead (1000 s) is refused, so the actuators fail safe at
    /// the timeout as if it never came; without the refusal it would count as fresh for
    /// 1000 s after its sender died. A command of a controller somewhat ahead of the
    /// plant's newest state, within the timeout, is applied at its time.
    #[test]
    fn a_command_stamped_far_ahead_cannot_hold_the_actuators() {
        let mut w = watchdog();
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), Some((10, 1.00)))
            .unwrap();
        w.actuate(1.00, 0.01);
        assert_eq!(
            w.offer(&command(1, 1001.0, 10, 12.0, 0.3), Some((10, 1.00))),
            Err(Rejection::Ahead)
        );
        assert_eq!(w.actuate(1.03, 0.01).shaft_speed, 8.0);
        w.actuate(1.04, 0.01);
        assert!(
            w.in_failsafe(),
            "the timeout runs from the last good command"
        );
        w.offer(&command(2, 1.07, 13, 6.0, -0.05), Some((13, 1.04)))
            .unwrap();
        let input = w.actuate(1.07, 0.01);
        assert_eq!((input.shaft_speed, input.rudder_angle), (6.0, -0.05));
    }

    /// A command stamped after the tick being computed waits for its time: the plant,
    /// held by the machine, computes its tick of 1.04 s (and on) after a restarted
    /// controller's first command of 1.06 s came, 60 ms after its predecessor's last.
    /// Applied at once, that command would have covered a silence it never covered.
    #[test]
    fn a_command_stamped_after_a_tick_waits_for_its_time() {
        let mut w = watchdog();
        w.offer(&command(0, 1.00, 10, 8.0, 0.1), Some((10, 1.00)))
            .unwrap();
        assert_eq!(w.actuate(1.00, 0.01).shaft_speed, 8.0);
        w.offer(&command(0, 1.06, 13, 6.0, -0.05), Some((13, 1.03)))
            .unwrap();
        for t in [1.04, 1.05] {
            let input = w.actuate(t, 0.01);
            assert!(w.in_failsafe(), "tick {t} s is past the 0.03 s timeout");
            assert_eq!(input.rudder_angle, 0.0);
        }
        assert_eq!(w.commands_applied, 1, "held until its stamp");
        let input = w.actuate(1.06, 0.01);
        assert_eq!((input.shaft_speed, input.rudder_angle), (6.0, -0.05));
        assert!(!w.in_failsafe());
        assert_eq!((w.commands_applied, w.failsafe_entries), (2, 1));
        // Two commands before a tick: the older is counted as superseded.
        w.offer(&command(1, 1.065, 14, 6.0, 0.0), Some((14, 1.06)))
            .unwrap();
        w.offer(&command(2, 1.068, 14, 5.0, 0.0), Some((14, 1.06)))
            .unwrap();
        assert_eq!(w.actuate(1.07, 0.01).shaft_speed, 5.0);
        assert_eq!((w.commands_applied, w.superseded), (3, 1));
    }
}
