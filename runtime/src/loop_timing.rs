//! Loop-timing figures of the periodic controller, kept in HDR histograms (ns).

use crate::histogram::{new_ns, record, table_us, HistogramDump};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

pub use crate::histogram::figures;

/// Per-cycle figures of a periodic loop against its absolute schedule.
pub struct LoopTiming {
    /// Wake-up lateness: how long after the release the loop was awake (0 when it woke
    /// ahead of the release, as the time-triggered schedule means to).
    pub lateness: Histogram<u64>,
    /// Compute time of the control step.
    pub compute: Histogram<u64>,
    /// Age of the state used, at the time of use.
    pub state_age: Histogram<u64>,
    /// Command publication relative to the release (deadline = one period).
    pub publish_offset: Histogram<u64>,
    /// Time spent spinning for the state, per cycle.
    pub spin: Histogram<u64>,
    /// The controller's turnaround: from seeing the state (its spin ended) to the
    /// command sent, cycles that did not block only.
    pub turnaround: Histogram<u64>,
    /// Its parts either side of the step: state seen to step started, and step done to
    /// command sent (the exit log shows them).
    pub pre_step: Histogram<u64>,
    pub post_step: Histogram<u64>,
    /// The sleep's own lateness, against the early wake-up it asked for (what a plain
    /// `clock_nanosleep` loop sees; the lead is there to absorb it).
    pub sleep_lateness: Histogram<u64>,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub stale_inputs: u64,
    /// Cycles whose state came after the spin window.
    pub blocked_waits: u64,
    pub spin_ns_total: u64,
    first_release_ns: Option<u64>,
    last_publish_ns: u64,
}

impl Default for LoopTiming {
    fn default() -> Self {
        Self {
            lateness: new_ns(),
            compute: new_ns(),
            state_age: new_ns(),
            publish_offset: new_ns(),
            spin: new_ns(),
            turnaround: new_ns(),
            pre_step: new_ns(),
            post_step: new_ns(),
            sleep_lateness: new_ns(),
            cycles: 0,
            deadline_misses: 0,
            stale_inputs: 0,
            blocked_waits: 0,
            spin_ns_total: 0,
            first_release_ns: None,
            last_publish_ns: 0,
        }
    }
}

/// One cycle's instants and durations, CLOCK_MONOTONIC ns.
#[derive(Debug, Clone, Copy, Default)]
pub struct CycleTimes {
    /// The cycle's release: the instant its state is due.
    pub release_ns: u64,
    /// When the loop's sleep returned.
    pub woke_ns: u64,
    /// The wake-up the sleep asked for, if it slept (release - lead).
    pub slept_until_ns: Option<u64>,
    pub spin_ns: u64,
    /// The state came after the spin window.
    pub blocked: bool,
    pub compute_ns: u64,
    pub publish_ns: u64,
    pub period_ns: u64,
    pub state_age_ns: Option<u64>,
    /// When the command went out (before the wake-up call and the telemetry).
    pub command_sent_ns: Option<u64>,
    /// When the step began (its end is this plus `compute_ns`).
    pub started_ns: u64,
}

impl LoopTiming {
    pub fn record(&mut self, c: &CycleTimes) {
        self.cycles += 1;
        self.first_release_ns.get_or_insert(c.release_ns);
        self.last_publish_ns = self.last_publish_ns.max(c.publish_ns);
        record(&mut self.lateness, c.woke_ns.saturating_sub(c.release_ns));
        if let Some(asked) = c.slept_until_ns {
            record(&mut self.sleep_lateness, c.woke_ns.saturating_sub(asked));
        }
        record(&mut self.compute, c.compute_ns);
        record(&mut self.spin, c.spin_ns);
        self.spin_ns_total += c.spin_ns;
        self.blocked_waits += u64::from(c.blocked);
        if let (Some(sent), false) = (c.command_sent_ns, c.blocked) {
            let seen = c.woke_ns + c.spin_ns;
            record(&mut self.turnaround, sent.saturating_sub(seen));
            record(&mut self.pre_step, c.started_ns.saturating_sub(seen));
            record(
                &mut self.post_step,
                sent.saturating_sub(c.started_ns + c.compute_ns),
            );
        }
        let offset = c.publish_ns.saturating_sub(c.release_ns);
        record(&mut self.publish_offset, offset);
        if offset > c.period_ns {
            self.deadline_misses += 1;
        }
        if let Some(age) = c.state_age_ns {
            record(&mut self.state_age, age);
        }
    }

    /// Wall time from the first release to the last publication, ns.
    pub fn running_ns(&self) -> u64 {
        self.first_release_ns
            .map_or(0, |first| self.last_publish_ns.saturating_sub(first))
    }

    /// Share of one core spent spinning.
    pub fn spin_share(&self) -> f64 {
        match self.running_ns() {
            0 => 0.0,
            running => self.spin_ns_total as f64 / running as f64,
        }
    }

    /// A table of the figures in microseconds, for the log at exit.
    pub fn summary(&self) -> String {
        let head = format!(
            "{} cycles, {} deadline misses, {} stale inputs, {} blocked waits, {:.2} % of a core spinning\n",
            self.cycles,
            self.deadline_misses,
            self.stale_inputs,
            self.blocked_waits,
            100.0 * self.spin_share(),
        );
        head + &table_us(&[
            ("wake-up lateness", &self.lateness),
            ("sleep lateness", &self.sleep_lateness),
            ("spin time", &self.spin),
            ("compute time", &self.compute),
            ("state seen to command sent", &self.turnaround),
            ("  seen to step", &self.pre_step),
            ("  step to sent", &self.post_step),
            ("state age at use", &self.state_age),
            ("publish after release", &self.publish_offset),
        ])
    }

    /// Everything, histograms in full, for `--timing-out` (read by latency-bench).
    pub fn dump(&self) -> TimingDump {
        TimingDump {
            cycles: self.cycles,
            deadline_misses: self.deadline_misses,
            stale_inputs: self.stale_inputs,
            blocked_waits: self.blocked_waits,
            spin_ns_total: self.spin_ns_total,
            running_ns: self.running_ns(),
            lateness: HistogramDump::of(&self.lateness),
            spin: HistogramDump::of(&self.spin),
            turnaround: HistogramDump::of(&self.turnaround),
            pre_step: HistogramDump::of(&self.pre_step),
            post_step: HistogramDump::of(&self.post_step),
            sleep_lateness: HistogramDump::of(&self.sleep_lateness),
            compute: HistogramDump::of(&self.compute),
            state_age: HistogramDump::of(&self.state_age),
            publish_offset: HistogramDump::of(&self.publish_offset),
            input_gaps: 0,
        }
    }
}

/// [`LoopTiming`] as written at exit.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TimingDump {
    pub cycles: u64,
    pub deadline_misses: u64,
    pub stale_inputs: u64,
    pub blocked_waits: u64,
    pub spin_ns_total: u64,
    pub running_ns: u64,
    pub lateness: HistogramDump,
    pub spin: HistogramDump,
    /// State seen to command sent (see [`LoopTiming::turnaround`]).
    #[serde(default)]
    pub turnaround: HistogramDump,
    /// The turnaround's first part: state seen to the step's start.
    #[serde(default)]
    pub pre_step: HistogramDump,
    /// The turnaround's last part: the step's end to the command sent.
    #[serde(default)]
    pub post_step: HistogramDump,
    pub sleep_lateness: HistogramDump,
    pub compute: HistogramDump,
    pub state_age: HistogramDump,
    pub publish_offset: HistogramDump,
    /// States and references missing from their sequence numbers (lost).
    pub input_gaps: u64,
}

impl TimingDump {
    /// Adds another run's counts and histograms: the figures of both runs together.
    pub fn absorb(&mut self, o: &Self) {
        self.cycles += o.cycles;
        self.deadline_misses += o.deadline_misses;
        self.stale_inputs += o.stale_inputs;
        self.blocked_waits += o.blocked_waits;
        self.spin_ns_total += o.spin_ns_total;
        self.running_ns += o.running_ns;
        self.input_gaps += o.input_gaps;
        self.lateness.absorb(&o.lateness);
        self.spin.absorb(&o.spin);
        self.turnaround.absorb(&o.turnaround);
        self.pre_step.absorb(&o.pre_step);
        self.post_step.absorb(&o.post_step);
        self.sleep_lateness.absorb(&o.sleep_lateness);
        self.compute.absorb(&o.compute);
        self.state_age.absorb(&o.state_age);
        self.publish_offset.absorb(&o.publish_offset);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misses_spin_and_lateness_are_counted() {
        let mut t = LoopTiming::default();
        t.record(&CycleTimes {
            release_ns: 1_000,
            woke_ns: 1_050,
            spin_ns: 400,
            compute_ns: 300,
            publish_ns: 1_500,
            period_ns: 10_000,
            state_age_ns: Some(2_000),
            command_sent_ns: Some(1_480),
            ..CycleTimes::default()
        });
        // Seen when the spin ended (1 050 + 400), sent 30 ns later.
        assert_eq!(t.turnaround.max(), 30);
        t.record(&CycleTimes {
            release_ns: 11_000,
            // Woke ahead of the release: lateness 0, recorded as the 1 ns floor.
            woke_ns: 10_990,
            // Asked to wake at 10 960 (a 40 ns lead): the sleep itself was 30 ns late.
            slept_until_ns: Some(10_960),
            spin_ns: 600,
            blocked: true,
            compute_ns: 300,
            publish_ns: 22_000,
            period_ns: 10_000,
            state_age_ns: None,
            // Blocked: no turnaround recorded.
            command_sent_ns: Some(21_900),
            started_ns: 21_000,
        });
        assert_eq!(t.turnaround.len(), 1);
        assert_eq!((t.cycles, t.deadline_misses, t.blocked_waits), (2, 1, 1));
        assert_eq!(figures(&t.lateness).max_ns, 50);
        assert_eq!(t.lateness.min(), 1);
        assert_eq!((t.sleep_lateness.len(), t.sleep_lateness.max()), (1, 30));
        assert_eq!(t.running_ns(), 21_000);
        assert!((t.spin_share() - 1_000.0 / 21_000.0).abs() < 1e-12);
        assert!(t.summary().contains("2 cycles, 1 deadline misses"));
        let dump = t.dump();
        assert_eq!(dump.spin.to_histogram().len(), 2);
        let mut both = dump.clone();
        both.absorb(&dump);
        assert_eq!((both.cycles, both.deadline_misses), (4, 2));
        assert_eq!(both.running_ns, 42_000);
        let spin = both.spin.to_histogram();
        // 600 ns at the histograms' 1 % resolution.
        assert_eq!((spin.len(), spin.max()), (4, spin.highest_equivalent(600)));
    }
}
