//! Spatial porosity: the porosity of each cell of an NX x NY x NZ cuboid grid over the
//! container (SPEC default 10 x 10 x 14), its mean over cells and the mid-height x-y slice.
//!
//! Each sphere is split among the cells exactly (closed-form orthant table, see
//! [`super::cuboid_grid`]); lenses inside one cell are subtracted exactly, lenses straddling a
//! cell face are apportioned by quadrature, and `lens_error_bound` is the largest, over
//! cells, of (volume of straddling lenses touching the cell) / (cell volume), a rigorous
//! bound on each cell's porosity error (0 when no lens straddles a face). Cell solid volumes
//! sum to the global solid volume of [`super::porosity`] up to rounding, because both use
//! the same sphere pieces and the same lens quadrature points.
//!
//! Mid-height slice: for odd NZ the middle layer; for even NZ mid-height is a cell face, and
//! the slice is the average of the two layers that meet there.

use super::cuboid_grid::CuboidGrid;
use super::porosity::solid_by_cell;
use super::{AnalysisError, Packing};
use serde::{Deserialize, Serialize};

/// Per-cell porosity on a cuboid grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpatialPorosity {
    /// Cells per axis `[nx, ny, nz]`.
    pub dims: [usize; 3],
    /// Porosity of each cell, nested `[nx][ny][nz]`.
    pub porosity: Vec<Vec<Vec<f64>>>,
    /// Solid volume of each cell, nested `[nx][ny][nz]`.
    pub solid: Vec<Vec<Vec<f64>>>,
    /// Mean of the cell porosities (equal cells, so also the global porosity up to the
    /// lens bound).
    pub mean: f64,
    /// Mid-height x-y slice, `[nx][ny]`.
    pub mid_slice: Vec<Vec<f64>>,
    /// Sum of the cell solid volumes.
    pub solid_total: f64,
    /// Largest per-cell porosity error bound from lenses straddling cell faces.
    pub lens_error_bound: f64,
}

/// Porosity of each cell of a `grid = [nx, ny, nz]` grid over the container.
pub fn spatial_porosity(p: &Packing, grid: [usize; 3]) -> Result<SpatialPorosity, AnalysisError> {
    let g = CuboidGrid::new(p.container(), grid)?;
    let cells = solid_by_cell(p, &g);
    if let Some(shape) = p.shape() {
        return Ok(in_domain(&g, &cells, shape));
    }
    let solid = cells.solid();
    let cv = g.cell_volume();
    let phi: Vec<f64> = solid.iter().map(|s| 1.0 - s / cv).collect();
    let [nx, ny, nz] = grid;
    let layers: Vec<usize> = if nz % 2 == 1 { vec![nz / 2] } else { vec![nz / 2 - 1, nz / 2] };
    let mid_slice = (0..nx)
        .map(|i| {
            (0..ny).map(|j| layers.iter().map(|&k| phi[g.flat(i, j, k)]).sum::<f64>() / layers.len() as f64).collect()
        })
        .collect();
    Ok(SpatialPorosity {
        dims: grid,
        mean: phi.iter().sum::<f64>() / phi.len() as f64,
        porosity: g.nested(&phi),
        solid: g.nested(&solid),
        mid_slice,
        solid_total: solid.iter().sum(),
        lens_error_bound: cells.bound.iter().fold(0.0, |m, b| m.max(b / cv)),
    })
}

/// The cells of a container that is not a plain box: each cell's porosity over its part
/// inside the side wall (NaN for a cell wholly outside), the mean weighted by those parts, the
/// bound that of the solid and of the cell's volume (a mesh's), over that volume.
fn in_domain(g: &CuboidGrid, cells: &super::porosity::SolidCells, shape: &crate::container::Shape) -> SpatialPorosity {
    let solid = cells.solid();
    let (volume, volume_bound) = super::domain::cell_volumes(g, shape);
    // A cell with less than this share inside is out (its porosity would be noise).
    let tiny = 1e-9 * g.cell_volume();
    let phi: Vec<f64> =
        solid.iter().zip(&volume).map(|(s, v)| if *v > tiny { 1.0 - s / v } else { f64::NAN }).collect();
    let [nx, ny, nz] = g.dims();
    let layers: Vec<usize> = if nz % 2 == 1 { vec![nz / 2] } else { vec![nz / 2 - 1, nz / 2] };
    let mid_slice = (0..nx)
        .map(|i| {
            (0..ny)
                .map(|j| {
                    let v: Vec<f64> = layers.iter().map(|&k| phi[g.flat(i, j, k)]).filter(|x| !x.is_nan()).collect();
                    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
                })
                .collect()
        })
        .collect();
    let (mut weighted, mut total) = (0.0, 0.0);
    let mut worst: f64 = 0.0;
    for c in 0..phi.len() {
        if !phi[c].is_nan() {
            weighted += phi[c] * volume[c];
            total += volume[c];
            // The porosity 1 - s / v errs by (ds + (1 - phi) dv) / v at most.
            worst = worst.max((cells.bound[c] + (1.0 - phi[c]).abs() * volume_bound[c]) / volume[c]);
        }
    }
    SpatialPorosity {
        dims: g.dims(),
        mean: weighted / total,
        porosity: g.nested(&phi),
        solid: g.nested(&solid),
        mid_slice,
        solid_total: solid.iter().sum(),
        lens_error_bound: worst,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::porosity::porosity;
    use crate::analysis::sphere_box::{cap_volume, sphere_volume};
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};

    fn check_lattice(lattice: Lattice) {
        // 10 x 10 x 14 unit cells on a 10 x 10 x 14 grid: every grid cell is one unit cell,
        // so interior cells must have exactly the lattice porosity; the shift makes the walls
        // cut the outer spheres.
        let (pos, rad, c) = lattice_packing(lattice, 1.0, [10, 10, 14], [0.37, 0.21, 0.13]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let s = spatial_porosity(&p, [10, 10, 14]).unwrap();
        let want = 1.0 - lattice.packing_fraction();
        let mut boundary_differs = false;
        for i in 0..10 {
            for j in 0..10 {
                for k in 0..14 {
                    let interior = i > 0 && i < 9 && j > 0 && j < 9 && k > 0 && k < 13;
                    let e = (s.porosity[i][j][k] - want).abs();
                    if interior {
                        assert!(e < 1e-10, "{lattice:?} cell {i},{j},{k}: {} vs {want}", s.porosity[i][j][k]);
                    } else if e > 1e-3 {
                        boundary_differs = true;
                    }
                }
            }
        }
        assert!(boundary_differs, "walls should cut spheres in the boundary cells");
        let g = porosity(&p);
        assert!((s.solid_total - g.solid_volume).abs() < 1e-10 * g.solid_volume);
        assert!((s.mean - g.porosity).abs() < 1e-12);
    }

    #[test]
    fn fcc_interior_cells() {
        check_lattice(Lattice::FaceCentredCubic);
    }

    #[test]
    fn bcc_interior_cells() {
        check_lattice(Lattice::BodyCentredCubic);
    }

    #[test]
    fn simple_cubic_interior_cells() {
        check_lattice(Lattice::SimpleCubic);
    }

    #[test]
    fn one_sphere_cut_by_faces_and_walls_gives_caps() {
        // Grid planes x = 1 and y = 1 over a 2 x 2 x 1 box; the sphere at x = 1.2 (r = 0.3)
        // is cut by the plane x = 1 only, 0.2 from its centre: the two pieces are caps.
        let c = Aabb::from_size(2.0, 2.0, 1.0);
        let r = 0.3;
        let rr = [r];
        let pos = [Vec3::new(1.2, 0.4, 0.5)];
        let s = spatial_porosity(&Packing::new(&pos, &rr, c).unwrap(), [2, 2, 1]).unwrap();
        let left = cap_volume(r, r - 0.2);
        assert!((s.solid[0][0][0] - left).abs() < 1e-15);
        assert!((s.solid[1][0][0] - (sphere_volume(r) - left)).abs() < 1e-15);
        assert_eq!(s.solid[0][1][0], 0.0);
        // Lower it to z = 0.28: the bottom wall also cuts, 0.28 below the centre. The caps
        // {x < 1} and {z < 0} are disjoint (0.2^2 + 0.28^2 > 0.3^2), so each cell holds the
        // sphere minus the caps it does not own, and the wall cap is lost.
        let pos = [Vec3::new(1.2, 0.4, 0.28)];
        let s = spatial_porosity(&Packing::new(&pos, &rr, c).unwrap(), [2, 2, 1]).unwrap();
        let below = cap_volume(r, r - 0.28);
        assert!((s.solid[0][0][0] - left).abs() < 1e-15);
        assert!((s.solid[1][0][0] - (sphere_volume(r) - left - below)).abs() < 1e-15);
        // And with the caps overlapping (z = 0.1): the pieces are checked against the
        // independent quadrature oracle.
        let x = Vec3::new(1.2, 0.4, 0.1);
        let pos = [x];
        let s = spatial_porosity(&Packing::new(&pos, &rr, c).unwrap(), [2, 2, 1]).unwrap();
        for (i, lo, hi) in [(0, 0.0, 1.0), (1, 1.0, 2.0)] {
            let q = crate::analysis::sphere_box::tests::quadrature_volume(
                &x,
                r,
                &Vec3::new(lo, 0.0, 0.0),
                &Vec3::new(hi, 1.0, 1.0),
            );
            assert!((s.solid[i][0][0] - q).abs() < 1e-14, "{} vs {q}", s.solid[i][0][0]);
        }
    }

    #[test]
    fn overlapping_lens_is_split_and_sums_to_global() {
        let (pos, rad, c) = crate::analysis::porosity::tests::random_dimers(7);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let s = spatial_porosity(&p, [4, 3, 5]).unwrap();
        let g = porosity(&p);
        assert!((s.solid_total - g.solid_volume).abs() < 1e-12 * g.solid_volume);
        assert!(s.lens_error_bound > 0.0);
        // Per-cell seeded Monte-Carlo check, 4 standard errors.
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(77);
        let g3 = CuboidGrid::new(c, [4, 3, 5]).unwrap();
        let (mut hits, mut tot) = (vec![0usize; 60], vec![0usize; 60]);
        for _ in 0..1_000_000 {
            let q = Vec3::new(rng.random_range(0.0..6.0), rng.random_range(0.0..5.0), rng.random_range(0.0..4.0));
            let cell = g3.flat_of(&q);
            tot[cell] += 1;
            if pos.iter().zip(&rad).any(|(x, &r)| (q - x).norm_squared() <= r * r) {
                hits[cell] += 1;
            }
        }
        let flat: Vec<f64> = s.porosity.iter().flatten().flatten().copied().collect();
        for cell in 0..60 {
            let phi = 1.0 - hits[cell] as f64 / tot[cell] as f64;
            let se = (phi * (1.0 - phi) / tot[cell] as f64).sqrt().max(1e-6);
            assert!((flat[cell] - phi).abs() < 4.0 * se, "cell {cell}: {} vs MC {phi} (se {se})", flat[cell]);
        }
    }

    #[test]
    fn bad_grid_is_an_error() {
        let pos = [Vec3::new(0.5, 0.5, 0.5)];
        let p = Packing::new(&pos, &[0.1], Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        assert!(matches!(spatial_porosity(&p, [10, 0, 14]), Err(AnalysisError::TooFew { .. })));
    }
}
