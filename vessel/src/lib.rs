//! The `vessel` front door as a library: the in-process closed loop, metrics, traces,
//! plots and the Table II reproduction. `main.rs` is the command line over it.

pub mod cdr;
pub mod faults;
pub mod foxglove;
pub mod launch;
pub mod live;
pub mod lock;
pub mod metrics;
pub mod output;
pub mod plots;
pub mod recorder;
pub mod report;
pub mod resume;
pub mod scenario;
pub mod segments;
pub mod shore_record;
pub mod sim;
pub mod sweep;
pub mod table2;
pub mod trace;
pub mod tune;
pub mod watch;
