//! The plant's side of the loop's timing: its own wake-up lateness on the tick schedule,
//! and sensor to actuator, from publishing a state to holding the command that answers it.

use crate::histogram::{figures, new_ns, record, table_us, HistogramDump};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use services::TimingFigures;

/// One realtime tick of the plant, monotonic ns.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickTimes {
    /// The tick's scheduled instant.
    pub tick_ns: u64,
    pub woke_ns: u64,
    /// The state computed, about to be published: sensor to actuator starts here.
    pub published_ns: u64,
    /// The state sent and the controller's wake-up call made.
    pub handed_ns: u64,
    /// The answer held (None: none in time).
    pub answered_ns: Option<u64>,
    /// Spun for the tick and the answer.
    pub spin_ns: u64,
    pub done_ns: u64,
}

/// Per-tick timing of the realtime plant, ns.
pub struct PlantTiming {
    /// Tick wake-up minus the tick's scheduled instant.
    pub lateness: Histogram<u64>,
    /// State published to answering command received.
    pub sensor_to_actuator: Histogram<u64>,
    /// Its first part, the plant's own: the state sent and the controller's wake-up
    /// call made, until the plant starts waiting for the answer.
    pub handoff: Histogram<u64>,
    /// Time spent spinning for the answer, per tick.
    pub answer_spin: Histogram<u64>,
    pub ticks: u64,
    /// States that got no answer before the next tick.
    pub unanswered: u64,
    pub spin_ns_total: u64,
    first_tick_ns: Option<u64>,
    last_ns: u64,
}

impl Default for PlantTiming {
    fn default() -> Self {
        Self {
            lateness: new_ns(),
            sensor_to_actuator: new_ns(),
            handoff: new_ns(),
            answer_spin: new_ns(),
            ticks: 0,
            unanswered: 0,
            spin_ns_total: 0,
            first_tick_ns: None,
            last_ns: 0,
        }
    }
}

impl PlantTiming {
    /// One tick's instants (see [`TickTimes`]).
    pub fn record_tick(&mut self, t: &TickTimes) {
        self.ticks += 1;
        self.first_tick_ns.get_or_insert(t.tick_ns);
        self.last_ns = self.last_ns.max(t.done_ns);
        record(&mut self.lateness, t.woke_ns.saturating_sub(t.tick_ns));
        record(&mut self.answer_spin, t.spin_ns);
        self.spin_ns_total += t.spin_ns;
        match t.answered_ns {
            Some(a) => {
                record(
                    &mut self.sensor_to_actuator,
                    a.saturating_sub(t.published_ns),
                );
                record(
                    &mut self.handoff,
                    t.handed_ns.saturating_sub(t.published_ns),
                );
            }
            None => self.unanswered += 1,
        }
    }

    pub fn sensor_to_actuator_figures(&self) -> TimingFigures {
        figures(&self.sensor_to_actuator)
    }

    /// Share of one core spent spinning for answers.
    pub fn spin_share(&self) -> f64 {
        let running = self
            .first_tick_ns
            .map_or(0, |f| self.last_ns.saturating_sub(f));
        if running == 0 {
            0.0
        } else {
            self.spin_ns_total as f64 / running as f64
        }
    }

    pub fn summary(&self) -> String {
        let head = format!(
            "{} ticks, {} unanswered states, {:.2} % of a core spinning\n",
            self.ticks,
            self.unanswered,
            100.0 * self.spin_share(),
        );
        head + &table_us(&[
            ("tick lateness", &self.lateness),
            ("sensor to actuator", &self.sensor_to_actuator),
            ("  of it, the hand-off", &self.handoff),
            ("spin (tick and answer)", &self.answer_spin),
        ])
    }

    pub fn dump(&self) -> PlantTimingDump {
        PlantTimingDump {
            ticks: self.ticks,
            unanswered: self.unanswered,
            spin_ns_total: self.spin_ns_total,
            lateness: HistogramDump::of(&self.lateness),
            sensor_to_actuator: HistogramDump::of(&self.sensor_to_actuator),
            handoff: HistogramDump::of(&self.handoff),
            answer_spin: HistogramDump::of(&self.answer_spin),
            command_gaps: 0,
        }
    }
}

/// [`PlantTiming`] as written at exit (`--timing-out`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PlantTimingDump {
    pub ticks: u64,
    pub unanswered: u64,
    pub spin_ns_total: u64,
    pub lateness: HistogramDump,
    pub sensor_to_actuator: HistogramDump,
    /// The plant's hand-off, the first part of sensor to actuator.
    #[serde(default)]
    pub handoff: HistogramDump,
    pub answer_spin: HistogramDump,
    /// Commands missing from their sequence numbers (lost).
    pub command_gaps: u64,
}

impl PlantTimingDump {
    /// Adds another run's counts and histograms: the figures of both runs together.
    pub fn absorb(&mut self, o: &Self) {
        self.ticks += o.ticks;
        self.unanswered += o.unanswered;
        self.spin_ns_total += o.spin_ns_total;
        self.command_gaps += o.command_gaps;
        self.lateness.absorb(&o.lateness);
        self.sensor_to_actuator.absorb(&o.sensor_to_actuator);
        self.handoff.absorb(&o.handoff);
        self.answer_spin.absorb(&o.answer_spin);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_and_misses_are_counted() {
        let mut t = PlantTiming::default();
        let tick = |tick_ns, woke_ns, published_ns, answered_ns, spin_ns, done_ns| TickTimes {
            tick_ns,
            woke_ns,
            published_ns,
            handed_ns: published_ns + 5,
            answered_ns,
            spin_ns,
            done_ns,
        };
        t.record_tick(&tick(1_000, 1_040, 1_050, Some(1_080), 30, 1_080));
        t.record_tick(&tick(2_000, 2_010, 2_020, None, 200, 2_900));
        assert_eq!((t.ticks, t.unanswered), (2, 1));
        assert_eq!(t.sensor_to_actuator.len(), 1);
        assert_eq!(t.sensor_to_actuator_figures().max_ns, 30);
        assert_eq!(t.handoff.max(), 5);
        assert!((t.spin_share() - 230.0 / 1_900.0).abs() < 1e-12);
        assert_eq!(t.dump().lateness.to_histogram().max(), 40);
    }
}
