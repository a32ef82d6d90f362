//! A short robustness campaign: seeded, the same on one thread as on two, and the worst
//! draw's mission reruns it.

use runtime::mission::Scenario;
use vessel::sweep::{self, SweepPlan};
use vessel_model::environment::SeaState;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

#[test]
fn a_short_sweep_is_deterministic_and_calm_draws_hold_the_path() {
    let plan = SweepPlan {
        draws: 6,
        seed: 9,
        duration: 120.0,
        scenarios: vec![Scenario::Circle, Scenario::Sine],
        sea_states: vec![SeaState::Calm, SeaState::Moderate],
        controller_file: None,
    };
    let one = sweep::run(&plan, &pool(1), |_| {});
    let two = sweep::run(&plan, &pool(2), |_| {});
    assert_eq!(one.len(), 6);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.draw, b.draw);
        assert_eq!(
            a.y_b_rms().to_bits(),
            b.y_b_rms().to_bits(),
            "draw {}",
            a.draw.index
        );
    }
    for o in one.iter().filter(|o| o.draw.sea_state == SeaState::Calm) {
        assert!(!o.diverged && o.error.is_none(), "{o:?}");
    }
    let groups = sweep::group(&one);
    assert_eq!(groups.len(), 4);
    assert_eq!(groups.iter().map(|g| g.draws).sum::<usize>(), 6);
    for g in &groups {
        // Every error of Table II, in its order; y_b's is the table's own column.
        let names: Vec<_> = g.errors.iter().map(|e| e.error).collect();
        assert_eq!(
            names,
            [
                "x_b [m]",
                "y_b [m]",
                "psi [rad]",
                "u [m/s]",
                "v [m/s]",
                "r [rad/s]"
            ]
        );
        assert_eq!((g.errors[1].rms, g.errors[1].inf), (g.y_b_rms, g.y_b_inf));
        assert!(
            g.errors.iter().all(|e| e.rms.is_some() && e.inf.is_some()),
            "{g:?}"
        );
    }
    let worst = sweep::worst(&one).unwrap();
    assert!(one
        .iter()
        .all(|o| o.y_b_rms() <= worst.y_b_rms() || !o.y_b_rms().is_finite()));
}

/// `--config`: every draw flies the overlay's controller, the same draws otherwise.
#[test]
fn a_controller_overlay_reaches_every_draw() {
    let overlay = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config/controller/tuned.toml")
        .canonicalize()
        .unwrap();
    let plan = SweepPlan {
        draws: 2,
        seed: 3,
        duration: 60.0,
        scenarios: vec![Scenario::Circle],
        sea_states: vec![SeaState::Calm],
        controller_file: None,
    };
    let default = sweep::run(&plan, &pool(2), |_| {});
    let tuned_plan = SweepPlan {
        controller_file: Some(overlay.clone()),
        ..plan
    };
    let tuned = sweep::run(&tuned_plan, &pool(2), |_| {});
    for (a, b) in default.iter().zip(&tuned) {
        assert_eq!(a.draw, b.draw);
        assert!(a.error.is_none() && b.error.is_none(), "{a:?} {b:?}");
        assert_ne!(
            a.y_b_rms().to_bits(),
            b.y_b_rms().to_bits(),
            "draw {}",
            a.draw.index
        );
    }
    let mission = tuned[0].draw.mission(60.0, Some(&overlay)).unwrap();
    assert_eq!(
        mission.controller.config_file.as_deref(),
        Some(overlay.as_path())
    );
}
