//! Workspace-level package: re-exports the engine for the integration tests, benchmarks and
//! examples, and holds the states they step ([`bench_states`]).
pub use dem_core::*;

pub mod bench_states;
