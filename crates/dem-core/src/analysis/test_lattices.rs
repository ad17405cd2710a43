//! Test fixtures: crystal lattices of just-touching equal spheres filling a box, shifted so
//! the walls cut the outer spheres.

use crate::math::{Aabb, Vec3};

/// Cubic lattices.
#[allow(clippy::enum_variant_names)]
#[derive(Clone, Copy, Debug)]
pub(crate) enum Lattice {
    SimpleCubic,
    BodyCentredCubic,
    FaceCentredCubic,
}

impl Lattice {
    fn basis(self) -> Vec<[f64; 3]> {
        match self {
            Lattice::SimpleCubic => vec![[0.0, 0.0, 0.0]],
            Lattice::BodyCentredCubic => vec![[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            Lattice::FaceCentredCubic => vec![[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]],
        }
    }

    /// Lattice constant for touching spheres of diameter `d`.
    pub fn constant(self, d: f64) -> f64 {
        match self {
            Lattice::SimpleCubic => d,
            Lattice::BodyCentredCubic => 2.0 * d / 3f64.sqrt(),
            Lattice::FaceCentredCubic => d * 2f64.sqrt(),
        }
    }

    /// Packing fraction of the infinite lattice.
    pub fn packing_fraction(self) -> f64 {
        let pi = std::f64::consts::PI;
        match self {
            Lattice::SimpleCubic => pi / 6.0,
            Lattice::BodyCentredCubic => pi * 3f64.sqrt() / 8.0,
            Lattice::FaceCentredCubic => pi / (3.0 * 2f64.sqrt()),
        }
    }

    pub fn coordination(self) -> usize {
        match self {
            Lattice::SimpleCubic => 6,
            Lattice::BodyCentredCubic => 8,
            Lattice::FaceCentredCubic => 12,
        }
    }
}

/// Spheres of diameter `d` on `lattice`, box of `cells` unit cells, lattice shifted by
/// `offset` (in lattice constants); every site with its centre inside the box is kept.
pub(crate) fn lattice_packing(
    lattice: Lattice,
    d: f64,
    cells: [usize; 3],
    offset: [f64; 3],
) -> (Vec<Vec3>, Vec<f64>, Aabb) {
    let a = lattice.constant(d);
    let size = Vec3::new(cells[0] as f64 * a, cells[1] as f64 * a, cells[2] as f64 * a);
    let container = Aabb::new(Vec3::zeros(), size);
    let mut pos = Vec::new();
    for i in -1..=cells[0] as i64 {
        for j in -1..=cells[1] as i64 {
            for k in -1..=cells[2] as i64 {
                for b in lattice.basis() {
                    let p = Vec3::new(
                        a * (i as f64 + b[0] + offset[0]),
                        a * (j as f64 + b[1] + offset[1]),
                        a * (k as f64 + b[2] + offset[2]),
                    );
                    if (0..3).all(|q| p[q] >= 0.0 && p[q] < size[q]) {
                        pos.push(p);
                    }
                }
            }
        }
    }
    let rad = vec![d / 2.0; pos.len()];
    (pos, rad, container)
}
