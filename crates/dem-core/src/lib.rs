//! # dem-core
//!
//! The engine of a Discrete Element Method (DEM) code for packing of spherical powders.
//! The pipeline of one step, in its fixed order, lives in [`simulation`]; the stages are
//! the modules below, each named after what it holds.
#![warn(missing_docs)]

pub mod analysis;
pub mod math;

pub use math::{Aabb, Vec3};
