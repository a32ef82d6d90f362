//! What a receiver counts: latency of every sample past the warm-up, and the samples
//! lost, reordered or seen twice, from their sequence numbers.

use hdrhistogram::Histogram;
use runtime::histogram::{new_ns, record, HistogramDump};
use serde::{Deserialize, Serialize};

/// Receiver-side bookkeeping for `count` samples numbered 0..count.
pub struct Tracker {
    pub latency: Histogram<u64>,
    warmup: u64,
    seen: Vec<bool>,
    highest: Option<u64>,
    pub received: u64,
    pub reordered: u64,
    pub duplicates: u64,
    /// Sequence numbers outside 0..count (a stray sender).
    pub foreign: u64,
}

/// A receiver's result, as it hands it to the bench.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Received {
    pub sent: u64,
    pub received: u64,
    pub lost: u64,
    pub reordered: u64,
    pub duplicates: u64,
    pub warmup: u64,
    pub latency: HistogramDump,
    /// Receivers that spin: time spent spinning and the wall time of the run, ns.
    pub spin_ns: u64,
    pub wall_ns: u64,
}

impl Tracker {
    pub fn new(count: u64, warmup: u64) -> Self {
        Self {
            latency: new_ns(),
            warmup,
            seen: vec![false; count as usize],
            highest: None,
            received: 0,
            reordered: 0,
            duplicates: 0,
            foreign: 0,
        }
    }

    /// Sample `sequence` arrived `latency_ns` after it was sent.
    pub fn on_sample(&mut self, sequence: u64, latency_ns: u64) {
        let Some(seen) = self.seen.get_mut(sequence as usize) else {
            self.foreign += 1;
            return;
        };
        if *seen {
            self.duplicates += 1;
            return;
        }
        *seen = true;
        self.received += 1;
        if self.highest.is_some_and(|h| sequence < h) {
            self.reordered += 1;
        }
        self.highest = Some(self.highest.map_or(sequence, |h| h.max(sequence)));
        if sequence >= self.warmup {
            record(&mut self.latency, latency_ns);
        }
    }

    /// Whether sample `sequence` has arrived.
    pub fn has(&self, sequence: u64) -> bool {
        self.seen.get(sequence as usize).copied().unwrap_or(false)
    }

    pub fn complete(&self) -> bool {
        self.received == self.seen.len() as u64
    }

    pub fn finish(&self, spin_ns: u64, wall_ns: u64) -> Received {
        let sent = self.seen.len() as u64;
        Received {
            sent,
            received: self.received,
            lost: sent - self.received,
            reordered: self.reordered,
            duplicates: self.duplicates,
            warmup: self.warmup,
            latency: HistogramDump::of(&self.latency),
            spin_ns,
            wall_ns,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn losses_reorders_and_duplicates_are_counted_and_warmup_left_out() {
        let mut t = Tracker::new(10, 2);
        for (seq, lat) in [
            (0, 5),
            (1, 5),
            (2, 100),
            (4, 200),
            (3, 250),
            (3, 1),
            (6, 50),
            (99, 1),
        ] {
            t.on_sample(seq, lat);
        }
        assert!(!t.complete() && t.has(4) && !t.has(5));
        let r = t.finish(0, 1);
        assert_eq!((r.sent, r.received, r.lost), (10, 6, 4));
        assert_eq!((r.reordered, r.duplicates, t.foreign), (1, 1, 1));
        let h = r.latency.to_histogram();
        assert_eq!(
            h.len(),
            4,
            "warm-up samples 0 and 1 are not in the histogram"
        );
        assert_eq!(h.max(), 250);
    }
}
