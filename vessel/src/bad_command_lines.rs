//! Generated `vessel sim` command lines (`VESSEL_BAD_INPUTS` of them, 1e4 by default):
//! each either refused with a message, or resolved into a mission that runs, commands
//! within the actuator limits and states finite. The processes' own command line is
//! generated in `tests/bad_inputs`.

use clap::Parser;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use crate::{Cli, Command};

const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "0.05",
    "2000",
    "1e12",
    "1e300",
    "-5",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e-300",
    "4.9e-324",
    "99999999999999999999",
    "",
    "abc",
    "0x10",
];

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(NUMBERS).prop_map(str::to_owned),
        1 => any::<f64>().prop_map(|v| v.to_string()),
        1 => (-1e4..1e4f64).prop_map(|v| v.to_string()),
    ]
}

/// A value for a flag: a number, a comma list of numbers, or a word.
fn value() -> impl Strategy<Value = String> {
    let words = prop_oneof![
        Just("circle"),
        Just("sine"),
        Just("line"),
        Just("path"),
        Just("A"),
        Just("b"),
        Just("moderate"),
        Just("rough"),
        Just("rtk"),
        Just("nonexistent.toml"),
    ];
    prop_oneof![
        3 => number(),
        2 => prop::collection::vec(number(), 1..5).prop_map(|v| v.join(",")),
        1 => words.prop_map(str::to_owned),
    ]
}

fn argument() -> impl Strategy<Value = Vec<String>> {
    let flags = prop::sample::select(
        &[
            "--scenario",
            "--duration",
            "--iz-scale",
            "--damping",
            "--x-g",
            "--quadratic-rudder",
            "--current",
            "--sea-state",
            "--wind",
            "--waves",
            "--sensors",
            "--gnss-dropout",
            "--sea-seed",
            "--no-lateral-force",
            "--type2",
            "--open-loop",
            "--ramp",
            "--plant-step",
            "--trace-every",
            "--bogus",
        ][..],
    );
    (flags, prop::option::weighted(0.85, value()))
        .prop_map(|(f, v)| std::iter::once(f.to_owned()).chain(v).collect())
}

fn within_limits(shaft: f64, rudder: f64) -> bool {
    shaft.abs() <= services::SHAFT_SPEED_LIMIT_RAD_S
        && rudder.abs() <= services::RUDDER_ANGLE_LIMIT_RAD
}

/// Where a command line was refused, or None where it resolved and ran; Err a broken
/// guarantee.
fn judge(argv: Vec<String>) -> Result<Option<&'static str>, TestCaseError> {
    let Ok(cli) = Cli::try_parse_from(argv) else {
        return Ok(Some("by clap (a message naming the option)"));
    };
    let Command::Sim(args) = cli.command else {
        return Ok(Some("not a sim"));
    };
    let Ok(mission) = args.mission() else {
        return Ok(Some("as a mission (one line naming the limit)"));
    };
    let Ok(mut sim) = vessel::sim::SimConfig::from_mission(&mission) else {
        return Ok(Some("resolving its parts"));
    };
    if !(sim.duration.is_finite() && sim.duration <= services::MAX_MISSION_TIME_S) {
        return Err(TestCaseError::fail(format!(
            "accepted a duration of {} s",
            sim.duration
        )));
    }
    sim.duration = sim.duration.min(0.2);
    let Ok(rows) = vessel::sim::simulate(&sim, |_| {}) else {
        return Ok(Some("running"));
    };
    for r in &rows {
        let finite = [r.x, r.y, r.psi, r.u, r.v, r.r]
            .iter()
            .all(|v| v.is_finite());
        if !(finite && within_limits(r.shaft_speed_cmd, r.rudder_angle_cmd)) {
            return Err(TestCaseError::fail(format!(
                "an accepted command line ran badly at {} s",
                r.t
            )));
        }
    }
    Ok(None)
}

#[test]
fn generated_sim_command_lines_are_refused_or_run_safely() {
    let cases = std::env::var("VESSEL_BAD_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let counts = std::cell::RefCell::new(std::collections::BTreeMap::<&str, u64>::new());
    let strategy = prop::collection::vec(argument(), 0..5);
    let outcome = runner.run(&strategy, |arguments| {
        let argv = ["vessel", "sim"]
            .map(str::to_owned)
            .into_iter()
            .chain(arguments.into_iter().flatten());
        let outcome = judge(argv.collect())?.unwrap_or("accepted and run");
        *counts.borrow_mut().entry(outcome).or_default() += 1;
        Ok(())
    });
    let counts = counts.into_inner();
    let accepted = counts.get("accepted and run").copied().unwrap_or(0);
    let tried: u64 = counts.values().sum();
    println!(
        "vessel sim command lines: {tried} tried, {accepted} accepted and run, {} refused",
        tried - accepted
    );
    for (outcome, n) in &counts {
        println!("    {n:>8}  {outcome}");
    }
    if let Err(e) = outcome {
        panic!("{e}");
    }
    assert!(accepted > 0 && tried > accepted);
}
