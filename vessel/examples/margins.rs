//! Stability margins of the kinematics loops, Type I against Type II (docs/controller.md
//! C21): loop 1's surge channel on loop 2, and loop 3 on loop 4, each linearised on a
//! straight path (r_nom = 0) with the inner loop closed by its own nominal part
//! (`mnl_tlc::margins`), and on an ideal inner loop beside it.
//!
//! `cargo run --release -p vessel --example margins [CONTROLLER_OVERLAY]`

use anyhow::{Context, Result};
use mnl_tlc::margins::{kinematics_loops, Margins};
use mnl_tlc::ControllerConfig;

fn main() -> Result<()> {
    let config = match std::env::args().nth(1) {
        None => ControllerConfig::default(),
        Some(path) => {
            let text =
                std::fs::read_to_string(&path).with_context(|| format!("cannot read {path}"))?;
            runtime::resolve::controller_overlay(&text, path.as_ref())?
        }
    };
    println!("| loop, inner loop | type | crossover [rad/s] | phase margin [deg] | delay margin [s] | gain margin up / down [dB] |");
    println!("|---|---|---|---|---|---|");
    for type2 in [false, true] {
        for (name, channel) in kinematics_loops(&config, type2) {
            for (label, channel) in [("designed", channel), ("ideal", channel.with_ideal_inner())] {
                let m = channel.margins().context("no gain crossover")?;
                let kind = if type2 { "II" } else { "I" };
                println!("| {name}, {label} | {kind} | {} |", row(&m));
            }
        }
    }
    Ok(())
}

fn row(m: &Margins) -> String {
    let db = |g: Option<f64>| g.map_or("none".to_owned(), |g| format!("{:+.1}", 20.0 * g.log10()));
    format!(
        "{:.5} | {:.1} | {:.1} | {} / {}",
        m.crossover,
        m.phase_margin.to_degrees(),
        m.delay_margin,
        db(m.gain_margin_up),
        db(m.gain_margin_down)
    )
}
