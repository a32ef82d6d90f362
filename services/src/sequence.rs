//! Sequence-number bookkeeping for a subscriber: gaps (samples lost), duplicates, and
//! publisher restarts (a new publisher life starts again from 0).

/// What one received sequence number says about the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    First,
    InOrder,
    /// This many samples are missing before this one.
    Gap(u64),
    Duplicate,
    /// The number went back: the publisher restarted (or the stream was reordered).
    Restart,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SequenceMonitor {
    last: Option<u64>,
    pub gaps: u64,
    pub duplicates: u64,
    pub restarts: u64,
}

impl SequenceMonitor {
    pub fn observe(&mut self, sequence: u64) -> SequenceEvent {
        let event = match self.last {
            None => SequenceEvent::First,
            // Sequence numbers come from other processes: any u64 may arrive, so no
            // arithmetic here may overflow.
            Some(last) if last.checked_add(1) == Some(sequence) => SequenceEvent::InOrder,
            Some(last) if sequence > last => {
                let missing = sequence - last - 1;
                self.gaps = self.gaps.saturating_add(missing);
                SequenceEvent::Gap(missing)
            }
            Some(last) if sequence == last => {
                self.duplicates = self.duplicates.saturating_add(1);
                SequenceEvent::Duplicate
            }
            Some(_) => {
                self.restarts = self.restarts.saturating_add(1);
                SequenceEvent::Restart
            }
        };
        if event != SequenceEvent::Duplicate {
            self.last = Some(sequence);
        }
        event
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_duplicates_and_restarts() {
        let mut m = SequenceMonitor::default();
        let events: Vec<_> = [5, 6, 6, 9, 0, 1].iter().map(|&s| m.observe(s)).collect();
        assert_eq!(
            events,
            vec![
                SequenceEvent::First,
                SequenceEvent::InOrder,
                SequenceEvent::Duplicate,
                SequenceEvent::Gap(2),
                SequenceEvent::Restart,
                SequenceEvent::InOrder
            ]
        );
        assert_eq!((m.gaps, m.duplicates, m.restarts), (2, 1, 1));
        // Extreme values from a corrupted or hostile peer do not overflow.
        assert_eq!(m.observe(u64::MAX), SequenceEvent::Gap(u64::MAX - 2));
        assert_eq!(m.observe(0), SequenceEvent::Restart);
        m.observe(u64::MAX);
        assert_eq!(m.gaps, u64::MAX);
    }
}
