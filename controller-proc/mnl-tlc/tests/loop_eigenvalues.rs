//! Each feedback loop, closed on its own linearised error dynamics (38)-(41), must have
//! the eigenvalues its (zeta, omega_n) design: -zeta w_n +- w_n sqrt(zeta^2 - 1).
//! The gains are probed black-box through each loop's `update`, so the test checks what
//! the controller actually does, not a formula copied from it.

use mnl_tlc::allocation::Saturation;
use mnl_tlc::config::ControllerConfig;
use mnl_tlc::rotational_dynamics::RotationalDynamics;
use mnl_tlc::rotational_kinematics::RotationalKinematics;
use mnl_tlc::translational_dynamics::{TranslationalDynamics, VelocityCommand};
use mnl_tlc::translational_kinematics::{LoopOneCommand, TranslationalKinematics};
use nalgebra::{Complex, DMatrix};

fn designed(zeta: f64, w: f64) -> [Complex<f64>; 2] {
    let d = Complex::new(zeta * zeta - 1.0, 0.0).sqrt() * w;
    [
        Complex::new(-zeta * w, 0.0) + d,
        Complex::new(-zeta * w, 0.0) - d,
    ]
}

fn eigenvalues(a: DMatrix<f64>) -> Vec<Complex<f64>> {
    a.complex_eigenvalues().iter().copied().collect()
}

fn assert_same_set(mut got: Vec<Complex<f64>>, mut want: Vec<Complex<f64>>, what: &str) {
    let key =
        |c: &Complex<f64>| (c.re * 1e9).round() as i64 * 1_000_000 + (c.im * 1e6).round() as i64;
    got.sort_by_key(key);
    want.sort_by_key(key);
    for (g, w) in got.iter().zip(want.iter()) {
        assert!(
            (g - w).norm() < 1e-7 * (1.0 + w.norm()),
            "{what}: got {got:?}, want {want:?}"
        );
    }
    println!("{what}: {got:?}");
}

fn config() -> ControllerConfig {
    let mut c = ControllerConfig::default();
    c.sideslip_feedback.enabled = false; // loop 3 alone, without the (44) path
    c
}

/// Loop 1's V_ctrl over `steps` steps of a constant unit position error along body axis
/// `axis`, seen from the nominal heading `psi_nom` turning at `r_nom`.
fn loop1_outputs(
    c: &ControllerConfig,
    axis: usize,
    steps: usize,
    psi_nom: f64,
    r_nom: f64,
) -> Vec<[f64; 2]> {
    let mut e = [0.0, 0.0];
    e[axis] = 1.0;
    let p_err = vessel_model::model::body_to_ned(psi_nom, e);
    let mut l = TranslationalKinematics::new(c);
    l.reset([0.0, 0.0], [0.0, 0.0]);
    let command = LoopOneCommand {
        p_com: [0.0, 0.0],
        psi_nom,
        r_nom,
        v_through: [0.0, 0.0],
        a_through: [0.0, 0.0],
    };
    (0..steps)
        .map(|_| {
            l.update(0.0, command, p_err, [0.0, 0.0], &Saturation::default())
                .v_ctrl
        })
        .collect()
}

#[test]
fn loop1_translational_kinematics() {
    let c = config();
    let dt = c.step;
    let r_nom = 0.0118; // the circle's turn rate: the off-diagonal terms must cancel it
    let psi_nom = 0.7;
    // Probe V_ctrl = -K_P1 R_b - K_I1 int R_b with unit errors along each body axis.
    let mut kp = DMatrix::zeros(2, 2);
    let mut ki = DMatrix::zeros(2, 2);
    for j in 0..2 {
        let u = loop1_outputs(&c, j, 2, psi_nom, r_nom);
        for i in 0..2 {
            kp[(i, j)] = -u[0][i];
            ki[(i, j)] = -(u[1][i] - u[0][i]) / dt;
        }
    }
    // State [int e; e]: d/dt int e = e, edot = S e + V_ctrl, S = [[0, r], [-r, 0]] (38).
    let s = DMatrix::from_row_slice(2, 2, &[0.0, r_nom, -r_nom, 0.0]);
    let mut a = DMatrix::zeros(4, 4);
    a.view_mut((0, 2), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    a.view_mut((2, 0), (2, 2)).copy_from(&(-&ki));
    a.view_mut((2, 2), (2, 2)).copy_from(&(s - &kp));
    let f = &c.guidance_outer.feedback;
    let w = |i: usize| f.omega_n[i].at(0.0).0;
    let mut want = designed(f.zeta[0], w(0)).to_vec();
    want.extend(designed(f.zeta[1], w(1)));
    assert_same_set(eigenvalues(a), want, "loop 1");
}

#[test]
fn loop2_translational_dynamics_surge() {
    let c = config();
    let dt = c.step;
    let m = c.surge_gain_mass();
    let r_nom = 0.0118;
    let probe = |u_err: f64, v_err: f64| {
        let mut l = TranslationalDynamics::new(&c);
        l.reset([0.0, 0.0]);
        let v_sen = [u_err, v_err];
        let free = Saturation::default();
        let [a, b] = [(); 2].map(|_| {
            l.update(
                0.0,
                &c.model,
                &VelocityCommand::default(),
                0.0,
                r_nom,
                v_sen,
                &free,
            )
            .force_ctrl
        });
        (a, b)
    };
    let (f1, f2) = probe(1.0, 0.0);
    let (kp, ki) = (-f1 / m, -(f2 - f1) / (m * dt));
    // The r_nom v_err term cancels the coupling of (39): u_err-dot = r v_err + F / m.
    let (fv, _) = probe(0.0, 1.0);
    assert!((fv / m + r_nom).abs() < 1e-12, "coupling term {}", fv / m);
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -ki, -kp]);
    let f = &c.guidance_inner.feedback;
    assert_same_set(
        eigenvalues(a),
        designed(f.zeta[0], f.omega_n[0].at(0.0).0).to_vec(),
        "loop 2 (surge)",
    );
}

#[test]
fn loop3_rotational_kinematics() {
    let c = config();
    let dt = c.step;
    let probe = |psi_err: f64| {
        let mut l = RotationalKinematics::new(&c);
        l.reset(0.0, 0.0);
        let a = l.update(0.0, 0.0, 0.0, 0.13, psi_err, &Saturation::default());
        let b = l.update(0.0, 0.0, 0.0, 0.13, psi_err, &Saturation::default());
        (a.r_ctrl, b.r_ctrl)
    };
    let (r1, r2) = probe(1e-3);
    let (kp, ki) = (-r1 / 1e-3, -(r2 - r1) / (1e-3 * dt));
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -ki, -kp]); // (40): psi_err-dot = r_ctrl
    let f = &c.steering_outer.feedback;
    assert_same_set(
        eigenvalues(a),
        designed(f.zeta, f.omega_n.at(0.0).0).to_vec(),
        "loop 3",
    );
}

#[test]
fn loop4_rotational_dynamics() {
    let c = config();
    let dt = c.step;
    let inertia = c.yaw_gain_inertia();
    let probe = |r_err: f64| {
        let mut l = RotationalDynamics::new(&c);
        l.reset(0.0);
        let free = Saturation::default();
        let [a, b] =
            [(); 2].map(|_| l.update(0.0, &c.model, [0.0, 0.0], [0.0, 0.0], 0.0, r_err, &free));
        (a.moment_ctrl, b.moment_ctrl)
    };
    let (n1, n2) = probe(1.0);
    let (kp, ki) = (-n1 / inertia, -(n2 - n1) / (inertia * dt));
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -ki, -kp]); // (41): r_err-dot = N / I_z
    let f = &c.steering_inner.feedback;
    assert_same_set(
        eigenvalues(a),
        designed(f.zeta, f.omega_n.at(0.0).0).to_vec(),
        "loop 4",
    );
}

#[test]
fn time_varying_bandwidth_keeps_the_designed_error_dynamics() {
    // (48)'s -wdot/w term: with w_n(t) scheduled, the integral gain changes so the
    // closed loop follows e'' + 2 zeta w e' + (w^2 - wdot/w) ... as designed. Check the
    // loop uses it: probe K_I at mid-ramp.
    let mut c = config();
    c.steering_inner.feedback.omega_n = mnl_tlc::gains::Bandwidth::Ramp {
        from: 0.2,
        to: 0.4,
        duration: 100.0,
    };
    let t = 50.0;
    let mut l = RotationalDynamics::new(&c);
    l.reset(0.0);
    let free = Saturation::default();
    let [a, b] = [(); 2].map(|_| l.update(t, &c.model, [0.0, 0.0], [0.0, 0.0], 0.0, 1.0, &free));
    let inertia = c.yaw_gain_inertia();
    let ki = -(b.moment_ctrl - a.moment_ctrl) / (inertia * c.step);
    let (w, wd) = c.steering_inner.feedback.omega_n.at(t);
    assert!(
        (ki - (w * w - wd / w)).abs() < 1e-9,
        "K_I {ki} vs {}",
        w * w - wd / w
    );
    assert!(wd > 0.0);
}

/// Gains (kp, ki, kii) of u = -kp e - ki int e - kii int int e from three steps of a
/// constant unit error: u1 = -kp, u2 = -kp - ki dt, u3 = -kp - 2 ki dt - kii dt^2.
fn three_gains(u: [f64; 3], dt: f64) -> (f64, f64, f64) {
    (
        -u[0],
        -(u[1] - u[0]) / dt,
        -(u[2] - 2.0 * u[1] + u[0]) / (dt * dt),
    )
}

fn type2_config() -> ControllerConfig {
    let mut c = config();
    c.type2_kinematics = true;
    c
}

/// The designed Type-II set: the PI pair and a real pole at -w_n (C21).
fn designed_type2(zeta: f64, w: f64) -> Vec<Complex<f64>> {
    let mut want = designed(zeta, w).to_vec();
    want.push(Complex::new(-w, 0.0));
    want
}

#[test]
fn loop1_type2_has_the_pi_pair_and_a_real_pole_per_channel() {
    let c = type2_config();
    let (dt, r_nom, psi_nom) = (c.step, 0.0118, 0.7);
    let mut k = [
        DMatrix::zeros(2, 2),
        DMatrix::zeros(2, 2),
        DMatrix::zeros(2, 2),
    ];
    for j in 0..2 {
        let u = loop1_outputs(&c, j, 3, psi_nom, r_nom);
        for i in 0..2 {
            let (kp, ki, kii) = three_gains([u[0][i], u[1][i], u[2][i]], dt);
            k[0][(i, j)] = kp;
            k[1][(i, j)] = ki;
            k[2][(i, j)] = kii;
        }
    }
    // State [int int e; int e; e]; edot = S e + V_ctrl (38).
    let s = DMatrix::from_row_slice(2, 2, &[0.0, r_nom, -r_nom, 0.0]);
    let mut a = DMatrix::zeros(6, 6);
    a.view_mut((0, 2), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    a.view_mut((2, 4), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    a.view_mut((4, 0), (2, 2)).copy_from(&(-&k[2]));
    a.view_mut((4, 2), (2, 2)).copy_from(&(-&k[1]));
    a.view_mut((4, 4), (2, 2)).copy_from(&(s - &k[0]));
    let f = &c.guidance_outer.feedback;
    let mut want = designed_type2(f.zeta[0], f.omega_n[0].at(0.0).0);
    want.extend(designed_type2(f.zeta[1], f.omega_n[1].at(0.0).0));
    assert_same_set(eigenvalues(a), want, "loop 1, Type II");
}

#[test]
fn loop3_type2_has_the_pi_pair_and_a_real_pole() {
    let c = type2_config();
    let mut l = RotationalKinematics::new(&c);
    l.reset(0.0, 0.0);
    let psi_err = 1e-3;
    let u: Vec<f64> = (0..3)
        .map(|_| {
            l.update(0.0, 0.0, 0.0, 0.13, psi_err, &Saturation::default())
                .r_ctrl
                / psi_err
        })
        .collect();
    let (kp, ki, kii) = three_gains([u[0], u[1], u[2]], c.step);
    // (40): psi_err-dot = r_ctrl; state [int int e, int e, e].
    let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -kii, -ki, -kp]);
    let f = &c.steering_outer.feedback;
    assert_same_set(
        eigenvalues(a),
        designed_type2(f.zeta, f.omega_n.at(0.0).0),
        "loop 3, Type II",
    );
}
