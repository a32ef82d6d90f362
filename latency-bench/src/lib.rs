//! latency-bench's measuring parts that hold no IPC: payload stamping, the receiver's
//! bookkeeping, the result table and the plot. The mechanisms themselves, which are
//! nothing but IPC, are in the binary.

pub mod payload;
pub mod plot;
pub mod report;
pub mod tracker;
