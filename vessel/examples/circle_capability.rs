//! What circle the vessel can hold in a sea: the capability (docs/controller.md C31) of
//! circles of other radii and speeds than the paper's, against a current alone and
//! against the `moderate` sea state scaled. A circle turns through every heading, so one
//! direction stands for all of them. It answers what it would take for the issue's
//! `moderate` circle to be followable at all.
//!
//! `cargo run --release -p vessel --example circle_capability`

use rayon::prelude::*;
use runtime::capability::{strongest, Push};
use trajectory::{Trajectory, TrajectoryConfig};
use vessel_model::environment::SeaState;
use vessel_model::VesselParams;

const RADII_M: [f64; 5] = [5.5, 11.0, 16.5, 22.0, 33.0];
const SPEEDS_M_S: [f64; 7] = [0.08, 0.13, 0.2, 0.25, 0.3, 0.35, 0.4];

fn main() {
    let vessel = VesselParams::default();
    let cells: Vec<(f64, f64)> = RADII_M
        .iter()
        .flat_map(|r| SPEEDS_M_S.iter().map(move |u| (*r, *u)))
        .collect();
    let limits: Vec<(f64, f64)> = cells
        .par_iter()
        .map(|&(radius, speed)| {
            let path =
                Trajectory::new(&TrajectoryConfig::circle(radius, speed)).expect("a valid circle");
            // Two laps at least, and the paper's 2000 s where that is longer.
            let duration = (2.0 * std::f64::consts::TAU * radius / speed).max(2000.0);
            let limit = |push| strongest(push, 0.0, &path, duration, &vessel).value;
            (
                Push::Current.full_scale(limit(Push::Current)),
                limit(Push::Sea(SeaState::Moderate)),
            )
        })
        .collect();
    println!(
        "Circle capability: full-scale current [m/s] / factor on the `moderate` sea (1 = moderate itself)\n"
    );
    let header: Vec<String> = SPEEDS_M_S.iter().map(|u| format!("{u} m/s")).collect();
    println!("| radius | {} |", header.join(" | "));
    println!("|---|{}", "---|".repeat(SPEEDS_M_S.len()));
    for (i, radius) in RADII_M.iter().enumerate() {
        let row: Vec<String> = limits[i * SPEEDS_M_S.len()..(i + 1) * SPEEDS_M_S.len()]
            .iter()
            .map(|(current, sea)| format!("{current:.2} / {sea:.2}"))
            .collect();
        println!("| {radius} m | {} |", row.join(" | "));
    }
}
