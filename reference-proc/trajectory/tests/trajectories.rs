//! Trajectory tests: analytic derivatives against finite differences, continuity, and
//! the geometry the parameters ask for.

use trajectory::{ReferenceError, Shape, Trajectory, TrajectoryConfig, Turn};

fn user_path() -> TrajectoryConfig {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/paths/harbour-loop.toml"
    ))
    .unwrap();
    TrajectoryConfig::from_path_toml(&text).unwrap()
}

fn all_scenarios(ramp: f64) -> Vec<(&'static str, TrajectoryConfig)> {
    let mut list = vec![
        ("line", TrajectoryConfig::line()),
        ("circle", TrajectoryConfig::paper_circle()),
        ("sine", TrajectoryConfig::paper_sine()),
        ("path", user_path()),
        (
            "port circle",
            TrajectoryConfig {
                shape: Shape::Circle {
                    radius: 5.0,
                    turn: Turn::Port,
                },
                ..TrajectoryConfig::paper_circle()
            },
        ),
    ];
    for (_, c) in &mut list {
        c.ramp_duration = ramp;
    }
    list
}

#[test]
fn analytic_derivatives_match_finite_differences() {
    let h = 1e-3;
    for ramp in [0.0, 30.0] {
        for (name, config) in all_scenarios(ramp) {
            let traj = Trajectory::new(&config).unwrap();
            let mut t = 0.5;
            while t < 1500.0 {
                let (a, b, c) = (traj.at(t - h), traj.at(t), traj.at(t + h));
                for i in 0..2 {
                    let v_fd = (c.position[i] - a.position[i]) / (2.0 * h);
                    let a_fd = (c.velocity[i] - a.velocity[i]) / (2.0 * h);
                    assert!(
                        (v_fd - b.velocity[i]).abs() < 1e-7,
                        "{name} ramp {ramp} t {t}: velocity {} vs fd {v_fd}",
                        b.velocity[i]
                    );
                    assert!(
                        (a_fd - b.acceleration[i]).abs() < 1e-7,
                        "{name} ramp {ramp} t {t}: acceleration {} vs fd {a_fd}",
                        b.acceleration[i]
                    );
                }
                t += 7.3;
            }
        }
    }
}

#[test]
fn position_velocity_and_acceleration_are_continuous_everywhere() {
    // A curvature jump of 1/8 1/m at 0.13 m/s is an acceleration jump of 2.1e-3 m/s^2
    // (1/100 1/m: 1.7e-4). A smooth trajectory changes its acceleration by jerk * dt per
    // step; the largest jerk here is the 40 s ramp's, 0.13 / 40^2 * 5.77 = 4.7e-4 m/s^3.
    let dt = 0.01;
    for (name, config) in all_scenarios(40.0) {
        let traj = Trajectory::new(&config).unwrap();
        let mut prev = traj.at(0.0);
        let mut worst = [0.0f64; 3];
        let steps = (1800.0 / dt) as usize;
        for k in 1..=steps {
            let p = traj.at(k as f64 * dt);
            for i in 0..2 {
                worst[0] = worst[0].max((p.position[i] - prev.position[i]).abs());
                worst[1] = worst[1].max((p.velocity[i] - prev.velocity[i]).abs());
                worst[2] = worst[2].max((p.acceleration[i] - prev.acceleration[i]).abs());
            }
            prev = p;
        }
        println!(
            "{name}: largest change per {dt} s step: dP {:.2e} m, dV {:.2e} m/s, dA {:.2e} m/s^2",
            worst[0], worst[1], worst[2]
        );
        assert!(worst[0] <= 0.13 * dt * 1.0001, "{name}: position jumps");
        assert!(worst[1] < 1e-4, "{name}: velocity jumps {}", worst[1]);
        assert!(worst[2] < 5e-5, "{name}: acceleration jumps {}", worst[2]);
    }
}

#[test]
fn ramp_starts_from_rest_and_reaches_cruise_smoothly() {
    let mut config = TrajectoryConfig::paper_circle();
    config.ramp_duration = 20.0;
    let traj = Trajectory::new(&config).unwrap();
    let start = traj.at(0.0);
    assert_eq!(start.velocity, [0.0, 0.0]);
    assert_eq!(start.acceleration, [0.0, 0.0]);
    assert_eq!(start.course, 0.0, "course is defined at rest");
    assert!(start.ramping);
    let cruise = traj.at(20.0);
    assert!((cruise.velocity[0].hypot(cruise.velocity[1]) - 0.13).abs() < 1e-12);
    assert!(!cruise.ramping);
    // Half the ramp's distance of a cruise at full speed.
    let no_ramp = Trajectory::new(&TrajectoryConfig::paper_circle()).unwrap();
    assert!(
        (no_ramp.at(0.0).velocity[0] - 0.13).abs() < 1e-15,
        "ramp 0 is full speed at t = 0"
    );
}

#[test]
fn speed_and_curvature_match_the_parameters() {
    let circle = Trajectory::new(&TrajectoryConfig::paper_circle()).unwrap();
    let sine = Trajectory::new(&TrajectoryConfig::paper_sine()).unwrap();
    for k in 0..2000 {
        let t = k as f64 * 1.01;
        let c = circle.at(t);
        assert!((c.velocity[0].hypot(c.velocity[1]) - 0.13).abs() < 1e-12);
        assert!((c.curvature - 1.0 / 11.0).abs() < 1e-15);
        let centre_distance = c.position[0].hypot(c.position[1] - 11.0);
        assert!((centre_distance - 11.0).abs() < 1e-9);
        let a = c.acceleration[0].hypot(c.acceleration[1]);
        assert!((a - 0.13 * 0.13 / 11.0).abs() < 1e-12);

        let s = sine.at(t);
        assert!(
            (s.velocity[0].hypot(s.velocity[1]) - 0.13).abs() < 1e-12,
            "constant path speed"
        );
        let on_curve = 12.0 * (2.0 * std::f64::consts::PI * s.position[0] / 74.0).sin();
        assert!((s.position[1] - on_curve).abs() < 1e-9);
    }
    // The sine's sharpest bend is at its crests: kappa = A k^2.
    let k = 2.0 * std::f64::consts::PI / 74.0;
    let peak = (0..20000)
        .map(|i| sine.at(i as f64 * 0.1).curvature.abs())
        .fold(0.0, f64::max);
    assert!((peak - 12.0 * k * k).abs() < 1e-6, "{peak}");

    // The user path: tightest radius equals corner_radius, it runs at its speed, and it
    // ends on its last leg heading south.
    let path = Trajectory::new(&user_path()).unwrap();
    let length = path.path_length().unwrap();
    let t_end = length / 0.13;
    let mut min_radius = f64::INFINITY;
    for i in 0..(t_end as usize * 10) {
        let p = path.at(i as f64 * 0.1);
        assert!((p.velocity[0].hypot(p.velocity[1]) - 0.13).abs() < 1e-12);
        if p.curvature != 0.0 {
            min_radius = min_radius.min(1.0 / p.curvature.abs());
        }
    }
    let geometry = trajectory::geometry::WaypointPath::new(
        &[[0.0, 0.0], [60.0, 0.0], [60.0, 25.0], [0.0, 25.0]],
        8.0,
    )
    .unwrap();
    println!("harbour loop: length {length:.3} m, tightest radius {min_radius:.3} m");
    assert!(
        (min_radius - geometry.min_turn_radius()).abs() < 0.01,
        "min radius {min_radius}"
    );
    assert!(min_radius > 0.5 * 8.0 && min_radius < 8.0);
    // The first blend leaves the first leg at the fillet's tangent point, 8 m before the
    // corner (R tan 45 deg): up to there the path is the straight leg itself.
    let at_tangent_point = path.at((60.0 - 8.0) / 0.13 - 1e-6);
    assert!(at_tangent_point.curvature.abs() < 1e-9 && at_tangent_point.position[1].abs() < 1e-12);
    let inside = path.at((60.0 - 8.0) / 0.13 + 1.0);
    assert!(inside.curvature > 0.0);
    let end = path.at(t_end);
    assert!(
        (end.position[0] - 0.0).abs() < 1e-6 && (end.position[1] - 25.0).abs() < 1e-6,
        "{:?}",
        end.position
    );
    assert!(
        (end.course - std::f64::consts::PI).abs() < 1e-12,
        "course {}",
        end.course
    );
    let after = path.at(t_end + 10.0);
    assert!(after.path_complete);
    assert!((after.position[0] + 1.3).abs() < 1e-6);
}

#[test]
fn bad_paths_are_errors_that_name_the_problem() {
    let path = |waypoints: Vec<[f64; 2]>, corner_radius: f64| TrajectoryConfig {
        speed: 0.13,
        ramp_duration: 0.0,
        shape: Shape::Path {
            waypoints,
            corner_radius,
        },
    };
    let err = |c: TrajectoryConfig| Trajectory::new(&c).unwrap_err().to_string();
    assert!(err(path(vec![[0.0, 0.0]], 8.0)).contains("at least two waypoints"));
    let e = err(path(
        vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
        8.0,
    ));
    assert!(
        e.contains("too short") && e.contains("corner_radius 8"),
        "{e}"
    );
    assert!(err(path(vec![[0.0, 0.0], [0.0, 0.0]], 8.0)).contains("coincide"));
    assert!(err(path(vec![[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]], 1.0)).contains("reverses"));
    assert!(err(path(vec![[0.0, 0.0], [10.0, 0.0]], -1.0)).contains("corner_radius"));
    let mut c = TrajectoryConfig::paper_circle();
    c.speed = 0.0;
    assert!(err(c.clone()).contains("speed"));
    c.speed = f64::NAN;
    assert!(err(c).contains("speed"));

    let bad_toml = "[path]\nspeed = 0.13\ncorner_radius = 8.0\nwaypoints = [[0.0, 0.0], [60.0]]\n";
    assert!(matches!(
        TrajectoryConfig::from_path_toml(bad_toml),
        Err(ReferenceError::BadPathFile(_))
    ));
    let unknown = "[path]\nspeed = 0.13\ncorner_radius = 8.0\nradius = 3\nwaypoints = [[0.0, 0.0], [60.0, 0.0]]\n";
    let e = TrajectoryConfig::from_path_toml(unknown)
        .unwrap_err()
        .to_string();
    assert!(e.contains("radius"), "{e}");
    let negative =
        "[path]\nspeed = -0.13\ncorner_radius = 8.0\nwaypoints = [[0.0, 0.0], [60.0, 0.0]]\n";
    assert!(TrajectoryConfig::from_path_toml(negative)
        .unwrap_err()
        .to_string()
        .contains("speed"));
}
