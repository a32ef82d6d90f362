//! A short tune: deterministic, never worse than the best of its coarse grid (which holds
//! the default) on its own training set, and the overlay it writes gives back the controller it found.

use mnl_tlc::ControllerConfig;
use vessel::tune;

#[test]
fn a_short_tune_is_deterministic_improves_its_training_cost_and_writes_a_true_overlay() {
    let base = ControllerConfig::default();
    let training = tune::training(120.0);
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
