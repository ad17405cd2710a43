//! # dem-core
//!
//! The engine of a Discrete Element Method (DEM) code for packing of spherical powders.
//! The world lives in [`simulation`], one step of it, in its fixed order, in [`step`]; the
//! other stages are the modules below, each named after what it holds:
//! [`neighbor`] (broad phase), [`contact`] (laws), [`walls`], [`effects`];
//! [`analysis`] measures a packing (coordination, porosity, RDF).
#![warn(missing_docs)]

pub mod analysis;
pub mod case;
pub mod contact;
pub mod container;
pub mod effects;
pub mod error;
pub mod fork;
pub mod io;
pub mod isa;
pub mod material;
pub mod math;
pub mod neighbor;
pub mod particles;
pub mod protocol;
pub mod simulation;
pub mod step;
pub mod step_policy;
pub mod timestep;
pub mod walls;

pub use error::{DemError, Result};
pub use math::{Aabb, Vec3};
