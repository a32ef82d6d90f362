//! Speed of the in-process simulation: simulated seconds per wall second for the paper's
//! 2000 s circle, and the time of one controller step against one plant step (RK4 of the
//! 10-state vessel) measured in the same run, so the ratio survives a noisy machine.
//!
//! `cargo bench -p vessel --bench sim_speed`

use std::hint::black_box;
use std::time::Instant;

use controller_proc::node::{measurement_of, reference_of};
use hdrhistogram::Histogram;
use mnl_tlc::{ControllerConfig, MnlTlc};
use plant_proc::node::state_sample;
use reference_proc::reference_sample;
use services::Header;
use trajectory::{Trajectory, TrajectoryConfig};
use vessel::sim::{simulate, simulate_summary, SimConfig};
use vessel_model::{ActuatorInput, Vessel, VesselParams};

fn main() {
    let config = SimConfig::with(
        "circle",
        TrajectoryConfig::paper_circle(),
        ControllerConfig::default(),
        VesselParams::default(),
        2000.0,
    );
    // Interleaved, so both ways see the same machine: the run as `vessel sim` does it
    // (every step reduced, every 10th row kept), and simulate() keeping every row.
    let (mut summarised, mut every_row, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..7 {
        let started = Instant::now();
        black_box(baseline(200_000));
        let baseline_wall = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let summary = simulate_summary(&config, 531.7, 10, |_| {}).unwrap();
        let wall = started.elapsed().as_secs_f64();
        black_box(summary.rows.len());
        summarised.push(config.duration / wall);
        ratios.push(wall / baseline_wall);
        let started = Instant::now();
        let rows = simulate(&config, |_| {}).unwrap();
        every_row.push(config.duration / started.elapsed().as_secs_f64());
        black_box(rows.len());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        (v[v.len() / 2], v[0], v[v.len() - 1])
    };
    let (rate, lo, hi) = median(&mut summarised);
    println!(
        "vessel sim, circle 2000 s (controller + plant, metrics of every step, every 10th row kept): median {rate:.0} simulated s per wall s (min {lo:.0}, max {hi:.0}, 7 runs)"
    );
    let (rate, lo, hi) = median(&mut every_row);
    println!(
        "  the same keeping every row (simulate(), as the tests do): median {rate:.0} simulated s per wall s (min {lo:.0}, max {hi:.0})"
    );
    let (ratio, lo, hi) = median(&mut ratios);
    println!(
        "  vessel sim against the baseline (200 000 RK4 steps of a fixed 10-state pendulum chain, run just before each): median {ratio:.2}x its time (min {lo:.2}, max {hi:.2})"
    );

    // One controller step and one plant step, interleaved so both see the same machine.
    let trajectory = Trajectory::new(&TrajectoryConfig::paper_circle()).unwrap();
    let mut controller = MnlTlc::new(ControllerConfig::default()).unwrap();
    let mut plant = Vessel::new(VesselParams::default(), Default::default()).unwrap();
    let mut controller_ns = Histogram::<u64>::new_with_bounds(1, 10_000_000, 3).unwrap();
    let mut plant_ns = Histogram::<u64>::new_with_bounds(1, 10_000_000, 3).unwrap();
    for k in 0..200_000u64 {
        let t = k as f64 * 0.01;
        let reference = reference_of(&reference_sample(&trajectory.at(t), k));
        let state = state_sample(plant.state(), Header::new(k, t), 0);
        let measured = measurement_of(&state);
        let started = Instant::now();
        let out = black_box(controller.step(black_box(&reference), black_box(&measured)));
        let controller_elapsed = started.elapsed();
        let input = ActuatorInput {
            shaft_speed: out.allocation.shaft_speed,
            rudder_angle: out.allocation.rudder_angle,
        };
        let started = Instant::now();
        black_box(plant.step(black_box(input), 0.01).unwrap());
        let plant_elapsed = started.elapsed();
        if k >= 1000 {
            controller_ns
                .record(controller_elapsed.as_nanos().max(1) as u64)
                .unwrap();
            plant_ns
                .record(plant_elapsed.as_nanos().max(1) as u64)
                .unwrap();
        }
    }
    for (name, h) in [
        ("controller step (MnlTlc::step)", &controller_ns),
        ("plant RK4 step (baseline)", &plant_ns),
    ] {
        println!(
            "{name:32} p50 {:>6} ns  p99 {:>6} ns  p99.9 {:>6} ns  max {:>8} ns  ({} samples)",
            h.value_at_quantile(0.5),
            h.value_at_quantile(0.99),
            h.value_at_quantile(0.999),
            h.max(),
            h.len()
        );
    }
    println!(
        "controller / plant step, p50: {:.2}",
        controller_ns.value_at_quantile(0.5) as f64 / plant_ns.value_at_quantile(0.5) as f64
    );
}

/// A fixed workload of the same kind (RK4, a little trigonometry per stage), none of the
/// project's code: the machine's speed of the moment, to divide the figures above by.
fn baseline(steps: usize) -> f64 {
    const N: usize = 10;
    let derivative = |x: &[f64; N]| {
        let mut d = [0.0; N];
        for i in 0..N / 2 {
            let (angle, rate) = (x[2 * i], x[2 * i + 1]);
            let coupling = if i > 0 { x[2 * i - 2] - angle } else { 0.0 };
            d[2 * i] = rate;
            d[2 * i + 1] = -9.81 * angle.sin() - 0.1 * rate + 0.5 * coupling;
        }
        d
    };
    let mut x = [0.1; N];
    let dt = 0.01;
    for _ in 0..steps {
        let k1 = derivative(&x);
        let k2 = derivative(&std::array::from_fn(|i| x[i] + 0.5 * dt * k1[i]));
        let k3 = derivative(&std::array::from_fn(|i| x[i] + 0.5 * dt * k2[i]));
        let k4 = derivative(&std::array::from_fn(|i| x[i] + dt * k3[i]));
        for i in 0..N {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        x = black_box(x);
    }
    x.iter().sum()
}
