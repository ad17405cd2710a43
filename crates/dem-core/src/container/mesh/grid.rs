//! The triangles near each cell of a uniform grid over a mesh: what the force pass looks up
//! for a particle (one cell, a short list) instead of walking the BVH every step. A cell
//! lists every triangle within `margin` (the largest radius plus the laws' reach) of any
//! point of it, so a particle centred in the cell finds every triangle it can touch.

use super::MeshWall;
use crate::math::{Aabb, Vec3};

/// Triangles by cell.
#[derive(Clone, Debug)]
pub struct TriangleGrid {
    lo: Vec3,
    inv_cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    triangles: Vec<u32>,
}

impl TriangleGrid {
    /// The grid over `mesh` for spheres of radius at most `r_max` with the laws' `reach`.
    pub fn new(mesh: &MeshWall, r_max: f64, reach: f64) -> Self {
        let margin = r_max + reach;
        let b = mesh.bounds();
        let (lo, hi) = (b.lo - Vec3::repeat(margin), b.hi + Vec3::repeat(margin));
        let size = hi - lo;
        // About a diameter a cell, at most ~2M cells.
        let cell = (2.0 * margin).max((size.x * size.y * size.z / 2.0e6).cbrt());
        let dims = [0, 1, 2].map(|k| ((size[k] / cell).ceil() as usize).max(1));
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let c_lo = lo + Vec3::new(i as f64, j as f64, k as f64) * cell;
                    let c = Aabb::new(c_lo, c_lo + Vec3::repeat(cell));
                    let (centre, half) = (c_lo + Vec3::repeat(0.5 * cell), 0.5 * 3f64.sqrt() * cell);
                    let list = &mut lists[(k * dims[1] + j) * dims[0] + i];
                    mesh.triangles_near(&c, margin, |t| {
                        if mesh.triangle_distance(t, &centre) <= margin + half {
                            list.push(t);
                        }
                    });
                }
            }
        }
        let mut start = Vec::with_capacity(lists.len() + 1);
        let mut triangles = Vec::new();
        start.push(0);
        for l in &lists {
            triangles.extend_from_slice(l);
            start.push(triangles.len() as u32);
        }
        TriangleGrid { lo, inv_cell: 1.0 / cell, dims, start, triangles }
    }

    /// The triangles a sphere centred at `x` may touch (none beyond the grid).
    #[inline(always)]
    pub fn candidates(&self, x: &Vec3) -> &[u32] {
        let f = (x - self.lo) * self.inv_cell;
        if !(f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0) {
            return &[];
        }
        let (i, j, k) = (f.x as usize, f.y as usize, f.z as usize);
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return &[];
        }
        let c = (k * self.dims[1] + j) * self.dims[0] + i;
        &self.triangles[self.start[c] as usize..self.start[c + 1] as usize]
    }
}
