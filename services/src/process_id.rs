//! Which process of the set: one enum for wake-up service names, scheduling tables,
//! binaries, checkpoints and log lines, instead of strings and indices.

use serde::{Deserialize, Serialize};

/// A process of the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProcessId {
    Reference,
    Controller,
    Plant,
}

impl ProcessId {
    /// Every process, in start-up order.
    pub const ALL: [ProcessId; 3] = [Self::Reference, Self::Controller, Self::Plant];
    /// Their binaries, in the same order.
    pub const ALL_BINARIES: [&'static str; 3] = ["reference-proc", "controller-proc", "plant-proc"];

    /// Short name: mission tables, wake-up services, checkpoint files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reference => "reference",
            Self::Controller => "controller",
            Self::Plant => "plant",
        }
    }

    /// Position in [`Self::ALL`], for tables kept per process.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The binary that runs it.
    pub fn binary(self) -> &'static str {
        Self::ALL_BINARIES[self.index()]
    }
}

impl std::fmt::Display for ProcessId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.binary())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_binary_follow_the_start_order() {
        for (i, p) in ProcessId::ALL.into_iter().enumerate() {
            assert_eq!(p.index(), i);
            assert!(p.binary().starts_with(p.name()));
            assert_eq!(format!("{p:<16}|"), format!("{:<16}|", p.binary()));
        }
    }
}
