//! Whether a packing is mechanically at rest: its rattlers and its unbalanced forces.
//!
//! - A particle's contacts are the particles and walls it actually touches (centre distance
//!   below the sum of radii, no cutoff factor). A **rattler** has fewer than `rattler_below`
//!   of them (default 4, the d + 1 a sphere needs to be held in 3-D): it carries no load.
//! - The **unbalanced-force ratio** is the mean over particles of the net force (contacts
//!   plus body force) over the mean normal contact force (PFC's measure of equilibrium; 0 at
//!   static equilibrium). The contact force scale is the Hertz normal force of each touching
//!   pair's overlap, 4/3 E* sqrt(R*) delta^(3/2), whatever law made the packing: it only has
//!   to be the same measure in every packing compared, and it needs no contact history.

use super::grid_search::CellList;
use super::{AnalysisError, Packing, check_positive};
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The material and rule the rest measures need.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestOptions {
    /// Young's modulus of the particles, Pa (the contact force scale).
    pub youngs_modulus: f64,
    /// Poisson's ratio of the particles.
    pub poisson_ratio: f64,
    /// A particle with fewer touching contacts (particles and walls) is a rattler.
    pub rattler_below: usize,
}

/// What the rest measures found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestState {
    /// Share of particles that are rattlers.
    pub rattler_fraction: f64,
    /// Mean number of touching contacts per particle (particles and walls).
    pub touching_mean: f64,
    /// Mean Hertz normal force of the touching particle pairs, N.
    pub mean_contact_force: f64,
    /// Mean |net force| over the mean contact force (`None` without forces).
    pub unbalanced_force_ratio: Option<f64>,
    /// Largest particle speed, m/s (`None` without velocities).
    pub max_speed: Option<f64>,
}

/// Touching contacts of every particle (particles and walls), and the sum of the Hertz
/// normal forces of the touching pairs with their count.
fn touching(p: &Packing, e_star: f64) -> (Vec<usize>, f64, usize) {
    let (pos, rad) = (p.positions(), p.radii());
    let rmax = p.max_radius();
    let list = CellList::new(pos, 2.0 * rmax);
    let c = p.container();
    let mut count = vec![0usize; pos.len()];
    let (mut force_sum, mut pairs) = (0.0, 0usize);
    for i in 0..pos.len() {
        list.for_each_within(&pos[i], rad[i] + rmax, |j, d2| {
            let s = rad[i] + rad[j];
            if j != i && d2 < s * s {
                count[i] += 1;
                if j > i {
                    let delta = s - d2.sqrt();
                    let r_eff = rad[i] * rad[j] / s;
                    force_sum += 4.0 / 3.0 * e_star * r_eff.sqrt() * delta.powf(1.5);
                    pairs += 1;
                }
            }
        });
        let (p, r) = (pos[i], rad[i]);
        count[i] += (0..3).map(|k| usize::from(p[k] - c.lo[k] < r) + usize::from(c.hi[k] - p[k] < r)).sum::<usize>();
    }
    (count, force_sum, pairs)
}

/// The rest measures of `p`; `net_force` (contacts plus body forces, N) and `velocities`
/// (m/s) are per particle when given.
pub fn rest_state(
    p: &Packing,
    net_force: Option<&[Vec3]>,
    velocities: Option<&[Vec3]>,
    o: &RestOptions,
) -> Result<RestState, AnalysisError> {
    check_positive("youngs_modulus", o.youngs_modulus)?;
    if !(o.poisson_ratio > -1.0 && o.poisson_ratio < 0.5) {
        return Err(AnalysisError::Invalid {
            arg: "poisson_ratio",
            reason: format!("must lie in (-1, 0.5), got {}", o.poisson_ratio),
        });
    }
    let n = p.len();
    for (name, a) in [("net_force", net_force), ("velocities", velocities)] {
        if let Some(a) = a {
            if a.len() != n {
                return Err(AnalysisError::LengthMismatch { a: name, len_a: a.len(), b: "positions", len_b: n });
            }
            if let Some((index, v)) = a.iter().enumerate().find(|(_, v)| !v.iter().all(|c| c.is_finite())) {
                let value = *v.iter().find(|c| !c.is_finite()).expect("a non-finite component");
                return Err(AnalysisError::NotFinite { arg: name, index, value });
            }
        }
    }
    if n == 0 {
        return Err(AnalysisError::TooFew { arg: "particles", min: 1, value: 0 });
    }
    let e_star = o.youngs_modulus / (2.0 * (1.0 - o.poisson_ratio * o.poisson_ratio));
    let (count, force_sum, pairs) = touching(p, e_star);
    let mean_contact_force = if pairs > 0 { force_sum / pairs as f64 } else { 0.0 };
    let unbalanced_force_ratio = net_force.map(|f| {
        let mean_net = f.iter().map(|v| v.norm()).sum::<f64>() / n as f64;
        if mean_contact_force > 0.0 { mean_net / mean_contact_force } else { f64::INFINITY }
    });
    Ok(RestState {
        rattler_fraction: count.iter().filter(|&&c| c < o.rattler_below).count() as f64 / n as f64,
        touching_mean: count.iter().sum::<usize>() as f64 / n as f64,
        mean_contact_force,
        unbalanced_force_ratio,
        max_speed: velocities.map(|v| v.iter().map(|v| v.norm()).fold(0.0, f64::max)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Aabb;

    const O: RestOptions = RestOptions { youngs_modulus: 1e9, poisson_ratio: 0.25, rattler_below: 4 };

    #[test]
    fn a_squeezed_column_and_a_loose_sphere() {
        // Three unit spheres in a column touching floor and lid (each overlapping by 0.01),
        // and one sphere alone in the middle of the room.
        let c = Aabb::from_size(10.0, 10.0, 5.97);
        let pos = [
            Vec3::new(2.0, 2.0, 0.995),
            Vec3::new(2.0, 2.0, 2.985),
            Vec3::new(2.0, 2.0, 4.975),
            Vec3::new(7.0, 7.0, 3.0),
        ];
        let p = Packing::new(&pos, &[1.0; 4], c).unwrap();
        let balanced = [Vec3::zeros(); 4];
        let r = rest_state(&p, Some(&balanced), Some(&balanced), &O).unwrap();
        // Contacts: bottom (floor + middle), middle (2), top (middle + lid), loose (none):
        // every one a rattler by the 3-D rule.
        assert_eq!(r.touching_mean, 6.0 / 4.0);
        assert_eq!(r.rattler_fraction, 1.0);
        let e_star = 1e9 / (2.0 * (1.0 - 0.0625));
        let f = 4.0 / 3.0 * e_star * 0.5f64.sqrt() * 0.01f64.powf(1.5);
        assert!((r.mean_contact_force - f).abs() < 1e-9 * f);
        assert_eq!(r.unbalanced_force_ratio, Some(0.0));
        let pushed = [Vec3::new(0.0, 0.0, f), Vec3::zeros(), Vec3::zeros(), Vec3::zeros()];
        let r = rest_state(&p, Some(&pushed), None, &RestOptions { rattler_below: 2, ..O }).unwrap();
        assert!((r.unbalanced_force_ratio.unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(r.rattler_fraction, 0.25, "only the loose sphere has fewer than 2");
        assert_eq!(r.max_speed, None);
    }

    #[test]
    fn bad_input_is_an_error() {
        let c = Aabb::from_size(1.0, 1.0, 1.0);
        let pos = [Vec3::new(0.5, 0.5, 0.5)];
        let p = Packing::new(&pos, &[0.1], c).unwrap();
        assert!(rest_state(&p, Some(&[]), None, &O).is_err());
        assert!(rest_state(&p, None, Some(&[Vec3::new(f64::NAN, 0.0, 0.0)]), &O).is_err());
        assert!(rest_state(&p, None, None, &RestOptions { poisson_ratio: 0.5, ..O }).is_err());
        assert!(rest_state(&p, None, None, &RestOptions { youngs_modulus: 0.0, ..O }).is_err());
        assert!(rest_state(&p, None, None, &O).is_ok());
    }
}
