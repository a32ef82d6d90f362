//! The controller on the observer's estimate (docs/observer.md): the targets on
//! the paper's circle over 2000 s, and a 30 s GNSS dropout.

use mnl_tlc::ControllerConfig;
use trajectory::TrajectoryConfig;
use vessel::metrics::compute;
use vessel::sim::{simulate, SimConfig};
use vessel::trace::TraceRow;
use vessel_model::sensors::SensorSet;
use vessel_model::VesselParams;

fn run(sensors: SensorSet, dropouts: Vec<[f64; 2]>) -> Vec<TraceRow> {
    let mut config = SimConfig::with(
        "observer",
        TrajectoryConfig::paper_circle(),
        ControllerConfig::default(),
        VesselParams::default(),
        2000.0,
    );
    config.sensors = sensors.profile().map(|mut p| {
        p.gnss_dropouts = dropouts;
        p
    });
    config.sensor_seed = 3;
    simulate(&config, |_| {}).unwrap()
}

fn rms(rows: &[TraceRow], f: fn(&TraceRow) -> f64) -> f64 {
    let late: Vec<f64> = rows.iter().filter(|r| r.t >= 100.0).map(f).collect();
    (late.iter().map(|e| e * e).sum::<f64>() / late.len() as f64).sqrt()
}

#[test]
fn rtk_and_lab_estimates_meet_their_bounds_and_tracking_barely_changes() {
    let truth = compute("truth", &run(SensorSet::Truth, vec![]), 100.0);
    let rtk_rows = run(SensorSet::Rtk, vec![]);
    let rtk = compute("rtk", &rtk_rows, 100.0);
    let lab = compute("lab", &run(SensorSet::Lab, vec![]), 100.0);
    let (u, v, r) = (
        rms(&rtk_rows, |r| r.est_err_u),
        rms(&rtk_rows, |r| r.est_err_v),
        rms(&rtk_rows, |r| r.est_err_r),
    );
    let position = rms(&rtk_rows, |r| r.est_err_x.hypot(r.est_err_y));
    let sigma = SensorSet::Rtk.profile().unwrap().gnss_sigma_m;
    println!(
        "rtk estimate rms: u {u:.5} v {v:.5} m/s, r {r:.5} rad/s, position {position:.4} m (GNSS sd {sigma}); y_b rms truth {:.4}, rtk {:.4}, lab {:.4} m",
        truth.errors.y_b.rms, rtk.errors.y_b.rms, lab.errors.y_b.rms
    );
    assert!(u <= 0.005 && v <= 0.005 && r <= 0.002);
    assert!(position < sigma);
    assert!(rtk.errors.y_b.rms <= 1.25 * truth.errors.y_b.rms);
    assert!(lab.errors.y_b.rms <= 1.05 * truth.errors.y_b.rms);
}

#[test]
fn a_gnss_dropout_is_dead_reckoned_and_the_boat_stays_on_track() {
    let rows = run(SensorSet::Rtk, vec![[600.0, 630.0]]);
    let during = |a: f64, b: f64| rows.iter().filter(move |r| r.t >= a && r.t < b);
    assert!(
        during(602.0, 630.0).all(|r| r.dead_reckoning),
        "flagged throughout"
    );
    assert!(during(100.0, 599.0).all(|r| !r.dead_reckoning));
    let worst = during(600.0, 700.0)
        .map(|r| r.e_yb.abs())
        .fold(0.0, f64::max);
    let band = during(500.0, 600.0)
        .map(|r| r.e_yb.abs())
        .fold(0.0, f64::max);
    let after = during(690.0, 750.0)
        .map(|r| r.e_yb.abs())
        .fold(0.0, f64::max);
    println!(
        "dropout: |y_b| before {band:.3}, during and after {worst:.3}, 60-120 s after {after:.3} m"
    );
    assert!(worst <= 1.0, "cross-track {worst} m");
    assert!(after <= band.max(0.05), "back in its band within 60 s");
}
