//! Type aliases and small geometric types shared by every stage of the pipeline.
//!
//! All quantities are SI and `f64`: packing studies accumulate millions of steps, and the
//! overlaps involved (~1e-9 m on particles of ~1e-5 m) leave no room for single precision.

use serde::{Deserialize, Serialize};

/// A 3-vector of `f64` (position, velocity, force...).
pub type Vec3 = nalgebra::Vector3<f64>;

/// An axis-aligned box given by its lower and upper corners.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner (x, y, z).
    pub lo: Vec3,
    /// Upper corner (x, y, z).
    pub hi: Vec3,
}

impl Aabb {
    /// A box from its two corners; `lo` must be below `hi` on every axis.
    pub fn new(lo: Vec3, hi: Vec3) -> Self {
        Self { lo, hi }
    }

    /// The box `[0, l] x [0, w] x [0, h]`.
    pub fn from_size(l: f64, w: f64, h: f64) -> Self {
        Self::new(Vec3::zeros(), Vec3::new(l, w, h))
    }

    /// Edge lengths.
    pub fn size(&self) -> Vec3 {
        self.hi - self.lo
    }

    /// Volume.
    pub fn volume(&self) -> f64 {
        let s = self.size();
        s.x * s.y * s.z
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.lo[k] && p[k] <= self.hi[k])
    }
}
