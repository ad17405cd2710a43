//! The NX x NY x NZ grid of equal cuboid cells over the container, and the exact split of
//! one sphere among those cells.
//!
//! Cell `(i, j, k)` spans `[lo + i dx, lo + (i + 1) dx]` (the last plane is exactly `hi`);
//! points on an interior plane belong to the upper cell, points outside the container are
//! clamped to the nearest cell by [`CuboidGrid::cell_of`] (callers that must not clamp check
//! containment first). The sphere split uses the closed-form orthant table of
//! [`super::sphere_box`], so a sphere's cell pieces are exact and sum to its volume inside the
//! container.

use super::AnalysisError;
use super::sphere_box::{sphere_box_volume, sphere_lattice_volumes};
use crate::math::{Aabb, Vec3};

/// Most cells a grid may have (per-cell vectors are allocated per worker thread).
pub const MAX_CELLS: usize = 1 << 24;

/// A uniform cuboid grid over a box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CuboidGrid {
    container: Aabb,
    dims: [usize; 3],
}

impl CuboidGrid {
    /// Grid of `dims` cells over `container` (assumed valid, e.g. from a `Packing`); every
    /// dimension must be at least 1.
    pub fn new(container: Aabb, dims: [usize; 3]) -> Result<Self, AnalysisError> {
        for (k, &n) in dims.iter().enumerate() {
            if n == 0 {
                let arg = ["grid[0] (nx)", "grid[1] (ny)", "grid[2] (nz)"][k];
                return Err(AnalysisError::TooFew { arg, min: 1, value: 0 });
            }
        }
        let total = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if total > MAX_CELLS {
            return Err(AnalysisError::TooMany { arg: "grid (nx * ny * nz)", max: MAX_CELLS, value: total });
        }
        Ok(Self { container, dims })
    }

    /// Number of cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Whether the grid has no cells (never true for a grid built by [`CuboidGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The container.
    pub fn container(&self) -> Aabb {
        self.container
    }

    /// Edge lengths of one cell.
    pub fn cell_size(&self) -> Vec3 {
        let s = self.container.size();
        Vec3::new(s.x / self.dims[0] as f64, s.y / self.dims[1] as f64, s.z / self.dims[2] as f64)
    }

    /// Volume of one cell.
    pub fn cell_volume(&self) -> f64 {
        self.cell_size().product()
    }

    /// Coordinate of plane `i` (0..=n) on `axis`.
    pub fn plane(&self, axis: usize, i: usize) -> f64 {
        let (lo, hi, n) = (self.container.lo[axis], self.container.hi[axis], self.dims[axis]);
        if i >= n { hi } else { lo + (hi - lo) * i as f64 / n as f64 }
    }

    /// Cell index on `axis` of coordinate `x`, clamped into the grid.
    pub fn cell_of(&self, axis: usize, x: f64) -> usize {
        let (lo, n) = (self.container.lo[axis], self.dims[axis]);
        let t = ((x - lo) / self.container.size()[axis] * n as f64).floor();
        if t <= 0.0 { 0 } else { (t as usize).min(n - 1) }
    }

    /// Flat index of cell `(i, j, k)` (z fastest).
    pub fn flat(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.dims[1] + j) * self.dims[2] + k
    }

    /// Flat index of the cell holding `p` (clamped).
    pub fn flat_of(&self, p: &Vec3) -> usize {
        self.flat(self.cell_of(0, p.x), self.cell_of(1, p.y), self.cell_of(2, p.z))
    }

    /// Reshape a flat per-cell vector into nested `[nx][ny][nz]`.
    pub fn nested(&self, flat: &[f64]) -> Vec<Vec<Vec<f64>>> {
        let [nx, ny, nz] = self.dims;
        (0..nx).map(|i| (0..ny).map(|j| (0..nz).map(|k| flat[self.flat(i, j, k)]).collect()).collect()).collect()
    }

    /// Cell ranges (inclusive, per axis) touched by the box `[lo, hi]` clipped to the
    /// container, or `None` when the box misses the container.
    pub fn cells_touched(&self, lo: &Vec3, hi: &Vec3) -> Option<[(usize, usize); 3]> {
        let c = &self.container;
        let mut out = [(0, 0); 3];
        for k in 0..3 {
            let (a, b) = (lo[k].max(c.lo[k]), hi[k].min(c.hi[k]));
            if a > b {
                return None;
            }
            out[k] = (self.cell_of(k, a), self.cell_of(k, b));
        }
        Some(out)
    }

    /// Split the sphere (`center`, `r`) among the cells: `f(flat_cell, volume)` for every cell
    /// it reaches, with exact volumes that sum to its volume inside the container.
    pub fn split_sphere(&self, center: &Vec3, r: f64, mut f: impl FnMut(usize, f64)) {
        let rv = Vec3::repeat(r);
        let Some(range) = self.cells_touched(&(center - rv), &(center + rv)) else {
            return;
        };
        if range.iter().all(|&(a, b)| a == b) {
            let (i, j, k) = (range[0].0, range[1].0, range[2].0);
            let lo = Vec3::new(self.plane(0, i), self.plane(1, j), self.plane(2, k));
            let hi = Vec3::new(self.plane(0, i + 1), self.plane(1, j + 1), self.plane(2, k + 1));
            let v = sphere_box_volume(center, r, &lo, &hi);
            if v > 0.0 {
                f(self.flat(i, j, k), v);
            }
            return;
        }
        // Breakpoints relative to the centre: the cell planes strictly inside, bracketed by the
        // clipped sphere extent on each side.
        let breaks: [Vec<f64>; 3] = std::array::from_fn(|k| {
            let (a, b) = range[k];
            let mut v = Vec::with_capacity(b - a + 2);
            v.push((self.plane(k, a) - center[k]).clamp(-r, r));
            for i in a + 1..=b {
                v.push((self.plane(k, i) - center[k]).clamp(-r, r));
            }
            v.push((self.plane(k, b + 1) - center[k]).clamp(-r, r));
            v
        });
        sphere_lattice_volumes(r, &breaks[0], &breaks[1], &breaks[2], |i, j, k, v| {
            if v > 0.0 {
                f(self.flat(range[0].0 + i, range[1].0 + j, range[2].0 + k), v);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::sphere_box::{cap_volume, sphere_volume};

    #[test]
    fn zero_dims_rejected() {
        let c = Aabb::from_size(1.0, 1.0, 1.0);
        assert!(matches!(CuboidGrid::new(c, [1, 0, 1]), Err(AnalysisError::TooFew { .. })));
        assert!(matches!(CuboidGrid::new(c, [1 << 30, 1 << 30, 1 << 30]), Err(AnalysisError::TooMany { .. })));
    }

    #[test]
    fn sphere_cut_by_one_face_gives_caps() {
        let g = CuboidGrid::new(Aabb::from_size(4.0, 2.0, 2.0), [2, 1, 1]).unwrap();
        let r = 0.6;
        let c = Vec3::new(2.25, 1.0, 1.0);
        let mut got = vec![0.0; g.len()];
        g.split_sphere(&c, r, |cell, v| got[cell] += v);
        let small = cap_volume(r, r - 0.25);
        assert!((got[0] - small).abs() < 1e-14);
        assert!((got[1] - (sphere_volume(r) - small)).abs() < 1e-14);
    }

    #[test]
    fn sphere_at_cell_corner_and_wall_splits_evenly() {
        // Centre on a grid vertex in x, y and on the bottom wall in z: four equal quarter
        // hemispheres inside, the half below the wall gone.
        let g = CuboidGrid::new(Aabb::from_size(2.0, 2.0, 2.0), [2, 2, 2]).unwrap();
        let r = 0.5;
        let mut got = vec![0.0; g.len()];
        g.split_sphere(&Vec3::new(1.0, 1.0, 0.0), r, |cell, v| got[cell] += v);
        for i in 0..2 {
            for j in 0..2 {
                assert!((got[g.flat(i, j, 0)] - sphere_volume(r) / 8.0).abs() < 1e-14);
                assert_eq!(got[g.flat(i, j, 1)], 0.0);
            }
        }
    }

    #[test]
    fn sphere_cut_by_two_faces_and_wall_matches_quadrature() {
        let g = CuboidGrid::new(Aabb::from_size(3.0, 3.0, 3.0), [3, 3, 3]).unwrap();
        let c = Vec3::new(1.3, 0.8, 2.7);
        let r = 0.55;
        let mut total = 0.0;
        g.split_sphere(&c, r, |cell, v| {
            let (i, j, k) = (cell / 9, (cell / 3) % 3, cell % 3);
            let lo = Vec3::new(i as f64, j as f64, k as f64);
            let q = crate::analysis::sphere_box::tests::quadrature_volume(&c, r, &lo, &(lo + Vec3::repeat(1.0)));
            assert!((v - q).abs() < 1e-12, "cell {cell}: {v} vs {q}");
            total += v;
        });
        let inside = sphere_box_volume(&c, r, &Vec3::zeros(), &Vec3::repeat(3.0));
        assert!((total - inside).abs() < 1e-13);
        assert!(inside < sphere_volume(r));
    }
}
