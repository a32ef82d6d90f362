//! The controller's view of its input streams: the newest valid state and reference,
//! with everything rejected, lost, repeated or restarted counted.

use services::sequence::SequenceMonitor;
use services::{ReferenceSample, ValidationError, VesselState};

#[derive(Debug, Clone, Default)]
pub struct Inputs {
    pub state: Option<VesselState>,
    pub reference: Option<ReferenceSample>,
    pub rejected: u64,
    pub states_seen: SequenceMonitor,
    pub references_seen: SequenceMonitor,
}

impl Inputs {
    /// Keeps a state if it validates; a rejected one is counted and changes nothing.
    pub fn offer_state(&mut self, s: &VesselState) -> Result<(), ValidationError> {
        s.validate().inspect_err(|_| self.rejected += 1)?;
        self.states_seen.observe(s.header.sequence);
        self.state = Some(*s);
        Ok(())
    }

    pub fn offer_reference(&mut self, r: &ReferenceSample) -> Result<(), ValidationError> {
        r.validate().inspect_err(|_| self.rejected += 1)?;
        self.references_seen.observe(r.header.sequence);
        self.reference = Some(*r);
        Ok(())
    }

    pub fn gaps(&self) -> u64 {
        self.states_seen.gaps + self.references_seen.gaps
    }

    pub fn duplicates(&self) -> u64 {
        self.states_seen.duplicates + self.references_seen.duplicates
    }

    pub fn restarts(&self) -> u64 {
        self.states_seen.restarts + self.references_seen.restarts
    }
}
