//! Global porosity: `1 - (solid volume inside the container) / (container volume)`.
//!
//! Solid volume = sum over spheres of the sphere clipped by the six walls (exact, closed form,
//! any number of walls cutting one sphere, see [`super::sphere_box`]) minus the sum of the
//! pairwise overlap lenses inside the container. Lenses wholly inside are exact; a lens cut by
//! a wall is apportioned by quadrature (see [`super::lens`]) and the total volume of such
//! lenses, divided by the container volume, is returned as a rigorous bound on the porosity
//! error (`lens_error_bound`, 0 when no lens touches a wall). Where three or more spheres
//! meet, what the lenses subtracted twice is added back by [`super::triple`] (to a rigorous
//! bound, added to the same error bound). The per-cell engine here is shared with [`super::spatial_porosity`]; the global
//! value is the same computation on a 1 x 1 x 1 grid.

use super::Packing;
use super::cuboid_grid::CuboidGrid;
use super::lens::{Overlap, overlapping_pairs};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Global porosity and its parts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PorosityResult {
    /// `1 - solid_volume / container_volume`.
    pub porosity: f64,
    /// Solid volume inside the container.
    pub solid_volume: f64,
    /// Container volume.
    pub container_volume: f64,
    /// Sum of sphere volumes clipped by the walls.
    pub sphere_volume: f64,
    /// Sum of overlap lens volumes inside the container.
    pub lens_volume: f64,
    /// Volume where three or more spheres meet that the lenses subtracted twice (added back).
    pub triple_volume: f64,
    /// Number of overlapping pairs.
    pub n_overlaps: usize,
    /// Number of triples of pairwise-overlapping spheres.
    pub n_triples: usize,
    /// Upper bound on the porosity error: lenses cut by walls, and the octree's leaves
    /// where three or more spheres meet (and, in a cylinder or mesh, where the side wall
    /// cuts spheres: [`super::domain`]).
    pub lens_error_bound: f64,
}

/// Per-cell solid volume with its parts (flat, indexed like [`CuboidGrid::flat`]).
pub(crate) struct SolidCells {
    pub sphere: Vec<f64>,
    pub lens: Vec<f64>,
    /// Where three or more spheres meet: what the lenses took twice (see [`super::triple`]).
    pub triple: Vec<f64>,
    pub bound: Vec<f64>,
    pub n_overlaps: usize,
    pub n_triples: usize,
}

impl SolidCells {
    pub fn solid(&self) -> Vec<f64> {
        self.sphere.iter().zip(&self.lens).zip(&self.triple).map(|((s, l), t)| s - l + t).collect()
    }
}

/// Parallel accumulation into `n_cells` bins with a fixed chunking and an in-order final sum,
/// so the result does not depend on thread scheduling.
pub(crate) fn accumulate<F>(n_items: usize, n_cells: usize, f: F) -> Vec<f64>
where
    F: Fn(usize, &mut Vec<f64>) + Sync,
{
    const CHUNK: usize = 2048;
    let parts: Vec<Vec<f64>> = (0..n_items.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut acc = vec![0.0; n_cells];
            for i in c * CHUNK..((c + 1) * CHUNK).min(n_items) {
                f(i, &mut acc);
            }
            acc
        })
        .collect();
    let mut out = vec![0.0; n_cells];
    for p in parts {
        for (o, v) in out.iter_mut().zip(p) {
            *o += v;
        }
    }
    out
}

pub(crate) fn solid_by_cell(p: &Packing, grid: &CuboidGrid) -> SolidCells {
    if let Some(shape) = p.shape() {
        return super::domain::solid_by_cell(p, grid, shape);
    }
    let (pos, rad) = (p.positions(), p.radii());
    let n_cells = grid.len();
    let sphere = accumulate(pos.len(), n_cells, |i, acc| grid.split_sphere(&pos[i], rad[i], |c, v| acc[c] += v));
    let pairs = overlapping_pairs(pos, rad);
    let overlap = |k: usize| {
        let (i, j) = pairs[k];
        Overlap::between(&pos[i], rad[i], &pos[j], rad[j])
    };
    let lens = accumulate(pairs.len(), n_cells, |k, acc| {
        if let Some(o) = overlap(k) {
            o.split(grid, |c, v| acc[c] += v, |_, _| {});
        }
    });
    let bound = accumulate(pairs.len(), n_cells, |k, acc| {
        if let Some(o) = overlap(k) {
            o.split(grid, |_, _| {}, |c, v| acc[c] += v);
        }
    });
    let triple = super::triple::triple_correction(p, grid, &pairs);
    let bound = bound.iter().zip(&triple.bound).map(|(a, b)| a + b).collect();
    SolidCells { sphere, lens, triple: triple.volume, bound, n_overlaps: pairs.len(), n_triples: triple.triples }
}

/// Exact global porosity of the packing (see the module docs for the one approximation).
pub fn porosity(p: &Packing) -> PorosityResult {
    let grid = CuboidGrid::new(p.container(), [1, 1, 1]).expect("1x1x1 grid is valid");
    let cells = solid_by_cell(p, &grid);
    let container_volume = p.domain_volume();
    let solid_volume = cells.solid()[0];
    PorosityResult {
        porosity: 1.0 - solid_volume / container_volume,
        solid_volume,
        container_volume,
        sphere_volume: cells.sphere[0],
        lens_volume: cells.lens[0],
        triple_volume: cells.triple[0],
        n_overlaps: cells.n_overlaps,
        n_triples: cells.n_triples,
        lens_error_bound: cells.bound[0] / container_volume,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analysis::sphere_box::sphere_volume;
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn simple_cubic_filling_the_box_exactly() {
        // Offset 1/2: spheres touch the walls and each other, nothing is cut.
        let (pos, rad, c) = lattice_packing(Lattice::SimpleCubic, 1.0, [5, 4, 3], [0.5, 0.5, 0.5]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let r = porosity(&p);
        assert!((r.porosity - (1.0 - std::f64::consts::PI / 6.0)).abs() < 1e-12, "{}", r.porosity);
        assert!(r.lens_volume.abs() < 1e-12);
    }

    #[test]
    fn sphere_cut_by_three_walls() {
        // One sphere in a corner: exactly one eighth is inside.
        let pos = [Vec3::zeros()];
        let c = Aabb::from_size(2.0, 2.0, 2.0);
        let r = porosity(&Packing::new(&pos, &[0.7], c).unwrap());
        assert!((r.solid_volume - sphere_volume(0.7) / 8.0).abs() < 1e-14);
    }

    #[test]
    fn two_overlapping_spheres_subtract_the_lens() {
        let pos = [Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.6, 1.1, 0.9)];
        let rad = [0.4, 0.3];
        let c = Aabb::from_size(3.0, 3.0, 3.0);
        let r = porosity(&Packing::new(&pos, &rad, c).unwrap());
        let d = (pos[1] - pos[0]).norm();
        let want = sphere_volume(0.4) + sphere_volume(0.3) - crate::analysis::lens_volume(0.4, 0.3, d);
        assert!((r.solid_volume - want).abs() < 1e-14);
        assert_eq!(r.n_overlaps, 1);
        assert_eq!(r.lens_error_bound, 0.0);
    }

    /// Random dimers of overlapping spheres, dimers kept apart so that no point is in three
    /// spheres, some cut by walls (and some of their lenses too), one sphere inside another.
    pub(crate) fn random_dimers(seed: u64) -> (Vec<Vec3>, Vec<f64>, Aabb) {
        let mut rng = StdRng::seed_from_u64(seed);
        let c = Aabb::from_size(6.0, 5.0, 4.0);
        let mut pos = Vec::new();
        let mut rad = Vec::new();
        let mut hulls: Vec<(Vec3, f64)> = Vec::new();
        let mut tries = 0;
        while hulls.len() < 30 && tries < 100_000 {
            tries += 1;
            let m = Vec3::new(rng.random_range(-0.3..6.3), rng.random_range(-0.3..5.3), rng.random_range(-0.3..4.3));
            let r1: f64 = rng.random_range(0.25..0.6);
            let r2: f64 = if hulls.is_empty() { 0.1 } else { rng.random_range(0.25..0.6) };
            let d = if hulls.is_empty() { 0.2 } else { rng.random_range(0.5..0.95) * (r1 + r2) };
            let u = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if u.norm() < 0.1 {
                continue;
            }
            let u = u.normalize();
            let hull = d / 2.0 + r1.max(r2);
            if hulls.iter().any(|(q, h)| (q - m).norm() < h + hull) {
                continue;
            }
            hulls.push((m, hull));
            pos.push(m - u * (d / 2.0));
            pos.push(m + u * (d / 2.0));
            rad.push(r1);
            rad.push(r2);
        }
        (pos, rad, c)
    }

    #[test]
    fn random_overlaps_match_monte_carlo() {
        let (pos, rad, c) = random_dimers(42);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let r = porosity(&p);
        assert!(r.n_overlaps >= 25);
        assert!(r.lens_error_bound > 0.0, "some lens must be cut by a wall");
        let mut rng = StdRng::seed_from_u64(4242);
        let m = 1_000_000;
        let mut hits = 0usize;
        for _ in 0..m {
            let q = Vec3::new(rng.random_range(0.0..6.0), rng.random_range(0.0..5.0), rng.random_range(0.0..4.0));
            if pos.iter().zip(&rad).any(|(x, &s)| (q - x).norm_squared() <= s * s) {
                hits += 1;
            }
        }
        let phi = 1.0 - hits as f64 / m as f64;
        let se = (phi * (1.0 - phi) / m as f64).sqrt();
        assert!(
            // The wall-cut lenses are apportioned far better than their (loose) bound, so
            // the plain 4-standard-error criterion is used.
            (r.porosity - phi).abs() < 4.0 * se,
            "exact {} vs MC {phi} (se {se}, bound {})",
            r.porosity,
            r.lens_error_bound
        );
        eprintln!(
            "porosity {} MC {phi} se {se} lens bound {} overlaps {}",
            r.porosity, r.lens_error_bound, r.n_overlaps
        );
        // Ignoring the lenses would be detectably wrong: the test can fail.
        let no_lens = 1.0 - r.sphere_volume / r.container_volume;
        assert!((no_lens - phi).abs() > 4.0 * se);
    }

    /// Polydisperse spheres placed at random with no care for overlap: overlaps beyond the
    /// smaller radius, spheres inside others, regions held by three to six spheres (the
    /// issue's soft beds and agglomerates). Clear of the walls, so that the bound is the
    /// triple regions' own (wall-cut lenses have theirs, tested above).
    fn heavy_overlaps(seed: u64, n: usize) -> (Vec<Vec3>, Vec<f64>, Aabb) {
        let mut rng = StdRng::seed_from_u64(seed);
        let c = Aabb::from_size(3.0, 3.0, 3.0);
        let pos = (0..n)
            .map(|_| {
                Vec3::new(rng.random_range(0.45..2.55), rng.random_range(0.45..2.55), rng.random_range(0.45..2.55))
            })
            .collect();
        let rad = (0..n).map(|_| rng.random_range(0.12..0.42)).collect();
        (pos, rad, c)
    }

    /// Monte-Carlo solid fraction of the box `b` (the packing's spheres), and its standard error.
    fn monte_carlo(pos: &[Vec3], rad: &[f64], b: &Aabb, m: usize, seed: u64) -> (f64, f64) {
        let mut rng = StdRng::seed_from_u64(seed);
        let hits = (0..m)
            .filter(|_| {
                let q = Vec3::new(
                    rng.random_range(b.lo.x..b.hi.x),
                    rng.random_range(b.lo.y..b.hi.y),
                    rng.random_range(b.lo.z..b.hi.z),
                );
                pos.iter().zip(rad).any(|(x, &s)| (q - x).norm_squared() <= s * s)
            })
            .count();
        let f = hits as f64 / m as f64;
        (f, (f * (1.0 - f) / m as f64).sqrt())
    }

    #[test]
    fn heavy_overlaps_of_three_and_more_spheres_match_monte_carlo_globally_and_per_cell() {
        for seed in [1] {
            let (pos, rad, c) = heavy_overlaps(seed, 120);
            let p = Packing::new(&pos, &rad, c).unwrap();
            let r = porosity(&p);
            assert!(r.n_triples > 50, "the set must have many triples ({})", r.n_triples);
            let (solid, se) = monte_carlo(&pos, &rad, &c, 2_000_000, 77 + seed);
            let phi = 1.0 - solid;
            eprintln!(
                "seed {seed}: porosity {} MC {phi} se {se} bound {} triples {} triple volume {}",
                r.porosity, r.lens_error_bound, r.n_triples, r.triple_volume
            );
            // Rigorous, and far below the pairwise error (0.08 here): a useful bound.
            assert!(r.lens_error_bound < 3e-3, "the bound must be useful: {}", r.lens_error_bound);
            assert!(
                (r.porosity - phi).abs() < 4.0 * se + r.lens_error_bound,
                "exact {} vs MC {phi} (se {se}, bound {})",
                r.porosity,
                r.lens_error_bound
            );
            // Pairwise lenses alone are detectably wrong here: the test can fail.
            let pairwise = 1.0 - (r.sphere_volume - r.lens_volume) / r.container_volume;
            assert!((pairwise - phi).abs() > 20.0 * se, "pairwise {pairwise} vs MC {phi}");
            // Per cell (2 x 2 x 2), each against its own Monte-Carlo estimate.
            let cells = crate::analysis::spatial_porosity(&p, [2, 2, 2]).unwrap();
            let g = CuboidGrid::new(c, [2, 2, 2]).unwrap();
            for (i, j, k) in (0..8).map(|f| (f / 4, f / 2 % 2, f % 2)) {
                let lo = Vec3::new(g.plane(0, i), g.plane(1, j), g.plane(2, k));
                let hi = Vec3::new(g.plane(0, i + 1), g.plane(1, j + 1), g.plane(2, k + 1));
                let (s, se) = monte_carlo(&pos, &rad, &Aabb::new(lo, hi), 400_000, 1000 + (i * 4 + j * 2 + k) as u64);
                let got = cells.porosity[i][j][k];
                assert!(
                    (got - (1.0 - s)).abs() < 4.0 * se + cells.lens_error_bound,
                    "cell {i},{j},{k}: {got} vs MC {} (se {se}, bound {})",
                    1.0 - s,
                    cells.lens_error_bound
                );
            }
        }
    }
}
