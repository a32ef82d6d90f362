//! The bench's result: one row per measured distribution, the table on stdout, the
//! latency targets judged from ratios within the run, and the JSON of it all.

use hdrhistogram::Histogram;
use runtime::histogram::HistogramDump;
use serde::{Deserialize, Serialize};

/// Percentiles of one distribution, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50_ns: u64,
    pub p90_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub p9999_ns: u64,
    pub max_ns: u64,
    pub mean_ns: f64,
}

impl Percentiles {
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            p9999_ns: h.value_at_quantile(0.9999),
            max_ns: h.max(),
            mean_ns: h.mean(),
        }
    }
}

/// The mechanism label of the busy-poll hops measured beside each closed-loop run: the
/// parts of its sensor-to-actuator target, measured in the same stretch of a shared
/// machine as the loop they are compared with (a hop's p50 moved by up to 2x between
/// the start of a bench and its closed loops here).
pub const HOPS_BESIDE_LOOP: &str = "iceoryx2 busy-poll, beside the loop";

/// One measured distribution.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// "floor", "iceoryx2 busy-poll", ..., "closed loop 1000 Hz".
    pub mechanism: String,
    /// "VesselState", "ActuatorCommand", or "VesselState -> ActuatorCommand".
    pub payload: String,
    /// What is timed: "one-way", "sensor to actuator", "wake-up lateness" (against the
    /// instant the loop must be awake), "sleep lateness" (against the wake-up asked for).
    pub measures: String,
    pub rate_hz: f64,
    pub sent: u64,
    pub lost: u64,
    /// Closed loop: states whose answer came after the plant stopped waiting for it
    /// (0.9 of a period): delivered, but too late for that tick.
    pub late: u64,
    pub reordered: u64,
    pub duplicates: u64,
    pub latency: Percentiles,
    /// p50 over the floor's p50 for the same payload (one-way rows).
    pub ratio_to_floor_p50: Option<f64>,
    /// Share of a core the receiving side burnt spinning, where it spins.
    pub spin_share: Option<f64>,
    pub histogram: HistogramDump,
}

impl Row {
    pub fn new(
        mechanism: &str,
        payload: &str,
        measures: &str,
        rate_hz: f64,
        histogram: &Histogram<u64>,
    ) -> Self {
        Self {
            mechanism: mechanism.into(),
            payload: payload.into(),
            measures: measures.into(),
            rate_hz,
            sent: 0,
            lost: 0,
            late: 0,
            reordered: 0,
            duplicates: 0,
            latency: Percentiles::of(histogram),
            ratio_to_floor_p50: None,
            spin_share: None,
            histogram: HistogramDump::of(histogram),
        }
    }
}

/// One latency target, judged in this run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Target {
    pub what: String,
    pub measured: String,
    pub met: bool,
}

/// The machine the run was on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Machine {
    pub cpus_online: usize,
    pub kernel: String,
    pub preempt_rt: bool,
    pub policy: String,
    pub pinned_cpus: Vec<usize>,
    pub cpu_model: String,
}

/// The whole result (`--json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BenchResult {
    pub machine: Machine,
    pub options: serde_json::Value,
    pub rows: Vec<Row>,
    pub controller: Vec<LoopFigures>,
    /// The same loops through `vessel launch` (recorder on), when run.
    pub launched: Vec<LoopFigures>,
    pub targets: Vec<Target>,
    /// iceoryx2 files of the bench's namespaces still on disk after its runs.
    pub leftover_ipc_files: Vec<String>,
    pub wall_s: f64,
}

/// The controller's own loop figures in a closed-loop run, and the plain
/// `clock_nanosleep` baseline they are compared with.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopFigures {
    pub rate_hz: f64,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub blocked_waits: u64,
    /// Awake after the release (the state's due instant).
    pub wakeup_lateness: Percentiles,
    /// The plain absolute-sleep loop at the same rate, policy and CPU.
    pub baseline_lateness: Option<Percentiles>,
    pub spin_time: Percentiles,
    pub compute_time: Percentiles,
    pub controller_spin_share: f64,
    pub plant_spin_share: f64,
    pub unanswered_states: u64,
    /// Through `vessel launch`: samples the recorder wrote, and samples missing from
    /// their publishers' sequence numbers (lost to the recording).
    #[serde(default)]
    pub recorded: Option<(u64, u64)>,
    /// Deadline misses of each of the pooled runs, in the order they ran.
    #[serde(default)]
    pub misses_per_run: Vec<u64>,
}

fn us(ns: u64) -> String {
    let v = ns as f64 / 1e3;
    if v < 10.0 {
        format!("{v:.2}")
    } else if v < 1000.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

/// The table printed on stdout (and pasted in the README).
pub fn table(rows: &[Row]) -> String {
    let header_cells = [44, 15, 6, 7, 7, 7, 7, 7, 7, 4, 4, 5, 7];
    let mut out = format!(
        "| {:<44} | {:<15} | {:>6} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>4} | {:>4} | {:>5} | {:>7} |\n",
        "mechanism", "payload", "count", "p50 us", "p90", "p99", "p99.9", "p99.99", "max", "lost", "late", "reord", "x floor"
    );
    out.push('|');
    for w in header_cells {
        out.push_str(&format!("{}|", "-".repeat(w + 2)));
    }
    out.push('\n');
    for r in rows {
        let l = &r.latency;
        let ratio = r
            .ratio_to_floor_p50
            .map_or("".to_owned(), |x| format!("{x:.1}"));
        out.push_str(&format!(
            "| {:<44} | {:<15} | {:>6} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>4} | {:>4} | {:>5} | {:>7} |\n",
            format!("{} ({})", r.mechanism, r.measures),
            r.payload,
            l.count,
            us(l.p50_ns),
            us(l.p90_ns),
            us(l.p99_ns),
            us(l.p999_ns),
            us(l.p9999_ns),
            us(l.max_ns),
            r.lost,
            r.late,
            r.reordered,
            ratio
        ));
    }
    out
}

/// Fills each one-way row's ratio to the floor of the same payload.
pub fn fill_floor_ratios(rows: &mut [Row], floor_name: &str) {
    let floors: Vec<(String, u64)> = rows
        .iter()
        .filter(|r| r.mechanism == floor_name)
        .map(|r| (r.payload.clone(), r.latency.p50_ns))
        .collect();
    for r in rows.iter_mut().filter(|r| r.measures == "one-way") {
        if let Some((_, floor)) = floors.iter().find(|(p, _)| *p == r.payload) {
            if *floor > 0 && r.latency.count > 0 {
                r.ratio_to_floor_p50 = Some(r.latency.p50_ns as f64 / *floor as f64);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::histogram::{new_ns, record};

    fn row(mechanism: &str, payload: &str, values: &[u64]) -> Row {
        let mut h = new_ns();
        for &v in values {
            record(&mut h, v);
        }
        Row::new(mechanism, payload, "one-way", 1000.0, &h)
    }

    #[test]
    fn ratios_are_per_payload_and_the_table_has_every_row() {
        let mut rows = vec![
            row("floor", "A", &[100, 100, 100]),
            row("floor", "B", &[200, 200, 200]),
            row("poll", "A", &[250, 250, 250]),
            row("poll", "B", &[250, 250, 250]),
        ];
        fill_floor_ratios(&mut rows, "floor");
        assert_eq!(rows[2].ratio_to_floor_p50, Some(2.5));
        assert_eq!(rows[3].ratio_to_floor_p50, Some(1.25));
        let t = table(&rows);
        assert_eq!(t.lines().count(), 2 + rows.len());
        assert!(t.contains("poll (one-way)"));
        assert!(t.lines().all(|l| l.starts_with('|') && l.ends_with('|')));
    }
}
