//! Generated bad input, at least 1e4 per kind here and 1e5 in the documented run
//! (`VESSEL_BAD_INPUTS=100000`, README "Bad input"): every sample type, mission, path and
//! controller files, and command lines. The guarantees checked on every case: no panic,
//! every refusal counted under its reason, and nothing invalid goes on (no command
//! outside the contract applied to the actuators, no invalid estimate published, no
//! accepted file or command line that then fails to run or runs to non-finite numbers).

mod files;
mod samples;
mod tally;

use plant_proc::watchdog::{Watchdog, WatchdogConfig};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use samples::{corrupt, corruption, stream_item};
use services::{
    ActuatorCommand, ControllerMode, ControllerStatus, ControllerTelemetry, GnssSample, Header,
    HeadingSample, PlantStatus, ReferenceSample, ShoreCommand, SpeedLogSample, VesselState,
    RUDDER_ANGLE_LIMIT_RAD, SHAFT_SPEED_LIMIT_RAD_S,
};
use tally::{run, Tally};

const STREAM: std::ops::Range<usize> = 1..24;

fn within_actuator_limits(shaft: f64, rudder: f64) -> bool {
    shaft.is_finite()
        && rudder.is_finite()
        && shaft.abs() <= SHAFT_SPEED_LIMIT_RAD_S
        && rudder.abs() <= RUDDER_ANGLE_LIMIT_RAD
}

/// The contract's rules for a command, written out again here rather than trusting
/// `validate`: finite, inside the actuator limits, a known mode, a time stamp in range.
fn command_is_valid(c: &ActuatorCommand) -> bool {
    let t = c.header.mission_time_s;
    within_actuator_limits(c.shaft_speed, c.rudder_angle)
        && c.mode().is_some()
        && (0.0..=services::MAX_MISSION_TIME_S).contains(&t)
}

fn ensure(ok: bool, what: impl FnOnce() -> String) -> Result<(), TestCaseError> {
    if ok {
        Ok(())
    } else {
        Err(TestCaseError::fail(what()))
    }
}

/// Commands off the wire into the plant's watchdog, which alone drives the actuators:
/// only a valid command, newer than the last, answering a published state and stamped
/// no more than the timeout after it, is applied.
#[test]
fn actuator_commands() {
    let size = std::mem::size_of::<ActuatorCommand>();
    let tally = run(
        "ActuatorCommand -> plant watchdog",
        prop::collection::vec(stream_item(size), STREAM),
        |stream, tally| {
            let config = WatchdogConfig {
                timeout: 0.03,
                shaft_ramp_rate: 4.0,
            };
            let mut watchdog = Watchdog::new(config);
            let offered = stream.len() as u64;
            let (mut seq, mut t, mut newest_state) = (0u64, 0.0f64, 0u64);
            let mut last_applied: Option<f64> = None;
            let mut accepted: Option<ActuatorCommand> = None;
            for (k, (seq_step, time_step, spoil)) in stream.into_iter().enumerate() {
                let now = 0.01 * k as f64;
                newest_state += 1;
                seq = seq_step.apply(seq);
                t = time_step.apply(t, 0.01);
                let good = ActuatorCommand {
                    header: Header::new(seq, t),
                    state_sequence: newest_state,
                    shaft_speed: 8.0,
                    rudder_angle: 0.1,
                    mode: ControllerMode::Tracking as u32,
                    _reserved: 0,
                };
                let command = spoil.map_or(good, |c| corrupt(good, &c));
                match watchdog.offer(&command, Some((newest_state, now))) {
                    Ok(()) => {
                        tally.accept();
                        accepted = Some(command);
                    }
                    Err(why) => tally.refuse(format!("{why:?}")),
                }
                let input = watchdog.actuate(now, 0.01);
                ensure(
                    within_actuator_limits(input.shaft_speed, input.rudder_angle),
                    || format!("actuators driven outside their limits: {input:?}"),
                )?;
                if let Some(c) = accepted.take() {
                    ensure(command_is_valid(&c), || {
                        format!("invalid command applied: {c:?}")
                    })?;
                    ensure(c.state_sequence <= newest_state, || {
                        format!("a command for a state not yet published was applied: {c:?}")
                    })?;
                    let time = c.header.mission_time_s;
                    ensure(time <= now + config.timeout + 1e-9, || {
                        format!("a command stamped beyond the newest state ({now} s) plus the timeout was applied: {c:?}")
                    })?;
                    ensure(last_applied.is_none_or(|l| time > l), || {
                        format!("a command not newer than the last ({last_applied:?}) was applied: {c:?}")
                    })?;
                    last_applied = Some(time);
                }
            }
            let w = &watchdog;
            let counted = w.commands_applied
                + w.rejected_invalid
                + w.rejected_stale
                + w.rejected_future
                + w.superseded
                + u64::from(w.holds_pending());
            ensure(counted == offered, || {
                format!("the watchdog counted {counted} of {offered} commands")
            })
        },
    );
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

/// A good state: the boat under way at 0.1 m/s.
fn boat_at(header: Header) -> VesselState {
    VesselState {
        header,
        u: 0.1,
        ..Default::default()
    }
}

/// A good reference: due north at the paper's 0.13 m/s.
fn northward_reference_at(header: Header) -> ReferenceSample {
    let t = header.mission_time_s;
    ReferenceSample {
        header,
        x: 0.13 * t,
        x_dot: 0.13,
        ..Default::default()
    }
}

/// States and references into the controller: whatever arrives, its command is valid
/// and inside the actuator limits, and what it refused it counted.
#[test]
fn states_and_references() {
    use controller_proc::{ControllerNode, Guarded};
    use mnl_tlc::{ControllerConfig, MnlTlc};
    let (s_size, r_size) = (
        std::mem::size_of::<VesselState>(),
        std::mem::size_of::<ReferenceSample>(),
    );
    let tally = run(
        "VesselState, ReferenceSample -> controller",
        prop::collection::vec((stream_item(s_size), stream_item(r_size)), STREAM),
        |stream, tally| {
            let mut node =
                ControllerNode::new(MnlTlc::new(ControllerConfig::default()).unwrap(), 0.03);
            let (mut seq, mut ts, mut tr) = ([0u64; 2], 0.0f64, 0.0f64);
            for (k, ((ss, st, s_spoil), (rs, rt, r_spoil))) in stream.into_iter().enumerate() {
                let now = 0.01 * k as f64;
                (seq[0], seq[1]) = (ss.apply(seq[0]), rs.apply(seq[1]));
                (ts, tr) = (st.apply(ts, 0.01), rt.apply(tr, 0.01));
                let state = boat_at(Header::new(seq[0], ts));
                let reference = northward_reference_at(Header::new(seq[1], tr));
                let state = s_spoil.map_or(state, |c| corrupt(state, &c));
                let reference = r_spoil.map_or(reference, |c| corrupt(reference, &c));
                match node.offer_state(&state) {
                    Ok(()) => tally.accept(),
                    Err(e) => tally.refuse(format!("state: {e}")),
                }
                match node.offer_reference(&reference) {
                    Ok(()) => tally.accept(),
                    Err(e) => tally.refuse(format!("reference: {e}")),
                }
                let (state, reference) = (node.inputs.state, node.inputs.reference);
                let command =
                    match node.cycle_guarded(now, state.as_ref(), reference.as_ref(), 0.03, 0.01) {
                        Guarded::Tracking(o) => o.command,
                        Guarded::Degraded(c) => c,
                    };
                ensure(command_is_valid(&command), || {
                    format!("the controller commanded outside the contract: {command:?}")
                })?;
            }
            Ok(())
        },
    );
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

/// Fixes and headings into the observer stage: every estimate it publishes is a valid
/// state, whatever the sensors said.
#[test]
fn sensor_samples() {
    use runtime::estimation::Estimation;
    use vessel_model::sensors::SensorSet;
    let (g_size, h_size) = (
        std::mem::size_of::<GnssSample>(),
        std::mem::size_of::<HeadingSample>(),
    );
    let p = vessel_model::VesselParams::default();
    let model = observer::ObserverModel {
        rigid_body: p.rigid_body,
        damping: p.damping,
        propeller_rudder: p.propeller_rudder,
    };
    let profile = SensorSet::Rtk.profile().unwrap();
    let tally = run(
        "GnssSample, HeadingSample -> observer",
        prop::collection::vec((stream_item(g_size), stream_item(h_size)), STREAM),
        |stream, tally| {
            let mut stage = Estimation::new(model, profile.clone(), None);
            let (mut tg, mut th) = (0.0f64, 0.0f64);
            for (k, ((gs, gt, g_spoil), (hs, ht, h_spoil))) in stream.into_iter().enumerate() {
                let now = 0.1 * (k + 1) as f64;
                (tg, th) = (gt.apply(tg, 0.1), ht.apply(th, 0.1));
                let fix = GnssSample {
                    header: Header::new(gs.apply(k as u64), now),
                    measured_at_s: tg.min(now),
                    north: 1.0,
                    east: 2.0,
                    hdop: 0.8,
                    fix_quality: 4,
                    satellites: 12,
                    ..Default::default()
                };
                let heading = HeadingSample {
                    header: Header::new(hs.apply(k as u64), now),
                    measured_at_s: th.min(now),
                    heading: 0.3,
                    yaw_rate: 0.01,
                    flags: services::sensor_samples::heading_flags::ALL,
                    ..Default::default()
                };
                let fix = g_spoil.map_or(fix, |c| corrupt(fix, &c));
                let heading = h_spoil.map_or(heading, |c| corrupt(heading, &c));
                match stage.offer_gnss(&fix) {
                    Ok(()) => tally.accept(),
                    Err(e) => tally.refuse(format!("fix: {e}")),
                }
                match stage.offer_heading(&heading) {
                    Ok(()) => tally.accept(),
                    Err(e) => tally.refuse(format!("heading: {e}")),
                }
                if let Some(s) = stage.estimate(Header::new(k as u64, now), 8.0, 0.1, 0) {
                    ensure(s.validate().is_ok(), || {
                        format!("invalid estimate published: {s:?}")
                    })?;
                }
            }
            Ok(())
        },
    );
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

/// Every number of an accepted sample, read through its serde form, is finite (a NaN
/// there would be written as `null`).
fn all_finite<T: serde::Serialize>(sample: &T) -> bool {
    fn walk(v: &serde_json::Value) -> bool {
        match v {
            serde_json::Value::Null => false,
            serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
            serde_json::Value::Array(a) => a.iter().all(walk),
            serde_json::Value::Object(o) => o.values().all(walk),
            _ => true,
        }
    }
    serde_json::to_value(sample).is_ok_and(|v| walk(&v))
}

/// A sample type that is only checked where it is read (the recorder, the shore link,
/// the plant's shore orders): an accepted one holds only finite numbers.
fn checked_alone<T>(kind: &str, validate: fn(&T) -> Result<(), services::ValidationError>)
where
    T: Copy + Default + serde::Serialize + std::fmt::Debug,
{
    let tally = run(kind, corruption(std::mem::size_of::<T>()), |c, tally| {
        let sample = corrupt(T::default(), &c);
        match validate(&sample) {
            Ok(()) => {
                tally.accept();
                ensure(all_finite(&sample), || {
                    format!("accepted with a non-finite field: {sample:?}")
                })
            }
            Err(e) => {
                tally.refuse(e);
                Ok(())
            }
        }
    });
    assert!(tally.refused_total() > 0, "{tally:?}");
}

#[test]
fn status_telemetry_and_shore_samples() {
    checked_alone::<ControllerStatus>("ControllerStatus", ControllerStatus::validate);
    checked_alone::<PlantStatus>("PlantStatus", PlantStatus::validate);
    checked_alone::<ControllerTelemetry>("ControllerTelemetry", ControllerTelemetry::validate);
    checked_alone::<SpeedLogSample>("SpeedLogSample", SpeedLogSample::validate);
    checked_alone::<ShoreCommand>("ShoreCommand", ShoreCommand::validate);
}

/// An accepted mission must run: resolved into its parts, then a short stretch in the
/// in-process loop (the same nodes as the processes), every command within the limits
/// and every state finite. A part refusing the mission is a refusal, counted.
fn runs_safely(mission: runtime::MissionConfig, tally: &mut Tally) -> Result<(), TestCaseError> {
    let mut sim = match vessel::sim::SimConfig::from_mission(&mission) {
        Ok(sim) => sim,
        Err(e) => {
            tally.refuse(format!("resolving: {e}"));
            return Ok(());
        }
    };
    sim.duration = sim.duration.min(0.2);
    match vessel::sim::simulate(&sim, |_| {}) {
        Ok(rows) => {
            tally.accept();
            for r in &rows {
                ensure(
                    within_actuator_limits(r.shaft_speed_cmd, r.rudder_angle_cmd),
                    || {
                        format!(
                            "an accepted mission commanded outside the limits at {} s",
                            r.t
                        )
                    },
                )?;
                ensure(
                    [r.x, r.y, r.psi, r.u, r.v, r.r]
                        .iter()
                        .all(|v| v.is_finite()),
                    || format!("an accepted mission ran to a non-finite state at {} s", r.t),
                )?;
            }
            Ok(())
        }
        Err(e) => {
            tally.refuse(format!("running: {e}"));
            Ok(())
        }
    }
}

fn mission_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/missions")
}

#[test]
fn mission_files() {
    let bases = files::shipped("missions", &[runtime::mission::DEFAULT_MISSION]);
    let path = mission_dir().join("spoiled.toml");
    let tally = run("mission files", files::spoiled(), |spoiled, tally| {
        let text = files::spoil(&bases, &spoiled);
        match runtime::MissionConfig::parse(&text, &path) {
            Ok(mut mission) => {
                mission.base_dir = mission_dir();
                runs_safely(mission, tally)
            }
            Err(e) => {
                tally.refuse(mission_refusal(&e));
                Ok(())
            }
        }
    });
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

/// A mission refusal by its kind and field, without the file's path.
fn mission_refusal(e: &runtime::mission::MissionError) -> String {
    use runtime::mission::MissionError;
    match e {
        MissionError::Read { .. } => "unreadable".into(),
        MissionError::Parse { message, .. } => format!("parse: {message}"),
        MissionError::Invalid { field, .. } => format!("invalid `{field}`"),
    }
}

#[test]
fn path_files() {
    use trajectory::{Trajectory, TrajectoryConfig};
    let bases = files::shipped("paths", &[]);
    let tally = run("path files", files::spoiled(), |spoiled, tally| {
        let text = files::spoil(&bases, &spoiled);
        let config = match TrajectoryConfig::from_path_toml(&text) {
            Ok(config) => config,
            Err(e) => {
                tally.refuse(e);
                return Ok(());
            }
        };
        tally.accept();
        let trajectory = Trajectory::new(&config)
            .map_err(|e| TestCaseError::fail(format!("accepted, then refused: {e}")))?;
        for t in [0.0, 0.5, 10.0, 1e3, 1e5] {
            let p = trajectory.at(t);
            let numbers = [p.position, p.velocity, p.acceleration].concat();
            ensure(
                numbers
                    .iter()
                    .chain([p.course, p.curvature].iter())
                    .all(|v| v.is_finite()),
                || format!("an accepted path is not finite at {t} s: {p:?}\n{text}"),
            )?;
        }
        Ok(())
    });
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

#[test]
fn controller_files() {
    use controller_proc::{ControllerNode, Guarded};
    use mnl_tlc::{ControllerConfig, MnlTlc};
    let bases = files::shipped("controller", &[]);
    let tally = run("controller files", files::spoiled(), |spoiled, tally| {
        let text = files::spoil(&bases, &spoiled);
        let controller = match ControllerConfig::from_toml(&text).and_then(MnlTlc::new) {
            Ok(c) => c,
            Err(e) => {
                tally.refuse(e);
                return Ok(());
            }
        };
        let mut node = ControllerNode::new(controller, 0.03);
        for k in 0..50u64 {
            let t = 0.01 * k as f64;
            let state = boat_at(Header::new(k, t));
            let reference = northward_reference_at(Header::new(k, t));
            let command = match node.cycle_guarded(t, Some(&state), Some(&reference), 0.03, 0.01) {
                Guarded::Tracking(o) => o.command,
                Guarded::Degraded(c) => c,
            };
            ensure(command_is_valid(&command), || {
                format!("an accepted controller file commanded outside the contract: {command:?}\n{text}")
            })?;
        }
        // Numbers that pass every check one by one can still combine into a loop that
        // computes NaN (a damping of 1e19 with a bandwidth removed, say): the node holds
        // the safe command instead, which is this run's refusal.
        if node.invalid_outputs > 0 {
            tally.refuse("loaded, but its output was invalid: held degraded by the node");
        } else {
            tally.accept();
        }
        Ok(())
    });
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}

/// The command line every process of the set takes (`runtime::process::CommonArgs`).
#[derive(clap::Parser, Debug)]
struct ProcessLine {
    #[command(flatten)]
    common: runtime::process::CommonArgs,
}

fn argument() -> impl Strategy<Value = Vec<String>> {
    let flags = prop_oneof![
        Just("--mission"),
        Just("--namespace"),
        Just("--mode"),
        Just("--time-scale"),
        Just("--duration"),
        Just("--epoch-ns"),
        Just("--state-dir"),
        Just("--fifo"),
        Just("--cpus"),
        Just("--mlockall"),
        Just("--bogus"),
        Just("-x"),
    ];
    let missions: Vec<String> = [
        "paper-circle.toml",
        "circle-realtime.toml",
        "boat.toml",
        "absent.toml",
    ]
    .iter()
    .map(|m| mission_dir().join(m).display().to_string())
    .collect();
    let values = prop_oneof![
        3 => samples::nasty_f64().prop_map(|v| v.to_string()),
        1 => samples::nasty_u64().prop_map(|v| v.to_string()),
        1 => prop_oneof![Just("-5"), Just(""), Just("lockstep"), Just("realtime"), Just("0-1"),
            Just("1,0"), Just("3-1"), Just("0-99999999999"), Just("a b"), Just("ns/../x")]
            .prop_map(str::to_owned),
        1 => prop::sample::select(missions),
        1 => "[a-zA-Z0-9_-]{0,70}",
    ];
    (flags, prop::option::weighted(0.8, values))
        .prop_map(|(f, v)| std::iter::once(f.to_owned()).chain(v).collect())
}

#[test]
fn process_command_lines() {
    use clap::Parser;
    let tally = run(
        "process command lines",
        prop::collection::vec(argument(), 0..5),
        |arguments, tally| {
            let argv =
                std::iter::once("plant-proc".to_owned()).chain(arguments.into_iter().flatten());
            let line = match ProcessLine::try_parse_from(argv) {
                Ok(line) => line,
                Err(e) => {
                    tally.refuse(format!("clap: {}", e.kind()));
                    return Ok(());
                }
            };
            match line.common.mission() {
                Ok(mission) => runs_safely(mission, tally),
                Err(e) => {
                    tally.refuse(e.split(": ").last().unwrap_or(&e).to_owned());
                    Ok(())
                }
            }
        },
    );
    assert!(tally.accepted > 0 && tally.refused_total() > 0, "{tally:?}");
}
