//! The fingerprint of a packing: the scalars by which two packings are called the same
//! (compared by [`super::verdict`]).
//!
//! - coordination number, mean and standard deviation (cutoff 1.01 (r_i + r_j));
//! - global porosity;
//! - solid fraction against distance from the nearest wall, in shells of 0-0.5, 0.5-1,
//!   1-1.5, 1.5-2, 2-3 d and beyond 3 d (the layering at the walls, [`super::wall_profile`]);
//!   in a box narrower than 12 d, the shells up to a quarter of its smallest width;
//! - the distribution of the 10 x 10 x 14 cell porosities: standard deviation, 10th, 50th
//!   and 90th percentiles;
//! - the RDF's first three peaks (highest bin near 1, sqrt 3 and 2 d): positions and heights;
//! - the share of rattlers ([`super::rest`]).
//!
//! Each scalar carries its resolution: the step below which the measure cannot tell two
//! values apart (an RDF bin for peak positions, one particle for the share of rattlers and
//! one particle's volume in the box for the porosity, 0 for the continuous measures). Whether the bed is at rest (unbalanced-force ratio, largest
//! speed) is carried beside the metrics: it is a condition on a packing, not a property two
//! packings share.

use super::coordination::{CoordinationOptions, coordination};
use super::porosity::porosity;
use super::rdf::{RdfOptions, rdf};
use super::rest::{RestOptions, RestState, rest_state};
use super::spatial_porosity::spatial_porosity;
use super::sphere_box::sphere_volume;
use super::wall_profile::{WallProfile, wall_profile};
use super::{AnalysisError, Packing};
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// One scalar of a fingerprint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// Stable key (JSON, scripts).
    pub key: String,
    /// What it is, for people.
    pub label: String,
    /// Its value.
    pub value: f64,
    /// The smallest difference the measure resolves.
    pub resolution: f64,
}

/// A packing's fingerprint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// The scalars, always in the same order.
    pub metrics: Vec<Metric>,
    /// Rattlers, unbalanced forces, largest speed.
    pub rest: RestState,
    /// Solid fraction against wall distance in shells of 0.05 d up to 3 d, or a quarter of
    /// the box's smallest width (for plots).
    pub wall_profile_fine: WallProfile,
    /// Mean particle diameter, m (the unit of the distances above).
    pub mean_diameter: f64,
}

impl Fingerprint {
    /// The metric of key `key`.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.metric(key).map(|m| m.value)
    }

    /// The metric of key `key`, with its resolution.
    pub fn metric(&self, key: &str) -> Option<&Metric> {
        self.metrics.iter().find(|m| m.key == key)
    }
}

/// What a fingerprint is computed from besides the packing.
#[derive(Clone, Copy, Debug)]
pub struct FingerprintInputs<'a> {
    /// Net force on each particle (contacts plus body forces), N, if known.
    pub net_force: Option<&'a [Vec3]>,
    /// Velocities, m/s, if known.
    pub velocities: Option<&'a [Vec3]>,
    /// Material and rattler rule.
    pub rest: RestOptions,
}

/// Edges of the coarse wall shells, in mean diameters.
pub const WALL_SHELLS: [f64; 6] = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0];
/// The cell grid of the porosity distribution (the paper's).
pub const CELL_GRID: [usize; 3] = [10, 10, 14];
/// Percentiles of the cell porosities in the fingerprint.
pub const CELL_PERCENTILES: [f64; 3] = [0.1, 0.5, 0.9];

/// Linear-interpolated quantile `q` of the sorted `v`.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (k, f) = (x.floor() as usize, x.fract());
    if k + 1 < sorted.len() { sorted[k] * (1.0 - f) + sorted[k + 1] * f } else { sorted[k] }
}

/// The fingerprint of `p`.
pub fn fingerprint(p: &Packing, inputs: &FingerprintInputs) -> Result<Fingerprint, AnalysisError> {
    if p.is_empty() {
        return Err(AnalysisError::TooFew { arg: "particles", min: 1, value: 0 });
    }
    let d = 2.0 * p.radii().iter().sum::<f64>() / p.len() as f64;
    let mut metrics = Vec::new();
    let mut put = |key: &str, label: String, value: f64, resolution: f64| {
        metrics.push(Metric { key: key.into(), label, value, resolution });
    };
    let cn = coordination(p, &CoordinationOptions::default())?;
    put("cn_mean", "coordination number, mean (cutoff 1.01)".into(), cn.mean, 0.0);
    put("cn_std", "coordination number, standard deviation".into(), cn.std, 0.0);
    // Two packings of the same particles in the same box differ in porosity only through
    // their overlaps unless by a particle's share of the box: that is its resolution.
    let c = p.container();
    let one_particle = p.radii().iter().map(|&r| sphere_volume(r)).sum::<f64>() / p.len() as f64 / c.volume();
    put("porosity", "porosity, global".into(), porosity(p).porosity, one_particle);
    // Shells up to where the interior left is still half the box's smallest width wide.
    let width = (0..3).map(|k| c.size()[k]).fold(f64::INFINITY, f64::min);
    let fits = |e: f64| 4.0 * e * d <= width;
    let coarse: Vec<f64> = WALL_SHELLS.iter().copied().filter(|&e| fits(e)).collect();
    let edges: Vec<f64> = coarse.iter().map(|e| e * d).collect();
    let shells = wall_profile(p, &edges)?;
    for (k, phi) in shells.solid_fraction.iter().enumerate() {
        let (key, label) = match coarse.get(k + 1) {
            Some(b) => {
                (format!("wall_{}_{}", coarse[k], b), format!("solid fraction {}-{} d from a wall", coarse[k], b))
            }
            None => ("wall_beyond".to_string(), format!("solid fraction beyond {} d from the walls", coarse[k])),
        };
        put(&key, label, *phi, 0.0);
    }
    let cells = spatial_porosity(p, CELL_GRID)?;
    let mut phis: Vec<f64> = cells.porosity.iter().flatten().flatten().copied().collect();
    phis.sort_by(f64::total_cmp);
    let mean = phis.iter().sum::<f64>() / phis.len() as f64;
    let std = (phis.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / phis.len() as f64).sqrt();
    put("cells_std", "cell porosity, standard deviation (10 x 10 x 14)".into(), std, 0.0);
    for q in CELL_PERCENTILES {
        let pct = (q * 100.0).round();
        put(&format!("cells_p{pct}"), format!("cell porosity, {pct}th percentile"), quantile(&phis, q), 0.0);
    }
    let ro = RdfOptions::default();
    let g = rdf(p, &ro)?;
    let bin = ro.r_max / ro.bins as f64;
    for (k, (peak, name)) in g.window_peaks.iter().zip(["1", "sqrt 3", "2"]).enumerate() {
        let peak = peak.ok_or(AnalysisError::Invalid {
            arg: "rdf",
            reason: format!("no bin in the window of the peak near {name} d"),
        })?;
        put(&format!("rdf{}_r", k + 1), format!("RDF peak near {name} d: position, d"), peak.r, bin);
        put(&format!("rdf{}_g", k + 1), format!("RDF peak near {name} d: height"), peak.g, 0.0);
    }
    let rest = rest_state(p, inputs.net_force, inputs.velocities, &inputs.rest)?;
    put(
        "rattlers",
        format!("share of rattlers (< {} contacts)", inputs.rest.rattler_below),
        rest.rattler_fraction,
        1.0 / p.len() as f64,
    );
    let fine: Vec<f64> = (0..=60).map(|k| 0.05 * k as f64).filter(|&e| fits(e)).map(|e| e * d).collect();
    Ok(Fingerprint { metrics, rest, wall_profile_fine: wall_profile(p, &fine)?, mean_diameter: d })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Aabb;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// `n` random points of radius 0.5 in a box (overlapping freely: an ideal gas).
    pub(crate) fn gas(n: usize, seed: u64) -> (Vec<Vec3>, Vec<f64>, Aabb) {
        let mut rng = StdRng::seed_from_u64(seed);
        let c = Aabb::from_size(12.0, 12.0, 12.0);
        let pos = (0..n)
            .map(|_| Vec3::new(rng.random_range(0.0..12.0), rng.random_range(0.0..12.0), rng.random_range(0.0..12.0)))
            .collect();
        (pos, vec![0.5; n], c)
    }

    #[test]
    fn metrics_of_a_gas() {
        let (pos, rad, c) = gas(3000, 7);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let o = RestOptions { youngs_modulus: 1e9, poisson_ratio: 0.2, rattler_below: 4 };
        let f = fingerprint(&p, &FingerprintInputs { net_force: None, velocities: None, rest: o }).unwrap();
        let keys: Vec<&str> = f.metrics.iter().map(|m| m.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "cn_mean",
                "cn_std",
                "porosity",
                "wall_0_0.5",
                "wall_0.5_1",
                "wall_1_1.5",
                "wall_1.5_2",
                "wall_2_3",
                "wall_beyond",
                "cells_std",
                "cells_p10",
                "cells_p50",
                "cells_p90",
                "rdf1_r",
                "rdf1_g",
                "rdf2_r",
                "rdf2_g",
                "rdf3_r",
                "rdf3_g",
                "rattlers"
            ]
        );
        // Uniform points: every shell holds the mean solid fraction (lenses uncounted) but the
        // first, where no centre lies beyond the wall: 1 - cap(r - s) / V at distance s, 0.81
        // of the mean on average over [0, r).
        let phi = 3000.0 * std::f64::consts::PI / 6.0 / 1728.0;
        for k in ["wall_1_1.5", "wall_1.5_2", "wall_2_3", "wall_beyond"] {
            assert!((f.get(k).unwrap() / phi - 1.0).abs() < 0.1, "{k}: {} vs {phi}", f.get(k).unwrap());
        }
        assert!((f.get("wall_0_0.5").unwrap() / phi - 0.81).abs() < 0.05, "{}", f.get("wall_0_0.5").unwrap() / phi);
        // g(r) of an ideal gas is 1: its "peaks" are noise near 1.
        assert!((f.get("rdf2_g").unwrap() - 1.0).abs() < 0.3);
        assert_eq!(f.metrics.iter().find(|m| m.key == "rdf1_r").unwrap().resolution, 0.01);
        assert!(f.get("cells_p10").unwrap() < f.get("cells_p50").unwrap());
        assert!(f.get("cells_p50").unwrap() < f.get("cells_p90").unwrap());
        assert_eq!(f.rest.unbalanced_force_ratio, None);
    }
}
