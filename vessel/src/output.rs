//! Writing a run to disk: trace.csv, metrics.json and the plots, the same for a
//! simulated run and (later) a recorded live run.

use std::fs;
use std::path::Path;

use anyhow::{Context, Result};

use crate::metrics::Metrics;
use crate::plots;
use crate::trace::TraceRow;

/// Writes `trace.csv` with every `trace_every`-th row (and the last).
pub fn write_trace(dir: &Path, rows: &[TraceRow], trace_every: usize) -> Result<()> {
    let path = dir.join("trace.csv");
    let mut writer = csv::Writer::from_path(&path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    let stride = trace_every.max(1);
    for (i, row) in rows.iter().enumerate() {
        if i % stride == 0 || i + 1 == rows.len() {
            writer.serialize(row)?;
        }
    }
    writer.flush()?;
    Ok(())
}

pub fn write_metrics(dir: &Path, metrics: &Metrics) -> Result<()> {
    let path = dir.join("metrics.json");
    fs::write(&path, serde_json::to_string_pretty(metrics)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Draws the four figures. A plot that cannot be drawn (no font on the machine, say) is
/// reported, not fatal: the numbers are already on disk.
pub fn write_plots(
    dir: &Path,
    label: &str,
    rows: &[TraceRow],
    shaft_limit: f64,
    rudder_limit: f64,
) -> Vec<String> {
    let mut failures = Vec::new();
    let mut attempt = |name: &str, result: Result<(), Box<dyn std::error::Error>>| {
        if let Err(e) = result {
            failures.push(format!("{name}: {e}"));
        }
    };
    attempt(
        "trajectory.png",
        plots::trajectory(
            &dir.join("trajectory.png"),
            &format!("{label}: track"),
            rows,
        ),
    );
    attempt(
        "position_errors.png",
        plots::position_errors(
            &dir.join("position_errors.png"),
            &format!("{label}: position and heading errors"),
            rows,
        ),
    );
    attempt(
        "velocities.png",
        plots::velocities(
            &dir.join("velocities.png"),
            &format!("{label}: velocity tracking"),
            rows,
        ),
    );
    attempt(
        "actuators.png",
        plots::actuators(
            &dir.join("actuators.png"),
            &format!("{label}: actuator commands and sideslip"),
            rows,
            shaft_limit,
            rudder_limit,
        ),
    );
    failures
}
