//! Solid fraction against distance from the nearest wall: the layering of a packing at its
//! walls (a wall orders the first layer of spheres at half a diameter from it, the next at
//! about 1.5 d, and the order fades over a few diameters).
//!
//! Shell `[a, b)` is the set of points whose distance to the nearest of the six faces lies
//! in `[a, b)`: the container shrunk by `a` on every side minus the container shrunk by `b`.
//! The solid volume of a sphere in it is therefore exact from the sphere-box primitive,
//! `V(sphere ∩ B(a)) - V(sphere ∩ B(b))`. Overlap lenses are not subtracted (in a packing
//! with overlaps of 1% of d they are ~1e-4 of the solid volume, the same in every shell).

use super::sphere_box::{sphere_box_volume, sphere_volume};
use super::{AnalysisError, Packing};
use crate::math::{Aabb, Vec3};
use serde::{Deserialize, Serialize};

/// Solid fraction of each shell between consecutive `edges` (distances from the nearest
/// wall); the last shell runs from the last edge to the centre of the container.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallProfile {
    /// Shell edges, m (ascending, from 0).
    pub edges: Vec<f64>,
    /// Solid fraction of shell `[edges[k], edges[k + 1])`, and of `[edges.last(), centre)`
    /// as the last entry.
    pub solid_fraction: Vec<f64>,
}

/// The container shrunk by `a` on every side (`None` once it has no volume).
fn shrunk(c: &Aabb, a: f64) -> Option<Aabb> {
    let b = Aabb::new(c.lo + Vec3::repeat(a), c.hi - Vec3::repeat(a));
    (0..3).all(|k| b.lo[k] < b.hi[k]).then_some(b)
}

/// Solid fraction of the shells between `edges` (m, ascending, the first 0) and of the rest
/// of the container beyond the last edge.
pub fn wall_profile(p: &Packing, edges: &[f64]) -> Result<WallProfile, AnalysisError> {
    let bad = |reason: String| Err(AnalysisError::Invalid { arg: "wall_profile edges", reason });
    if edges.first() != Some(&0.0) {
        return bad(format!("the first edge must be 0, got {:?}", edges.first()));
    }
    if let Some(w) = edges.windows(2).find(|w| !(w[1] > w[0] && w[1].is_finite())) {
        return bad(format!("edges must ascend and be finite, got {} then {}", w[0], w[1]));
    }
    let c = p.container();
    let boxes: Vec<Option<Aabb>> = edges.iter().map(|&a| shrunk(&c, a)).collect();
    if boxes.last().is_none_or(|b| b.is_none()) {
        return bad(format!("the last edge {} reaches the container's centre", edges[edges.len() - 1]));
    }
    // inside[k]: solid volume inside B(edges[k]).
    let mut inside = vec![0.0; edges.len()];
    for (x, &r) in p.positions().iter().zip(p.radii()) {
        let d = p.wall_distance(x);
        for (k, b) in boxes.iter().enumerate() {
            let b = b.as_ref().expect("checked above: every shrunk box has volume");
            // A sphere farther than r inside B(a) lies wholly in it.
            inside[k] += if d - edges[k] >= r { sphere_volume(r) } else { sphere_box_volume(x, r, &b.lo, &b.hi) };
        }
    }
    let vol = |k: usize| boxes[k].as_ref().map_or(0.0, Aabb::volume);
    let mut solid_fraction: Vec<f64> =
        (0..edges.len() - 1).map(|k| (inside[k] - inside[k + 1]) / (vol(k) - vol(k + 1))).collect();
    solid_fraction.push(inside[edges.len() - 1] / vol(edges.len() - 1));
    Ok(WallProfile { edges: edges.to_vec(), solid_fraction })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_lattices::{Lattice, lattice_packing};

    #[test]
    fn a_sphere_at_a_face_fills_the_first_shells_only() {
        // One sphere of radius 1 touching the floor of a 10^3 box, centred in x and y.
        let c = Aabb::from_size(10.0, 10.0, 10.0);
        let pos = [Vec3::new(5.0, 5.0, 1.0)];
        let p = Packing::new(&pos, &[1.0], c).unwrap();
        let w = wall_profile(&p, &[0.0, 1.0, 2.0]).unwrap();
        // Half the sphere lies within 1 of the floor, the other half within [1, 2).
        let v = sphere_volume(1.0) / 2.0;
        let shell = |a: f64, b: f64| (10.0 - 2.0 * a).powi(3) - (10.0 - 2.0 * b).powi(3);
        assert!((w.solid_fraction[0] - v / shell(0.0, 1.0)).abs() < 1e-14);
        assert!((w.solid_fraction[1] - v / shell(1.0, 2.0)).abs() < 1e-14);
        assert_eq!(w.solid_fraction[2], 0.0);
    }

    #[test]
    fn solid_of_the_shells_adds_up_to_the_packing() {
        let (pos, rad, c) = lattice_packing(Lattice::FaceCentredCubic, 1.0, [6, 6, 8], [0.37, 0.21, 0.13]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let edges = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0];
        let w = wall_profile(&p, &edges).unwrap();
        let vol = |a: f64| shrunk(&c, a).map_or(0.0, |b| b.volume());
        let mut total: f64 =
            (0..edges.len() - 1).map(|k| w.solid_fraction[k] * (vol(edges[k]) - vol(edges[k + 1]))).sum();
        total += w.solid_fraction.last().unwrap() * vol(*edges.last().unwrap());
        let spheres: f64 =
            rad.iter().map(|&r| sphere_box_volume(&Vec3::zeros(), r, &Vec3::repeat(-9.0), &Vec3::repeat(9.0))).sum();
        let clipped: f64 = pos.iter().zip(&rad).map(|(x, &r)| sphere_box_volume(x, r, &c.lo, &c.hi)).sum();
        assert!(clipped < spheres, "the lattice is cut by the walls");
        assert!((total - clipped).abs() < 1e-9 * clipped, "{total} vs {clipped}");
        // Deep inside, the FCC solid fraction.
        let fcc = Lattice::FaceCentredCubic.packing_fraction();
        assert!((w.solid_fraction.last().unwrap() - fcc).abs() < 0.05, "{:?}", w.solid_fraction);
    }

    #[test]
    fn bad_edges_are_errors() {
        let c = Aabb::from_size(1.0, 1.0, 1.0);
        let pos = [Vec3::new(0.5, 0.5, 0.5)];
        let p = Packing::new(&pos, &[0.1], c).unwrap();
        assert!(wall_profile(&p, &[0.1, 0.2]).is_err());
        assert!(wall_profile(&p, &[0.0, 0.2, 0.2]).is_err());
        assert!(wall_profile(&p, &[0.0, 0.6]).is_err());
        assert!(wall_profile(&p, &[0.0, 0.2]).is_ok());
    }
}
