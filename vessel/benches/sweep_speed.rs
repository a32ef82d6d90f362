//! How `vessel sweep` scales with threads: the same seeded campaign on one thread and on
//! every core, interleaved so both see the same machine, and their ratio. The issue asks
//! for at least 1.8x on 2 cores. Draws are independent simulations; what keeps the ratio
//! under the core count is the last draws' tail (a draw that loses the boat takes several
//! times a calm one) and whatever else shares the machine.
//!
//! `cargo bench -p vessel --bench sweep_speed`

use std::time::Instant;

use runtime::mission::Scenario;
use vessel::sweep::{self, SweepPlan};
use vessel_model::environment::SeaState;

/// Repetitions of each thread count; the medians are printed.
const RUNS: usize = 5;

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // The CLI's campaign (both paths, calm and moderate), shortened so a run takes seconds.
    let plan = SweepPlan {
        draws: 40,
        seed: 0,
        duration: 600.0,
        scenarios: vec![Scenario::Circle, Scenario::Sine],
        sea_states: vec![SeaState::Calm, SeaState::Moderate],
        controller_file: None,
    };
    let pools = [1, cores].map(|threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
    });
    let simulated = plan.draws as f64 * plan.duration;
    let (mut walls, mut ratios) = ([Vec::new(), Vec::new()], Vec::new());
    for _ in 0..RUNS {
        let mut wall = [0.0; 2];
        for (i, pool) in pools.iter().enumerate() {
            let started = Instant::now();
            let outcomes = sweep::run(&plan, pool, |_| {});
            wall[i] = started.elapsed().as_secs_f64();
            assert_eq!(outcomes.len(), plan.draws);
            walls[i].push(wall[i]);
        }
        ratios.push(wall[0] / wall[1]);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        (v[v.len() / 2], v[0], v[v.len() - 1])
    };
    for (i, threads) in [1, cores].iter().enumerate() {
        let (w, lo, hi) = median(&mut walls[i]);
        println!(
            "vessel sweep, {} draws of {} s on {threads} thread(s): median {w:.2} s wall (min {lo:.2}, max {hi:.2}, {RUNS} runs), {:.0} simulated s per wall s",
            plan.draws,
            plan.duration,
            simulated / w
        );
    }
    let (r, lo, hi) = median(&mut ratios);
    println!(
        "speed-up on {cores} threads against 1, run by run: median {r:.2}x (min {lo:.2}, max {hi:.2}); the issue asks for 1.8x on 2 cores"
    );
}
