//! Where three or more spheres share a region, spheres minus pairwise lenses is not the
//! solid volume. With m(x) the number of spheres holding x, the union's indicator is
//! `[m >= 1] = m - C(m, 2) + C(m - 1, 2)`: the sum of spheres counts x m times, the sum of
//! lenses takes C(m, 2) off, and what is left to add is `C(m - 1, 2)`, zero wherever
//! m <= 2. So the solid is exact once `∫ C(m - 1, 2) dx` over the container is added.
//!
//! That integral lives only where three pairwise-overlapping spheres meet, inside the
//! intersection of the boxes of their three lenses. Those regions are covered by voxels (a set, so no
//! point is counted twice), each voxel split by the analysis cells and the container, and
//! each piece integrated by octree: a box whose spheres all hold it or miss it has a known
//! m, one that a single sphere's surface crosses an exact value (the sphere's volume in the
//! box, closed form); otherwise it is cut in eight, down to [`MAX_DEPTH`] levels, where the
//! leaf is bounded above and below through the convexity of C(m - 1, 2) and the exact
//! volumes of its spheres in it, takes the middle and adds half the gap to a rigorous error
//! bound: what is left are the leaves where two or more surfaces cross, along curves. An ordinary packing (overlaps of ~1% of d) has its
//! triple regions empty or tiny: its cost is a few boxes per triangle of contacts.

use super::Packing;
use super::cuboid_grid::CuboidGrid;
use super::porosity::accumulate;
use super::sphere_box::sphere_box_volume;
use crate::math::{Aabb, Vec3};

/// Octree levels below a voxel: leaves of 1/4 of a voxel edge (1/8 of the smallest
/// radius).
const MAX_DEPTH: u32 = 2;

/// The correction per cell (to be added to the solid), its error bound per cell, and the
/// number of triples of pairwise-overlapping spheres.
pub(crate) struct TripleCorrection {
    pub volume: Vec<f64>,
    pub bound: Vec<f64>,
    pub triples: usize,
}

fn g(m: usize) -> f64 {
    if m < 3 { 0.0 } else { ((m - 1) * (m - 2) / 2) as f64 }
}

fn bbox(c: &Vec3, r: f64) -> Aabb {
    Aabb::new(c - Vec3::repeat(r), c + Vec3::repeat(r))
}

/// A box holding the lens of two overlapping spheres. When each centre lies on its own side
/// of the lens's plane, the lens lies in the cylinder of the plane's circle (radius rho)
/// between the two caps' apexes (a point beyond the plane towards `b` is held by `a`'s
/// sphere, so its distance from the axis is at most sqrt(r_a^2 - t^2) <= rho); otherwise the
/// spheres' boxes' intersection.
fn lens_box(ca: &Vec3, ra: f64, cb: &Vec3, rb: f64) -> Option<Aabb> {
    let spheres = intersect(&bbox(ca, ra), &bbox(cb, rb));
    let d = (cb - ca).norm();
    if d <= 0.0 {
        return spheres;
    }
    let a = (d * d + ra * ra - rb * rb) / (2.0 * d);
    if !(0.0..=d).contains(&a) {
        return spheres;
    }
    let n = (cb - ca) / d;
    let rho = (ra * ra - a * a).max(0.0).sqrt();
    let (p, q) = (ca + n * (d - rb), ca + n * ra);
    let half = Vec3::new(
        (1.0 - n.x * n.x).max(0.0).sqrt(),
        (1.0 - n.y * n.y).max(0.0).sqrt(),
        (1.0 - n.z * n.z).max(0.0).sqrt(),
    ) * rho;
    let cylinder = Aabb::new(p.inf(&q) - half, p.sup(&q) + half);
    spheres.and_then(|s| intersect(&s, &cylinder))
}

fn intersect(a: &Aabb, b: &Aabb) -> Option<Aabb> {
    let lo = a.lo.sup(&b.lo);
    let hi = a.hi.inf(&b.hi);
    (0..3).all(|k| lo[k] < hi[k]).then(|| Aabb::new(lo, hi))
}

/// `∫ C(m - 1, 2)` over `b` with `inside` spheres holding all of it and `partial` the rest
/// that may reach it: (estimate, bound on its error).
fn integrate(b: &Aabb, pos: &[Vec3], rad: &[f64], partial: &[usize], inside: usize, depth: u32) -> (f64, f64) {
    let mut holds = inside;
    let mut reach = Vec::with_capacity(partial.len());
    for &s in partial {
        let (c, r) = (pos[s], rad[s]);
        // Nearest and farthest points of the box from the centre.
        let near = (0..3).map(|k| (c[k] - c[k].clamp(b.lo[k], b.hi[k])).powi(2)).sum::<f64>();
        let far = (0..3).map(|k| (c[k] - b.lo[k]).abs().max((c[k] - b.hi[k]).abs()).powi(2)).sum::<f64>();
        if far <= r * r {
            holds += 1;
        } else if near < r * r {
            reach.push(s);
        }
    }
    let vol = b.volume();
    let (lo, hi) = (g(holds), g(holds + reach.len()));
    if lo == hi {
        return (lo * vol, 0.0);
    }
    if reach.len() == 1 || depth == MAX_DEPTH {
        // g is convex and nondecreasing, so with n(x) of the p reaching spheres holding x,
        // g(h) + n (g(h+1) - g(h)) <= g(h + n) <= g(h) + n (g(h+p) - g(h)) / p, and the
        // integral of n is the exact sum of the spheres' volumes in the box. One sphere: exact.
        let p = reach.len();
        let inside: f64 = reach.iter().map(|&s| sphere_box_volume(&pos[s], rad[s], &b.lo, &b.hi)).sum();
        let low = lo * vol + (g(holds + 1) - lo) * inside;
        let high = lo * vol + (hi - lo) / p as f64 * inside;
        return (0.5 * (low + high), 0.5 * (high - low));
    }
    let mid = 0.5 * (b.lo + b.hi);
    let (mut v, mut e) = (0.0, 0.0);
    for octant in 0..8 {
        let pick = |k: usize, bit: usize| if octant >> bit & 1 == 0 { (b.lo[k], mid[k]) } else { (mid[k], b.hi[k]) };
        let (x, y, z) = (pick(0, 0), pick(1, 1), pick(2, 2));
        let child = Aabb::new(Vec3::new(x.0, y.0, z.0), Vec3::new(x.1, y.1, z.1));
        let (cv, ce) = integrate(&child, pos, rad, &reach, holds, depth + 1);
        v += cv;
        e += ce;
    }
    (v, e)
}

/// The correction of [`TripleCorrection`] for `p` on `grid`, given the overlapping pairs
/// (`i < j`, sorted).
pub(crate) fn triple_correction(p: &Packing, grid: &CuboidGrid, pairs: &[(usize, usize)]) -> TripleCorrection {
    let (pos, rad) = (p.positions(), p.radii());
    let n_cells = grid.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); pos.len()];
    for &(i, j) in pairs {
        adj[i].push(j);
        adj[j].push(i);
    }
    for a in &mut adj {
        a.sort_unstable();
    }
    // Every triple i < j < k of pairwise-overlapping spheres, with the box its common
    // region lies in.
    let container = p.container();
    let mut regions: Vec<(Aabb, [usize; 3])> = Vec::new();
    for &(i, j) in pairs {
        let (a, b) = (&adj[i], &adj[j]);
        let (mut x, mut y) = (0, 0);
        while x < a.len() && y < b.len() {
            match a[x].cmp(&b[y]) {
                std::cmp::Ordering::Less => x += 1,
                std::cmp::Ordering::Greater => y += 1,
                std::cmp::Ordering::Equal => {
                    let k = a[x];
                    if k > j {
                        let lens = |a: usize, b: usize| lens_box(&pos[a], rad[a], &pos[b], rad[b]);
                        let r = lens(i, j)
                            .and_then(|r| intersect(&r, &lens(i, k)?))
                            .and_then(|r| intersect(&r, &lens(j, k)?))
                            .and_then(|r| intersect(&r, &container));
                        if let Some(r) = r {
                            regions.push((r, [i, j, k]));
                        }
                    }
                    x += 1;
                    y += 1;
                }
            }
        }
    }
    let triples = regions.len();
    if regions.is_empty() {
        return TripleCorrection { volume: vec![0.0; n_cells], bound: vec![0.0; n_cells], triples };
    }
    // Voxels of half the smallest radius of the spheres in triples, each with the spheres of
    // the triples whose region touches it: every sphere holding a point where m >= 3 is in a
    // triple whose region holds that point.
    let h = 0.5 * regions.iter().flat_map(|(_, t)| t.iter().map(|&s| rad[s])).fold(f64::INFINITY, f64::min);
    let origin = container.lo;
    let index = |x: f64, k: usize| ((x - origin[k]) / h).floor() as i64;
    let mut marks: Vec<([i64; 3], usize)> = Vec::new();
    for (r, t) in &regions {
        let lo = [0, 1, 2].map(|k| index(r.lo[k], k));
        let hi = [0, 1, 2].map(|k| index(r.hi[k], k));
        for a in lo[0]..=hi[0] {
            for b in lo[1]..=hi[1] {
                for c in lo[2]..=hi[2] {
                    for &s in t {
                        marks.push(([a, b, c], s));
                    }
                }
            }
        }
    }
    marks.sort_unstable();
    marks.dedup();
    let mut voxels: Vec<([i64; 3], Vec<usize>)> = Vec::new();
    for (v, s) in marks {
        match voxels.last_mut() {
            Some((w, list)) if *w == v => list.push(s),
            _ => voxels.push((v, vec![s])),
        }
    }
    let integrate_voxel = |k: usize, sink: &mut dyn FnMut(usize, f64, f64)| {
        let (v, spheres) = &voxels[k];
        let lo = origin + Vec3::new(v[0] as f64, v[1] as f64, v[2] as f64) * h;
        let Some(voxel) = intersect(&Aabb::new(lo, lo + Vec3::repeat(h)), &container) else { return };
        let Some(range) = grid.cells_touched(&voxel.lo, &voxel.hi) else { return };
        for ci in range[0].0..=range[0].1 {
            for cj in range[1].0..=range[1].1 {
                for ck in range[2].0..=range[2].1 {
                    let cell = Aabb::new(
                        Vec3::new(grid.plane(0, ci), grid.plane(1, cj), grid.plane(2, ck)),
                        Vec3::new(grid.plane(0, ci + 1), grid.plane(1, cj + 1), grid.plane(2, ck + 1)),
                    );
                    if let Some(piece) = intersect(&voxel, &cell) {
                        let (val, err) = integrate(&piece, pos, rad, spheres, 0, 0);
                        sink(grid.flat(ci, cj, ck), val, err);
                    }
                }
            }
        }
    };
    // Values in the first n_cells bins, bounds in the next.
    let both = accumulate(voxels.len(), 2 * n_cells, |k, acc| {
        integrate_voxel(k, &mut |c, v, e| {
            acc[c] += v;
            acc[n_cells + c] += e;
        })
    });
    let (volume, bound) = both.split_at(n_cells);
    TripleCorrection { volume: volume.to_vec(), bound: bound.to_vec(), triples }
}
