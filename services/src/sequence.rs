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
            Some(last) if sequence == last + 1 => SequenceEvent::InOrder,
            Some(last) if sequence > last => {
                self.gaps += sequence - last - 1;
                SequenceEvent::Gap(sequence - last - 1)
            }
            Some(last) if sequence == last => {
                self.duplicates += 1;
                SequenceEvent::Duplicate
            }
            Some(_) => {
                self.restarts += 1;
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
    }
}
