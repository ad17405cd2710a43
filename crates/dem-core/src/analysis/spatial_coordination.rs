//! Spatial coordination number: mean CN of the particles in each x-y cell of an NX x NY grid
//! over the container, for the particles in a z-band around mid-height and for whole columns.
//!
//! Uses the per-particle counts of [`super::coordination`] (neighbours counted wherever they
//! are) and every particle whose centre is inside the container (the wall exclusion of the
//! global statistics is deliberately not applied: the maps are meant to show the wall
//! effect). A particle is in the mid band when `|z - z_mid| <= band / 2`. Cells with no
//! particle are `None`.

use super::coordination::CoordinationResult;
use super::{AnalysisError, Packing, check_positive};
use serde::{Deserialize, Serialize};

/// Mean CN maps over the x-y grid, nested `[nx][ny]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpatialCoordination {
    /// `[nx, ny]`.
    pub dims: [usize; 2],
    /// Thickness of the mid-height band.
    pub band: f64,
    /// Mean CN of the particles in the mid band, per x-y cell.
    pub mid: Vec<Vec<Option<f64>>>,
    /// Mean CN of all particles in the column, per x-y cell.
    pub column: Vec<Vec<Option<f64>>>,
    /// Number of particles behind each `mid` entry.
    pub mid_counts: Vec<Vec<usize>>,
    /// Number of particles behind each `column` entry.
    pub column_counts: Vec<Vec<usize>>,
}

/// CN maps from the per-particle counts `cn` of the same packing.
pub fn spatial_coordination(
    p: &Packing,
    cn: &CoordinationResult,
    dims: [usize; 2],
    band: f64,
) -> Result<SpatialCoordination, AnalysisError> {
    if cn.per_particle.len() != p.len() {
        return Err(AnalysisError::LengthMismatch {
            a: "cn.per_particle",
            len_a: cn.per_particle.len(),
            b: "positions",
            len_b: p.len(),
        });
    }
    check_positive("mid_band", band)?;
    let grid = super::cuboid_grid::CuboidGrid::new(p.container(), [dims[0], dims[1], 1])?;
    let c = p.container();
    let z_mid = 0.5 * (c.lo.z + c.hi.z);
    let [nx, ny] = dims;
    let mut sum = [vec![0usize; nx * ny], vec![0usize; nx * ny]];
    let mut cnt = [vec![0usize; nx * ny], vec![0usize; nx * ny]];
    for (x, &n) in p.positions().iter().zip(&cn.per_particle) {
        if !c.contains(x) {
            continue;
        }
        let cell = grid.cell_of(0, x.x) * ny + grid.cell_of(1, x.y);
        sum[1][cell] += n;
        cnt[1][cell] += 1;
        if (x.z - z_mid).abs() <= 0.5 * band {
            sum[0][cell] += n;
            cnt[0][cell] += 1;
        }
    }
    let map = |w: usize| -> Vec<Vec<Option<f64>>> {
        (0..nx)
            .map(|i| {
                (0..ny)
                    .map(|j| {
                        let k = i * ny + j;
                        (cnt[w][k] > 0).then(|| sum[w][k] as f64 / cnt[w][k] as f64)
                    })
                    .collect()
            })
            .collect()
    };
    let counts = |w: usize| -> Vec<Vec<usize>> { (0..nx).map(|i| cnt[w][i * ny..(i + 1) * ny].to_vec()).collect() };
    Ok(SpatialCoordination { dims, band, mid: map(0), column: map(1), mid_counts: counts(0), column_counts: counts(1) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::coordination::{CoordinationOptions, coordination};
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};

    #[test]
    fn simple_cubic_maps() {
        // 10 x 10 x 14 simple cubic: interior columns average over 12 interior layers (6)
        // and 2 wall layers (5); at mid-height interior cells are exactly 6, edge cells 5,
        // corner cells 4.
        let (pos, rad, c) = lattice_packing(Lattice::SimpleCubic, 1.0, [10, 10, 14], [0.5, 0.5, 0.5]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let cn = coordination(&p, &CoordinationOptions::default()).unwrap();
        let s = spatial_coordination(&p, &cn, [10, 10], 14.0 / 14.0).unwrap();
        for i in 0..10 {
            for j in 0..10 {
                let walls = usize::from(i == 0 || i == 9) + usize::from(j == 0 || j == 9);
                // The band |z - 7| <= 0.5 holds the layers at 6.5 and 7.5.
                assert_eq!(s.mid_counts[i][j], 2);
                assert_eq!(s.mid[i][j], Some(6.0 - walls as f64));
                let col = ((6 - walls) * 12 + (5 - walls) * 2) as f64 / 14.0;
                assert!((s.column[i][j].unwrap() - col).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn empty_cells_and_errors() {
        let pos = [Vec3::new(0.1, 0.1, 0.5)];
        let rad = [0.05];
        let p = Packing::new(&pos, &rad, Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        let cn = coordination(&p, &CoordinationOptions::default()).unwrap();
        let s = spatial_coordination(&p, &cn, [2, 2], 0.1).unwrap();
        assert_eq!(s.mid[0][0], Some(0.0));
        assert_eq!(s.mid[1][1], None);
        assert!(matches!(spatial_coordination(&p, &cn, [0, 2], 0.1), Err(AnalysisError::TooFew { .. })));
        assert!(matches!(spatial_coordination(&p, &cn, [2, 2], 0.0), Err(AnalysisError::NonPositive { .. })));
    }
}
