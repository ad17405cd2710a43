//! The integration tests but `isa.rs`, one module per file, as one test binary: the
//! engine's generic step is compiled once for all of them, not once per file (`isa.rs`
//! keeps its own binary: the instruction-set choice it makes is process-wide). Run one
//! file's tests with `cargo test --release --test suite FILE::`.

mod common;

mod bad_cases;
mod case_inputs;
mod checkpoint;
mod compression;
mod conservation;
mod containers;
mod force_pass;
mod friction;
mod fuzz_inputs;
mod growth_neighbors;
mod hard_cases;
mod impact;
mod impact_cases;
mod jkr;
mod protocols;
mod rolling;
