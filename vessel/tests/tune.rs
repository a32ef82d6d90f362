//! A short tune: deterministic, never worse than where it started on its own training
//! set, and the overlay it writes gives back the controller it found.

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
    let text = tune::overlay(&a.controller, "test");
    let parsed =
        runtime::resolve::controller_overlay(&text, std::path::Path::new("tuned.toml")).unwrap();
    assert_eq!(parsed, a.controller);
}
