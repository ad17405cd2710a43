//! Empty: Cargo resolves `[build-dependencies]` (here, to set syn's features for the proc
//! macros' build) only for a package with a build script.
fn main() {}
