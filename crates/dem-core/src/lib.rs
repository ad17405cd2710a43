//! # dem-core
//!
//! The engine of a Discrete Element Method (DEM) code for packing of spherical powders.
//! The pipeline of one step, in its fixed order, lives in [`simulation`]; the stages are
//! the modules below, each named after what it holds:
//! [`neighbor`] (broad phase), [`contact`] (laws), [`walls`], [`integrator`], [`effects`];
//! [`analysis`] measures a packing (coordination, porosity, RDF).
#![warn(missing_docs)]

pub mod analysis;
pub mod case;
pub mod contact;
pub mod effects;
pub mod error;
pub mod forces;
pub mod integrator;
pub mod io;
pub mod isa;
mod kick_lanes;
pub mod material;
pub mod math;
pub mod neighbor;
pub mod particles;
pub mod protocol;
pub mod simulation;
pub mod step_policy;
mod team;
mod threads;
pub mod timestep;
pub mod walls;

pub use error::{DemError, Result};
pub use math::{Aabb, Vec3};
