//! Packing analysis (SPEC section 4): coordination number, exact global and spatial
//! porosity, spatial coordination maps and the wall-corrected radial distribution function.
//!
//! Every measure takes a validated [`Packing`] view, so the measures themselves never see
//! NaN, mismatched arrays, non-positive radii or an empty container. Options that can be
//! wrong (cutoffs, grid sizes, bin counts) are checked where they are used and reported as
//! [`AnalysisError`], never as a panic. Geometry is exact where the SPEC asks for it (sphere
//! clipped by boxes, lens volumes); the one approximation, a lens cut by a wall or cell face,
//! comes with a computed error bound (see [`lens`]).

pub mod coordination;
pub mod cuboid_grid;
pub mod domain;
pub mod fingerprint;
pub mod grid_search;
pub mod lens;
pub mod porosity;
pub mod rdf;
pub mod report;
pub mod rest;
pub mod size_profile;
pub mod spatial_coordination;
pub mod spatial_porosity;
pub mod sphere_box;
mod triple;
pub mod verdict;
pub mod wall_profile;

#[cfg(test)]
pub(crate) mod test_lattices;

pub use coordination::{CoordinationOptions, CoordinationResult, coordination, coordination_brute_force};
pub use cuboid_grid::CuboidGrid;
pub use fingerprint::{Fingerprint, FingerprintInputs, Metric, fingerprint};
pub use lens::lens_volume;
pub use porosity::{PorosityResult, porosity};
pub use rdf::{RdfOptions, RdfPeak, RdfResult, rdf};
pub use report::{AnalysisOptions, AnalysisReport, analyze};
pub use rest::{RestOptions, RestState, rest_state};
pub use size_profile::{SizeProfile, size_profile};
pub use spatial_coordination::{SpatialCoordination, spatial_coordination};
pub use spatial_porosity::{SpatialPorosity, spatial_porosity};
pub use sphere_box::{sphere_box_volume, sphere_orthant_volume};
pub use verdict::{Comparison, Row, compare, pair_distances, self_check};
pub use wall_profile::{WallProfile, wall_profile};

use crate::container::Shape;
use crate::math::{Aabb, Vec3};
use thiserror::Error;

/// Why an analysis refused its input. Each variant names the offending argument.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum AnalysisError {
    /// Two arrays that must be parallel have different lengths.
    #[error("length mismatch: `{a}` has {len_a} entries but `{b}` has {len_b}")]
    LengthMismatch {
        /// First argument.
        a: &'static str,
        /// Its length.
        len_a: usize,
        /// Second argument.
        b: &'static str,
        /// Its length.
        len_b: usize,
    },
    /// A value is NaN or infinite.
    #[error("`{arg}` (entry {index}) is not finite: {value}")]
    NotFinite {
        /// Argument name.
        arg: &'static str,
        /// Index of the entry (0 for scalars).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value that must be strictly positive is not.
    #[error("`{arg}` (entry {index}) must be > 0, got {value}")]
    NonPositive {
        /// Argument name.
        arg: &'static str,
        /// Index of the entry (0 for scalars).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value that must be >= 0 is negative.
    #[error("`{arg}` must be >= 0, got {value}")]
    Negative {
        /// Argument name.
        arg: &'static str,
        /// The value.
        value: f64,
    },
    /// The container has no volume on some axis.
    #[error("`container` is empty on axis {axis}: lo = {lo}, hi = {hi}")]
    EmptyBox {
        /// Axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Lower bound on that axis.
        lo: f64,
        /// Upper bound on that axis.
        hi: f64,
    },
    /// A count (grid dimension, number of bins, particles) is below its minimum.
    #[error("`{arg}` must be at least {min}, got {value}")]
    TooFew {
        /// Argument name.
        arg: &'static str,
        /// The minimum accepted.
        min: usize,
        /// The value given.
        value: usize,
    },
    /// An option that is wrong for another reason than its sign or size.
    #[error("`{arg}`: {reason}")]
    Invalid {
        /// Argument name.
        arg: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A count (grid cells) is above what can be allocated sensibly.
    #[error("`{arg}` must be at most {max}, got {value}")]
    TooMany {
        /// Argument name.
        arg: &'static str,
        /// The maximum accepted.
        max: usize,
        /// The value given (saturated at `usize::MAX`).
        value: usize,
    },
}

/// Check that a scalar option is finite and strictly positive.
pub(crate) fn check_positive(arg: &'static str, value: f64) -> Result<(), AnalysisError> {
    if !value.is_finite() {
        return Err(AnalysisError::NotFinite { arg, index: 0, value });
    }
    if value <= 0.0 {
        return Err(AnalysisError::NonPositive { arg, index: 0, value });
    }
    Ok(())
}

/// A read-only, validated view of a packing: sphere centres, radii and the container box,
/// and the side wall of a container that is not a plain box ([`Packing::within`]: the
/// measures then take the domain inside it and the box, [`domain`]).
///
/// Construction guarantees: `positions.len() == radii.len()`, every coordinate finite, every
/// radius finite and `> 0`, the container finite with `lo < hi` on all three axes. Spheres
/// may stick out of (or lie outside) the container; every measure clips to it.
#[derive(Clone, Copy, Debug)]
pub struct Packing<'a> {
    positions: &'a [Vec3],
    radii: &'a [f64],
    container: Aabb,
    shape: Option<&'a Shape>,
}

impl<'a> Packing<'a> {
    /// Validate and wrap the arrays.
    pub fn new(positions: &'a [Vec3], radii: &'a [f64], container: Aabb) -> Result<Self, AnalysisError> {
        if positions.len() != radii.len() {
            return Err(AnalysisError::LengthMismatch {
                a: "positions",
                len_a: positions.len(),
                b: "radii",
                len_b: radii.len(),
            });
        }
        for (index, p) in positions.iter().enumerate() {
            if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                return Err(AnalysisError::NotFinite { arg: "positions", index, value });
            }
        }
        for (index, &value) in radii.iter().enumerate() {
            if !value.is_finite() {
                return Err(AnalysisError::NotFinite { arg: "radii", index, value });
            }
            if value <= 0.0 {
                return Err(AnalysisError::NonPositive { arg: "radii", index, value });
            }
        }
        for axis in 0..3 {
            let (lo, hi) = (container.lo[axis], container.hi[axis]);
            if !lo.is_finite() || !hi.is_finite() {
                let value = if lo.is_finite() { hi } else { lo };
                return Err(AnalysisError::NotFinite { arg: "container", index: axis, value });
            }
            // `!(lo < hi)` rather than `lo >= hi` is unnecessary here (both finite), but the
            // strict test keeps zero-thickness boxes out: they would divide by zero later.
            if lo >= hi {
                return Err(AnalysisError::EmptyBox { axis, lo, hi });
            }
        }
        Ok(Self { positions, radii, container, shape: None })
    }

    /// The same packing in the container whose side wall is `shape` (None: the box).
    pub fn within(self, shape: Option<&'a Shape>) -> Self {
        Self { shape, ..self }
    }

    /// The side wall, if the container is not a plain box.
    pub fn shape(&self) -> Option<&'a Shape> {
        self.shape
    }

    /// Volume of the domain: the box's, or the part of it inside the side wall (closed
    /// form for a cylinder, the mesh's signed volume for a mesh).
    pub fn domain_volume(&self) -> f64 {
        self.shape.map_or(self.container.volume(), |s| s.volume(&self.container))
    }

    /// Whether `p` lies in the domain (the box, and inside the side wall).
    pub fn holds(&self, p: &Vec3) -> bool {
        self.container.contains(p) && self.shape.is_none_or(|s| s.clearance(p) >= 0.0)
    }

    /// Sphere centres.
    pub fn positions(&self) -> &'a [Vec3] {
        self.positions
    }

    /// Sphere radii.
    pub fn radii(&self) -> &'a [f64] {
        self.radii
    }

    /// The container box.
    pub fn container(&self) -> Aabb {
        self.container
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// Whether there are no spheres.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// Largest radius (0 for an empty packing).
    pub fn max_radius(&self) -> f64 {
        self.radii.iter().copied().fold(0.0, f64::max)
    }

    /// Distance from `p` to the nearest wall (the box's six faces and the side wall);
    /// negative outside.
    pub fn wall_distance(&self, p: &Vec3) -> f64 {
        let c = &self.container;
        let d = (0..3).map(|k| (p[k] - c.lo[k]).min(c.hi[k] - p[k])).fold(f64::INFINITY, f64::min);
        match self.shape {
            None => d,
            Some(s) => d.min(s.clearance(p)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_rejects_bad_input() {
        let box1 = Aabb::from_size(1.0, 1.0, 1.0);
        let p = [Vec3::new(0.5, 0.5, 0.5)];
        assert!(Packing::new(&p, &[0.1], box1).is_ok());
        assert!(matches!(Packing::new(&p, &[0.1, 0.2], box1), Err(AnalysisError::LengthMismatch { .. })));
        assert!(matches!(Packing::new(&p, &[0.0], box1), Err(AnalysisError::NonPositive { arg: "radii", .. })));
        assert!(matches!(Packing::new(&p, &[f64::NAN], box1), Err(AnalysisError::NotFinite { arg: "radii", .. })));
        let q = [Vec3::new(f64::NAN, 0.5, 0.5)];
        assert!(matches!(Packing::new(&q, &[0.1], box1), Err(AnalysisError::NotFinite { arg: "positions", .. })));
        let flat = Aabb::from_size(1.0, 0.0, 1.0);
        assert!(matches!(Packing::new(&p, &[0.1], flat), Err(AnalysisError::EmptyBox { axis: 1, .. })));
        let nan_box = Aabb::new(Vec3::zeros(), Vec3::new(1.0, f64::NAN, 1.0));
        assert!(matches!(Packing::new(&p, &[0.1], nan_box), Err(AnalysisError::NotFinite { arg: "container", .. })));
    }
}
