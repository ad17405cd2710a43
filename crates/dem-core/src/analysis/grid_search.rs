//! A uniform cell list over a point set for fixed-radius neighbour queries.
//!
//! Points are binned by counting sort into cells at least `reach` wide (the grid is coarsened
//! so that it never has more than about two cells per point), so a query of radius
//! `<= reach` visits at most 27 cells and the build is O(N). Guarantees: a query returns every
//! point within the radius exactly once (points on any cell boundary included), whatever the
//! radius, only more slowly for radii above `reach`.

use crate::math::Vec3;

/// Cell list over a borrowed slice of points.
#[derive(Clone, Debug)]
pub struct CellList<'a> {
    points: &'a [Vec3],
    origin: Vec3,
    inv_cell: Vec3,
    dims: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<'a> CellList<'a> {
    /// Build over `points` (all finite) with cells at least `reach` wide; a non-positive or
    /// non-finite `reach` falls back to one cell, which is correct but slow.
    pub fn new(points: &'a [Vec3], reach: f64) -> Self {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if points.is_empty() {
            lo = Vec3::zeros();
            hi = Vec3::zeros();
        }
        let ext = hi - lo;
        let max_cells = 2 * points.len() + 8;
        let mut reach = if reach.is_finite() && reach > 0.0 { reach } else { f64::INFINITY };
        let dims = loop {
            let d: [usize; 3] = std::array::from_fn(|k| ((ext[k] / reach).floor() as usize).clamp(1, 1 << 20));
            if d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= max_cells {
                break d;
            }
            // Sparse sets in a big box would otherwise allocate mostly empty cells.
            reach *= 1.25;
        };
        let inv_cell = Vec3::from_fn(|k, _| if ext[k] > 0.0 { dims[k] as f64 / ext[k] } else { 0.0 });
        let mut list = Self { points, origin: lo, inv_cell, dims, start: Vec::new(), items: Vec::new() };
        let n_cells = dims[0] * dims[1] * dims[2];
        let cell_of: Vec<usize> = points.iter().map(|p| list.flat(list.cell(p))).collect();
        let mut start = vec![0usize; n_cells + 1];
        for &c in &cell_of {
            start[c + 1] += 1;
        }
        for c in 0..n_cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0usize; points.len()];
        for (i, &c) in cell_of.iter().enumerate() {
            items[fill[c]] = i;
            fill[c] += 1;
        }
        list.start = start;
        list.items = items;
        list
    }

    fn coord(&self, k: usize, x: f64) -> usize {
        let t = ((x - self.origin[k]) * self.inv_cell[k]).floor();
        if t <= 0.0 { 0 } else { (t as usize).min(self.dims[k] - 1) }
    }

    fn cell(&self, p: &Vec3) -> [usize; 3] {
        std::array::from_fn(|k| self.coord(k, p[k]))
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[0] * self.dims[1] + c[1]) * self.dims[2] + c[2]
    }

    /// Call `f(j, distance_squared)` for every point `j` with `|x_j - p| <= radius`.
    pub fn for_each_within(&self, p: &Vec3, radius: f64, mut f: impl FnMut(usize, f64)) {
        let r2 = radius * radius;
        let a = self.cell(&(p - Vec3::repeat(radius)));
        let b = self.cell(&(p + Vec3::repeat(radius)));
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    let c = self.flat([i, j, k]);
                    for &q in &self.items[self.start[c]..self.start[c + 1]] {
                        let d2 = (self.points[q] - p).norm_squared();
                        if d2 <= r2 {
                            f(q, d2);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn queries_match_brute_force() {
        let mut rng = StdRng::seed_from_u64(5);
        let pts: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(rng.random_range(0.0..10.0), rng.random_range(0.0..3.0), rng.random_range(-1.0..1.0)))
            .collect();
        let list = CellList::new(&pts, 0.7);
        for radius in [0.3, 0.7, 2.5] {
            for i in (0..pts.len()).step_by(37) {
                let mut got = Vec::new();
                list.for_each_within(&pts[i], radius, |j, _| got.push(j));
                got.sort();
                let want: Vec<usize> = (0..pts.len()).filter(|&j| (pts[j] - pts[i]).norm() <= radius).collect();
                assert_eq!(got, want);
            }
        }
    }

    #[test]
    fn degenerate_sets() {
        let empty: Vec<Vec3> = Vec::new();
        let list = CellList::new(&empty, 1.0);
        list.for_each_within(&Vec3::zeros(), 1.0, |_, _| panic!("empty"));
        let same = vec![Vec3::new(1.0, 1.0, 1.0); 5];
        let list = CellList::new(&same, 0.0);
        let mut n = 0;
        list.for_each_within(&Vec3::new(1.0, 1.0, 1.0), 0.0, |_, _| n += 1);
        assert_eq!(n, 5);
    }
}
