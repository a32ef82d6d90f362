//! The boat in a constant current (docs/controller.md C18, C19): 0.05 m/s, about
//! 0.4 m/s at full scale, from eight directions, on the paper's circle and sine over the
//! paper's 2000 s, from the mission's default start (C14) as `vessel sim` flies them.
//! The bounds are issue 11's targets, not fitted to our results.

use mnl_tlc::ControllerConfig;
use trajectory::TrajectoryConfig;
use vessel::metrics::{compute, Metrics};
use vessel::sim::{simulate, SimConfig};
use vessel::trace::TraceRow;
use vessel_model::VesselParams;

const DURATION_S: f64 = 2000.0;

fn in_current(
    trajectory: TrajectoryConfig,
    controller: ControllerConfig,
    speed: f64,
    direction_deg: f64,
) -> (Vec<TraceRow>, Metrics) {
    let mut config = SimConfig::with(
        "current",
        trajectory,
        controller,
        VesselParams::default(),
        DURATION_S,
    );
    config.environment.current.speed = speed;
    config.environment.current.direction = direction_deg.to_radians();
    let rows = simulate(&config, |_| {}).unwrap();
    let metrics = compute("current", &rows, 100.0);
    (rows, metrics)
}

#[test]
fn a_current_from_eight_directions_leaves_the_boat_on_track_and_is_estimated() {
    let speed = 0.05;
    for (name, path) in [
        ("circle", TrajectoryConfig::paper_circle()),
        ("sine", TrajectoryConfig::paper_sine()),
    ] {
        let path = TrajectoryConfig {
            ramp_duration: vessel::tune::default_start_ramp().unwrap(),
            ..path
        };
        for k in 0..8 {
            let direction = 45.0 * k as f64;
            let (rows, m) = in_current(path.clone(), ControllerConfig::default(), speed, direction);
            let last = rows.last().unwrap();
            let towards = direction.to_radians();
            let truth = [speed * towards.cos(), speed * towards.sin()];
            let miss = (last.current_north - truth[0]).hypot(last.current_east - truth[1]);
            let saturated = m.actuators.rudder_saturated_after_transient_s;
            let steerage = m.actuators.steerage_first_after_transient_s;
            println!(
                "{name} {direction:>5} deg: y_b {:.3} m peak, {:.3} m rms; estimate off by {miss:.5} m/s; rudder saturated after the start {saturated} s, held at steerage first's share {steerage:.1} s",
                m.errors.y_b.inf, m.errors.y_b.rms
            );
            // The flag the telemetry carries is steerage first's, and what the metric
            // counts after the start holds the rudder at its share of its travel (C27) or
            // beyond, never short of it. (From rest the surge loop asks for a hair of
            // thrust astern, and steerage first's astern branch turns the shaft ahead with
            // the rudder near zero: the first 2 s.)
            let share = 0.8 * vessel_model::RUDDER_ANGLE_LIMIT_RAD;
            let after_start = |r: &&TraceRow| r.t >= m.actuators.transient_s;
            for r in rows.iter().filter(after_start).filter(|r| r.steerage_first) {
                assert!(
                    r.rudder_angle_cmd.abs() >= share - 1e-9,
                    "{name} {direction}: {r:?}"
                );
            }
            assert!(
                m.errors.y_b.rms <= 0.5,
                "{name} {direction}: {:?}",
                m.errors.y_b
            );
            assert_eq!(saturated, 0.0, "{name} {direction}");
            assert!(
                miss < 0.1 * speed,
                "{name} {direction}: estimate off by {miss}"
            );
        }
    }
}

/// With the sideslip lag of Table I's lateral bandwidth (1/75 rad/s, this project's
/// first choice), the paper's (28) and no remedy, the boat is lost; anti-windup alone keeps it near the
/// path, and so does steerage first alone (C27); the default controller needs the
/// estimate to meet the bound above.
#[test]
fn the_paper_controller_loses_the_boat_and_each_remedy_is_needed() {
    let circle = TrajectoryConfig::paper_circle;
    let configure = |lag_omega: f64, estimate: bool, anti_windup: bool, steerage: bool| {
        let mut c = ControllerConfig::default();
        c.lateral_force.sway_model = mnl_tlc::config::SwayModel::Damping;
        c.sideslip_feedback.lag_omega = lag_omega;
        c.current_estimate.enabled = estimate;
        c.anti_windup.enabled = anti_windup;
        c.guards.yaw_priority = steerage;
        c
    };
    let default_lag = ControllerConfig::default().sideslip_feedback.lag_omega;
    let rms = |c: ControllerConfig| in_current(circle(), c, 0.05, 0.0).1.errors.y_b.rms;
    let paper = rms(configure(1.0 / 75.0, false, false, false));
    let anti_windup = rms(configure(1.0 / 75.0, false, true, false));
    let steerage = rms(configure(1.0 / 75.0, false, false, true));
    let no_estimate = rms(configure(default_lag, false, true, true));
    let full = rms(ControllerConfig::default());
    println!(
        "circle, 0.05 m/s from north, y_b rms: lag 1/75 alone {paper:.3} m, with anti-windup {anti_windup:.3} m, with steerage first {steerage:.3} m; default lag without the estimate {no_estimate:.3} m, with it {full:.3} m"
    );
    assert!(paper > 5.0, "the paper's controller held on: {paper}");
    assert!(anti_windup < 0.5 * paper, "anti-windup must help");
    assert!(steerage < 0.5 * paper, "steerage first must help");
    assert!(full < 0.5 * no_estimate, "the estimate must help");
}
