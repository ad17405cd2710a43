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

/// A volume-weighted mean diameter, accumulated one sphere at a time.
#[derive(Clone, Copy, Default)]
struct MeanDiameter {
    volume: f64,
    volume_diameter: f64,
}

impl MeanDiameter {
    fn add(&mut self, r: f64) {
        let v = r * r * r;
        self.volume += v;
        self.volume_diameter += v * 2.0 * r;
    }

    /// `None` when no sphere was added.
    fn value(&self) -> Option<f64> {
        (self.volume > 0.0).then(|| self.volume_diameter / self.volume)
    }
}

/// The profile over `layers` equal layers of the container's height.
pub fn size_profile(p: &Packing, layers: usize) -> SizeProfile {
    let c = p.container();
    let (lo, h) = (c.lo.z, c.size().z);
    let layers = layers.max(1);
    let dz = h / layers as f64;
    let layer_of = |z: f64| (((z - lo) / dz).floor().max(0.0) as usize).min(layers - 1);
    let (bottom, top) =
        p.positions().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x.z), b.max(x.z)));
    let third = (top - bottom) / 3.0;
    let (mut by_layer, mut all, mut low, mut high) = (
        vec![MeanDiameter::default(); layers],
        MeanDiameter::default(),
        MeanDiameter::default(),
        MeanDiameter::default(),
    );
    for (x, &r) in p.positions().iter().zip(p.radii()) {
        by_layer[layer_of(x.z)].add(r);
        all.add(r);
        if x.z < bottom + third {
            low.add(r);
        }
        if x.z > top - third {
            high.add(r);
        }
    }
    let segregation_index = match (all.value(), low.value(), high.value()) {
        (Some(a), Some(l), Some(t)) if third > 0.0 => (t - l) / a,
        _ => 0.0,
    };
    SizeProfile {
        z: (0..layers).map(|k| lo + (k as f64 + 0.5) * dz).collect(),
        diameter: by_layer.iter().map(MeanDiameter::value).collect(),
        segregation_index,
    }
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
