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
    write_json(&dir.join("metrics.json"), &serde_json::to_value(metrics)?)
}

/// metrics.json with the stretches of the path the vessel could not follow beside the
/// figures (docs/controller.md C20): an empty list for a feasible path.
pub fn write_metrics_of_path(
    dir: &Path,
    metrics: &Metrics,
    infeasible: &[runtime::feasibility::Infeasible],
) -> Result<()> {
    let mut value = serde_json::to_value(metrics)?;
    if let serde_json::Value::Object(fields) = &mut value {
        fields.insert("path_infeasible".into(), serde_json::to_value(infeasible)?);
    }
    write_json(&dir.join("metrics.json"), &value)
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Draws the four figures, and a fifth of the disturbances when there are any. A plot that cannot be drawn (no font on the machine, say) is
/// reported, not fatal: the numbers are already on disk.
pub fn write_plots(
    dir: &Path,
    label: &str,
    rows: &[TraceRow],
    shaft_limit: f64,
    rudder_limit: f64,
) -> Vec<String> {
    type Draw<'a> = Box<dyn Fn(&Path) -> Result<(), Box<dyn std::error::Error>> + 'a>;
    let mut plots: Vec<(&str, Draw)> = vec![
        (
            "trajectory.png",
            Box::new(|p| plots::trajectory(p, &format!("{label}: track"), rows)),
        ),
        (
            "position_errors.png",
            Box::new(|p| {
                let title = format!("{label}: position and heading errors");
                plots::position_errors(p, &title, rows)
            }),
        ),
        (
            "velocities.png",
            Box::new(|p| plots::velocities(p, &format!("{label}: velocity tracking"), rows)),
        ),
        (
            "actuators.png",
            Box::new(|p| {
                let title = format!("{label}: actuator commands and sideslip");
                plots::actuators(p, &title, rows, shaft_limit, rudder_limit)
            }),
        ),
    ];
    if plots::has_environment(rows) {
        plots.push((
            "environment.png",
            Box::new(|p| {
                let title = format!("{label}: disturbances, rudder and the current estimate");
                plots::environment(p, &title, rows, rudder_limit)
            }),
        ));
    }
    let mut failures = Vec::new();
    for (name, draw) in plots {
        if let Err(e) = write_whole(&dir.join(name), |p| draw(p)) {
            failures.push(format!("{name}: {e}"));
        }
    }
    failures
}

/// Draws into a temporary file beside `path` and renames it into place only when the
/// drawing succeeded: a plot that cannot be drawn is not written, and never replaces a
/// good one with a blank.
pub fn write_whole(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), Box<dyn std::error::Error>> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("plot.png");
    // The extension stays last: the PNG encoder is chosen by it.
    let tmp = path.with_file_name(format!(".{name}.partial.png"));
    match draw(&tmp) {
        Ok(()) => Ok(std::fs::rename(&tmp, path)?),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod plot_file_tests {
    use super::*;

    #[test]
    fn a_plot_that_fails_is_not_written_and_keeps_the_good_one() {
        let dir = std::env::temp_dir().join(format!("plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        std::fs::write(&path, b"good").unwrap();
        let failed = write_whole(&path, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err("cannot draw".into())
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"good");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no partial file left"
        );
        write_whole(&path, |tmp| Ok(std::fs::write(tmp, b"new")?)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_embedded_font_draws_every_plot() {
        let dir = std::env::temp_dir().join(format!("plots-font-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows: Vec<TraceRow> = (0..100)
            .map(|k| TraceRow {
                t: k as f64,
                u: 0.1,
                ..Default::default()
            })
            .collect();
        let failures = write_plots(&dir, "test", &rows, 16.0, 0.5);
        assert!(failures.is_empty(), "{failures:?}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 4);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// `value` to `decimals` places, without the minus of a negative number that rounds to
/// zero: a sine's mean sideslip of -0.001 deg reads 0.00, not -0.00.
pub fn fixed(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => text,
    }
}

#[cfg(test)]
mod fixed_tests {
    use super::fixed;

    #[test]
    fn a_negative_that_rounds_to_zero_loses_its_minus() {
        assert_eq!(fixed(-0.001, 2), "0.00");
        assert_eq!(fixed(-0.0, 1), "0.0");
        assert_eq!(fixed(-0.005, 2), "-0.01");
        assert_eq!(fixed(-10.92, 2), "-10.92");
        assert_eq!(fixed(1.23456, 3), "1.235");
        assert_eq!(fixed(f64::NAN, 2), "NaN");
    }
}
