//! The bridge as a node: sensor readings and commands offered, one step per tick. No
//! sockets here (they are the ports'), so the node is tested alone.

use boat_io::SensorReading;
use plant_proc::watchdog::{Rejection, Watchdog, WatchdogConfig};
use runtime::driver::{Node, Tick};
use runtime::estimation::{Estimation, SampleRefused};
use runtime::mission_bridge::ServoMap;
use services::{
    state_flags, ActuatorCommand, GnssSample, Header, HeadingSample, PlantStatus, VesselState,
};
use vessel_model::actuator::{
    actuator_acceleration, enforce_limits, saturate_command, ActuatorState,
};
use vessel_model::params::ActuatorDynamics;
use vessel_model::ActuatorInput;

/// The autopilot board's heartbeat, watched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardWatch {
    /// None: no board on this boat.
    pub timeout_s: Option<f64>,
    pub last_heartbeat: Option<f64>,
    pub lost: bool,
    /// Times the board was lost.
    pub losses: u64,
}

impl BoardWatch {
    /// Whether the board is silent at `t` (a board never heard counts from the start).
    fn silent(&self, t: f64) -> bool {
        match self.timeout_s {
            None => false,
            Some(timeout) => t - self.last_heartbeat.unwrap_or(0.0) > timeout,
        }
    }
}

/// The actuators as they follow what is applied: (15)/(16) on the commands, since a
/// board reports no shaft speed; the observer predicts with these.
#[derive(Debug, Clone, Copy)]
struct ActuatorEstimate {
    shaft: (ActuatorDynamics, ActuatorState),
    rudder: (ActuatorDynamics, ActuatorState),
}

/// Integration step of the actuator estimate, s.
const ACTUATOR_STEP: f64 = 1e-3;

fn follow(dynamics: &ActuatorDynamics, state: &mut ActuatorState, command: f64, dt: f64) {
    let n = (dt / ACTUATOR_STEP).ceil().clamp(1.0, 10_000.0) as usize;
    let h = dt / n as f64;
    let command = saturate_command(dynamics, command);
    for _ in 0..n {
        state.rate += actuator_acceleration(dynamics, *state, command) * h;
        state.position += state.rate * h;
        enforce_limits(dynamics, state);
    }
}

/// What one step gives the ports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BridgeOutput {
    /// The estimate; none until the observer has a fix and a heading.
    pub state: Option<VesselState>,
    /// The readings fused in this step, for the recording.
    pub gnss: Vec<GnssSample>,
    pub heading: Vec<HeadingSample>,
    /// (channel, PWM) of the rudder and the throttle.
    pub outputs: [(u8, u16); 2],
}

pub struct BridgeNode {
    estimation: Estimation,
    pub watchdog: Watchdog,
    actuators: ActuatorEstimate,
    pub board: BoardWatch,
    rudder: ServoMap,
    throttle: ServoMap,
    gnss: Vec<GnssSample>,
    heading: Vec<HeadingSample>,
    published: (u64, u64),
    last_emitted: Option<(u64, f64)>,
    /// Readings the observer refused (invalid, or a fix without a position).
    pub refused: u64,
}

impl BridgeNode {
    pub fn new(
        estimation: Estimation,
        watchdog: WatchdogConfig,
        actuators: (ActuatorDynamics, ActuatorDynamics),
        maps: (ServoMap, ServoMap),
        board_timeout_s: Option<f64>,
    ) -> Self {
        Self {
            estimation,
            watchdog: Watchdog::new(watchdog),
            actuators: ActuatorEstimate {
                shaft: (actuators.0, ActuatorState::default()),
                rudder: (actuators.1, ActuatorState::default()),
            },
            board: BoardWatch {
                timeout_s: board_timeout_s,
                last_heartbeat: None,
                lost: false,
                losses: 0,
            },
            rudder: maps.0,
            throttle: maps.1,
            gnss: Vec::new(),
            heading: Vec::new(),
            published: (0, 0),
            last_emitted: None,
            refused: 0,
        }
    }

    /// A reading off a sensor link, to the observer (checked there) and the recording.
    pub fn offer_reading(&mut self, reading: SensorReading) -> Result<(), SampleRefused> {
        let refused = match reading {
            SensorReading::Gnss(mut fix) => {
                fix.header.sequence = self.published.0;
                let r = self.estimation.offer_gnss(&fix);
                if r.is_ok() {
                    self.published.0 += 1;
                    self.gnss.push(fix);
                }
                r
            }
            SensorReading::Heading(mut h) => {
                h.header.sequence = self.published.1;
                let r = self.estimation.offer_heading(&h);
                if r.is_ok() {
                    self.published.1 += 1;
                    self.heading.push(h);
                }
                r
            }
        };
        if refused.is_err() {
            self.refused += 1;
        }
        refused
    }

    pub fn offer_command(&mut self, command: &ActuatorCommand) -> Result<(), Rejection> {
        self.watchdog.offer(command, self.last_emitted)
    }

    pub fn board_heartbeat(&mut self, t: f64) {
        self.board.last_heartbeat = Some(t);
    }

    pub fn flags(&self) -> u32 {
        let mut flags = 0;
        if self.watchdog.in_failsafe() || self.board.lost {
            flags |= state_flags::FAILSAFE;
        }
        if self.watchdog.shore_stopped() {
            flags |= state_flags::SHORE_STOP;
        }
        flags
    }

    pub fn status(&self, header: Header) -> PlantStatus {
        self.watchdog.status(header, self.flags())
    }

    /// What is applied at `t`: the watchdog's, and at rest while the board is lost (its
    /// outputs cannot be trusted to follow; the neutral PWM goes out so it is there
    /// the moment the link returns).
    fn applied(&mut self, t: f64, period: f64) -> ActuatorInput {
        let input = self.watchdog.actuate(t, period);
        let silent = self.board.silent(t);
        if silent && !self.board.lost {
            self.board.losses += 1;
            tracing::warn!(
                "autopilot board silent for over {:?} s: failsafe",
                self.board.timeout_s
            );
        } else if !silent && self.board.lost {
            tracing::info!("autopilot board heard again");
        }
        self.board.lost = silent;
        if silent {
            ActuatorInput::default()
        } else {
            input
        }
    }
}

impl Node for BridgeNode {
    type Output = BridgeOutput;
    const CLOCK: bool = true;

    /// Real sensors keep their own time: the bridge runs in realtime only.
    fn lockstep_due(&self) -> Option<u64> {
        None
    }

    fn step(&mut self, tick: &Tick) -> BridgeOutput {
        let input = self.applied(tick.t, tick.period);
        let dt = tick.since_last.unwrap_or(0.0);
        let a = &mut self.actuators;
        follow(&a.shaft.0, &mut a.shaft.1, input.shaft_speed, dt);
        follow(&a.rudder.0, &mut a.rudder.1, input.rudder_angle, dt);
        let (shaft, rudder) = (a.shaft.1.position, a.rudder.1.position);
        let header = Header::new(tick.sequence, tick.t);
        let state = self
            .estimation
            .estimate(header, shaft, rudder, self.flags());
        if state.is_some() {
            self.last_emitted = Some((tick.sequence, tick.t));
        }
        BridgeOutput {
            state,
            gnss: std::mem::take(&mut self.gnss),
            heading: std::mem::take(&mut self.heading),
            outputs: [
                (self.rudder.channel, self.rudder.pulse(input.rudder_angle)),
                (
                    self.throttle.channel,
                    self.throttle.pulse(input.shaft_speed),
                ),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::estimation::{gnss_sample, heading_sample};
    use services::ControllerMode;
    use vessel_model::sensors::{GnssFix, HeadingReading, SensorSet};
    use vessel_model::VesselParams;

    fn node(board_timeout_s: Option<f64>) -> BridgeNode {
        let p = VesselParams::default();
        let model = observer::ObserverModel {
            rigid_body: p.rigid_body,
            damping: p.damping,
            propeller_rudder: p.propeller_rudder,
        };
        let estimation = Estimation::new(model, SensorSet::Rtk.profile().unwrap(), None);
        let map = |channel, full_throw| ServoMap {
            channel,
            min_us: 1100,
            trim_us: 1500,
            max_us: 1900,
            reversed: false,
            full_throw,
        };
        let watchdog = WatchdogConfig {
            timeout: 0.1,
            shaft_ramp_rate: 1e3,
        };
        BridgeNode::new(
            estimation,
            watchdog,
            (p.shaft, p.rudder),
            (map(1, 0.5), map(3, 16.0)),
            board_timeout_s,
        )
    }

    fn tick(k: u64) -> Tick {
        Tick {
            k,
            t: k as f64 * 0.01,
            period: 0.01,
            since_last: (k > 0).then_some(0.01),
            sequence: k,
        }
    }

    fn sense(n: &mut BridgeNode, t: f64) {
        let fix = GnssFix {
            time: t,
            position: [1.0, 2.0],
        };
        let h = HeadingReading {
            time: t,
            psi: Some(0.3),
            r: Some(0.0),
        };
        n.offer_reading(SensorReading::Gnss(gnss_sample(&fix, Header::new(0, t))))
            .unwrap();
        n.offer_reading(SensorReading::Heading(heading_sample(
            &h,
            Header::new(0, t),
        )))
        .unwrap();
    }

    fn command(k: u64, t: f64) -> ActuatorCommand {
        ActuatorCommand {
            header: Header::new(k, t),
            state_sequence: k,
            shaft_speed: 8.0,
            rudder_angle: 0.25,
            mode: ControllerMode::Tracking as u32,
            _reserved: 0,
        }
    }

    #[test]
    fn no_state_before_a_fix_then_commands_go_out_as_pwm() {
        let mut n = node(None);
        assert_eq!(
            n.step(&tick(0)).state,
            None,
            "a blind start waits for a fix"
        );
        sense(&mut n, 0.01);
        let out = n.step(&tick(1));
        let s = out.state.expect("a state once a fix and a heading came");
        assert!((s.x - 1.0).abs() < 1e-9 && (s.psi - 0.3).abs() < 1e-9);
        assert_eq!((out.gnss.len(), out.heading.len()), (1, 1));
        n.offer_command(&command(1, 0.01)).unwrap();
        let out = n.step(&tick(2));
        assert_eq!(out.outputs, [(1, 1700), (3, 1700)]);
        assert_eq!(n.flags(), 0);
    }

    #[test]
    fn a_silent_board_is_a_failsafe_with_neutral_outputs_until_it_is_heard() {
        let mut n = node(Some(3.0));
        sense(&mut n, 0.0);
        n.board_heartbeat(0.0);
        let mut k = 0;
        while k * 10 < 3100 {
            let t = k as f64 * 0.01;
            if k > 0 {
                n.offer_command(&command(k - 1, t)).ok();
            }
            let out = n.step(&tick(k));
            if k > 0 && t < 3.0 {
                assert_eq!(out.outputs[0].1, 1700, "t {t}");
            }
            k += 1;
        }
        let out = n.step(&tick(k));
        assert_eq!(out.outputs, [(1, 1500), (3, 1500)], "neutral once silent");
        assert_eq!(n.flags() & state_flags::FAILSAFE, state_flags::FAILSAFE);
        assert_eq!(
            out.state.map(|s| s.flags & state_flags::FAILSAFE),
            Some(state_flags::FAILSAFE)
        );
        assert_eq!(n.board.losses, 1);
        n.board_heartbeat(k as f64 * 0.01);
        n.offer_command(&command(k, k as f64 * 0.01 + 0.001)).ok();
        let out = n.step(&tick(k + 1));
        assert_eq!(out.outputs[0].1, 1700, "back when heard");
    }
}
