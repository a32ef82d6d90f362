//! The latency distributions as one PNG of four panels: latency against percentile, both
//! on log axes, the way HdrHistogram plots are read (tails to the right). One-way runs,
//! one panel per payload; sensor to actuator; and the controller's wake-up lateness
//! beside the plain `clock_nanosleep` baseline.

use std::path::Path;

use plotters::prelude::*;

/// DejaVu Sans, embedded (`assets/fonts/LICENSE-DejaVu.txt`): no fontconfig, FreeType or
/// system font needed.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

use crate::report::Row;

/// One colour per mechanism, the same in every panel.
fn color_of(mechanism: &str) -> RGBColor {
    // The hops beside the loop: busy-poll's hue, lighter.
    if mechanism == crate::report::HOPS_BESIDE_LOOP {
        return RGBColor(120, 190, 235);
    }
    const PALETTE: [(&str, RGBColor); 6] = [
        ("floor", RGBColor(40, 40, 40)),
        ("iceoryx2 busy-poll", RGBColor(31, 119, 180)),
        ("iceoryx2 WaitSet", RGBColor(255, 127, 14)),
        ("iceoryx2 controller", RGBColor(44, 160, 44)),
        ("Unix", RGBColor(214, 39, 40)),
        ("UDP", RGBColor(148, 103, 189)),
    ];
    // Through `vessel launch`: the bare loop's hue, darker (100 Hz) or orange (1 kHz).
    if mechanism.starts_with("launched") {
        return if mechanism.contains(" 100 Hz") {
            RGBColor(23, 60, 120)
        } else {
            RGBColor(255, 127, 14)
        };
    }
    if mechanism.contains("sleep alone") {
        return if mechanism.contains(" 100 Hz") {
            RGBColor(140, 190, 230)
        } else {
            RGBColor(150, 215, 140)
        };
    }
    if mechanism.starts_with("closed loop 100 ") || mechanism.starts_with("controller 100 ") {
        return RGBColor(31, 119, 180);
    }
    if mechanism.starts_with("closed loop") || mechanism.starts_with("controller") {
        return RGBColor(44, 160, 44);
    }
    if mechanism.contains("baseline 100 ") {
        return RGBColor(140, 86, 75);
    }
    if mechanism.contains("baseline") {
        return RGBColor(214, 39, 40);
    }
    PALETTE
        .iter()
        .find(|(prefix, _)| mechanism.starts_with(prefix))
        .map_or(RGBColor(127, 127, 127), |(_, c)| *c)
}

/// "99.9" for x = 1000: the percentile whose x is 1 / (1 - q).
fn percentile_label(x: f64) -> String {
    let q = 100.0 * (1.0 - 1.0 / x);
    let text = format!("{q:.4}");
    text.trim_end_matches('0').trim_end_matches('.').to_owned()
}

type Curve = (String, RGBColor, Vec<(f64, f64)>);

fn curve(r: &Row, label: String) -> Curve {
    let h = r.histogram.to_histogram();
    let n = h.len().max(2) as f64;
    let points = (0..=300)
        .map(|i| {
            // From p0 to the last quantile the sample count resolves, dense in the tail.
            let x = n.powf(i as f64 / 300.0);
            let q = 1.0 - 1.0 / x;
            (x, (h.value_at_quantile(q) as f64 / 1e3).max(MIN_US))
        })
        .collect();
    (label, color_of(&r.mechanism), points)
}

/// Latencies below this are drawn on it (a wake-up ahead of time is recorded as 1 ns).
const MIN_US: f64 = 0.05;

fn panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    curves: Vec<Curve>,
) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{title}: {e}");
    if curves.is_empty() {
        return Ok(());
    }
    let x_max = curves
        .iter()
        .flat_map(|(_, _, p)| p.last().map(|&(x, _)| x))
        .fold(10.0f64, f64::max);
    let y_max = curves
        .iter()
        .flat_map(|(_, _, p)| p.iter().map(|&(_, y)| y))
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        // Headroom above the curves for the legend.
        .build_cartesian_2d(
            (1.0f64..x_max).log_scale(),
            (MIN_US..y_max * 60.0).log_scale(),
        )
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency [us]")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| {
            if *y >= 1.0 {
                format!("{y:.0}")
            } else {
                format!("{y}")
            }
        })
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| fail(&e))?;
    for (label, color, points) in curves {
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| fail(&e))?;
    Ok(())
}

/// Draws the four panels from the bench's rows.
/// A plot that cannot be drawn is not written: it is drawn beside `path` and renamed.
pub fn distributions(path: &Path, rows: &[Row]) -> Result<(), String> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("plot.png");
    let tmp = path.with_file_name(format!(".{name}.partial.png"));
    let drawn = draw_distributions(&tmp, rows)
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drawn
}

fn draw_distributions(path: &Path, rows: &[Row]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| fail(&"the embedded font does not parse"))?;
    let root = BitMapBackend::new(path, (1600, 1100)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let panels = root.split_evenly((2, 2));
    let with_samples = |r: &&Row| r.latency.count > 0;
    let mut payloads: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| r.measures == "one-way") {
        if !payloads.contains(&r.payload.as_str()) {
            payloads.push(&r.payload);
        }
    }
    for (i, payload) in payloads.iter().take(2).enumerate() {
        let curves = rows
            .iter()
            .filter(with_samples)
            .filter(|r| r.measures == "one-way" && r.payload == *payload)
            .map(|r| curve(r, r.mechanism.clone()))
            .collect();
        panel(&panels[i], &format!("one-way, {payload}"), curves)?;
    }
    let s2a = rows
        .iter()
        .filter(with_samples)
        .filter(|r| r.measures == "sensor to actuator")
        .map(|r| curve(r, r.mechanism.clone()))
        .collect();
    panel(
        &panels[2],
        "sensor to actuator, through the process set",
        s2a,
    )?;
    let wake = rows
        .iter()
        .filter(with_samples)
        .filter(|r| matches!(r.measures.as_str(), "wake-up lateness" | "sleep lateness"))
        .map(|r| curve(r, r.mechanism.clone()))
        .collect();
    panel(
        &panels[3],
        "wake-up lateness: controller vs plain clock_nanosleep",
        wake,
    )?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_labels_read_as_percentiles() {
        assert_eq!(percentile_label(1.0), "0");
        assert_eq!(percentile_label(10.0), "90");
        assert_eq!(percentile_label(1000.0), "99.9");
        assert_eq!(percentile_label(10_000.0), "99.99");
    }
}
