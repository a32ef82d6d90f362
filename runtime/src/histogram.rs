//! Latency histograms (ns) shared by the processes and the bench: one range and
//! precision everywhere, the percentiles the project reports, and a lossless dump that a
//! process writes at exit and another reads back.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use services::TimingFigures;

/// 1 ns .. 60 s at 2 significant digits (1 % resolution). The loops record into several
/// of these every cycle and read their percentiles for each status: at 3 digits each
/// was 221 kB of counters, and a status's percentile scans swept the controller's L2
/// cache every 10 ms; at 2 digits each is 30 kB (docs/latency.md).
pub fn new_ns() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 2).expect("valid histogram bounds")
}

/// Records `ns`, clamped into the histogram's range (0 is recorded as 1 ns).
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    h.saturating_record(ns.max(1));
}

/// p50, p99, p99.9 and max, as carried in status samples.
pub fn figures(h: &Histogram<u64>) -> TimingFigures {
    if h.is_empty() {
        return TimingFigures::default();
    }
    // One pass over the counters for all three.
    let mut q = h.value_at_quantiles([0.5, 0.99, 0.999]);
    let mut next = || q.next().unwrap_or(0);
    TimingFigures {
        p50_ns: next(),
        p99_ns: next(),
        p999_ns: next(),
        max_ns: h.max(),
    }
}

/// A table of p50, p99, p99.9 and max in microseconds, one row per named histogram.
pub fn table_us(rows: &[(&str, &Histogram<u64>)]) -> String {
    let us = |ns: u64| ns as f64 / 1e3;
    let mut out = format!(
        "{:<22}{:>10}{:>10}{:>10}{:>10}  (us)\n",
        "figure", "p50", "p99", "p99.9", "max"
    );
    for (name, h) in rows {
        let f = figures(h);
        out.push_str(&format!(
            "{name:<22}{:>10.1}{:>10.1}{:>10.1}{:>10.1}\n",
            us(f.p50_ns),
            us(f.p99_ns),
            us(f.p999_ns),
            us(f.max_ns)
        ));
    }
    out
}

/// A histogram as (value, count) pairs of its non-empty buckets: exact, and small
/// (a few thousand pairs at most).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HistogramDump {
    pub buckets: Vec<(u64, u64)>,
}

impl HistogramDump {
    pub fn of(h: &Histogram<u64>) -> Self {
        Self {
            buckets: h
                .iter_recorded()
                .map(|v| (v.value_iterated_to(), v.count_at_value()))
                .collect(),
        }
    }

    /// Adds `other`'s counts (the histogram of both runs together).
    pub fn absorb(&mut self, other: &Self) {
        self.buckets.extend_from_slice(&other.buckets);
    }

    pub fn to_histogram(&self) -> Histogram<u64> {
        let mut h = new_ns();
        for &(value, count) in &self.buckets {
            let _ = h.record_n(value.max(1), count);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dump_reads_back_the_same_percentiles() {
        let mut h = new_ns();
        for i in 0..10_000u64 {
            record(&mut h, 1_000 + (i * 7919) % 50_000);
        }
        record(&mut h, 0);
        let back = HistogramDump::of(&h).to_histogram();
        assert_eq!(back.len(), h.len());
        for q in [0.5, 0.9, 0.99, 0.999, 0.9999, 1.0] {
            assert_eq!(back.value_at_quantile(q), h.value_at_quantile(q), "q {q}");
        }
        assert_eq!(figures(&back), figures(&h));
        assert_eq!(figures(&new_ns()), TimingFigures::default());
    }
}
