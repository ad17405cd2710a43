//! Particle-particle overlap lenses: exact volume, enumeration of overlapping pairs, and the
//! split of a lens among container cells.
//!
//! The lens of spheres `(r1, r2)` at centre distance `d` is
//! `pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d)`, or the whole smaller
//! sphere when one contains the other. Solid volume is `sum(spheres) - sum(lenses)`, which is
//! exact only if no point lies in three spheres: that is assumed (it holds for DEM overlaps,
//! which are small against the radii), not checked.
//!
//! Splitting a lens among cells (or clipping it by the container walls): a lens whose
//! bounding box lies in one cell goes there whole, exactly; a contained sphere is split
//! exactly with the sphere-box primitive. A lens that straddles a cell face or wall is
//! apportioned by a product quadrature of 2 x 256 points (4 Gauss points along the axis of
//! each cap, 4 in area-uniform radius, 16 angles) whose weights sum exactly to the lens
//! volume, each point's weight going to the cell that holds it (points outside the container
//! are dropped). This is not exact: per lens the misallocation is at most its volume, and the
//! callers report the sum of straddling lens volumes per cell as a rigorous error bound.

use super::cuboid_grid::CuboidGrid;
use super::grid_search::CellList;
use crate::math::Vec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Volume of the intersection of two balls of radii `r1`, `r2` with centres `d` apart.
pub fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    let small = r1.min(r2);
    if d <= (r1 - r2).abs() {
        return 4.0 / 3.0 * PI * small * small * small;
    }
    let s = r1 + r2 - d;
    let dr = r1 - r2;
    (PI * s * s * (d * d + 2.0 * d * (r1 + r2) - 3.0 * dr * dr) / (12.0 * d)).max(0.0)
}

/// The overlap region of two spheres, ready to be split among cells.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Overlap {
    /// One sphere inside the other: the overlap is the small sphere.
    Contained {
        /// Centre of the small sphere.
        center: Vec3,
        /// Its radius.
        r: f64,
    },
    /// A proper lens.
    Lens(Lens),
}

/// A proper lens: two caps on either side of the radical plane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lens {
    pub volume: f64,
    c1: Vec3,
    r1: f64,
    c2: Vec3,
    r2: f64,
    /// Unit vector from c1 to c2.
    e: Vec3,
    /// Signed distance from c1 to the radical plane along `e`.
    x1: f64,
    d: f64,
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Overlap {
    /// The overlap of two spheres, or `None` if they do not overlap.
    pub fn between(c1: &Vec3, r1: f64, c2: &Vec3, r2: f64) -> Option<Self> {
        let dv = c2 - c1;
        let d = dv.norm();
        if d >= r1 + r2 {
            return None;
        }
        if d <= (r1 - r2).abs() {
            let (center, r) = if r1 <= r2 { (*c1, r1) } else { (*c2, r2) };
            return Some(Overlap::Contained { center, r });
        }
        let e = dv / d;
        let x1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let x2 = d - x1;
        let a = (r1 * r1 - x1 * x1).max(0.0).sqrt();
        // A cap larger than a hemisphere reaches radially past the rim circle.
        let rho = if x1 < 0.0 {
            r1
        } else if x2 < 0.0 {
            r2
        } else {
            a
        };
        let h = (r1 - x1).max(r2 - x2);
        let rb = (rho * rho + h * h).sqrt();
        let c0 = c1 + e * x1;
        let lo = (c0 - Vec3::repeat(rb)).sup(&(c1 - Vec3::repeat(r1))).sup(&(c2 - Vec3::repeat(r2)));
        let hi = (c0 + Vec3::repeat(rb)).inf(&(c1 + Vec3::repeat(r1))).inf(&(c2 + Vec3::repeat(r2)));
        Some(Overlap::Lens(Lens { volume: lens_volume(r1, r2, d), c1: *c1, r1, c2: *c2, r2, e, x1, d, lo, hi }))
    }

    /// Volume of the overlap.
    #[cfg(test)]
    pub fn volume(&self) -> f64 {
        match self {
            Overlap::Contained { r, .. } => 4.0 / 3.0 * PI * r * r * r,
            Overlap::Lens(l) => l.volume,
        }
    }

    /// [`Overlap::split`] of the part where `keep` holds (inside a side wall): by quadrature,
    /// every touched cell bounded by the overlap's volume.
    pub fn split_where(
        &self,
        grid: &CuboidGrid,
        keep: impl Fn(&Vec3) -> bool,
        mut sub: impl FnMut(usize, f64),
        mut bound: impl FnMut(usize, f64),
    ) {
        match self {
            // One sphere inside another: split whole, its every piece bounded (rare).
            Overlap::Contained { center, r } => grid.split_sphere(center, *r, |c, v| {
                sub(c, v);
                bound(c, v);
            }),
            Overlap::Lens(l) => {
                let Some(range) = grid.cells_touched(&l.lo, &l.hi) else {
                    return;
                };
                for i in range[0].0..=range[0].1 {
                    for j in range[1].0..=range[1].1 {
                        for k in range[2].0..=range[2].1 {
                            bound(grid.flat(i, j, k), l.volume);
                        }
                    }
                }
                let container = grid.container();
                l.quadrature(|p, w| {
                    if container.contains(&p) && keep(&p) {
                        sub(grid.flat_of(&p), w);
                    }
                });
            }
        }
    }

    /// Split among `grid` cells: `sub(cell, volume)` for the apportioned volume and
    /// `bound(cell, volume)` for every cell whose share is approximate (the lens volume is
    /// the most that cell can be off by).
    pub fn split(&self, grid: &CuboidGrid, mut sub: impl FnMut(usize, f64), mut bound: impl FnMut(usize, f64)) {
        match self {
            Overlap::Contained { center, r } => grid.split_sphere(center, *r, sub),
            Overlap::Lens(l) => {
                let Some(range) = grid.cells_touched(&l.lo, &l.hi) else {
                    return;
                };
                let container = grid.container();
                let inside = container.contains(&l.lo) && container.contains(&l.hi);
                if inside && range.iter().all(|&(a, b)| a == b) {
                    sub(grid.flat(range[0].0, range[1].0, range[2].0), l.volume);
                    return;
                }
                for i in range[0].0..=range[0].1 {
                    for j in range[1].0..=range[1].1 {
                        for k in range[2].0..=range[2].1 {
                            bound(grid.flat(i, j, k), l.volume);
                        }
                    }
                }
                l.quadrature(|p, w| {
                    if container.contains(&p) {
                        sub(grid.flat_of(&p), w);
                    }
                });
            }
        }
    }
}

/// 4-point Gauss-Legendre on [0, 1].
const GL4: [(f64, f64); 4] = [
    (0.5 - 0.5 * 0.861_136_311_594_052_6, 0.5 * 0.347_854_845_137_453_9),
    (0.5 - 0.5 * 0.339_981_043_584_856_3, 0.5 * 0.652_145_154_862_546_1),
    (0.5 + 0.5 * 0.339_981_043_584_856_3, 0.5 * 0.652_145_154_862_546_1),
    (0.5 + 0.5 * 0.861_136_311_594_052_6, 0.5 * 0.347_854_845_137_453_9),
];
const N_ANGLE: usize = 16;

impl Lens {
    /// Quadrature points and weights over the lens; weights sum to its volume (the axial rule
    /// integrates the quadratic disc area exactly).
    pub fn quadrature(&self, mut f: impl FnMut(Vec3, f64)) {
        let e = self.e;
        let helper = if e.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
        let e1 = e.cross(&helper).normalize();
        let e2 = e.cross(&e1);
        let caps = [(self.c1, self.r1, e, self.x1), (self.c2, self.r2, -e, self.d - self.x1)];
        for (c, r, n, u0) in caps {
            let h = r - u0;
            for &(tu, wu) in &GL4 {
                let u = u0 + h * tu;
                let rho2 = (r * r - u * u).max(0.0);
                let slice = wu * h * PI * rho2;
                for &(ts, ws) in &GL4 {
                    let rho = (rho2 * ts).sqrt();
                    for m in 0..N_ANGLE {
                        let th = 2.0 * PI * (m as f64 + 0.5) / N_ANGLE as f64;
                        let p = c + n * u + e1 * (rho * th.cos()) + e2 * (rho * th.sin());
                        f(p, slice * ws / N_ANGLE as f64);
                    }
                }
            }
        }
    }
}

/// All pairs `(i, j)`, `i < j`, with `|x_i - x_j| < r_i + r_j`, sorted.
pub(crate) fn overlapping_pairs(positions: &[Vec3], radii: &[f64]) -> Vec<(usize, usize)> {
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let list = CellList::new(positions, 2.0 * rmax);
    (0..positions.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let mut out = Vec::new();
            list.for_each_within(&positions[i], radii[i] + rmax, |j, d2| {
                let s = radii[i] + radii[j];
                if j > i && d2 < s * s {
                    out.push((i, j));
                }
            });
            out.sort_unstable();
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::sphere_box::sphere_volume;
    use crate::math::Aabb;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn lens_formula_matches_caps_and_limits() {
        let mut rng = StdRng::seed_from_u64(1);
        for _ in 0..100 {
            let r1: f64 = rng.random_range(0.2..1.0);
            let r2: f64 = rng.random_range(0.2..1.0);
            let d = rng.random_range((r1 - r2).abs() + 1e-6..r1 + r2);
            // Independent: sum of the two caps cut off by the radical plane.
            let x1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
            let caps = crate::analysis::sphere_box::cap_volume(r1, r1 - x1)
                + crate::analysis::sphere_box::cap_volume(r2, r2 - (d - x1));
            assert!((lens_volume(r1, r2, d) - caps).abs() < 1e-13, "{r1} {r2} {d}");
        }
        assert_eq!(lens_volume(0.5, 0.5, 1.0), 0.0);
        assert!((lens_volume(0.5, 0.2, 0.1) - sphere_volume(0.2)).abs() < 1e-15);
        // Equal spheres, d -> 0: the whole sphere.
        assert!((lens_volume(0.5, 0.5, 1e-9) - sphere_volume(0.5)).abs() < 1e-8);
    }

    #[test]
    fn lens_matches_monte_carlo() {
        let (c1, r1, c2, r2) = (Vec3::zeros(), 1.0, Vec3::new(0.9, 0.3, -0.2), 0.7);
        let v = lens_volume(r1, r2, (c2 - c1).norm());
        let mut rng = StdRng::seed_from_u64(9);
        let n = 400_000;
        let lo = Vec3::new(-0.7, -1.0, -1.0);
        let hi = Vec3::new(1.0, 1.0, 1.0);
        let bv = (hi - lo).product();
        let hits = (0..n)
            .filter(|_| {
                let p =
                    Vec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z));
                (p - c1).norm() <= r1 && (p - c2).norm() <= r2
            })
            .count();
        let p = hits as f64 / n as f64;
        let se = bv * (p * (1.0 - p) / n as f64).sqrt();
        assert!((p * bv - v).abs() < 4.0 * se, "{v} vs {}", p * bv);
    }

    #[test]
    fn quadrature_weights_sum_and_points_lie_in_lens() {
        let (c1, r1, c2, r2) = (Vec3::new(0.1, 0.2, 0.3), 0.5, Vec3::new(0.6, 0.5, 0.1), 0.3);
        let Some(Overlap::Lens(l)) = Overlap::between(&c1, r1, &c2, r2) else { panic!("no lens") };
        let mut sum = 0.0;
        let mut centroid = Vec3::zeros();
        l.quadrature(|p, w| {
            assert!((p - c1).norm() <= r1 + 1e-12 && (p - c2).norm() <= r2 + 1e-12);
            assert!(p.iter().enumerate().all(|(k, &x)| x >= l.lo[k] - 1e-12 && x <= l.hi[k] + 1e-12));
            sum += w;
            centroid += p * w;
        });
        assert!((sum - l.volume).abs() < 1e-14 * l.volume.max(1.0));
        // The centroid of a lens lies on the centre line.
        let c = centroid / sum;
        let e = (c2 - c1).normalize();
        let off = (c - c1) - e * (c - c1).dot(&e);
        assert!(off.norm() < 1e-12);
    }

    #[test]
    fn lens_split_by_plane_is_close_to_half() {
        // Equal spheres, symmetric about x = 1: each half-space gets half the lens.
        let g = CuboidGrid::new(Aabb::from_size(2.0, 2.0, 2.0), [2, 1, 1]).unwrap();
        let o = Overlap::between(&Vec3::new(0.55, 1.0, 1.0), 0.5, &Vec3::new(1.45, 1.0, 1.0), 0.5).unwrap();
        let mut got = [0.0f64; 2];
        let mut bound = [0.0f64; 2];
        o.split(&g, |c, v| got[c] += v, |c, v| bound[c] += v);
        assert!((got[0] - got[1]).abs() < 1e-14 && (got[0] + got[1] - o.volume()).abs() < 1e-15);
        assert_eq!(bound, [o.volume(), o.volume()]);
        // Off-centre planes normal to the axis (the worst case for the product rule, whose
        // axial nodes are then all on one side or the other): the exact share is a cap and
        // the quadrature share must be within the stated bound (the lens volume), and in
        // fact much closer.
        for plane in [1.01, 1.02, 1.035] {
            let g = CuboidGrid::new(Aabb::new(Vec3::zeros(), Vec3::new(2.0 * plane, 2.0, 2.0)), [2, 1, 1]).unwrap();
            let mut got = [0.0f64; 2];
            o.split(&g, |c, v| got[c] += v, |_, _| {});
            let exact_right = crate::analysis::sphere_box::cap_volume(0.5, 1.05 - plane);
            let err = (got[1] - exact_right).abs() / o.volume();
            eprintln!("plane {plane}: relative misallocation {err}");
            assert!(err < 0.1, "{} vs {exact_right}", got[1]);
        }
    }

    #[test]
    fn pairs_match_brute_force() {
        let mut rng = StdRng::seed_from_u64(2);
        let n = 800;
        let pos: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rng.random_range(0.0..8.0), rng.random_range(0.0..8.0), rng.random_range(0.0..8.0)))
            .collect();
        let rad: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..0.6)).collect();
        let got = overlapping_pairs(&pos, &rad);
        let mut want = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if (pos[i] - pos[j]).norm() < rad[i] + rad[j] {
                    want.push((i, j));
                }
            }
        }
        assert_eq!(got, want);
        assert!(!want.is_empty());
        let vol: f64 = got.iter().map(|&(i, j)| lens_volume(rad[i], rad[j], (pos[i] - pos[j]).norm())).sum();
        let vol_bf: f64 = want.iter().map(|&(i, j)| lens_volume(rad[i], rad[j], (pos[i] - pos[j]).norm())).sum();
        assert!((vol - vol_bf).abs() < 1e-12);
    }
}
