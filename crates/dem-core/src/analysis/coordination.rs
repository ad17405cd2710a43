//! Coordination number: pair `(i, j)` is a contact when `|x_i - x_j| <= f (r_i + r_j)`, with a
//! settable cutoff factor `f` (SPEC default 1.01; 1.0 and 1.005 are also in use).
//!
//! Per-particle counts come from a cell list (O(N), parallel over particles); the statistics
//! (mean, population standard deviation, histogram) are over the particles whose centre is
//! farther than `wall_exclusion` from every wall (all particles when it is 0), while their
//! neighbours are counted wherever they are. Particle-wall contacts (centre-to-wall distance
//! `<= f r`, a particle in a corner touching up to three walls) are counted separately over all
//! particles and are not part of the per-particle coordination number.
//! [`coordination_brute_force`] is the O(N^2) oracle the fast path is tested against.

use super::grid_search::CellList;
use super::{AnalysisError, Packing, check_positive};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Options of the coordination-number analysis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoordinationOptions {
    /// Contact when centre distance `<= cutoff_factor * (r_i + r_j)`.
    pub cutoff_factor: f64,
    /// Only particles whose centre is farther than this from every wall enter the statistics
    /// (0: all particles).
    pub wall_exclusion: f64,
}

impl Default for CoordinationOptions {
    fn default() -> Self {
        Self { cutoff_factor: 1.01, wall_exclusion: 0.0 }
    }
}

/// Coordination numbers and their statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoordinationResult {
    /// Particle-particle contacts of every particle (whether included or not).
    pub per_particle: Vec<usize>,
    /// Whether each particle passes the wall exclusion.
    pub included: Vec<bool>,
    /// Number of included particles.
    pub n_included: usize,
    /// Mean coordination number of the included particles.
    pub mean: f64,
    /// Population standard deviation over the included particles.
    pub std: f64,
    /// `histogram[c]` = number of included particles with `c` contacts.
    pub histogram: Vec<usize>,
    /// Total particle-wall contacts over all particles.
    pub wall_contacts: usize,
}

fn validate(p: &Packing, o: &CoordinationOptions) -> Result<(), AnalysisError> {
    check_positive("cn_cutoff", o.cutoff_factor)?;
    if !o.wall_exclusion.is_finite() {
        return Err(AnalysisError::NotFinite { arg: "wall_exclusion", index: 0, value: o.wall_exclusion });
    }
    if o.wall_exclusion < 0.0 {
        return Err(AnalysisError::Negative { arg: "wall_exclusion", value: o.wall_exclusion });
    }
    let _ = p;
    Ok(())
}

fn finish(p: &Packing, o: &CoordinationOptions, per_particle: Vec<usize>) -> Result<CoordinationResult, AnalysisError> {
    let c = p.container();
    let included: Vec<bool> =
        p.positions().iter().map(|x| o.wall_exclusion == 0.0 || p.wall_distance(x) > o.wall_exclusion).collect();
    let wall_contacts = p
        .positions()
        .iter()
        .zip(p.radii())
        .map(|(x, &r)| {
            (0..3)
                .map(|k| {
                    usize::from(x[k] - c.lo[k] <= o.cutoff_factor * r)
                        + usize::from(c.hi[k] - x[k] <= o.cutoff_factor * r)
                })
                .sum::<usize>()
        })
        .sum();
    let counts: Vec<usize> = per_particle.iter().zip(&included).filter(|(_, inc)| **inc).map(|(n, _)| *n).collect();
    if counts.is_empty() {
        return Err(AnalysisError::TooFew { arg: "particles beyond wall_exclusion", min: 1, value: 0 });
    }
    let n = counts.len() as f64;
    let mean = counts.iter().sum::<usize>() as f64 / n;
    let std = (counts.iter().map(|&c| (c as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mut histogram = vec![0usize; counts.iter().copied().max().unwrap_or(0) + 1];
    for &c in &counts {
        histogram[c] += 1;
    }
    Ok(CoordinationResult { per_particle, included, n_included: counts.len(), mean, std, histogram, wall_contacts })
}

/// Coordination numbers via a cell list.
pub fn coordination(p: &Packing, o: &CoordinationOptions) -> Result<CoordinationResult, AnalysisError> {
    validate(p, o)?;
    let (pos, rad) = (p.positions(), p.radii());
    let f = o.cutoff_factor;
    let rmax = p.max_radius();
    let list = CellList::new(pos, 2.0 * f * rmax);
    let per_particle = (0..pos.len())
        .into_par_iter()
        .map(|i| {
            let mut n = 0;
            list.for_each_within(&pos[i], f * (rad[i] + rmax), |j, d2| {
                let s = f * (rad[i] + rad[j]);
                if j != i && d2 <= s * s {
                    n += 1;
                }
            });
            n
        })
        .collect();
    finish(p, o, per_particle)
}

/// Coordination numbers by checking every pair: the O(N^2) test oracle.
pub fn coordination_brute_force(p: &Packing, o: &CoordinationOptions) -> Result<CoordinationResult, AnalysisError> {
    validate(p, o)?;
    let (pos, rad) = (p.positions(), p.radii());
    let mut per_particle = vec![0usize; pos.len()];
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let s = o.cutoff_factor * (rad[i] + rad[j]);
            if (pos[i] - pos[j]).norm_squared() <= s * s {
                per_particle[i] += 1;
                per_particle[j] += 1;
            }
        }
    }
    finish(p, o, per_particle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn check_lattice(lattice: Lattice) {
        let (pos, rad, c) = lattice_packing(lattice, 1.0, [6, 6, 7], [0.37, 0.21, 0.13]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        // Excluding one lattice constant from the walls leaves only particles with complete
        // shells of neighbours.
        let o = CoordinationOptions { cutoff_factor: 1.01, wall_exclusion: lattice.constant(1.0) };
        let r = coordination(&p, &o).unwrap();
        let z = lattice.coordination();
        assert!(r.n_included > 50);
        assert_eq!(r.mean, z as f64, "{lattice:?}");
        assert_eq!(r.std, 0.0);
        assert_eq!(r.histogram[z], r.n_included);
        // Without the exclusion the wall particles pull the mean down.
        let all = coordination(&p, &CoordinationOptions::default()).unwrap();
        assert!(all.mean < z as f64 && all.n_included == pos.len());
        assert_eq!(all, coordination_brute_force(&p, &CoordinationOptions::default()).unwrap());
    }

    #[test]
    fn fcc_is_12() {
        check_lattice(Lattice::FaceCentredCubic);
    }

    #[test]
    fn bcc_is_8() {
        check_lattice(Lattice::BodyCentredCubic);
    }

    #[test]
    fn simple_cubic_is_6() {
        check_lattice(Lattice::SimpleCubic);
    }

    #[test]
    fn random_polydisperse_matches_brute_force() {
        let mut rng = StdRng::seed_from_u64(17);
        let n = 3000;
        let c = Aabb::from_size(12.0, 10.0, 9.0);
        let pos: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rng.random_range(0.0..12.0), rng.random_range(0.0..10.0), rng.random_range(0.0..9.0)))
            .collect();
        let rad: Vec<f64> = (0..n).map(|_| rng.random_range(0.15..0.6)).collect();
        let p = Packing::new(&pos, &rad, c).unwrap();
        for (f, w) in [(1.0, 0.0), (1.01, 0.0), (1.005, 1.5)] {
            let o = CoordinationOptions { cutoff_factor: f, wall_exclusion: w };
            let fast = coordination(&p, &o).unwrap();
            let slow = coordination_brute_force(&p, &o).unwrap();
            assert_eq!(fast, slow);
            assert!(fast.mean > 0.5, "dense enough to be a meaningful check");
        }
    }

    #[test]
    fn wall_contacts_and_cutoff() {
        let c = Aabb::from_size(2.0, 2.0, 2.0);
        // In a corner (3 walls), on a face (1), and a pair at 1.005 (r1 + r2).
        let pos = [Vec3::new(0.3, 0.3, 0.3), Vec3::new(1.0, 1.5, 1.0), Vec3::new(1.0, 1.5 - 1.005 * 0.75, 1.0)];
        let rad = [0.3, 0.5, 0.25];
        let p = Packing::new(&pos, &rad, c).unwrap();
        let r = coordination(&p, &CoordinationOptions::default()).unwrap();
        assert_eq!(r.wall_contacts, 4);
        assert_eq!(r.per_particle, vec![0, 1, 1]);
        let strict = coordination(&p, &CoordinationOptions { cutoff_factor: 1.0, wall_exclusion: 0.0 }).unwrap();
        assert_eq!(strict.per_particle, vec![0, 0, 0]);
        assert_eq!(r.histogram, vec![1, 2]);
        assert!((r.std - (2.0f64 / 9.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn bad_options_are_errors() {
        let pos = [Vec3::new(0.5, 0.5, 0.5)];
        let rad = [0.1];
        let p = Packing::new(&pos, &rad, Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        let bad = |f, w| coordination(&p, &CoordinationOptions { cutoff_factor: f, wall_exclusion: w });
        assert!(matches!(bad(0.0, 0.0), Err(AnalysisError::NonPositive { arg: "cn_cutoff", .. })));
        assert!(matches!(bad(f64::NAN, 0.0), Err(AnalysisError::NotFinite { arg: "cn_cutoff", .. })));
        assert!(matches!(bad(1.0, -1.0), Err(AnalysisError::Negative { .. })));
        assert!(matches!(bad(1.0, 0.6), Err(AnalysisError::TooFew { .. })));
    }
}
