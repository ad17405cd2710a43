//! Uniform grid of cubic cells over the container, filled by a counting sort.
//!
//! Particles outside the container (a wall overlap, or a particle that escaped) are clamped
//! into the border cells. Clamping is monotone along each axis, so two particles closer than
//! one cell still land in the same or adjacent cells and the 27-cell stencil stays complete.

use crate::math::{Aabb, Vec3};

/// A cell list: for each cell, the particles in it.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    origin: Vec3,
    inv_cell: Vec3,
    dims: [usize; 3],
    /// `start[c]..start[c+1]` indexes `items` for cell c.
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

/// Most cells a grid may have; beyond it the cells are made larger (still correct).
const MAX_CELLS: usize = 1 << 26;

impl CellGrid {
    /// Bins `pos` in cells of edge at least `min_cell` over `bounds`. The edge is enlarged
    /// so that there are at most about 2 cells per particle (cells far smaller than the
    /// particle spacing only cost memory and time).
    pub fn build(&mut self, bounds: &Aabb, min_cell: f64, pos: &[Vec3]) {
        let size = bounds.size();
        let n = pos.len().max(1);
        let mut cell = min_cell.max((size.x * size.y * size.z / (2 * n) as f64).cbrt());
        if !(cell.is_finite() && cell > 0.0) {
            cell = size.max().max(1e-300);
        }
        loop {
            let dims = [0, 1, 2].map(|k| ((size[k] / cell).floor() as usize).max(1));
            if dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]) <= MAX_CELLS {
                self.dims = dims;
                break;
            }
            cell *= 1.5;
        }
        // Cells are at least `cell` wide on each axis: stretch them to tile the box exactly.
        self.origin = bounds.lo;
        self.inv_cell = Vec3::from_fn(|k, _| 1.0 / (size[k] / self.dims[k] as f64).max(cell));
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(pos.iter().map(|p| self.cell_index(p) as u32));
        self.cell_of = cell_of;
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(pos.len(), 0);
        let mut fill = self.start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    #[inline(always)]
    fn coord(&self, p: &Vec3, k: usize) -> usize {
        let c = ((p[k] - self.origin[k]) * self.inv_cell[k]).floor();
        // NaN maps to 0 through the saturating cast; the run guards catch it elsewhere.
        (c.max(0.0) as usize).min(self.dims[k] - 1)
    }

    #[inline(always)]
    fn cell_index(&self, p: &Vec3) -> usize {
        (self.coord(p, 2) * self.dims[1] + self.coord(p, 1)) * self.dims[0] + self.coord(p, 0)
    }

    /// Grid dimensions in cells.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Calls `f(j)` for every particle in the 27 cells around particle `i`'s cell
    /// (including `i` itself).
    #[inline]
    pub fn for_each_candidate(&self, p: &Vec3, mut f: impl FnMut(u32)) {
        let c = [self.coord(p, 0), self.coord(p, 1), self.coord(p, 2)];
        let lo = c.map(|x| x.saturating_sub(1));
        let hi = [0, 1, 2].map(|k| (c[k] + 1).min(self.dims[k] - 1));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let a = self.start[row + lo[0]] as usize;
                let b = self.start[row + hi[0] + 1] as usize;
                for &j in &self.items[a..b] {
                    f(j);
                }
            }
        }
    }
}
