//! PNG plots of a run, like the paper's Figs. 8-11: the 2-D track against the reference,
//! position errors, velocity tracking, actuator commands with their limits.
//! Angles are shown in degrees, and labelled so.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// DejaVu Sans, embedded (its licence: `assets/fonts/LICENSE-DejaVu.txt`): the plots need
/// no fontconfig, FreeType or system font.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Below this speed through the water (m/s) the sideslip is not plotted.
const MIN_SIDESLIP_SPEED: f64 = 0.01;

/// Registers the embedded font as "sans-serif", once per process.
fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Fails only if the font does not parse, which a test would show.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

use crate::trace::TraceRow;

/// Most points drawn per series; longer series are thinned evenly.
const MAX_POINTS: usize = 4000;

struct Series {
    label: &'static str,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

struct Panel {
    y_label: &'static str,
    series: Vec<Series>,
    /// Horizontal lines (limits), drawn dashed in red.
    limits: Vec<f64>,
    /// Whether the vertical range is that of the bulk of the samples (all but the
    /// [`OUTLIER_SHARE`] at either end) rather than of every one, where the rest would
    /// squeeze the bulk into less than 1 / [`BULK_SQUEEZE`] of the panel.
    bulk_range: bool,
}

const REFERENCE: RGBColor = RGBColor(40, 40, 40);
const VESSEL: RGBColor = RGBColor(31, 119, 180);
const COMMAND: RGBColor = RGBColor(255, 127, 14);
const THIRD: RGBColor = RGBColor(44, 160, 44);
const LIMIT: RGBColor = RGBColor(214, 39, 40);

fn thin(rows: &[TraceRow], f: impl Fn(&TraceRow) -> (f64, f64)) -> Vec<(f64, f64)> {
    let stride = rows.len().div_ceil(MAX_POINTS).max(1);
    let mut points: Vec<(f64, f64)> = rows.iter().step_by(stride).map(&f).collect();
    if let Some(last) = rows.last() {
        points.push(f(last));
    }
    points
}

fn series(
    rows: &[TraceRow],
    label: &'static str,
    color: RGBColor,
    f: impl Fn(&TraceRow) -> f64,
) -> Series {
    Series {
        label,
        color,
        points: thin(rows, |r| (r.t, f(r))),
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    // A flat series (no wind, say: its force is zero throughout) gets a span of its
    // own; a pad of 1e-6 had every tick of the axis labelled "0.0".
    if hi - lo <= 1e-9 * hi.abs().max(lo.abs()).max(1.0) {
        let pad = (hi.abs() * 0.1).max(1.0);
        return (lo - pad, hi + pad);
    }
    let pad = (hi - lo) * 0.06;
    (lo - pad, hi + pad)
}

/// Share of the samples at either end left out of a [`Panel::bulk_range`] panel's range.
const OUTLIER_SHARE: f64 = 0.005;

/// How many times wider than the bulk all the samples must spread before a
/// [`Panel::bulk_range`] panel cuts its range to the bulk.
const BULK_SQUEEZE: f64 = 2.0;

/// The vertical range of a panel, and the span of the samples left outside it (only for
/// a bulk-range panel that left some out).
fn panel_y_range(panel: &Panel) -> ((f64, f64), Option<(f64, f64)>) {
    let values = || {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
    };
    let all = range(values().chain(panel.limits.iter().copied()));
    if !panel.bulk_range {
        return (all, None);
    }
    let mut sorted: Vec<f64> = values().collect();
    sorted.sort_by(f64::total_cmp);
    let Some(last) = sorted.len().checked_sub(1) else {
        return (all, None);
    };
    let cut = (OUTLIER_SHARE * sorted.len() as f64) as usize;
    let (lo, hi) = (sorted[cut], sorted[last - cut]);
    // Only outliers that would squeeze the rest into a fraction of the panel are cut.
    if sorted[last] - sorted[0] <= BULK_SQUEEZE * (hi - lo) {
        return (all, None);
    }
    let bulk = range([lo, hi].into_iter().chain(panel.limits.iter().copied()));
    (bulk, Some((sorted[0], sorted[last])))
}

/// A tick's label as plotters prints an f64 axis, but with a tick that is zero up to the
/// rounding of the tick arithmetic printed "0.0", not "-0.0".
fn tick_label(value: f64, span: f64) -> String {
    let value = if value.abs() <= 1e-6 * span {
        0.0
    } else {
        value
    };
    plotters::data::float::FloatPrettyPrinter {
        allow_scientific: false,
        min_decimal: 1,
        max_decimal: 5,
    }
    .print(value)
}

/// The plotting area of a [`stacked`] panel, px (its 1100 x 260 less the label areas and
/// margins), and a legend's make-up at 14 px type: a row per series, about 7 px a
/// character and 40 px of swatch and padding.
const PLOT_PX: (f64, f64) = (1014.0, 208.0);
const LEGEND_ROW_PX: f64 = 18.0;
const LEGEND_CHAR_PX: f64 = 7.0;

/// The corner of the panel (or the middle of a side) where the legend hides the fewest
/// points: upper right when they tie, then the other corners.
fn legend_corner(panel: &Panel, (t0, t1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    let longest = panel
        .series
        .iter()
        .map(|s| s.label.len())
        .max()
        .unwrap_or(0);
    let width = ((longest as f64 * LEGEND_CHAR_PX + 40.0) / PLOT_PX.0).min(1.0);
    let height = ((panel.series.len() as f64 * LEGEND_ROW_PX + 12.0) / PLOT_PX.1).min(1.0);
    // Where along an axis, as a share of it: 0 the low end, 0.5 the middle, 1 the high.
    let inside = |f: f64, share: f64, at: f64| (f - at).abs() <= share * (0.5 + (at - 0.5).abs());
    let corners = [
        (SeriesLabelPosition::UpperRight, 1.0, 1.0),
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0),
        (SeriesLabelPosition::LowerRight, 1.0, 0.0),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
        (SeriesLabelPosition::MiddleRight, 1.0, 0.5),
        (SeriesLabelPosition::MiddleLeft, 0.0, 0.5),
    ];
    let hidden = |across: f64, up: f64| {
        let points = panel.series.iter().flat_map(|s| s.points.iter());
        points
            .filter(|p| {
                inside((p.0 - t0) / (t1 - t0), width, across)
                    && inside((p.1 - y0) / (y1 - y0), height, up)
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|&(_, across, up)| hidden(across, up))
        .map_or(SeriesLabelPosition::UpperRight, |c| c.0)
}

fn stacked(path: &Path, title: &str, panels: &[Panel]) -> Result<(), Box<dyn std::error::Error>> {
    let height = 260 * panels.len() as u32 + 40;
    font();
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (t0, t1) = range(
            panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0)),
        );
        let ((y0, y1), outside) = panel_y_range(panel);
        let x_desc = match outside {
            None => "mission time [s]".to_string(),
            Some((lo, hi)) => format!(
                "mission time [s]     (the range holds {:.0} % of the samples; all lie in {lo:.1} .. {hi:.1})",
                100.0 * (1.0 - 2.0 * OUTLIER_SHARE)
            ),
        };
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(panel.y_label)
            .y_label_formatter(&|v| tick_label(*v, y1 - y0))
            .label_style(("sans-serif", 14))
            .draw()?;
        for s in &panel.series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))?
                .label(s.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        for &limit in &panel.limits {
            chart.draw_series(DashedLineSeries::new(
                vec![(t0, limit), (t1, limit)],
                6,
                4,
                LIMIT.stroke_width(1),
            ))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(legend_corner(panel, (t0, t1), (y0, y1)))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// The vessel's track against the reference, north up, equal scales.
pub fn trajectory(
    path: &Path,
    title: &str,
    rows: &[TraceRow],
) -> Result<(), Box<dyn std::error::Error>> {
    font();
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (e0, e1) = range(rows.iter().flat_map(|r| [r.y, r.y_nom]));
    let (n0, n1) = range(rows.iter().flat_map(|r| [r.x, r.x_nom]));
    let half = 0.5 * (e1 - e0).max(n1 - n0);
    let (ec, nc) = (0.5 * (e0 + e1), 0.5 * (n0 + n1));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(ec - half..ec + half, nc - half..nc + half)?;
    chart
        .configure_mesh()
        .x_desc("east y [m]")
        .y_desc("north x [m]")
        .label_style(("sans-serif", 14))
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            thin(rows, |r| (r.y_nom, r.x_nom)),
            REFERENCE.stroke_width(2),
        ))?
        .label("reference P_nom")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], REFERENCE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            thin(rows, |r| (r.y, r.x)),
            VESSEL.stroke_width(2),
        ))?
        .label("vessel")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], VESSEL.stroke_width(2)));
    if let Some(first) = rows.first() {
        chart.draw_series(std::iter::once(Circle::new(
            (first.y, first.x),
            5,
            VESSEL.filled(),
        )))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

pub fn position_errors(
    path: &Path,
    title: &str,
    rows: &[TraceRow],
) -> Result<(), Box<dyn std::error::Error>> {
    stacked(
        path,
        title,
        &[
            Panel {
                y_label: "along-track x_b [m]",
                series: vec![series(rows, "x_b error", VESSEL, |r| r.e_xb)],
                limits: vec![],
                bulk_range: false,
            },
            Panel {
                y_label: "cross-track y_b [m]",
                series: vec![series(rows, "y_b error", VESSEL, |r| r.e_yb)],
                limits: vec![],
                bulk_range: false,
            },
            Panel {
                y_label: "heading error [deg]",
                series: vec![
                    series(rows, "psi - psi_com", VESSEL, |r| r.e_psi.to_degrees()),
                    series(rows, "psi - psi_nom", COMMAND, |r| r.e_psi_nom.to_degrees()),
                ],
                limits: vec![],
                bulk_range: false,
            },
        ],
    )
}

/// Surge or sway against its command. The commands are through the water (C18 of
/// docs/controller.md); in a current the velocity through the water is drawn beside
/// the one over the ground, so that the command is compared with its like.
fn velocity_panel(rows: &[TraceRow], sway: bool) -> Panel {
    let i = usize::from(sway);
    let [name, ground, water, command] = if sway {
        [
            "v",
            "v over the ground",
            "v through the water",
            "v_com (through the water)",
        ]
    } else {
        [
            "u",
            "u over the ground",
            "u through the water",
            "u_com (through the water)",
        ]
    };
    let in_current = rows.iter().any(|r| r.through_water() != [r.u, r.v]);
    let over_ground = move |r: &TraceRow| [r.u, r.v][i];
    let mut lines = vec![series(
        rows,
        if in_current { ground } else { name },
        VESSEL,
        over_ground,
    )];
    if in_current {
        lines.push(series(rows, water, THIRD, move |r| r.through_water()[i]));
    }
    lines.push(series(rows, command, COMMAND, move |r| {
        [r.u_com, r.v_com][i]
    }));
    Panel {
        y_label: if sway {
            "sway v [m/s]"
        } else {
            "surge u [m/s]"
        },
        series: lines,
        limits: vec![],
        bulk_range: false,
    }
}

pub fn velocities(
    path: &Path,
    title: &str,
    rows: &[TraceRow],
) -> Result<(), Box<dyn std::error::Error>> {
    stacked(
        path,
        title,
        &[
            velocity_panel(rows, false),
            velocity_panel(rows, true),
            Panel {
                y_label: "yaw rate r [deg/s]",
                series: vec![
                    series(rows, "r", VESSEL, |r| r.r.to_degrees()),
                    series(rows, "r_com", COMMAND, |r| r.r_com.to_degrees()),
                ],
                limits: vec![],
                bulk_range: false,
            },
        ],
    )
}

pub fn actuators(
    path: &Path,
    title: &str,
    rows: &[TraceRow],
    shaft_limit: f64,
    rudder_limit: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    // Sideslip is undefined at rest: atan2(v, u) of two near-zero speeds swings to
    // +-180 deg and would set the panel's range.
    let moving: Vec<TraceRow> = rows
        .iter()
        .filter(|r| {
            let [u, v] = r.through_water();
            u.hypot(v) >= MIN_SIDESLIP_SPEED
        })
        .copied()
        .collect();
    stacked(
        path,
        title,
        &[
            Panel {
                y_label: "shaft speed [rad/s]",
                series: vec![
                    series(rows, "command", COMMAND, |r| r.shaft_speed_cmd),
                    series(rows, "actual", VESSEL, |r| r.shaft_speed),
                ],
                limits: vec![shaft_limit, -shaft_limit],
                bulk_range: false,
            },
            Panel {
                y_label: "rudder angle [deg]",
                series: vec![
                    series(rows, "command", COMMAND, |r| {
                        r.rudder_angle_cmd.to_degrees()
                    }),
                    series(rows, "actual", VESSEL, |r| r.rudder_angle.to_degrees()),
                ],
                limits: vec![rudder_limit.to_degrees(), -rudder_limit.to_degrees()],
                bulk_range: false,
            },
            Panel {
                y_label: "sideslip [deg]",
                series: vec![
                    series(
                        &moving,
                        "beta = atan2(v, u) through the water, moving",
                        VESSEL,
                        |r| r.sideslip().to_degrees(),
                    ),
                    series(rows, "beta_nom", COMMAND, |r| r.beta_nom.to_degrees()),
                    series(rows, "beta_ctrl", THIRD, |r| r.beta_ctrl.to_degrees()),
                ],
                limits: vec![],
                // At rest in a current the hull meets the water broadside or astern
                // for a few seconds: a real sideslip of up to 180 deg that would flatten
                // the rest of the run.
                bulk_range: true,
            },
        ],
    )
}

/// Whether a trace has anything for [`environment`] to show.
pub fn has_environment(rows: &[TraceRow]) -> bool {
    rows.iter().any(|r| {
        r.env_x != 0.0
            || r.env_y != 0.0
            || r.true_current_north != 0.0
            || r.true_current_east != 0.0
    })
}

/// The disturbances beside the actuators that answer them, and the controller's current
/// estimate against the truth.
pub fn environment(
    path: &Path,
    title: &str,
    rows: &[TraceRow],
    rudder_limit: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let forces = vec![
        Panel {
            y_label: "wind + wave drift [N]",
            series: vec![
                series(rows, "surge X", VESSEL, |r| r.env_x),
                series(rows, "sway Y", COMMAND, |r| r.env_y),
            ],
            limits: vec![],
            bulk_range: false,
        },
        Panel {
            y_label: "yaw moment N [N m]",
            series: vec![series(rows, "wind", VESSEL, |r| r.env_n)],
            limits: vec![],
            bulk_range: false,
        },
    ];
    let answers = [
        Panel {
            y_label: "rudder angle [deg]",
            series: vec![series(rows, "actual", VESSEL, |r| {
                r.rudder_angle.to_degrees()
            })],
            limits: vec![rudder_limit.to_degrees(), -rudder_limit.to_degrees()],
            bulk_range: false,
        },
        Panel {
            y_label: "current [m/s]",
            series: vec![
                series(rows, "north, true", VESSEL, |r| r.true_current_north),
                series(rows, "north, estimated", COMMAND, |r| r.current_north),
                series(rows, "east, true", THIRD, |r| r.true_current_east),
                series(rows, "east, estimated", REFERENCE, |r| r.current_east),
            ],
            limits: vec![],
            bulk_range: false,
        },
    ];
    // A current alone puts no force on the hull: two flat panels would say nothing.
    let pushed = rows
        .iter()
        .any(|r| r.env_x != 0.0 || r.env_y != 0.0 || r.env_n != 0.0);
    let panels: Vec<Panel> = match pushed {
        true => forces.into_iter().chain(answers).collect(),
        false => answers.into_iter().collect(),
    };
    stacked(path, title, &panels)
}

/// Bins of [`histograms`] per panel.
const BINS: usize = 24;

/// One panel of [`histograms`]: its caption, and the values with a flag each; flagged
/// values are stacked on top in a colour of their own.
pub struct HistogramGroup {
    pub label: String,
    pub values: Vec<(f64, bool)>,
}

/// Counts of unflagged and flagged values per bin of `width`; beyond the last bin, in it.
fn bin_counts(values: &[(f64, bool)], width: f64) -> [[usize; BINS]; 2] {
    let mut counts = [[0usize; BINS]; 2];
    for &(v, flagged) in values.iter().filter(|(v, _)| v.is_finite()) {
        counts[usize::from(flagged)][((v / width) as usize).min(BINS - 1)] += 1;
    }
    counts
}

/// One histogram panel per group of values, on a shared axis from 0 to `x_max`; values
/// beyond it fall in the last bin. `mark` is drawn as a dashed red line (a target);
/// `flagged` names the values stacked on top (in the legend).
pub fn histograms(
    path: &Path,
    title: &str,
    x_label: &str,
    groups: &[HistogramGroup],
    x_max: f64,
    mark: f64,
    flagged: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    font();
    let height = 200 * groups.len().max(1) as u32 + 40;
    let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let width = x_max / BINS as f64;
    for (area, group) in root
        .split_evenly((groups.len().max(1), 1))
        .iter()
        .zip(groups)
    {
        let [plain, marked] = bin_counts(&group.values, width);
        let total = |i: usize| plain[i] + marked[i];
        // Counts: a whole number of draws at the top, and whole-number ticks.
        let top = ((0..BINS).map(total).max().unwrap_or(1) as f64 * 1.15 + 1.0).ceil();
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .caption(&group.label, ("sans-serif", 16))
            .x_label_area_size(34)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("draws")
            .y_labels((top as usize + 1).min(11))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 13))
            .draw()?;
        let bar = |i: usize, from: usize, to: usize, colour: RGBColor| {
            let x0 = i as f64 * width;
            Rectangle::new(
                [(x0, from as f64), (x0 + width * 0.92, to as f64)],
                colour.filled(),
            )
        };
        chart.draw_series((0..BINS).map(|i| bar(i, 0, plain[i], VESSEL)))?;
        chart
            .draw_series((0..BINS).map(|i| bar(i, plain[i], total(i), COMMAND)))?
            .label(flagged)
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], COMMAND.filled()));
        chart.draw_series(DashedLineSeries::new(
            vec![(mark, 0.0), (mark, top)],
            6,
            4,
            LIMIT.stroke_width(2),
        ))?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperMiddle)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// One polar panel of [`capability`]: a value per direction (deg from north), and
/// rings (a value and its label) drawn dashed in red and named on the ring.
pub struct PolarPanel {
    pub title: String,
    pub directions_deg: Vec<f64>,
    pub values: Vec<f64>,
    pub rings: Vec<(f64, String)>,
    /// The mission's own value, at its direction (deg, value): drawn as a black cross.
    pub mark: Option<(f64, f64)>,
}

/// A round step for `span` split in about four: 1, 2 or 5 times a power of ten.
fn round_step(span: f64) -> f64 {
    let rough = (span / 4.0).max(f64::MIN_POSITIVE);
    let power = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * power)
        .find(|step| *step >= rough)
        .unwrap_or(10.0 * power)
}

/// The point at `radius` towards `deg` from north, as the chart draws it: north up,
/// east to the right, as a chart of the sea is drawn.
fn polar_point(radius: f64, deg: f64) -> (f64, f64) {
    let (s, c) = deg.to_radians().sin_cos();
    (radius * s, radius * c)
}

/// Capability polar plots (a DP capability plot's layout), a panel each, two a row.
pub fn capability(
    path: &Path,
    title: &str,
    panels: &[PolarPanel],
) -> Result<(), Box<dyn std::error::Error>> {
    font();
    let rows = panels.len().div_ceil(2).max(1);
    let root = BitMapBackend::new(path, (1200, 670 * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    for (area, panel) in root.split_evenly((rows, 2)).iter().zip(panels) {
        // A strip below each panel says what its lines are: a legend inside would
        // cover the compass labels.
        let (chart, strip) = area.split_vertically(640);
        polar_panel(&chart, panel)?;
        let rings: Vec<String> = panel
            .rings
            .iter()
            .map(|(value, label)| format!("{label} {}", tick_label(*value, *value)))
            .collect();
        let mark = if panel.mark.is_some() {
            "; cross: the mission's"
        } else {
            ""
        };
        let key = format!(
            "blue: feasible inside; red dashed: {}{mark}",
            rings.join(", ")
        );
        strip.draw(&Text::new(key, (40, 4), ("sans-serif", 14)))?;
    }
    root.present()?;
    Ok(())
}

/// The bearing (deg) of the panel's directions at which its curve is farthest from the
/// ring of `radius`, clear of the grid's value labels at 45 deg, and the curve's value
/// there.
fn ring_label_bearing(panel: &PolarPanel, radius: f64) -> (f64, f64) {
    panel
        .directions_deg
        .iter()
        .zip(&panel.values)
        .filter(|(d, _)| (**d - 45.0).abs() > 20.0)
        .max_by(|a, b| (a.1 - radius).abs().total_cmp(&(b.1 - radius).abs()))
        .map_or((200.0, 0.0), |(d, v)| (*d, *v))
}

type PolarChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn polar_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &PolarPanel,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let top = panel
        .values
        .iter()
        .chain(panel.rings.iter().map(|(r, _)| r))
        .fold(0.0f64, |m, v| m.max(*v));
    let step = round_step(top);
    // A ring a little beyond the largest value, so that no curve runs on the last ring.
    let outer = (1.05 * top / step).ceil().max(1.0) * step;
    let edge = outer * 1.18;
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .caption(&panel.title, ("sans-serif", 16))
        .build_cartesian_2d(-edge..edge, -edge..edge)?;
    polar_grid(&mut chart, step, outer, edge)?;
    for (value, label) in &panel.rings {
        chart.draw_series(DashedLineSeries::new(
            polar_circle(*value),
            6,
            4,
            LIMIT.stroke_width(2),
        ))?;
        let (at, anchor) = ring_label_place(panel, *value);
        let font = ("sans-serif", 13).into_font().color(&LIMIT).pos(anchor);
        chart.draw_series(std::iter::once(Text::new(label.clone(), at, font)))?;
    }
    let mut points: Vec<(f64, f64)> = panel
        .directions_deg
        .iter()
        .zip(&panel.values)
        .map(|(d, v)| polar_point(*v, *d))
        .collect();
    if let Some(first) = points.first().copied() {
        points.push(first);
    }
    chart.draw_series(LineSeries::new(points.clone(), VESSEL.stroke_width(2)))?;
    chart.draw_series(points.iter().map(|p| Circle::new(*p, 3, VESSEL.filled())))?;
    if let Some((deg, value)) = panel.mark {
        let at = polar_point(value, deg);
        chart.draw_series(std::iter::once(Cross::new(at, 7, BLACK.stroke_width(3))))?;
        let font = ("sans-serif", 13)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Bottom));
        chart.draw_series(std::iter::once(Text::new("  mission", at, font)))?;
    }
    Ok(())
}

/// A circle of `radius` about the centre, as points.
fn polar_circle(radius: f64) -> Vec<(f64, f64)> {
    (0..=180)
        .map(|k| polar_point(radius, 2.0 * k as f64))
        .collect()
}

/// The grid: a ring every `step` out to `outer`, labelled at 45 deg, and a spoke every
/// 30 deg, labelled with its bearing outside `outer`.
fn polar_grid<DB: DrawingBackend>(
    chart: &mut PolarChart<'_, DB>,
    step: f64,
    outer: f64,
    edge: f64,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let grid = RGBColor(200, 200, 200);
    let mut r = step;
    while r <= outer + 1e-9 * step {
        chart.draw_series(LineSeries::new(polar_circle(r), grid.stroke_width(1)))?;
        chart.draw_series(std::iter::once(Text::new(
            tick_label(r, outer),
            polar_point(r, 45.0),
            ("sans-serif", 12)
                .into_font()
                .color(&RGBColor(110, 110, 110)),
        )))?;
        r += step;
    }
    for deg in (0..360).step_by(30) {
        let deg = f64::from(deg);
        chart.draw_series(LineSeries::new(
            [(0.0, 0.0), polar_point(outer, deg)],
            grid.stroke_width(1),
        ))?;
        let (x, y) = polar_point(outer * 1.09, deg);
        chart.draw_series(std::iter::once(Text::new(
            format!("{deg:.0}"),
            (x - 0.03 * edge, y + 0.02 * edge),
            ("sans-serif", 13),
        )))?;
    }
    Ok(())
}

/// Where a ring's name goes: on the ring, so that two rings can be told apart, where the
/// curve is farthest from it, anchored on the side of the ring away from the curve.
fn ring_label_place(panel: &PolarPanel, radius: f64) -> ((f64, f64), Pos) {
    let (bearing, curve) = ring_label_bearing(panel, radius);
    let (x, y) = polar_point(radius, bearing);
    let outward = curve < radius;
    let horizontal = if (x >= 0.0) == outward {
        HPos::Left
    } else {
        HPos::Right
    };
    let vertical = if (y >= 0.0) == outward {
        VPos::Bottom
    } else {
        VPos::Top
    };
    ((x, y), Pos::new(horizontal, vertical))
}

#[cfg(test)]
mod tests {
    use super::range;

    #[test]
    fn flagged_values_are_counted_apart_and_the_far_ones_fall_in_the_last_bin() {
        let values = [
            (0.01, false),
            (0.02, true),
            (0.5, false),
            (9.0, true),
            (f64::NAN, true),
        ];
        let [plain, flagged] = super::bin_counts(&values, 0.1);
        assert_eq!((plain[0], flagged[0]), (1, 1));
        assert_eq!(plain[5], 1);
        assert_eq!(flagged[super::BINS - 1], 1);
        assert_eq!(
            plain.iter().sum::<usize>() + flagged.iter().sum::<usize>(),
            4
        );
    }

    fn panel(values: Vec<f64>, bulk_range: bool) -> super::Panel {
        let points = values.into_iter().enumerate();
        super::Panel {
            y_label: "sideslip [deg]",
            series: vec![super::Series {
                label: "beta",
                color: super::VESSEL,
                points: points.map(|(i, v)| (i as f64, v)).collect(),
            }],
            limits: vec![],
            bulk_range,
        }
    }

    #[test]
    fn a_bulk_range_panel_leaves_a_start_up_spike_outside_and_says_how_far_it_went() {
        // 1000 samples within +-10, five of them at the start far beyond.
        let mut values: Vec<f64> = (0..1000).map(|i| 10.0 * (i as f64 * 0.01).sin()).collect();
        values[..3].copy_from_slice(&[170.0, -175.0, 120.0]);
        values[3..5].copy_from_slice(&[90.0, -60.0]);
        let ((lo, hi), outside) = super::panel_y_range(&panel(values.clone(), true));
        assert!(
            lo > -12.0 && lo < -10.0 && hi > 10.0 && hi < 12.0,
            "{lo}..{hi}"
        );
        assert_eq!(outside, Some((-175.0, 170.0)));
        // The same samples in an ordinary panel: every one is inside.
        let ((lo, hi), outside) = super::panel_y_range(&panel(values, false));
        assert!(lo < -175.0 && hi > 170.0 && outside.is_none(), "{lo}..{hi}");
        // A bulk-range panel with nothing far out is an ordinary one.
        let calm: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.01).sin()).collect();
        let (bulk, outside) = super::panel_y_range(&panel(calm.clone(), true));
        assert_eq!(
            (bulk, outside),
            (super::panel_y_range(&panel(calm, false)).0, None)
        );
    }

    #[test]
    fn the_legend_goes_where_it_hides_the_fewest_points() {
        use plotters::prelude::SeriesLabelPosition as At;
        let corner = |values: Vec<f64>| {
            let p = panel(values, false);
            format!("{:?}", super::legend_corner(&p, (0.0, 999.0), (0.0, 1.0)))
        };
        // A line along the top: the legend goes below it, on the right first.
        assert_eq!(corner(vec![0.95; 1000]), format!("{:?}", At::LowerRight));
        // A line along the bottom: upper right, the default.
        assert_eq!(corner(vec![0.05; 1000]), format!("{:?}", At::UpperRight));
        // A line that rises from the bottom left to the top right: the upper left.
        let rising: Vec<f64> = (0..1000).map(|i| i as f64 / 999.0).collect();
        assert_eq!(corner(rising), format!("{:?}", At::UpperLeft));
    }

    #[test]
    fn a_zero_tick_is_printed_without_a_sign() {
        assert_eq!(super::tick_label(-2.7e-17, 0.2), "0.0");
        assert_eq!(super::tick_label(-0.05, 0.2), "-0.05");
        assert_eq!(super::tick_label(25.0, 50.0), "25.0");
    }

    #[test]
    fn a_flat_series_gets_an_axis_span_of_its_own() {
        assert_eq!(range([0.0, 0.0].into_iter()), (-1.0, 1.0));
        let (lo, hi) = range([5.0].into_iter());
        assert!(lo < 5.0 - 0.4 && hi > 5.0 + 0.4, "{lo}..{hi}");
        let (lo, hi) = range([1e-4, 3e-4].into_iter());
        assert!(lo < 1e-4 && hi > 3e-4 && hi - lo < 1e-3, "{lo}..{hi}");
        assert_eq!(range(std::iter::empty()), (-1.0, 1.0));
    }
}
