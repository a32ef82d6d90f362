//! Tests of the vessel model that could fail: each checks the simulation against an
//! independent solve or a property the physics demands.

use vessel_model::actuator::thrust;
use vessel_model::steady_turn::{solve_steady_turn, solve_turn_from};
use vessel_model::{ActuatorInput, DampingSet, ModelError, PlantState, Vessel, VesselParams};

fn vessel(params: VesselParams, initial: PlantState) -> Vessel {
    Vessel::new(params, initial).unwrap()
}

/// Root of T(w) + X_u u + X_|u|u |u| u + X_uuu u^3 = 0 by bisection.
fn surge_root(params: &VesselParams, shaft_speed: f64) -> f64 {
    let d = &params.damping;
    let t = thrust(&params.propeller_rudder, shaft_speed);
    let f = |u: f64| t + d.X_u * u + d.X_absu_u * u.abs() * u + d.X_uuu * u * u * u;
    let (mut lo, mut hi) = (0.0, 5.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn steady_surge_speed_is_the_root_of_the_surge_equation() {
    let params = VesselParams::default();
    for w in [4.0, 8.0, 16.0] {
        let mut boat = vessel(params, PlantState::default());
        let input = ActuatorInput {
            shaft_speed: w,
            rudder_angle: 0.0,
        };
        for _ in 0..40_000 {
            boat.step(input, 0.01).unwrap();
        }
        let expected = surge_root(&params, w);
        let u = boat.state().u;
        assert!(
            (u - expected).abs() < 1e-6,
            "w = {w}: u = {u}, root = {expected}"
        );
        assert!(boat.state().v.abs() < 1e-12 && boat.state().r.abs() < 1e-12);
    }
}

#[test]
fn paper_circle_steady_turn_has_eleven_degrees_of_sideslip_with_set_b() {
    let params = VesselParams::cybership2(DampingSet::B);
    let (speed, radius) = (0.13, 11.0);
    let turn = solve_steady_turn(&params, speed, speed / radius).unwrap();
    let beta_deg = turn.sideslip.to_degrees();
    println!(
        "set B steady turn: beta = {beta_deg:.2} deg, rudder = {:.2} deg, shaft = {:.3} rad/s, u = {:.4}, v = {:.4}",
        turn.rudder_angle.to_degrees(),
        turn.shaft_speed,
        turn.u,
        turn.v
    );
    assert!((beta_deg + 11.0).abs() <= 1.5, "beta = {beta_deg} deg");
    // Sideslip outward of the turn: a starboard turn slides to port (v < 0).
    assert!(turn.v < 0.0);

    // The solved turn is an equilibrium of the simulation too: started there, the
    // vessel stays on it (speed, yaw rate and sideslip hold for 200 s).
    let initial = PlantState {
        u: turn.u,
        v: turn.v,
        r: turn.r,
        shaft: vessel_model::actuator::ActuatorState {
            position: turn.shaft_speed,
            rate: 0.0,
        },
        rudder: vessel_model::actuator::ActuatorState {
            position: turn.rudder_angle,
            rate: 0.0,
        },
        ..Default::default()
    };
    let mut boat = vessel(params, initial);
    let input = ActuatorInput {
        shaft_speed: turn.shaft_speed,
        rudder_angle: turn.rudder_angle,
    };
    for _ in 0..20_000 {
        boat.step(input, 0.01).unwrap();
    }
    let s = boat.state();
    assert!((s.r - turn.r).abs() < 1e-9 && (s.v - turn.v).abs() < 1e-9);
    // After 200 s on a circle of 11 m it is still 11 m from the centre.
    // The course starts at beta (heading 0), so the centre lies to starboard of it.
    let centre = [-radius * turn.sideslip.sin(), radius * turn.sideslip.cos()];
    let d = ((s.x - centre[0]).powi(2) + (s.y - centre[1]).powi(2)).sqrt();
    assert!((d - radius).abs() < 1e-3, "distance from centre {d}");

    let set_a = solve_steady_turn(
        &VesselParams::cybership2(DampingSet::A),
        speed,
        speed / radius,
    )
    .unwrap();
    println!(
        "set A steady turn: beta = {:.2} deg",
        set_a.sideslip.to_degrees()
    );
    assert!(set_a.sideslip.to_degrees() < -15.0);

    // Mirror turn: mirrored sideslip and rudder.
    let port = solve_steady_turn(&params, speed, -speed / radius).unwrap();
    assert!((port.sideslip + turn.sideslip).abs() < 1e-9);
    assert!((port.rudder_angle + turn.rudder_angle).abs() < 1e-9);
}

#[test]
fn unforced_motion_decays() {
    for set in [DampingSet::A, DampingSet::B] {
        let params = VesselParams::cybership2(set);
        let m = vessel_model::model::mass_matrix(&params.rigid_body);
        let initial = PlantState {
            u: 0.4,
            v: -0.1,
            r: 0.3,
            ..Default::default()
        };
        let mut boat = vessel(params, initial);
        let energy = |s: &PlantState| 0.5 * s.nu().dot(&(m * s.nu()));
        let mut last = energy(boat.state());
        let first = last;
        for _ in 0..60_000 {
            let s = boat.step(ActuatorInput::default(), 0.01).unwrap();
            let e = energy(&s);
            assert!(e <= last + 1e-15, "{set:?}: energy rose from {last} to {e}");
            last = e;
        }
        assert!(
            last < 1e-3 * first,
            "{set:?}: energy {last} of {first} left"
        );
    }
}

/// Final state after `t_end` from a smooth, non-saturating manoeuvre.
fn run_for(step: f64, t_end: f64) -> PlantState {
    let initial = PlantState {
        // Signs as the manoeuvre drives them, so |v| v and |r| r stay smooth.
        u: 0.15,
        v: 0.02,
        r: -0.05,
        shaft: vessel_model::actuator::ActuatorState {
            position: 7.0,
            rate: 0.0,
        },
        rudder: vessel_model::actuator::ActuatorState {
            position: 0.1,
            rate: 0.0,
        },
        ..Default::default()
    };
    let mut boat = vessel(VesselParams::default(), initial);
    let input = ActuatorInput {
        shaft_speed: 9.0,
        rudder_angle: 0.2,
    };
    let n = (t_end / step).round() as usize;
    for _ in 0..n {
        boat.step(input, step).unwrap();
    }
    *boat.state()
}

#[test]
fn rk4_error_falls_about_sixteen_fold_when_the_step_halves() {
    let t_end = 10.0;
    let truth = run_for(0.003125, t_end);
    let err = |h: f64| {
        let s = run_for(h, t_end);
        [
            s.x - truth.x,
            s.y - truth.y,
            s.psi - truth.psi,
            s.u - truth.u,
            s.v - truth.v,
            s.r - truth.r,
        ]
        .iter()
        .map(|e| e * e)
        .sum::<f64>()
        .sqrt()
    };
    let (e1, e2) = (err(0.04), err(0.02));
    let ratio = e1 / e2;
    println!("RK4 global error: h=0.04 -> {e1:.3e}, h=0.02 -> {e2:.3e}, ratio {ratio:.2}");
    assert!((12.0..=20.0).contains(&ratio), "ratio {ratio}");
}

#[test]
fn saturation_holds_for_every_input() {
    let params = VesselParams::default();
    let mut boat = vessel(params, PlantState::default());
    let inputs = [
        (1e6, 1e6),
        (-1e6, -1e6),
        (f64::MAX, -f64::MAX),
        (17.0, 0.6),
        (-30.0, -0.6),
        (16.0, 0.52),
        (0.0, 0.0),
    ];
    for _ in 0..3 {
        for &(w, d) in &inputs {
            for _ in 0..300 {
                let s = boat
                    .step(
                        ActuatorInput {
                            shaft_speed: w,
                            rudder_angle: d,
                        },
                        0.01,
                    )
                    .unwrap();
                assert!(s.shaft.position.abs() <= params.shaft.limit, "{s:?}");
                assert!(s.rudder.position.abs() <= params.rudder.limit, "{s:?}");
            }
        }
    }
}

#[test]
fn non_finite_commands_are_rejected_and_leave_the_state_untouched() {
    let mut boat = vessel(VesselParams::default(), PlantState::default());
    boat.step(
        ActuatorInput {
            shaft_speed: 8.0,
            rudder_angle: 0.1,
        },
        0.01,
    )
    .unwrap();
    let before = *boat.state();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let r = boat.step(
            ActuatorInput {
                shaft_speed: bad,
                rudder_angle: 0.0,
            },
            0.01,
        );
        assert_eq!(r, Err(ModelError::NonFiniteCommand("shaft_speed")));
        let r = boat.step(
            ActuatorInput {
                shaft_speed: 1.0,
                rudder_angle: bad,
            },
            0.01,
        );
        assert_eq!(r, Err(ModelError::NonFiniteCommand("rudder_angle")));
        assert!(boat.step(ActuatorInput::default(), bad).is_err());
    }
    assert!(boat.step(ActuatorInput::default(), 0.0).is_err());
    assert!(boat.step(ActuatorInput::default(), -0.01).is_err());
    assert_eq!(*boat.state(), before);
}

#[test]
fn a_current_carries_the_drifting_vessel_along() {
    let mut boat = vessel(VesselParams::default(), PlantState::default());
    let towards_east = vessel_model::environment::EnvironmentSample {
        current_ned: [0.0, 0.05],
        ..Default::default()
    };
    boat.set_surroundings(Default::default(), towards_east);
    for _ in 0..60_000 {
        boat.step(ActuatorInput::default(), 0.01).unwrap();
    }
    // Unpowered, the hull comes to rest relative to the water: it drifts east at 0.05 m/s.
    let s = boat.state();
    let v_ned = vessel_model::model::body_to_ned(s.psi, [s.u, s.v]);
    assert!(
        (v_ned[1] - 0.05).abs() < 1e-4 && v_ned[0].abs() < 1e-4,
        "{v_ned:?}"
    );
}

/// The turn of a vessel gaining speed along the path (docs/controller.md C23): the model's
/// acceleration at the solution is the speed rate along the velocity with no yaw
/// acceleration, and the shaft turns faster than in the steady turn at that speed, so
/// the rudder's wash is larger and the turn needs less sideslip.
#[test]
fn an_accelerating_turn_needs_more_shaft_and_less_sideslip_than_the_steady_one() {
    let params = VesselParams::cybership2(DampingSet::B);
    let (speed, radius, speed_rate) = (0.04, 11.0, 0.013);
    let steady = solve_steady_turn(&params, speed, speed / radius).unwrap();
    let turn = solve_turn_from(&params, speed, speed_rate, speed / radius, None).unwrap();
    println!(
        "U = {speed} m/s, U-dot = {speed_rate} m/s^2: beta {:.2} deg (steady {:.2}), shaft {:.3} rad/s (steady {:.3})",
        turn.sideslip.to_degrees(),
        steady.sideslip.to_degrees(),
        turn.shaft_speed,
        steady.shaft_speed
    );
    let nu = nalgebra::Vector3::new(turn.u, turn.v, turn.r);
    let tau = vessel_model::actuator::control_force(
        &params.propeller_rudder,
        turn.shaft_speed,
        turn.rudder_angle,
    );
    let nu_dot = vessel_model::model::body_acceleration(
        &params.rigid_body,
        &params.damping,
        &nu,
        [0.0, 0.0],
        &tau,
    );
    let along = [turn.u / speed, turn.v / speed];
    assert!(
        (nu_dot[0] - speed_rate * along[0]).abs() < 1e-10,
        "{nu_dot:?}"
    );
    assert!(
        (nu_dot[1] - speed_rate * along[1]).abs() < 1e-10,
        "{nu_dot:?}"
    );
    assert!(nu_dot[2].abs() < 1e-10, "{nu_dot:?}");
    assert!(turn.shaft_speed > steady.shaft_speed);
    assert!(turn.sideslip.abs() < steady.sideslip.abs());
    // Without a speed rate it is the steady turn.
    let same = solve_turn_from(&params, speed, 0.0, speed / radius, None).unwrap();
    assert!((same.sideslip - steady.sideslip).abs() < 1e-9);
}

/// A straight run holding against a steady beam wind (docs/controller.md C20): the solve
/// against the environment's mean force crabs into the wind, and the plant, given that
/// crab, heading, shaft and rudder, stays on it (its own wind force, from its own state).
#[test]
fn a_straight_run_against_a_beam_wind_holds_the_solved_crab() {
    use vessel_model::actuator::ActuatorState;
    use vessel_model::environment::{Environment, EnvironmentConfig, WindConfig};
    use vessel_model::steady_turn::solve_turn_against;
    let params = VesselParams::default();
    let config = EnvironmentConfig {
        wind: WindConfig {
            speed: 1.8,
            from: std::f64::consts::FRAC_PI_2, // from the east, across a run north
            gusts: false,
        },
        ..Default::default()
    };
    let environment = Environment::new(config).unwrap();
    let (speed, course) = (0.13, 0.0);
    let external = |beta: f64, nu: &nalgebra::Vector3<f64>| {
        nalgebra::Vector3::from(environment.mean_force(course - beta, [nu[0], nu[1]]))
    };
    let run = solve_turn_against(&params, speed, 0.0, 0.0, &external, None).unwrap();
    let calm = solve_steady_turn(&params, speed, 0.0).unwrap();
    println!(
        "beam wind 1.8 m/s: sideslip {:.2} deg, rudder {:.2} deg, shaft {:.3} rad/s (calm: {:.2}, {:.2}, {:.3})",
        run.sideslip.to_degrees(),
        run.rudder_angle.to_degrees(),
        run.shaft_speed,
        calm.sideslip.to_degrees(),
        calm.rudder_angle.to_degrees(),
        calm.shaft_speed,
    );
    // The wind pushes west, to port of a run north: the hull supplies the force to
    // starboard by moving to port through the water, its bow turned to windward.
    assert!(run.v < -1e-2 && course - run.sideslip > 0.1, "{run:?}");
    // Calm water: no crab, to the solver's tolerance (sway good to about 1e-9 m/s).
    assert!(
        calm.v.abs() < 1e-9 && calm.rudder_angle.abs() < 1e-9,
        "{calm:?}"
    );
    let psi = course - run.sideslip;
    let mut boat = vessel(
        params,
        PlantState {
            psi,
            u: run.u,
            v: run.v,
            shaft: ActuatorState {
                position: run.shaft_speed,
                rate: 0.0,
            },
            rudder: ActuatorState {
                position: run.rudder_angle,
                rate: 0.0,
            },
            ..PlantState::default()
        },
    );
    let input = ActuatorInput {
        shaft_speed: run.shaft_speed,
        rudder_angle: run.rudder_angle,
    };
    let still_air_but_wind = vessel_model::environment::EnvironmentSample {
        wind_ned: [0.0, -1.8], // blowing towards the west
        ..Default::default()
    };
    boat.set_surroundings(config.hull, still_air_but_wind);
    for _ in 0..1000 {
        boat.step(input, 0.01).unwrap();
    }
    let s = boat.state();
    let course_over_ground =
        (s.psi.sin() * s.u + s.psi.cos() * s.v).atan2(s.psi.cos() * s.u - s.psi.sin() * s.v);
    assert!(
        (s.u - run.u).abs() < 1e-6 && (s.v - run.v).abs() < 1e-6 && s.r.abs() < 1e-6,
        "after 10 s: u {} v {} r {} against {run:?}",
        s.u,
        s.v,
        s.r
    );
    assert!(
        course_over_ground.abs() < 1e-5,
        "course {course_over_ground}"
    );
}

/// A turn that tightens (docs/controller.md C23): the course rate grows from 0.004 to
/// 0.016 rad/s over 120 s at 0.13 m/s, so the sideslip the turn needs grows with it.
/// The model, integrated (RK4) open loop on the shaft and rudder of each instant's
/// solution, follows the sliding turn's sideslip; on the steady turn's it lags, by the
/// sway inertia that the steady turn leaves out.
#[test]
fn a_tightening_turn_follows_the_sliding_turn_and_lags_the_steady_one() {
    use nalgebra::Vector3;
    use vessel_model::steady_turn::{solve_sliding_turn, PathMotion, SteadyTurn};
    let params = VesselParams::default();
    let (speed, duration, dt) = (0.13, 120.0, 0.01);
    let course_rate = |t: f64| 0.004 + 0.012 * t / duration;
    let still = |_: f64, _: &Vector3<f64>| Vector3::zeros();
    let steady = |t: f64| solve_turn_from(&params, speed, 0.0, course_rate(t), None).unwrap();
    let sliding = |t: f64| {
        let h = 0.5;
        let sideslip_rate = (steady(t + h).sideslip - steady(t - h).sideslip) / (2.0 * h);
        let motion = PathMotion {
            speed,
            speed_rate: 0.0,
            course_rate: course_rate(t),
            sideslip_rate,
        };
        solve_sliding_turn(&params, &motion, &still, Some(&steady(t))).unwrap()
    };
    let drift = |turn_at: &dyn Fn(f64) -> SteadyTurn| {
        let first = turn_at(0.0);
        let mut nu = Vector3::new(first.u, first.v, first.r);
        let acceleration = |nu: &Vector3<f64>, turn: &SteadyTurn| {
            let tau = vessel_model::actuator::control_force(
                &params.propeller_rudder,
                turn.shaft_speed,
                turn.rudder_angle,
            );
            vessel_model::model::body_acceleration(
                &params.rigid_body,
                &params.damping,
                nu,
                [0.0, 0.0],
                &tau,
            )
        };
        let steps = (duration / dt).round() as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            let (now, mid, end) = (turn_at(t), turn_at(t + dt / 2.0), turn_at(t + dt));
            let k1 = acceleration(&nu, &now);
            let k2 = acceleration(&(nu + k1 * (dt / 2.0)), &mid);
            let k3 = acceleration(&(nu + k2 * (dt / 2.0)), &mid);
            let k4 = acceleration(&(nu + k3 * dt), &end);
            nu += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        }
        let last = turn_at(duration);
        (
            nu[1].atan2(nu[0]) - last.sideslip,
            last.sideslip - first.sideslip,
        )
    };
    let (sliding_error, change) = drift(&sliding);
    let (steady_error, _) = drift(&steady);
    println!(
        "sideslip {change:.4} rad over {duration} s; the model's lag behind it: sliding turn {sliding_error:.5} rad, steady turn {steady_error:.5} rad"
    );
    assert!(
        change.abs() > 0.1,
        "the turn must ask for a changing sideslip"
    );
    assert!(steady_error.abs() > 0.1 * change.abs(), "{steady_error}");
    assert!(
        sliding_error.abs() < 0.1 * steady_error.abs(),
        "{sliding_error}"
    );
}

/// A `TurnSolver` kept from one solve to the next (as the controller keeps it, with the
/// last Jacobian) gives the turn a fresh solve gives, to the solve's tolerance, along a
/// turn that tightens step by step; and a model with a singular mass matrix is refused
/// by name rather than solved.
#[test]
fn a_kept_turn_solver_agrees_with_fresh_solves_and_refuses_a_singular_model() {
    use nalgebra::Vector3;
    use vessel_model::steady_turn::{solve_sliding_turn, PathMotion, TurnSolver};
    let params = VesselParams::default();
    let still = |_: f64, _: &Vector3<f64>| Vector3::zeros();
    let mut kept = TurnSolver::new(&params);
    let mut last = None;
    for k in 0..500 {
        let motion = PathMotion::at_constant_sideslip(0.13, 0.0, 0.004 + 2e-5 * k as f64);
        let reused = kept.solve(&motion, &still, last.as_ref()).unwrap();
        let fresh = solve_sliding_turn(&params, &motion, &still, None).unwrap();
        for (a, b) in [
            (reused.sideslip, fresh.sideslip),
            (reused.shaft_speed, fresh.shaft_speed),
            (reused.rudder_angle, fresh.rudder_angle),
        ] {
            assert!(
                (a - b).abs() < 1e-8,
                "step {k}: kept {reused:?}, fresh {fresh:?}"
            );
        }
        last = Some(reused);
    }
    let mut singular = params;
    singular.rigid_body.m = 0.0;
    singular.rigid_body.X_udot = 0.0;
    let motion = PathMotion::at_constant_sideslip(0.13, 0.0, 0.0118);
    let refused = TurnSolver::new(&singular).solve(&motion, &still, None);
    let why = refused
        .expect_err("a singular mass matrix has no turn")
        .to_string();
    assert!(why.contains("singular mass matrix"), "{why}");
}
