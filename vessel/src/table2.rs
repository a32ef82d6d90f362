//! The paper's Table II, reproduced: four cases plus the lateral-force ablation, with
//! our figures beside the paper's.

use serde::Serialize;

use crate::metrics::Metrics;

/// One case of Table II.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub name: &'static str,
    pub sine: bool,
    /// Factor on the plant's I_z (the controller keeps the nominal value).
    pub iz_scale: f64,
    pub lateral_force: bool,
    /// The paper's column, when Table II has one.
    pub paper: Option<PaperColumn>,
}

/// One column of the paper's Table II: (inf, rms) per error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PaperColumn {
    pub x_b: (f64, f64),
    pub y_b: (f64, f64),
    pub psi: (f64, f64),
    pub u: (f64, f64),
    pub v: (f64, f64),
    pub r: (f64, f64),
}

pub const CASES: [Case; 5] = [
    Case {
        name: "circle, unperturbed",
        sine: false,
        iz_scale: 1.0,
        lateral_force: true,
        paper: Some(PaperColumn {
            x_b: (1.058, 0.281),
            y_b: (0.425, 0.228),
            psi: (0.050, 0.030),
            u: (0.094, 0.011),
            v: (0.016, 0.003),
            r: (0.022, 0.002),
        }),
    },
    Case {
        name: "circle, I_z x6",
        sine: false,
        iz_scale: 6.0,
        lateral_force: true,
        paper: Some(PaperColumn {
            x_b: (1.111, 0.297),
            y_b: (0.415, 0.225),
            psi: (0.070, 0.031),
            u: (0.094, 0.012),
            v: (0.031, 0.004),
            r: (0.033, 0.004),
        }),
    },
    Case {
        name: "sine, unperturbed",
        sine: true,
        iz_scale: 1.0,
        lateral_force: true,
        paper: Some(PaperColumn {
            x_b: (1.041, 0.256),
            y_b: (0.408, 0.239),
            psi: (0.025, 0.015),
            u: (0.095, 0.011),
            v: (0.0045, 0.0024),
            r: (0.0019, 0.0011),
        }),
    },
    Case {
        name: "sine, I_z x5",
        sine: true,
        iz_scale: 5.0,
        lateral_force: true,
        paper: Some(PaperColumn {
            x_b: (1.041, 0.255),
            y_b: (0.419, 0.257),
            psi: (0.028, 0.016),
            u: (0.095, 0.011),
            v: (0.0047, 0.0026),
            r: (0.0019, 0.0011),
        }),
    },
    Case {
        name: "circle, lateral force off",
        sine: false,
        iz_scale: 1.0,
        lateral_force: false,
        // The paper prints only y_b for this case, in its text: 1.93 m peak, 1.05 m RMS.
        paper: None,
    },
];

/// The ablation figures the paper gives in its text (section IV-A).
pub const PAPER_ABLATION_Y_B: (f64, f64) = (1.93, 1.05);

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub metric: String,
    pub case: String,
    pub ours: f64,
    pub paper: Option<f64>,
    pub ratio: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Table {
    pub duration_s: f64,
    pub rows: Vec<Row>,
    pub cases: Vec<Metrics>,
    /// y_b with lateral-force generation off over y_b with it on (circle): (inf, rms).
    pub ablation_ratio: (f64, f64),
    pub paper_ablation_ratio: (f64, f64),
}

pub fn build(duration: f64, results: &[(Case, Metrics)]) -> Table {
    let mut rows = Vec::new();
    for (case, m) in results {
        let ours = m.errors.table_ii();
        let paper: Option<[(f64, f64); 6]> =
            case.paper.map(|p| [p.x_b, p.y_b, p.psi, p.u, p.v, p.r]);
        for (i, (name, norms)) in ours.iter().enumerate() {
            let (p_inf, p_rms) = match (paper, case.lateral_force, i) {
                (Some(p), _, _) => (Some(p[i].0), Some(p[i].1)),
                (None, false, 1) => (Some(PAPER_ABLATION_Y_B.0), Some(PAPER_ABLATION_Y_B.1)),
                _ => (None, None),
            };
            for (kind, value, p) in [("inf", norms.inf, p_inf), ("rms", norms.rms, p_rms)] {
                rows.push(Row {
                    metric: format!("{name} {kind}"),
                    case: case.name.to_owned(),
                    ours: value,
                    paper: p,
                    ratio: p.map(|p| value / p),
                });
            }
        }
    }
    let on = results
        .iter()
        .find(|(c, _)| !c.sine && c.iz_scale == 1.0 && c.lateral_force);
    let off = results.iter().find(|(c, _)| !c.lateral_force);
    let ablation_ratio = match (on, off) {
        (Some((_, on)), Some((_, off))) => (
            off.errors.y_b.inf / on.errors.y_b.inf,
            off.errors.y_b.rms / on.errors.y_b.rms,
        ),
        _ => (f64::NAN, f64::NAN),
    };
    Table {
        duration_s: duration,
        rows,
        cases: results.iter().map(|(_, m)| m.clone()).collect(),
        ablation_ratio,
        paper_ablation_ratio: (PAPER_ABLATION_Y_B.0 / 0.425, PAPER_ABLATION_Y_B.1 / 0.228),
    }
}

fn fmt(v: f64) -> String {
    if v.abs() < 0.01 {
        format!("{v:.4}")
    } else {
        format!("{v:.3}")
    }
}

/// Markdown: one line per metric, the cases side by side as "ours / paper (ratio)".
pub fn markdown(table: &Table) -> String {
    let mut cases: Vec<String> = Vec::new();
    for r in &table.rows {
        if !cases.contains(&r.case) {
            cases.push(r.case.clone());
        }
    }
    let mut out = format!(
        "Table II reproduced: {} s runs, controller step 0.01 s, plant RK4. Each cell: ours / paper (ours:paper).\n\n| metric | {} |\n|---|{}\n",
        table.duration_s,
        cases.join(" | "),
        "---|".repeat(cases.len())
    );
    let mut metrics: Vec<String> = Vec::new();
    for r in &table.rows {
        if !metrics.contains(&r.metric) {
            metrics.push(r.metric.clone());
        }
    }
    for metric in &metrics {
        out.push_str(&format!("| {metric} |"));
        for case in &cases {
            let cell = table
                .rows
                .iter()
                .find(|r| &r.metric == metric && &r.case == case)
                .map(|r| match (r.paper, r.ratio) {
                    (Some(p), Some(q)) => format!(" {} / {} ({q:.2}) |", fmt(r.ours), fmt(p)),
                    _ => format!(" {} |", fmt(r.ours)),
                })
                .unwrap_or_else(|| " |".into());
            out.push_str(&cell);
        }
        out.push('\n');
    }
    let (ours, paper) = (table.ablation_ratio, table.paper_ablation_ratio);
    out.push_str(&format!(
        "\nLateral-force generation off vs on (circle), y_b: {:.2}x peak, {:.2}x RMS (paper: {:.2}x, {:.2}x).\n",
        ours.0, ours.1, paper.0, paper.1
    ));
    // The paper's text states the ablation as a reduction, (off - on) / on: "3.5X", "3.6X".
    out.push_str(&format!(
        "In the paper's reduction form, (off - on) / on: {:.2} peak, {:.2} RMS (paper: {:.2}, {:.2}; its text: 3.5X, 3.6X).\n",
        ours.0 - 1.0, ours.1 - 1.0, paper.0 - 1.0, paper.1 - 1.0
    ));
    out.push_str("\nSteady sideslip (mean over the last lap / period) and actuators:\n\n| case | steady sideslip [deg] | peak rudder [deg] | peak rudder after 100 s [deg] | peak shaft [rad/s] | rudder saturated after 100 s [s] |\n|---|---|---|---|---|---|\n");
    for (case, m) in cases.iter().zip(&table.cases) {
        out.push_str(&format!(
            "| {case} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
            crate::output::fixed(m.steady_sideslip_deg, 2),
            m.actuators.peak_rudder_deg,
            m.actuators.peak_rudder_after_transient_deg,
            m.actuators.peak_shaft_speed_rad_s,
            m.actuators.rudder_saturated_after_transient_s
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{ActuatorMetrics, ErrorMetrics, Norms};

    fn with_y_b(inf: f64, rms: f64) -> Metrics {
        Metrics {
            scenario: "circle".into(),
            duration_s: 2000.0,
            errors: ErrorMetrics {
                y_b: Norms { inf, rms },
                ..Default::default()
            },
            steady_sideslip_deg: 0.0,
            steady_window_s: 0.0,
            actuators: ActuatorMetrics::default(),
            estimation: None,
        }
    }

    /// The paper's own figures (0.425 / 0.228 m on, 1.93 / 1.05 m off) give its text's
    /// "3.5X" and "3.6X" only in the reduction form; both forms are printed.
    #[test]
    fn the_ablation_is_printed_as_a_ratio_and_as_the_paper_s_reduction() {
        let results = [
            (CASES[0], with_y_b(0.2, 0.05)),
            (CASES[4], with_y_b(0.6, 0.2)),
        ];
        let table = build(2000.0, &results);
        assert!((table.ablation_ratio.0 - 3.0).abs() < 1e-12);
        assert!((table.ablation_ratio.1 - 4.0).abs() < 1e-12);
        let text = markdown(&table);
        assert!(
            text.contains("3.00x peak, 4.00x RMS (paper: 4.54x, 4.61x)"),
            "{text}"
        );
        assert!(
            text.contains("(off - on) / on: 2.00 peak, 3.00 RMS (paper: 3.54, 3.61;"),
            "{text}"
        );
    }
}
