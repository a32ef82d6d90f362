//! A short tune: deterministic, never worse than the best of its coarse grid (which holds
//! the default) on its own training set, and the overlay it writes gives back the controller it found.

use mnl_tlc::ControllerConfig;
use vessel::tune;

#[test]
fn a_short_tune_is_deterministic_improves_its_training_cost_and_writes_a_true_overlay() {
    let base = ControllerConfig::default();
    let training = tune::training(120.0, tune::default_start_ramp().unwrap());
    let run = || tune::tune(&base, &training, 4, &|_| {}).unwrap();
    let (a, b) = (run(), run());
    assert_eq!(a.factors, b.factors, "the search is deterministic");
    assert!(a.cost <= a.initial_cost, "{} > {}", a.cost, a.initial_cost);
    assert!(a.evaluations > tune::KNOBS.len());
    // The grid holds the default (1, 1); Nelder-Mead starts at its cheapest point and
    // keeps that point in its simplex, so nothing it returns costs more.
    assert_eq!(
        a.grid.len(),
        tune::LOOP_SCALES.len() * tune::LAG_SCALES.len()
    );
    let default = a.grid.iter().find(|g| (g.0, g.1) == (1.0, 1.0)).unwrap();
    assert!((default.2 - a.initial_cost).abs() < 1e-12);
    assert!(a.grid.iter().all(|g| g.2 >= a.start.2));
    assert!(a.cost <= a.start.2, "{} > {}", a.cost, a.start.2);
    let text = tune::overlay(&a.controller, "test");
    let parsed =
        runtime::resolve::controller_overlay(&text, std::path::Path::new("tuned.toml")).unwrap();
    assert_eq!(parsed, a.controller);
}

/// A scenario no gains can hold would teach the tuner nothing (docs/controller.md C20):
/// every training and held-out path is one the vessel can turn in its water, against the
/// mean wind and wave drift as well as the current.
#[test]
fn every_tuning_scenario_is_a_path_the_vessel_can_hold() {
    use runtime::feasibility::{check_path, Surroundings};
    use vessel_model::environment::Environment;
    let ramp = tune::default_start_ramp().unwrap();
    for s in tune::training(600.0, ramp)
        .iter()
        .chain(&tune::held_out(2000.0, ramp))
    {
        let trajectory = trajectory::Trajectory::new(&s.trajectory).unwrap();
        let environment = Environment::new(s.environment).unwrap();
        let surroundings = Surroundings::of(&environment);
        let stretches = check_path(&trajectory, s.duration, &s.vessel, &surroundings);
        assert!(stretches.is_empty(), "{}: {}", s.name, stretches[0]);
    }
}

/// The rudder's activity after the start is priced against the default's with a floor:
/// a rudder at rest in calm water (thousandths of a degree per second) costs as the
/// default's does, while one that answers waves pays for it.
#[test]
fn a_resting_rudder_costs_nothing_more_and_a_busy_one_does() {
    let reference = tune::Score {
        y_b_rms: 0.06,
        y_b_inf: 0.2,
        x_b_rms: 0.1,
        rudder_rate_rms_deg_s: 0.5,
        rudder_rate_rms_after_start_deg_s: 0.001,
        rudder_saturated_after_start_s: 0.0,
        failed: false,
    };
    let base = tune::price(&reference, &reference, 2000.0);
    assert!((base - 1.75).abs() < 1e-12, "{base}");
    let resting = tune::Score {
        rudder_rate_rms_after_start_deg_s: 0.002,
        ..reference
    };
    assert!(tune::price(&resting, &reference, 2000.0) - base < 0.01);
    let busy = tune::Score {
        rudder_rate_rms_after_start_deg_s: 0.5,
        ..reference
    };
    assert!(tune::price(&busy, &reference, 2000.0) - base > 2.0);
}

/// Tuned from a base overlay (`vessel tune --config`), the overlay written keeps the
/// base's other fields and replaces the searched ones: read back, it is the controller
/// the search found.
#[test]
fn an_overlay_tuned_from_a_base_keeps_the_base_and_gives_back_the_tuned_controller() {
    let base_text = "[wave_filter]\nenabled = true\nomega = 2.5\nzeta = 0.7\n\n[sideslip_feedback]\nlag_omega = 0.04\n";
    let path = std::path::Path::new("base.toml");
    let base = runtime::resolve::controller_overlay(base_text, path).unwrap();
    let mut factors = vec![1.3; tune::KNOBS.len()];
    factors[4] = 0.5; // the sideslip lag
    let tuned = tune::apply(&base, &factors);
    let text = tune::overlay_on(Some(base_text), &tuned, "test").unwrap();
    let parsed = runtime::resolve::controller_overlay(&text, path).unwrap();
    assert_eq!(parsed, tuned);
    assert!(parsed.wave_filter.enabled && parsed.wave_filter.omega == 2.5);
    assert_eq!(parsed.sideslip_feedback.lag_omega, 0.02);
    // Without a base, the overlay alone on Table I loses the filter: the base matters.
    let alone = tune::overlay_on(None, &tuned, "test").unwrap();
    let parsed = runtime::resolve::controller_overlay(&alone, path).unwrap();
    assert!(!parsed.wave_filter.enabled);
}

/// The tuner trains and judges on the start the vessel is given (docs/controller.md C14,
/// C22): the ramp the built-in mission resolves to, not the bare path's step start.
#[test]
fn every_tuning_scenario_flies_the_mission_s_default_start() {
    let mission = runtime::MissionConfig::builtin_default();
    let ramp = mission.trajectory_config().unwrap().ramp_duration;
    assert!(
        ramp > 1.0,
        "the default start is a ramp, not a step: {ramp} s"
    );
    let start = tune::default_start_ramp().unwrap();
    for s in tune::training(600.0, start)
        .iter()
        .chain(&tune::held_out(2000.0, start))
    {
        assert_eq!(s.trajectory.ramp_duration, ramp, "{}", s.name);
    }
}

/// The held-out report's verdict counts each target over the scenarios it is about: the
/// 3x on calm water only, the rudder everywhere, the 0.5 m in a current or a sea; a lost
/// boat holds none.
#[test]
fn the_verdict_counts_each_target_over_its_own_scenarios() {
    let ramp = tune::default_start_ramp().unwrap();
    let scenarios = tune::held_out(2000.0, ramp);
    let default = tune::Score {
        y_b_rms: 0.3,
        y_b_inf: 1.0,
        x_b_rms: 0.2,
        rudder_rate_rms_deg_s: 0.5,
        rudder_rate_rms_after_start_deg_s: 0.2,
        rudder_saturated_after_start_s: 0.0,
        failed: false,
    };
    // More than 3x better everywhere with the same rudder, except the last scenario (the sea): lost.
    let better = tune::Score {
        y_b_rms: 0.09,
        ..default
    };
    let mut scores: Vec<_> = scenarios.iter().map(|_| (default, better)).collect();
    let lost = tune::Score {
        failed: true,
        ..better
    };
    *scores.last_mut().unwrap() = (default, lost);
    let calm = scenarios
        .iter()
        .filter(|s| s.environment == Default::default())
        .count();
    assert_eq!(calm, 3, "three calm held-out scenarios");
    let lines = tune::verdict(&scenarios, &scores);
    assert_eq!(lines.len(), 3);
    assert!(lines[0].contains(": 3 of 3 ("), "{}", lines[0]);
    let n = scenarios.len();
    assert!(
        lines[1].contains(&format!(": {} of {n} (", n - 1)),
        "{}",
        lines[1]
    );
    assert!(
        lines[2].contains(&format!(": {} of {} (", n - 4, n - 3)),
        "{}",
        lines[2]
    );
    assert!(lines[2].ends_with("(no))"), "{}", lines[2]);
}
