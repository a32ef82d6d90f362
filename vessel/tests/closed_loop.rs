//! Shortened closed-loop runs of the in-process simulation. The bounds are the paper's
//! Table II figures for its scenarios, with margin; they are not fitted to our results.

use mnl_tlc::ControllerConfig;
use trajectory::TrajectoryConfig;
use vessel::metrics::{compute, Metrics};
use vessel::sim::{simulate, SimConfig};
use vessel::trace::TraceRow;
use vessel_model::VesselParams;

fn run(
    trajectory: TrajectoryConfig,
    controller: ControllerConfig,
    vessel: VesselParams,
    duration: f64,
) -> (Vec<TraceRow>, Metrics) {
    let config = SimConfig::with("test", trajectory, controller, vessel, duration);
    let rows = simulate(&config, |_| {}).unwrap();
    let metrics = compute("test", &rows, 100.0);
    (rows, metrics)
}

fn circle(duration: f64) -> (Vec<TraceRow>, Metrics) {
    run(
        TrajectoryConfig::paper_circle(),
        ControllerConfig::default(),
        VesselParams::default(),
        duration,
    )
}

#[test]
fn circle_tracking_errors_stay_bounded_over_300_s() {
    let (_, m) = circle(300.0);
    let e = &m.errors;
    println!(
        "circle 300 s: {e:?}, steady sideslip {:.2} deg",
        m.steady_sideslip_deg
    );
    assert!(e.x_b.inf <= 1.1 && e.x_b.rms <= 0.5, "x_b {:?}", e.x_b);
    assert!(e.y_b.inf <= 0.45, "y_b {:?}", e.y_b);
    assert!(
        (9.0..=13.0).contains(&-m.steady_sideslip_deg),
        "sideslip {}",
        m.steady_sideslip_deg
    );
    assert_eq!(m.actuators.rudder_saturated_after_transient_s, 0.0);
    assert!(m.actuators.peak_shaft_speed_rad_s < 16.0);
}

#[test]
fn sine_tracking_errors_stay_bounded_over_300_s() {
    let (_, m) = run(
        TrajectoryConfig::paper_sine(),
        ControllerConfig::default(),
        VesselParams::default(),
        300.0,
    );
    let e = &m.errors;
    println!("sine 300 s: {e:?}");
    assert!(e.x_b.inf <= 1.1, "x_b {:?}", e.x_b);
    assert!(e.y_b.inf <= 0.45, "y_b {:?}", e.y_b);
    assert!(e.psi.inf <= 0.06, "psi {:?}", e.psi);
    assert_eq!(m.actuators.rudder_saturated_after_transient_s, 0.0);
}

#[test]
fn the_same_mission_gives_the_same_trace_bit_for_bit() {
    let (a, _) = circle(60.0);
    let (b, _) = circle(60.0);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.x.to_bits(), y.x.to_bits());
        assert_eq!(x.rudder_angle_cmd.to_bits(), y.rudder_angle_cmd.to_bits());
    }
}

#[test]
fn lateral_force_generation_and_the_sideslip_feedback_each_reduce_cross_track_error() {
    let duration = 600.0;
    let (_, on) = circle(duration);
    let mut no_lfg = ControllerConfig::default();
    no_lfg.lateral_force.enabled = false;
    let (_, off) = run(
        TrajectoryConfig::paper_circle(),
        no_lfg,
        VesselParams::default(),
        duration,
    );
    let mut no_ssf = ControllerConfig::default();
    no_ssf.sideslip_feedback.enabled = false;
    let (_, no_feedback) = run(
        TrajectoryConfig::paper_circle(),
        no_ssf,
        VesselParams::default(),
        duration,
    );
    println!(
        "y_b rms over {duration} s: full {:.3}, lateral force off {:.3}, sideslip feedback off {:.3}",
        on.errors.y_b.rms, off.errors.y_b.rms, no_feedback.errors.y_b.rms
    );
    assert!(off.errors.y_b.rms > 2.0 * on.errors.y_b.rms);
    // The sign chosen for beta_ctrl in (44) must shrink the cross-track error.
    assert!(no_feedback.errors.y_b.rms > 1.2 * on.errors.y_b.rms);
}

#[test]
fn yaw_inertia_mismatch_barely_changes_cross_track_error() {
    let mut heavy = VesselParams::default();
    heavy.rigid_body.I_z *= 6.0;
    let (_, nominal) = circle(600.0);
    let (_, perturbed) = run(
        TrajectoryConfig::paper_circle(),
        ControllerConfig::default(),
        heavy,
        600.0,
    );
    println!(
        "y_b rms: nominal {:.3}, I_z x6 {:.3}",
        nominal.errors.y_b.rms, perturbed.errors.y_b.rms
    );
    assert!(perturbed.errors.y_b.rms <= 1.25 * nominal.errors.y_b.rms);
}

#[test]
fn open_loop_drifts_but_stays_finite() {
    let open = ControllerConfig {
        feedback_enabled: false,
        ..Default::default()
    };
    let (rows, m) = run(
        TrajectoryConfig::paper_circle(),
        open,
        VesselParams::default(),
        1000.0,
    );
    println!(
        "open loop 1000 s: x_b inf {:.2} m, y_b inf {:.2} m",
        m.errors.x_b.inf, m.errors.y_b.inf
    );
    assert!(rows.iter().all(|r| r.x.is_finite() && r.y.is_finite()));
    assert!(
        m.errors.x_b.inf.max(m.errors.y_b.inf) > 3.0,
        "open loop cannot hold the track"
    );
}

/// A path shipped in `config/paths/`.
fn shipped_path(name: &str) -> TrajectoryConfig {
    let file = format!("{}/../config/paths/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&file).unwrap();
    TrajectoryConfig::from_path_toml(&text).unwrap()
}

#[test]
fn user_path_is_tracked() {
    let (_, m) = run(
        shipped_path("harbour-loop"),
        ControllerConfig::default(),
        VesselParams::default(),
        1200.0,
    );
    println!("harbour loop: {:?}", m.errors);
    assert!(
        m.errors.y_b.inf < 1.0 && m.errors.x_b.inf < 1.5,
        "{:?}",
        m.errors
    );
}

/// Type-II kinematics loops (docs/controller.md C21) on the paper's sine: the steady
/// cross-track error and the heading error shrink; the start-up is not judged here.
#[test]
fn type2_loops_cut_the_steady_errors_on_the_sine() {
    let steady_rms = |rows: &[TraceRow], f: fn(&TraceRow) -> f64| {
        let late: Vec<f64> = rows.iter().filter(|r| r.t >= 1000.0).map(f).collect();
        (late.iter().map(|e| e * e).sum::<f64>() / late.len() as f64).sqrt()
    };
    let type2 = ControllerConfig {
        type2_kinematics: true,
        ..Default::default()
    };
    let sine = TrajectoryConfig::paper_sine;
    let (one, _) = run(
        sine(),
        ControllerConfig::default(),
        VesselParams::default(),
        2000.0,
    );
    let (two, _) = run(sine(), type2, VesselParams::default(), 2000.0);
    let (y1, y2) = (steady_rms(&one, |r| r.e_yb), steady_rms(&two, |r| r.e_yb));
    let (p1, p2) = (steady_rms(&one, |r| r.e_psi), steady_rms(&two, |r| r.e_psi));
    println!("sine, last 1000 s rms: y_b {y1:.4} -> {y2:.4} m, psi {p1:.4} -> {p2:.4} rad");
    assert!(y2 < 0.85 * y1 && p2 < 0.7 * p1);
}

/// Step 2 from the model's steady turn (docs/controller.md C23) more than halves the
/// steady sway offset that (28) leaves on the circle.
#[test]
fn the_steady_turn_sway_model_shrinks_the_circle_s_sway_offset() {
    let steady_v = |rows: &[TraceRow]| {
        let late: Vec<f64> = rows
            .iter()
            .filter(|r| r.t >= 300.0)
            .map(|r| r.e_v)
            .collect();
        late.iter().sum::<f64>() / late.len() as f64
    };
    let with = |sway_model| {
        let mut controller = ControllerConfig::default();
        controller.lateral_force.sway_model = sway_model;
        let circle = TrajectoryConfig::paper_circle();
        run(circle, controller, VesselParams::default(), 600.0).0
    };
    let paper = with(mnl_tlc::config::SwayModel::Damping);
    let model = with(mnl_tlc::config::SwayModel::SteadyTurn);
    let (a, b) = (steady_v(&paper), steady_v(&model));
    println!("circle, mean e_v after 300 s: (28) {a:.5}, steady turn {b:.5} m/s");
    assert!(a < -0.003 && b.abs() < 0.5 * a.abs());
}

/// On the sine the sideslip a turn needs changes all along the path, in calm water too:
/// step 2 from the sliding turn (docs/controller.md C23), which also supplies the sway
/// inertia of that change, tracks it closer than the steady turn does.
#[test]
fn the_sliding_turn_tracks_the_sine_closer_than_the_steady_turn() {
    use mnl_tlc::config::SwayModel;
    let with = |sway_model| {
        let mut controller = ControllerConfig::default();
        controller.lateral_force.sway_model = sway_model;
        let (_, m) = run(
            TrajectoryConfig::paper_sine(),
            controller,
            VesselParams::default(),
            1000.0,
        );
        m.errors.y_b.rms
    };
    let (steady, sliding) = (with(SwayModel::SteadyTurn), with(SwayModel::SlidingTurn));
    println!("sine, 1000 s, y_b rms: steady turn {steady:.4} m, sliding turn {sliding:.4} m");
    assert!(sliding < 0.85 * steady);
}

/// From rest on the start ramp (C14) the sliding turn's sideslip builds as the ramp
/// ends, faster than the bow can follow; started on (28) and handed over after the ramp
/// (docs/controller.md C23), its start-up peaks are (28)'s, and the handover is what
/// makes them so: without it, at once, they are not.
#[test]
fn the_sliding_turn_handed_over_after_the_ramp_starts_as_28_does() {
    use mnl_tlc::config::SwayModel;
    let mut circle = TrajectoryConfig::paper_circle();
    circle.ramp_duration = vessel::tune::default_start_ramp().unwrap();
    let peaks = |sway_model, handover: f64| {
        let mut controller = ControllerConfig::default();
        controller.lateral_force.sway_model = sway_model;
        controller.lateral_force.model_turn_handover = handover;
        let (_, m) = run(circle.clone(), controller, VesselParams::default(), 300.0);
        (m.errors.psi.inf, m.errors.v.inf)
    };
    let paper = peaks(SwayModel::Damping, 30.0);
    let handed_over = peaks(SwayModel::SlidingTurn, 30.0);
    let switched = peaks(SwayModel::SlidingTurn, 0.0);
    println!("circle from rest, psi inf / v inf: (28) {paper:?}, sliding turn handed over in 30 s {handed_over:?}, switched at the ramp's end {switched:?}");
    assert!(
        handed_over.0 <= 1.02 * paper.0,
        "{handed_over:?} against {paper:?}"
    );
    assert!(
        handed_over.1 <= 1.05 * paper.1,
        "{handed_over:?} against {paper:?}"
    );
    assert!(switched.1 > 2.0 * paper.1, "{switched:?} against {paper:?}");
}

/// `vessel sim` keeps only the rows it writes and reduces the rest as they come: its
/// metrics must be those of every row, as `compute` gives them, bit for bit; and the
/// rows it keeps are the full run's at the stride, with the last.
#[test]
fn the_summarised_run_has_the_metrics_of_every_row() {
    let mut config = SimConfig::with(
        "circle",
        TrajectoryConfig::paper_circle(),
        ControllerConfig::default(),
        VesselParams::default(),
        250.0,
    );
    config.environment.current.speed = 0.02;
    config.environment.current.direction = 1.0;
    let rows = simulate(&config, |_| {}).unwrap();
    let summary = vessel::sim::simulate_summary(&config, 100.0, 7, |_| {}).unwrap();
    assert_eq!(summary.metrics, compute("circle", &rows, 100.0));
    let kept: Vec<f64> = summary.rows.iter().map(|r| r.t).collect();
    let expected: Vec<f64> = rows
        .iter()
        .enumerate()
        .filter(|(i, _)| i % 7 == 0 || i + 1 == rows.len())
        .map(|(_, r)| r.t)
        .collect();
    assert_eq!(kept, expected);
    assert_eq!(
        summary.rows.last().map(|r| r.e_yb),
        rows.last().map(|r| r.e_yb)
    );
}

/// The figure-eight's corners ask for more moment than 80 % of the rudder gives at the
/// cruising thrust, and steerage first (C27) turns the shaft up for it: the boat gains on
/// its schedule at every corner. Loop 2's integrator now integrates under that boost
/// (C19), so the lead is given back; while it held, the lead grew from corner to corner,
/// to 4.4 m over 800-1000 s.
#[test]
fn the_lead_steerage_first_gives_on_the_figure_eight_is_given_back() {
    let (rows, m) = run(
        shipped_path("figure-eight"),
        ControllerConfig::default(),
        VesselParams::default(),
        1000.0,
    );
    let lead = rows
        .iter()
        .filter(|r| r.t >= 800.0)
        .map(|r| r.e_xb.abs())
        .fold(0.0, f64::max);
    println!(
        "figure-eight: |x_b| over 800-1000 s at most {lead:.2} m; {:?}",
        m.errors
    );
    assert!(lead < 1.5, "the boat kept a lead of {lead:.2} m");
}

/// With (22) at Table I's 1/27 rad/s, loop 2's nominal force takes the ramp's
/// acceleration tens of seconds late and the boat falls behind its schedule by most of a
/// metre (the paper's own x_b inf is 1.06 m). The rate of V_nom from the path (C29) asks
/// for the ramp's thrust as the ramp asks for it.
#[test]
fn the_analytic_nominal_rate_keeps_the_boat_on_the_ramp_s_schedule() {
    use mnl_tlc::config::NominalVelocityRate;
    let mut circle = TrajectoryConfig::paper_circle();
    circle.ramp_duration = vessel::tune::default_start_ramp().unwrap();
    let errors = |rate| {
        let controller = ControllerConfig {
            nominal_velocity_rate: rate,
            ..Default::default()
        };
        let (_, m) = run(circle.clone(), controller, VesselParams::default(), 200.0);
        m
    };
    let paper = errors(NominalVelocityRate::PseudoDifferentiator);
    let analytic = errors(NominalVelocityRate::Analytic);
    let peaks = |m: &Metrics| (m.errors.x_b.inf, m.errors.u.inf);
    println!(
        "circle from rest, 200 s, x_b inf / u inf: (22) {:?}, analytic {:?}",
        peaks(&paper),
        peaks(&analytic)
    );
    assert!(paper.errors.x_b.inf > 0.5, "{:?}", paper.errors.x_b);
    assert!(analytic.errors.x_b.inf < 0.2, "{:?}", analytic.errors.x_b);
    assert!(analytic.errors.u.inf < 0.2 * paper.errors.u.inf);
    assert!(analytic.actuators.peak_shaft_speed_rad_s < 16.0);
}
