//! Loop-timing figures of the periodic controller, kept in HDR histograms (ns).

use hdrhistogram::Histogram;
use services::TimingFigures;

/// Per-cycle figures of a periodic loop against its absolute schedule.
pub struct LoopTiming {
    /// Wake-up lateness: actual wake-up minus the scheduled release.
    pub lateness: Histogram<u64>,
    /// Compute time of the control step.
    pub compute: Histogram<u64>,
    /// Age of the state used, at the time of use.
    pub state_age: Histogram<u64>,
    /// Command publication relative to the release (deadline = one period).
    pub publish_offset: Histogram<u64>,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub stale_inputs: u64,
}

fn histogram() -> Histogram<u64> {
    // 1 ns .. 60 s at 3 significant digits.
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds")
}

impl Default for LoopTiming {
    fn default() -> Self {
        Self {
            lateness: histogram(),
            compute: histogram(),
            state_age: histogram(),
            publish_offset: histogram(),
            cycles: 0,
            deadline_misses: 0,
            stale_inputs: 0,
        }
    }
}

/// p50, p99, p99.9 and max of a histogram.
pub fn figures(h: &Histogram<u64>) -> TimingFigures {
    if h.is_empty() {
        return TimingFigures::default();
    }
    TimingFigures {
        p50_ns: h.value_at_quantile(0.5),
        p99_ns: h.value_at_quantile(0.99),
        p999_ns: h.value_at_quantile(0.999),
        max_ns: h.max(),
    }
}

fn record(h: &mut Histogram<u64>, ns: u64) {
    h.saturating_record(ns.max(1));
}

impl LoopTiming {
    /// Records one cycle: times on CLOCK_MONOTONIC, ns.
    pub fn record_cycle(
        &mut self,
        release_ns: u64,
        wake_ns: u64,
        compute_ns: u64,
        publish_ns: u64,
        period_ns: u64,
        state_age_ns: Option<u64>,
    ) {
        self.cycles += 1;
        record(&mut self.lateness, wake_ns.saturating_sub(release_ns));
        record(&mut self.compute, compute_ns);
        let offset = publish_ns.saturating_sub(release_ns);
        record(&mut self.publish_offset, offset);
        if offset > period_ns {
            self.deadline_misses += 1;
        }
        if let Some(age) = state_age_ns {
            record(&mut self.state_age, age);
        }
    }

    /// A table of the figures in microseconds, for the log at exit.
    pub fn summary(&self) -> String {
        let mut out = format!(
            "{} cycles, {} deadline misses, {} stale inputs\n{:<22}{:>10}{:>10}{:>10}{:>10}  (us)\n",
            self.cycles, self.deadline_misses, self.stale_inputs, "figure", "p50", "p99", "p99.9", "max"
        );
        for (name, h) in [
            ("wake-up lateness", &self.lateness),
            ("compute time", &self.compute),
            ("state age at use", &self.state_age),
            ("publish after release", &self.publish_offset),
        ] {
            let f = figures(h);
            out.push_str(&format!(
                "{name:<22}{:>10.1}{:>10.1}{:>10.1}{:>10.1}\n",
                f.p50_ns as f64 / 1e3,
                f.p99_ns as f64 / 1e3,
                f.p999_ns as f64 / 1e3,
                f.max_ns as f64 / 1e3
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misses_are_counted_against_one_period() {
        let mut t = LoopTiming::default();
        t.record_cycle(1_000, 1_050, 300, 1_500, 10_000, Some(2_000));
        t.record_cycle(11_000, 11_020, 300, 22_000, 10_000, None);
        assert_eq!((t.cycles, t.deadline_misses), (2, 1));
        assert_eq!(figures(&t.lateness).max_ns, 50);
        assert!(t.summary().contains("2 cycles, 1 deadline misses"));
    }
}
