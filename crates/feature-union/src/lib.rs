//! No code: this crate's dependencies set one union of features for the workspace's builds
//! (see its `Cargo.toml`).
