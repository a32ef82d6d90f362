//! The project's seeded generator lives with the disturbance models that need it.
pub use vessel_model::rng::SplitMix64;
