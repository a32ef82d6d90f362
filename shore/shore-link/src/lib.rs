//! The set's link to the shore over Zenoh (docs/shore.md): `shore-link` forwards chosen
//! services, each at its own rate, to `vessel/<namespace>/<service>`, and takes a few
//! mission orders (stop, resume, hold, return) from a shore that authenticated. The
//! shore's side (`vessel record --zenoh`) reads the same keys with [`wire`].

pub mod link;
pub mod session;
pub mod wire;
