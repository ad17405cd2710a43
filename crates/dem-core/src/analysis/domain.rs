//! The analysis in a container that is not a plain box: the domain is the part of the box
//! inside the side wall ([`crate::container::Shape`]), and every volume is taken in it.
//!
//! - A sphere wholly inside the side wall is split among the cells exactly, as in a box. A
//!   sphere the side wall cuts is split exactly too, less its part beyond the wall, found by
//!   octree over its bounding box: a box whose centre is at least its half-diagonal inside
//!   the wall (the wall's clearance is a distance, so the whole box is then inside) takes
//!   nothing off, one at least that far outside takes off the sphere's exact volume in it
//!   (closed form, [`super::sphere_box`]), and the rest are cut in eight down to
//!   [`sphere_depth`] levels. What of such a leaf lies beyond the wall is between none and all
//!   of its part in the sphere: the leaf takes off half its volume when its centre is in the
//!   sphere (nothing otherwise), and the most that can be off (half its volume, or all of it)
//!   goes to a rigorous error bound. Spheres in contact with a wall overlap it by a thin cap,
//!   so the octree only walks a thin band and the bound stays small.
//! - A lens between two spheres is exact where one of them is wholly inside the wall (the
//!   lens is inside that sphere); otherwise its quadrature points outside the wall are
//!   dropped and its volume goes to the bound. The triple correction (`super::triple`) is
//!   clipped by the box only, its whole volume added to the bound.
//! - A cell's volume is its part inside the wall: closed form for a cylinder (a rectangle
//!   in a circle times the height), by the same octree for a mesh (with its bound). Cells
//!   wholly outside have no porosity (NaN, `null` in JSON).

use super::Packing;
use super::cuboid_grid::CuboidGrid;
use super::lens::{Overlap, overlapping_pairs};
use super::porosity::{SolidCells, accumulate};
use super::sphere_box::sphere_box_volume;
use crate::container::Shape;
use crate::math::{Aabb, Vec3};

/// Octree levels below a cut sphere's bounding box: leaves of 1/256 (cylinder) or 1/128
/// (mesh, whose distance query costs more) of its diameter. The leaves left uncertain are
/// those within a leaf's half-diagonal of the wall: for a sphere pressed on it (a thin cap) a
/// ring of about `5.4 r / leaf` of them, so the cost and the bound go as `2^depth` and
/// `2^-depth`.
pub fn sphere_depth(shape: &Shape) -> u32 {
    match shape {
        Shape::Cylinder(_) => 8,
        Shape::Mesh(_) => 7,
    }
}
/// Octree levels below a cell for its volume inside a mesh: leaves of 1/32 of its edges.
pub const CELL_DEPTH: u32 = 5;

/// Calls `f(piece, certain)` for boxes covering the part of `b` beyond the side wall: each
/// `certain` piece is wholly beyond, the others straddle it (at the finest level); what is
/// wholly inside is not visited further. `skip` drops a box that cannot matter (outside the
/// sphere being split).
fn octree(shape: &Shape, b: Aabb, depth: u32, skip: &impl Fn(&Aabb) -> bool, f: &mut impl FnMut(&Aabb, bool)) {
    if skip(&b) {
        return;
    }
    let m = 0.5 * (b.lo + b.hi);
    let h = 0.5 * (b.hi - b.lo).norm();
    let clearance = shape.clearance(&m);
    if clearance <= -h {
        f(&b, true);
    } else if clearance < h {
        if depth == 0 {
            f(&b, false);
            return;
        }
        for octant in 0..8 {
            let pick = |k: usize, lo: f64, hi: f64| if octant >> k & 1 == 0 { (lo, m[k]) } else { (m[k], hi) };
            let (x, y, z) = (pick(0, b.lo.x, b.hi.x), pick(1, b.lo.y, b.hi.y), pick(2, b.lo.z, b.hi.z));
            let child = Aabb::new(Vec3::new(x.0, y.0, z.0), Vec3::new(x.1, y.1, z.1));
            octree(shape, child, depth - 1, skip, f);
        }
    }
}

/// Volume of the box `b` inside the side wall, and a bound on its error (0 when exact).
pub fn box_volume(shape: &Shape, b: &Aabb) -> (f64, f64) {
    match shape {
        Shape::Cylinder(c) => (c.rectangle_area(b.lo.x, b.hi.x, b.lo.y, b.hi.y) * (b.hi.z - b.lo.z).max(0.0), 0.0),
        Shape::Mesh(_) => octree_volume(shape, b, CELL_DEPTH),
    }
}

/// Volume of the sphere (`c`, `r`) inside the side wall and the box `bounds`, and a bound on
/// its error (see the module documentation).
pub fn sphere_volume(shape: &Shape, bounds: &Aabb, c: &Vec3, r: f64) -> (f64, f64) {
    let (mut v, mut bound) = (sphere_box_volume(c, r, &bounds.lo, &bounds.hi), 0.0);
    sphere_pieces(shape, bounds, c, r, |piece, certain| {
        let (take, b) = beyond(c, r, piece, certain);
        v -= take;
        bound += b;
    });
    (v, bound)
}

/// What the piece `b` of the sphere (`c`, `r`) takes off its volume in the domain, and the
/// error bound it adds: a piece wholly beyond the wall (`certain`) its exact sphere volume
/// (the box's own when the sphere holds it: no transcendental functions); a straddling one
/// its estimate of the module documentation.
fn beyond(c: &Vec3, r: f64, b: &Aabb, certain: bool) -> (f64, f64) {
    if certain {
        let far = Vec3::from_fn(|k, _| (b.lo[k] - c[k]).abs().max((b.hi[k] - c[k]).abs()));
        let v = if far.norm_squared() <= r * r { b.volume() } else { sphere_box_volume(c, r, &b.lo, &b.hi) };
        return (v, 0.0);
    }
    let v = b.volume();
    if (0.5 * (b.lo + b.hi) - c).norm_squared() <= r * r { (0.5 * v, 0.5 * v) } else { (0.0, v) }
}

/// The octree pieces beyond the side wall of a sphere it cuts, within `bounds`.
fn sphere_pieces(shape: &Shape, bounds: &Aabb, c: &Vec3, r: f64, mut f: impl FnMut(&Aabb, bool)) {
    let lo = (c - Vec3::repeat(r)).sup(&bounds.lo);
    let hi = (c + Vec3::repeat(r)).inf(&bounds.hi);
    if (0..3).any(|k| lo[k] >= hi[k]) {
        return;
    }
    let outside_sphere = |b: &Aabb| {
        let nearest = c.sup(&b.lo).inf(&b.hi);
        (nearest - c).norm_squared() >= r * r
    };
    octree(shape, Aabb::new(lo, hi), sphere_depth(shape), &outside_sphere, &mut f);
}

/// Splits the box `b` among the grid's cells: `f(cell, part of b in it)`.
fn split_box(grid: &CuboidGrid, b: &Aabb, mut f: impl FnMut(usize, &Aabb)) {
    let Some(range) = grid.cells_touched(&b.lo, &b.hi) else { return };
    for i in range[0].0..=range[0].1 {
        for j in range[1].0..=range[1].1 {
            for k in range[2].0..=range[2].1 {
                let cell = [(0, i), (1, j), (2, k)];
                let lo = Vec3::from_fn(|a, _| b.lo[a].max(grid.plane(a, cell[a].1)));
                let hi = Vec3::from_fn(|a, _| b.hi[a].min(grid.plane(a, cell[a].1 + 1)));
                if (0..3).all(|a| lo[a] < hi[a]) {
                    f(grid.flat(i, j, k), &Aabb::new(lo, hi));
                }
            }
        }
    }
}

/// The solid of each cell inside the side wall `shape` (see the module documentation).
pub(crate) fn solid_by_cell(p: &Packing, grid: &CuboidGrid, shape: &Shape) -> SolidCells {
    let (pos, rad) = (p.positions(), p.radii());
    let (n_cells, bounds) = (grid.len(), grid.container());
    // Sphere volumes, then their bounds, in one accumulation.
    let both = accumulate(pos.len(), 2 * n_cells, |i, acc| {
        let (c, r) = (&pos[i], rad[i]);
        grid.split_sphere(c, r, |cell, v| acc[cell] += v);
        if shape.holds(c, r) {
            return;
        }
        sphere_pieces(shape, &bounds, c, r, |piece, certain| {
            split_box(grid, piece, |cell, part| {
                let (take, bound) = beyond(c, r, part, certain);
                acc[cell] -= take;
                acc[n_cells + cell] += bound;
            })
        });
    });
    let (sphere, sphere_bound) = both.split_at(n_cells);
    let pairs = overlapping_pairs(pos, rad);
    let overlap = |k: usize| {
        let (i, j) = pairs[k];
        let inside = shape.holds(&pos[i], rad[i]) || shape.holds(&pos[j], rad[j]);
        Overlap::between(&pos[i], rad[i], &pos[j], rad[j]).map(|o| (o, inside))
    };
    let keep = |x: &Vec3| shape.clearance(x) >= 0.0;
    let lens_and_bound = accumulate(pairs.len(), 2 * n_cells, |k, acc| {
        let Some((o, inside)) = overlap(k) else { return };
        let (lens, bound) = acc.split_at_mut(n_cells);
        if inside {
            o.split(grid, |c, v| lens[c] += v, |c, v| bound[c] += v);
        } else {
            o.split_where(grid, keep, |c, v| lens[c] += v, |c, v| bound[c] += v);
        }
    });
    let (lens, lens_bound) = lens_and_bound.split_at(n_cells);
    let triple = super::triple::triple_correction(p, grid, &pairs);
    let bound =
        (0..n_cells).map(|c| sphere_bound[c] + lens_bound[c] + triple.bound[c] + triple.volume[c].abs()).collect();
    SolidCells {
        sphere: sphere.to_vec(),
        lens: lens.to_vec(),
        triple: triple.volume,
        bound,
        n_overlaps: pairs.len(),
        n_triples: triple.triples,
    }
}

/// Each cell's volume inside the side wall and the bound on its error.
pub(crate) fn cell_volumes(grid: &CuboidGrid, shape: &Shape) -> (Vec<f64>, Vec<f64>) {
    let [nx, ny, nz] = grid.dims();
    let mut volume = vec![0.0; grid.len()];
    let mut bound = vec![0.0; grid.len()];
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let lo = Vec3::new(grid.plane(0, i), grid.plane(1, j), grid.plane(2, k));
                let hi = Vec3::new(grid.plane(0, i + 1), grid.plane(1, j + 1), grid.plane(2, k + 1));
                let (v, b) = box_volume(shape, &Aabb::new(lo, hi));
                volume[grid.flat(i, j, k)] = v;
                bound[grid.flat(i, j, k)] = b;
            }
        }
    }
    (volume, bound)
}

/// Volume of `b` inside the side wall by octree, and its error bound.
pub fn octree_volume(shape: &Shape, b: &Aabb, depth: u32) -> (f64, f64) {
    let (mut v, mut bound) = (b.volume(), 0.0);
    octree(shape, *b, depth, &|_: &Aabb| false, &mut |piece, certain| {
        let w = piece.volume();
        if certain {
            v -= w;
        } else {
            v -= 0.5 * w;
            bound += 0.5 * w;
        }
    });
    (v.max(0.0), bound)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::sphere_box::sphere_volume as ball;
    use crate::analysis::{porosity, spatial_porosity};
    use crate::container::Cylinder;
    use std::f64::consts::PI;

    fn cylinder(radius: f64) -> Shape {
        Shape::Cylinder(Cylinder { center: [0.0, 0.0], radius })
    }

    #[test]
    fn a_sphere_through_a_narrower_cylinder_keeps_the_napkin_ring_formula_within_its_bound() {
        // The part of a ball of radius r inside a coaxial cylinder of radius a < r: the ball
        // less its napkin ring, 4/3 pi (r^3 - (r^2 - a^2)^(3/2)).
        let (r, a) = (1.0, 0.6);
        let bounds = Aabb::new(Vec3::repeat(-2.0), Vec3::repeat(2.0));
        let (v, bound) = sphere_volume(&cylinder(a), &bounds, &Vec3::zeros(), r);
        let want = 4.0 / 3.0 * PI * (r * r * r - (r * r - a * a).powf(1.5));
        assert!((v - want).abs() <= bound, "{v} vs {want}, bound {bound}");
        assert!(bound < 0.02 * want, "bound {bound} of {want}");
        // A sphere pressed into the wall by 1% of its radius: the cap beyond is tiny, its
        // bound smaller still against the sphere.
        let wide = Aabb::new(Vec3::repeat(-12.0), Vec3::repeat(12.0));
        let (v, bound) = sphere_volume(&cylinder(10.0), &wide, &Vec3::new(9.01, 0.0, 0.0), 1.0);
        assert!(v < ball(1.0), "the wall cuts it");
        assert!((ball(1.0) - v) < 1e-3 * ball(1.0) && bound < 2e-4 * ball(1.0), "{v} {bound}");
    }

    #[test]
    fn octree_volumes_bracket_the_closed_form_of_a_box_in_a_cylinder() {
        let shape = cylinder(1.0);
        for b in [
            Aabb::new(Vec3::new(0.5, 0.2, 0.0), Vec3::new(0.9, 0.9, 0.3)),
            Aabb::new(Vec3::new(-1.2, -0.3, 0.0), Vec3::new(-0.4, 0.4, 1.0)),
            Aabb::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 0.5)),
        ] {
            let (exact, zero) = box_volume(&shape, &b);
            let (v, bound) = octree_volume(&shape, &b, 6);
            assert_eq!(zero, 0.0);
            assert!((v - exact).abs() <= bound && bound < 0.05 * b.volume(), "{b:?}: {v} vs {exact} +- {bound}");
        }
    }

    /// Spheres of radius `r` on a cubic lattice of pitch 2 r (touching), those wholly inside a
    /// cylinder of radius `a` about the box's centre line; the box's height is `layers` pitches.
    fn lattice_in_cylinder(r: f64, a: f64, layers: usize) -> (Vec<Vec3>, Aabb) {
        let bounds = Aabb::new(Vec3::new(-a, -a, 0.0), Vec3::new(a, a, 2.0 * r * layers as f64));
        let n = (a / (2.0 * r)).ceil() as i64;
        let mut pos = Vec::new();
        for k in 0..layers {
            for i in -n..=n {
                for j in -n..=n {
                    let x = Vec3::new(2.0 * r * i as f64, 2.0 * r * j as f64, r + 2.0 * r * k as f64);
                    if a - x.xy().norm() >= r {
                        pos.push(x);
                    }
                }
            }
        }
        (pos, bounds)
    }

    #[test]
    fn a_lattice_in_a_cylinder_has_the_porosity_of_its_count() {
        let (r, a) = (1.0, 7.3);
        let (pos, bounds) = lattice_in_cylinder(r, a, 5);
        let rad = vec![r; pos.len()];
        let shape = cylinder(a);
        let p = Packing::new(&pos, &rad, bounds).unwrap().within(Some(&shape));
        let got = porosity(&p);
        let want = 1.0 - pos.len() as f64 * ball(r) / (PI * a * a * bounds.size().z);
        assert!((got.porosity - want).abs() < 1e-12, "{} vs {want}", got.porosity);
        assert_eq!(got.lens_error_bound, 0.0);
        // The cells: those wholly outside have none; the mean over the rest, weighted by
        // their parts inside, is the global porosity.
        let s = spatial_porosity(&p, [6, 6, 5]).unwrap();
        assert!(s.porosity[0][0].iter().all(|c| !c.is_nan()) || s.porosity[0][0].iter().all(|c| c.is_nan()));
        assert!((s.mean - want).abs() < 1e-9, "{} vs {want}", s.mean);
        // A 12 x 12 grid: the corner cell's nearest point to the axis, (6.08, 6.08), is 8.6 out.
        let outside = Packing::new(&pos, &rad, bounds).unwrap().within(Some(&shape));
        let s = spatial_porosity(&outside, [12, 12, 1]).unwrap();
        assert!(s.porosity[0][0][0].is_nan(), "the corner cell lies wholly outside the circle");
    }

    #[test]
    fn the_same_lattice_in_a_mesh_cylinder_differs_by_the_polygons_deficit() {
        let (r, a, n) = (1.0, 7.3, 256);
        let (pos, bounds) = lattice_in_cylinder(r, a, 5);
        let rad = vec![r; pos.len()];
        // A mesh cylinder through the vertices at a / cos(pi / n): it holds the circle, and the
        // lattice's spheres are wholly inside both.
        let mesh = crate::container::mesh::polygon_cylinder(n, a / (PI / n as f64).cos(), bounds.size().z);
        let shape = Shape::Mesh(std::sync::Arc::new(mesh));
        let mb = if let Shape::Mesh(m) = &shape { m.bounds() } else { unreachable!() };
        let exact = 1.0 - pos.len() as f64 * ball(r) / (PI * a * a * bounds.size().z);
        let p = Packing::new(&pos, &rad, mb).unwrap().within(Some(&shape));
        let got = porosity(&p);
        // The polygon circumscribes the circle: its area is larger by tan(pi/n) / (pi/n).
        let deficit = (PI / n as f64).tan() / (PI / n as f64) - 1.0;
        let want = 1.0 - (1.0 - exact) / (1.0 + deficit);
        assert!((got.porosity - want).abs() < 1e-9 + got.lens_error_bound, "{} vs {want}", got.porosity);
        assert!((got.porosity - exact).abs() < 2.0 * deficit, "{} vs the circle's {exact}", got.porosity);
    }
}
