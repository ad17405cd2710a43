//! Size segregation with height: the mean diameter of the particles in each horizontal layer
//! of the container, weighted by volume (what a sieve weighs), and one number for the
//! whole bed, the segregation index `(d_top - d_bottom) / d_all`: the volume-weighted mean
//! diameters of the top and bottom thirds of the bed (by centre height, between the lowest
//! and the highest centre) against the whole bed's. 0 for a bed without segregation (and
//! for equal sizes); positive when the coarse particles sit on top (shaken or poured
//! powders: the fines percolate down), negative when they sink.

use super::Packing;
use serde::{Deserialize, Serialize};

/// The size profile of a packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SizeProfile {
    /// Centre height of each layer, m.
    pub z: Vec<f64>,
    /// Volume-weighted mean diameter of the particles whose centres lie in the layer, m
    /// (`None`: no particle).
    pub diameter: Vec<Option<f64>>,
    /// `(d_top - d_bottom) / d_all` over the bed's thirds.
    pub segregation_index: f64,
}

/// Volume-weighted mean diameter of `(z, r)` pairs, `None` when empty.
fn mean_diameter<'a>(it: impl Iterator<Item = (&'a f64, &'a f64)>) -> Option<f64> {
    let (mut w, mut wd) = (0.0, 0.0);
    for (_, r) in it {
        let v = r * r * r;
        w += v;
        wd += v * 2.0 * r;
    }
    (w > 0.0).then(|| wd / w)
}

/// The profile over `layers` equal layers of the container's height.
pub fn size_profile(p: &Packing, layers: usize) -> SizeProfile {
    let c = p.container();
    let (lo, h) = (c.lo.z, c.size().z);
    let zs: Vec<f64> = p.positions().iter().map(|x| x.z).collect();
    let rad = p.radii();
    let layers = layers.max(1);
    let dz = h / layers as f64;
    let layer_of = |z: f64| (((z - lo) / dz).floor().max(0.0) as usize).min(layers - 1);
    let diameter = (0..layers).map(|k| mean_diameter(zs.iter().zip(rad).filter(|(z, _)| layer_of(**z) == k))).collect();
    let (bottom, top) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| (a.min(z), b.max(z)));
    let third = (top - bottom) / 3.0;
    let all = mean_diameter(zs.iter().zip(rad));
    let low = mean_diameter(zs.iter().zip(rad).filter(|(z, _)| **z < bottom + third));
    let high = mean_diameter(zs.iter().zip(rad).filter(|(z, _)| **z > top - third));
    let segregation_index = match (all, low, high) {
        (Some(a), Some(l), Some(t)) if third > 0.0 => (t - l) / a,
        _ => 0.0,
    };
    SizeProfile { z: (0..layers).map(|k| lo + (k as f64 + 0.5) * dz).collect(), diameter, segregation_index }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Aabb, Vec3};

    #[test]
    fn coarse_on_top_gives_a_positive_index_and_a_rising_profile() {
        // Two layers of spheres: radius 1 below z = 5, radius 2 above, as many of each.
        let mut pos = Vec::new();
        let mut rad = Vec::new();
        for i in 0..10 {
            pos.push(Vec3::new(2.0 + i as f64 * 4.0, 5.0, 1.0));
            rad.push(1.0);
            pos.push(Vec3::new(2.0 + i as f64 * 4.0, 5.0, 8.0));
            rad.push(2.0);
        }
        let c = Aabb::from_size(40.0, 10.0, 10.0);
        let s = size_profile(&Packing::new(&pos, &rad, c).unwrap(), 2);
        assert_eq!(s.z, vec![2.5, 7.5]);
        assert_eq!(s.diameter, vec![Some(2.0), Some(4.0)]);
        // Volume-weighted over all: (10 * 1 * 2 + 10 * 8 * 4) / (10 * 1 + 10 * 8) = 340 / 90.
        let all = 340.0 / 90.0;
        assert!((s.segregation_index - (4.0 - 2.0) / all).abs() < 1e-12, "{}", s.segregation_index);
        // Upside down: the same magnitude, negative.
        let flipped: Vec<Vec3> = pos.iter().map(|x| Vec3::new(x.x, x.y, 9.0 - x.z)).collect();
        let f = size_profile(&Packing::new(&flipped, &rad, c).unwrap(), 2);
        assert!((f.segregation_index + s.segregation_index).abs() < 1e-12);
        // Equal sizes: no segregation, whatever the arrangement; an empty layer is None.
        let equal = vec![1.5; rad.len()];
        let e = size_profile(&Packing::new(&pos, &equal, c).unwrap(), 4);
        assert_eq!(e.segregation_index, 0.0);
        assert_eq!(e.diameter, vec![Some(3.0), None, None, Some(3.0)]);
    }
}
