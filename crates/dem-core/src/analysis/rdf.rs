//! Radial distribution function g(r) (SPEC eq 2-3) with r in units of the mean diameter d.
//!
//! Bins of width `dr = r_max / bins` (in d); bin `k` covers `[k dr, (k+1) dr)` and is reported
//! at its centre. Reference particles and neighbours are the particles whose centre is
//! inside the container. Wall correction: each reference particle's shell is the exact
//! sphere-shell ∩ container volume `V_box(x_i, r_{k+1}) - V_box(x_i, r_k)` (closed-form
//! sphere-box primitive), and
//! `g_k = sum_i n_ik / (rho sum_i V_ik)` with `rho = (N - 1) / V_container`,
//! the ratio of sums, so that an ideal gas gives `E[g_k] = 1` at every r, near walls too (the
//! `N - 1` makes that exact: a reference particle is not its own neighbour).
//!
//! In a cylinder or a mesh the shell in the domain has no closed form; there the reference
//! particles are those at least `r_max` from every wall, whose shells lie wholly inside (exact
//! and unbiased, at the price of the particles near the walls as references; they still count
//! as neighbours), and `rho = (N - 1) / V_domain`.
//!
//! Peaks: bins that are the largest within +-`bins / 100` bins (at least 1), are strictly above
//! the previous bin, and exceed `peak_threshold`; and, for the SPEC's windows
//! [0.9, 1.1], [1.6, 1.8], [1.9, 2.1], the highest bin in each window.

use super::grid_search::CellList;
use super::sphere_box::{sphere_box_volume, sphere_volume};
use super::{AnalysisError, Packing, check_positive};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Options of the RDF.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RdfOptions {
    /// Largest r, in mean diameters.
    pub r_max: f64,
    /// Number of bins.
    pub bins: usize,
    /// Local maxima below this are not peaks.
    pub peak_threshold: f64,
}

impl Default for RdfOptions {
    fn default() -> Self {
        Self { r_max: 3.0, bins: 300, peak_threshold: 1.2 }
    }
}

/// A peak of g(r).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RdfPeak {
    /// Position, in mean diameters (bin centre).
    pub r: f64,
    /// g at the peak.
    pub g: f64,
}

/// The RDF and its peaks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RdfResult {
    /// Bin centres, in mean diameters.
    pub r: Vec<f64>,
    /// g(r) per bin.
    pub g: Vec<f64>,
    /// Mean diameter used as the unit (of the particles inside the container).
    pub mean_diameter: f64,
    /// Local maxima above the threshold, by increasing r.
    pub peaks: Vec<RdfPeak>,
    /// Highest bin in each of [0.9, 1.1], [1.6, 1.8], [1.9, 2.1] (None if out of range).
    pub window_peaks: Vec<Option<RdfPeak>>,
}

/// The SPEC's peak windows, in mean diameters.
pub const PEAK_WINDOWS: [(f64, f64); 3] = [(0.9, 1.1), (1.6, 1.8), (1.9, 2.1)];

/// The `arg` of the error of an RDF that has no reference particle (a narrow cylinder or
/// mesh): the report gives it as absent.
pub const NO_REFERENCES: &str = "rdf_max (reference particles)";

/// Wall-corrected g(r) of the packing.
pub fn rdf(p: &Packing, o: &RdfOptions) -> Result<RdfResult, AnalysisError> {
    check_positive("rdf_max", o.r_max)?;
    if o.bins == 0 {
        return Err(AnalysisError::TooFew { arg: "rdf_bins", min: 1, value: 0 });
    }
    if !o.peak_threshold.is_finite() {
        return Err(AnalysisError::NotFinite { arg: "rdf_peak_threshold", index: 0, value: o.peak_threshold });
    }
    let c = p.container();
    let inside: Vec<usize> = (0..p.len()).filter(|&i| p.holds(&p.positions()[i])).collect();
    if inside.len() < 2 {
        return Err(AnalysisError::TooFew { arg: "particles inside the container (rdf)", min: 2, value: inside.len() });
    }
    let pos: Vec<_> = inside.iter().map(|&i| p.positions()[i]).collect();
    let d = 2.0 * inside.iter().map(|&i| p.radii()[i]).sum::<f64>() / inside.len() as f64;
    let (nb, dr) = (o.bins, o.r_max * d / o.bins as f64);
    let rmax = o.r_max * d;
    let list = CellList::new(&pos, rmax);
    // In a cylinder or mesh, only the particles whose shells are wholly inside are references.
    let shaped = p.shape().is_some();
    if shaped && !pos.iter().any(|x| p.wall_distance(x) >= rmax) {
        return Err(AnalysisError::Invalid {
            arg: NO_REFERENCES,
            reason: format!("no particle is {} mean diameters from every wall of this container", o.r_max),
        });
    }
    // Fixed chunks summed in order: deterministic whatever the thread schedule.
    const CHUNK: usize = 1024;
    let parts: Vec<(Vec<u64>, Vec<f64>)> = (0..pos.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut counts = vec![0u64; nb];
            let mut vols = vec![0.0; nb];
            let mut edge = vec![0.0; nb + 1];
            let first = ch * CHUNK;
            for (i, &x) in pos.iter().enumerate().skip(first).take(CHUNK) {
                let wall = p.wall_distance(&x);
                if shaped && wall < rmax {
                    continue;
                }
                list.for_each_within(&x, rmax, |j, d2| {
                    let k = (d2.sqrt() / dr) as usize;
                    if j != i && k < nb {
                        counts[k] += 1;
                    }
                });
                for (k, e) in edge.iter_mut().enumerate() {
                    let r = k as f64 * dr;
                    *e = if r <= wall { sphere_volume(r) } else { sphere_box_volume(&x, r, &c.lo, &c.hi) };
                }
                for k in 0..nb {
                    vols[k] += (edge[k + 1] - edge[k]).max(0.0);
                }
            }
            (counts, vols)
        })
        .collect();
    let mut counts = vec![0u64; nb];
    let mut vols = vec![0.0; nb];
    for (cn, vn) in parts {
        for k in 0..nb {
            counts[k] += cn[k];
            vols[k] += vn[k];
        }
    }
    let rho = (pos.len() - 1) as f64 / p.domain_volume();
    let g: Vec<f64> = (0..nb).map(|k| if vols[k] > 0.0 { counts[k] as f64 / (rho * vols[k]) } else { 0.0 }).collect();
    let r: Vec<f64> = (0..nb).map(|k| (k as f64 + 0.5) * o.r_max / nb as f64).collect();
    let peaks = find_peaks(&r, &g, o.peak_threshold);
    let window_peaks = PEAK_WINDOWS
        .iter()
        .map(|&(a, b)| {
            (0..nb)
                .filter(|&k| r[k] >= a && r[k] <= b)
                .max_by(|&i, &j| g[i].total_cmp(&g[j]).then(j.cmp(&i)))
                .map(|k| RdfPeak { r: r[k], g: g[k] })
        })
        .collect();
    Ok(RdfResult { r, g, mean_diameter: d, peaks, window_peaks })
}

fn find_peaks(r: &[f64], g: &[f64], threshold: f64) -> Vec<RdfPeak> {
    let n = g.len();
    let w = (n / 100).max(1);
    (0..n)
        .filter(|&k| {
            let (a, b) = (k.saturating_sub(w), (k + w).min(n - 1));
            g[k] > threshold && (k == 0 || g[k] > g[k - 1]) && (a..=b).all(|j| g[j] <= g[k])
        })
        .map(|k| RdfPeak { r: r[k], g: g[k] })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn uniform_random_points_give_one() {
        // Ideal gas: 60 000 points at unit density in a box, walls everywhere within reach.
        let mut rng = StdRng::seed_from_u64(2024);
        let n = 60_000;
        let l = (n as f64).cbrt();
        let c = Aabb::from_size(l, l, l);
        let pos: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rng.random_range(0.0..l), rng.random_range(0.0..l), rng.random_range(0.0..l)))
            .collect();
        let rad = vec![0.5; n];
        let p = Packing::new(&pos, &rad, c).unwrap();
        let res = rdf(&p, &RdfOptions::default()).unwrap();
        // Average groups of 20 bins (0.2 d) over r in [1, 3]: about 0.4 % standard error.
        for k0 in (100..300).step_by(20) {
            let m = res.g[k0..k0 + 20].iter().sum::<f64>() / 20.0;
            assert!((m - 1.0).abs() < 0.02, "r ~ {}: g = {m}", res.r[k0]);
        }
        // Small-r bins hold a handful of pairs and fluctuate; beyond r = 1 there is no peak.
        assert!(res.peaks.iter().all(|pk| pk.r < 1.0), "{:?}", res.peaks);
        // The correction matters: the average in-box fraction of the shell at 2.9 d is well
        // below 1, so an uncorrected g would fail the 2 % check there.
        let frac: f64 = pos
            .iter()
            .step_by(50)
            .map(|x| {
                let v = |r: f64| crate::analysis::sphere_box::sphere_box_volume(x, r, &c.lo, &c.hi);
                (v(2.91) - v(2.89)) / (sphere_volume(2.91) - sphere_volume(2.89))
            })
            .sum::<f64>()
            / pos.iter().step_by(50).count() as f64;
        assert!(frac < 0.9, "{frac}");
    }

    #[test]
    fn fcc_peaks() {
        let (pos, rad, c) = lattice_packing(Lattice::FaceCentredCubic, 1.0, [8, 8, 8], [0.25, 0.25, 0.25]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let res = rdf(&p, &RdfOptions::default()).unwrap();
        let dr = 0.01;
        let want = [1.0, 2f64.sqrt(), 3f64.sqrt(), 2.0];
        assert!(res.peaks.len() >= 4);
        for (pk, w) in res.peaks.iter().zip(want) {
            assert!((pk.r - w).abs() <= 1.5 * dr, "peak {} expected {w}", pk.r);
        }
        // First shell: 12 neighbours, so the integral of rho g 4 pi r^2 dr over the first
        // peak is 12 (the wall correction makes this hold for every reference particle).
        let rho = (pos.len() - 1) as f64 / c.volume();
        let first: f64 = (95..106)
            .map(|k| {
                res.g[k] * rho * 4.0 / 3.0
                    * std::f64::consts::PI
                    * (((k + 1) as f64 * dr).powi(3) - (k as f64 * dr).powi(3))
            })
            .sum();
        assert!((first - 12.0).abs() < 0.5, "first shell {first}");
        let w = &res.window_peaks;
        assert!((w[0].unwrap().r - 1.0).abs() <= 1.5 * dr);
        assert!((w[1].unwrap().r - 3f64.sqrt()).abs() <= 1.5 * dr);
        assert!((w[2].unwrap().r - 2.0).abs() <= 1.5 * dr);
    }

    #[test]
    fn bad_options_are_errors() {
        let pos = [Vec3::new(0.5, 0.5, 0.5), Vec3::new(0.2, 0.5, 0.5)];
        let rad = [0.1, 0.1];
        let p = Packing::new(&pos, &rad, Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        assert!(matches!(rdf(&p, &RdfOptions { bins: 0, ..Default::default() }), Err(AnalysisError::TooFew { .. })));
        assert!(matches!(
            rdf(&p, &RdfOptions { r_max: -1.0, ..Default::default() }),
            Err(AnalysisError::NonPositive { .. })
        ));
        let one = Packing::new(&pos[..1], &rad[..1], Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        assert!(matches!(rdf(&one, &RdfOptions::default()), Err(AnalysisError::TooFew { .. })));
    }
}
