//! Random placement of spheres without overlap (random sequential addition), seeded, in a
//! region of the container: the Generate stage of FF and the Seed stage of GP.
//!
//! Guarantee: either every sphere is placed, inside the region (and wholly inside the side
//! wall of a cylinder or mesh) and overlapping no other (nor any wall), or an error says how
//! many could be placed and why the fill is out of reach. Random sequential addition jams near a solid fraction of 0.38 for equal spheres;
//! fills above `MAX_RSA_FILL` are refused up front.

use crate::container::Shape;
use crate::error::{DemError, Result};
use crate::math::{Aabb, Vec3};
use rand::{Rng, RngExt};

/// Largest solid fraction attempted (random sequential addition jams at ~0.38).
pub const MAX_RSA_FILL: f64 = 0.35;

/// Places spheres of radii `radii` (largest first is fastest) at random in `region`.
pub fn place_random(radii: &[f64], region: &Aabb, rng: &mut impl Rng, field: &str) -> Result<Vec<Vec3>> {
    place_random_in(radii, region, None, rng, field)
}

/// [`place_random`] in the part of `region` inside the side wall `shape` (a candidate whose
/// sphere is not wholly inside is drawn again).
pub fn place_random_in(
    radii: &[f64],
    region: &Aabb,
    shape: Option<&Shape>,
    rng: &mut impl Rng,
    field: &str,
) -> Result<Vec<Vec3>> {
    let n = radii.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let size = region.size();
    if (0..3).any(|k| size[k] <= 2.0 * r_max) {
        return Err(DemError::invalid(
            field,
            format!("the region {size:?} m is too small for spheres of radius {r_max:e} m"),
        ));
    }
    let solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
    let space = shape.map_or(region.volume(), |s| s.volume(region));
    let fill = solid / space;
    if fill > MAX_RSA_FILL {
        return Err(DemError::invalid(
            field,
            format!(
                "cannot place {n} spheres without overlap: they would fill {fill:.3} of the region, \
                 random placement jams near 0.38 and at most {MAX_RSA_FILL} is attempted; use a taller \
                 region or fewer/smaller particles"
            ),
        ));
    }
    // Hash grid with cells of at least one largest diameter (a candidate meets only 27
    // cells), and no more cells than about two per sphere (tiny GP seeds in a big box).
    let cell = (2.0 * r_max).max((region.volume() / (2 * n) as f64).cbrt());
    let dims = [0, 1, 2].map(|k| ((size[k] / cell).floor() as usize).max(1));
    let inv = Vec3::from_fn(|k, _| dims[k] as f64 / size[k]);
    let idx = |p: &Vec3| [0, 1, 2].map(|k| (((p[k] - region.lo[k]) * inv[k]) as usize).min(dims[k] - 1));
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    let max_tries = 2000usize;
    for (i, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..max_tries.saturating_mul(1 + i / 1000) {
            let p = Vec3::from_fn(|k, _| rng.random_range(region.lo[k] + r..region.hi[k] - r));
            if let Some(s) = shape
                && !s.holds(&p, r)
            {
                continue;
            }
            let c = idx(&p);
            let mut ok = true;
            'scan: for z in c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1) {
                for y in c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1) {
                    for x in c[0].saturating_sub(1)..=(c[0] + 1).min(dims[0] - 1) {
                        for &j in &cells[(z * dims[1] + y) * dims[0] + x] {
                            let d = radii[j as usize] + r;
                            if (pos[j as usize] - p).norm_squared() < d * d {
                                ok = false;
                                break 'scan;
                            }
                        }
                    }
                }
            }
            if ok {
                cells[(c[2] * dims[1] + c[1]) * dims[0] + c[0]].push(i as u32);
                pos.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(DemError::invalid(
                field,
                format!(
                    "random placement jammed after {i} of {n} spheres (fill {fill:.3}); use a taller region or fewer particles"
                ),
            ));
        }
    }
    Ok(pos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn paper_ff_generation_fits_without_overlap() {
        let region = Aabb::from_size(0.375e-3, 0.375e-3, 1.675e-3);
        let radii = vec![12.5e-6; 5000];
        let pos = place_random(&radii, &region, &mut StdRng::seed_from_u64(1), "particles").unwrap();
        assert_eq!(pos.len(), 5000);
        let pairs = crate::neighbor::brute_force_pairs(&pos, &radii, 0.0);
        assert!(pairs.is_empty(), "{} overlaps", pairs.len());
        assert!(pos.iter().all(|p| (0..3).all(|k| p[k] >= 12.5e-6 && p[k] <= region.hi[k] - 12.5e-6)));
    }

    #[test]
    fn refuses_impossible_fill() {
        let region = Aabb::from_size(1.0, 1.0, 1.0);
        let radii = vec![0.1; 200];
        let err = place_random(&radii, &region, &mut StdRng::seed_from_u64(1), "particles.count").unwrap_err();
        assert!(err.to_string().starts_with("particles.count: cannot place 200 spheres"), "{err}");
    }

    #[test]
    fn same_seed_same_placement() {
        let region = Aabb::from_size(1.0, 1.0, 1.0);
        let radii = vec![0.02; 500];
        let a = place_random(&radii, &region, &mut StdRng::seed_from_u64(7), "p").unwrap();
        let b = place_random(&radii, &region, &mut StdRng::seed_from_u64(7), "p").unwrap();
        assert_eq!(a, b);
    }
}
