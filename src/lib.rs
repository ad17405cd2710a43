pub use dem_core::*;
