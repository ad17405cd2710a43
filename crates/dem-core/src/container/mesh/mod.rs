//! A closed triangle mesh as a container's wall (read from STL, [`stl`]; checked by
//! [`topology`]). Its queries (closest points on triangles, inside tests, distances) are
//! parry's, on its BVH; `grid` lists the triangles near each cell of space for the force
//! pass.
//!
//! Contacts of a sphere with the mesh ([`MeshWall::contacts`]): each triangle within reach
//! gives its closest point and the feature it lies on (the face's interior, an edge, a
//! vertex), and the contact is the flat-wall law at that point. Every face contact counts
//! (two faces of a concave corner both push). An edge or vertex contact counts once, under
//! its feature's key, and:
//! - on a convex or flat edge (or a vertex all of whose edges are), only when every
//!   triangle around the feature finds its closest point on it: a sphere over a ridge
//!   touches it once, not once per triangle, and a sphere over a flat join, whose closest
//!   point on one triangle is inside that face, takes no extra contact from its neighbour;
//! - on a concave edge (or a vertex with one), always: there the sphere does cross the
//!   neighbour's triangle at its edge, and dropping that contact would make it appear with a
//!   finite overlap when the closest point moves into the face (a force jump that pumps
//!   energy into a bed at rest).
//!
//! Every contact starts at zero overlap and the rule's switches happen where two features
//! give the same point, so the force is continuous along any path.

pub mod grid;
pub mod stl;
pub mod topology;

use crate::error::{DemError, Result};
use crate::math::{Aabb, Vec3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::{PointQuery, PointQueryWithLocation};
use parry3d_f64::shape::{TriMesh, TriMeshFlags, Triangle, TrianglePointLocation};

/// Most contacts one sphere has with a mesh at once (beyond: the farthest are dropped).
pub const MAX_CONTACTS: usize = 8;
/// One triangle within reach: its feature's key, overlap, normal, whether it is its face's
/// interior, and the closest point.
type Found = (u32, f64, Vec3, bool, Vec3);

thread_local! {
    /// Each thread's list of the triangles within reach of the sphere it weighs (every one:
    /// a fan of triangles about a vertex, as an STL's floor often is, puts them all within
    /// reach of a sphere over it), kept between calls so that no call allocates or clears
    /// more than it uses.
    static FOUND: std::cell::RefCell<Vec<Found>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A closed, outward-oriented triangle mesh.
#[derive(Clone)]
pub struct MeshWall {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    edges: topology::Edges,
    mesh: TriMesh,
    /// Per triangle: its outward unit normal and the plane's offset (n . x for x on it).
    planes: Vec<(Vec3, f64)>,
    /// Per triangle: a ball holding it (its centroid, the farthest vertex's distance).
    balls: Vec<(Vec3, f64)>,
    /// Per edge, then per vertex: whether it is concave seen from inside.
    concave: Vec<bool>,
    volume: f64,
    bounds: Aabb,
    file: String,
}

impl std::fmt::Debug for MeshWall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MeshWall({}: {} triangles, volume {:e} m^3)", self.file, self.triangles.len(), self.volume)
    }
}

impl PartialEq for MeshWall {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.triangles == other.triangles
    }
}

fn p(v: &Vec3) -> PVec {
    PVec::new(v.x, v.y, v.z)
}
fn v(p: PVec) -> Vec3 {
    Vec3::new(p.x, p.y, p.z)
}

/// One contact of a sphere with the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshContact {
    /// The feature's key: a triangle's index for its face, then edges, then vertices.
    pub key: u32,
    /// Overlap, m (negative: apart, within reach).
    pub overlap: f64,
    /// Unit normal from the sphere's centre towards the wall.
    pub normal: Vec3,
}

impl MeshWall {
    /// The mesh of `vertices` (m) and `triangles`, checked ([`topology::check`]); `field` and
    /// `file` name it in errors.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>, field: &str, file: &str) -> Result<Self> {
        let edges = topology::check(&vertices, &triangles, field, file)?;
        let volume = topology::signed_volume(&vertices, &triangles);
        let pv: Vec<PVec> = vertices.iter().map(p).collect();
        let flags = TriMeshFlags::ORIENTED | TriMeshFlags::HALF_EDGE_TOPOLOGY;
        let mesh = TriMesh::with_flags(pv, triangles.clone(), flags)
            .map_err(|e| DemError::invalid(field, format!("{file}: {e}")))?;
        let lo = vertices.iter().fold(Vec3::repeat(f64::INFINITY), |m, x| m.inf(x));
        let hi = vertices.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |m, x| m.sup(x));
        let planes: Vec<(Vec3, f64)> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                let n = (b - a).cross(&(c - a)).normalize();
                (n, n.dot(&a))
            })
            .collect();
        let balls = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                let m = (a + b + c) / 3.0;
                (m, (a - m).norm().max((b - m).norm()).max((c - m).norm()))
            })
            .collect();
        // An edge is concave when the far vertex of one triangle lies on the inner side of the
        // other's plane (beyond rounding: a flat join is not); a vertex when one of its edges is.
        let scale = (hi - lo).norm();
        let mut concave = vec![false; edges.count + vertices.len()];
        let mut first: Vec<Option<(usize, u32)>> = vec![None; edges.count];
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let e = edges.of_triangle[t][k] as usize;
                let far = tri[(k + 2) % 3];
                match first[e] {
                    None => first[e] = Some((t, far)),
                    Some((t0, far0)) => {
                        let (n0, d0) = planes[t0];
                        let (n1, d1) = planes[t];
                        let inner = |n: Vec3, d: f64, w: u32| n.dot(&vertices[w as usize]) - d < -1e-9 * scale;
                        if inner(n0, d0, far) || inner(n1, d1, far0) {
                            concave[e] = true;
                            let (u, v) = (tri[k], tri[(k + 1) % 3]);
                            concave[edges.count + u as usize] = true;
                            concave[edges.count + v as usize] = true;
                        }
                    }
                }
            }
        }
        let bounds = Aabb::new(lo, hi);
        Ok(MeshWall { vertices, triangles, edges, mesh, planes, balls, concave, volume, bounds, file: file.into() })
    }

    /// The vertices, m.
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// The triangles (vertex indices, counter-clockwise seen from outside).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The enclosed volume, m^3.
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// The bounding box of the vertices.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The file it was read from.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Distance from `x` to the surface, positive inside.
    pub fn signed_distance(&self, x: &Vec3) -> f64 {
        let proj = self.mesh.project_local_point(p(x), false);
        let d = (v(proj.point) - x).norm();
        if proj.is_inside { d } else { -d }
    }

    fn triangle(&self, t: u32) -> Triangle {
        let [a, b, c] = self.triangles[t as usize].map(|i| p(&self.vertices[i as usize]));
        Triangle::new(a, b, c)
    }

    /// Distance from `x` to triangle `t`.
    pub fn triangle_distance(&self, t: u32, x: &Vec3) -> f64 {
        let proj = self.triangle(t).project_local_point(p(x), false);
        (v(proj.point) - x).norm()
    }

    /// Calls `f(triangle)` for the triangles whose bounding boxes come within `margin` of the
    /// box `b` (a superset of those within `margin`).
    pub(crate) fn triangles_near(&self, b: &Aabb, margin: f64, mut f: impl FnMut(u32)) {
        let lo = b.lo - Vec3::repeat(margin);
        let hi = b.hi + Vec3::repeat(margin);
        let query = parry3d_f64::bounding_volume::Aabb::new(p(&lo), p(&hi));
        for leaf in self.mesh.bvh().intersect_aabb(&query) {
            f(leaf);
        }
    }

    /// The contacts of a sphere at `x` of radius `r` with the triangles `candidates`, those
    /// within `reach` beyond touch, by the rule of the module documentation; returns how many
    /// it wrote into `out`.
    pub fn contacts(
        &self,
        x: &Vec3,
        r: f64,
        reach: f64,
        candidates: &[u32],
        out: &mut [MeshContact; MAX_CONTACTS],
    ) -> usize {
        FOUND.with_borrow_mut(|found| {
            found.clear();
            self.within_reach(x, r, reach, candidates, found);
            self.select(found, r, out)
        })
    }

    /// The triangles among `candidates` within `reach` of the sphere, into `found`.
    fn within_reach(&self, x: &Vec3, r: f64, reach: f64, candidates: &[u32], found: &mut Vec<Found>) {
        let (t_count, e_count) = (self.triangles.len() as u32, self.edges.count as u32);
        for &t in candidates {
            // Far from the triangle's plane or from a ball holding it: far from the triangle
            // (most candidates; the second drops a fan's far triangles, coplanar with the near).
            let (plane_n, plane_d) = self.planes[t as usize];
            let (centre, radius) = self.balls[t as usize];
            let within = r + reach;
            if (plane_n.dot(x) - plane_d).abs() >= within || (x - centre).norm_squared() >= (radius + within).powi(2) {
                continue;
            }
            let tri = self.triangle(t);
            let (proj, loc) = tri.project_local_point_and_get_location(p(x), false);
            let q = v(proj.point);
            let d = q - x;
            let dist = d.norm();
            if dist >= r + reach {
                continue;
            }
            let tri_idx = self.triangles[t as usize];
            let (key, face) = match loc {
                TrianglePointLocation::OnEdge(i, _) => {
                    // parry's edges: 0 = AB, 1 = BC, 2 = AC; ours: AB, BC, CA.
                    (t_count + self.edges.of_triangle[t as usize][i as usize], false)
                }
                TrianglePointLocation::OnVertex(i) => (t_count + e_count + tri_idx[i as usize], false),
                _ => (t, true),
            };
            let outward = plane_n;
            // The centre behind a face (it passed through): pushed back along the normal.
            let behind = face && (x - q).dot(&outward) > 0.0;
            let (overlap, normal) =
                if dist > 1e-12 * r && !behind { (r - dist, d / dist) } else { (r + dist, outward) };
            found.push((key, overlap, normal, face, q));
        }
    }

    /// The contacts of the rule of the module documentation among `found`, into `out`.
    fn select(&self, found: &[Found], r: f64, out: &mut [MeshContact; MAX_CONTACTS]) -> usize {
        let (t_count, e_count) = (self.triangles.len() as u32, self.edges.count as u32);
        let n = found.len();
        let valence = |key: u32| -> usize {
            if key < t_count + e_count {
                2
            } else {
                self.edges.vertex_valence[(key - t_count - e_count) as usize] as usize
            }
        };
        let mut m = 0;
        let mut kept = [Vec3::zeros(); MAX_CONTACTS];
        for k in 0..n {
            let (key, overlap, normal, face, q) = found[k];
            // Two triangles whose closest points coincide touch at their common boundary: one
            // contact (a point exactly over a shared edge may read as inside both faces).
            if kept[..m].iter().any(|p| (p - q).norm() <= 1e-9 * r) {
                continue;
            }
            if !face {
                // Once per feature; on a convex one, only when every triangle around it agrees.
                if found[..k].iter().any(|f| f.0 == key) {
                    continue;
                }
                let concave = self.concave[(key - t_count) as usize];
                if !concave && found[..n].iter().filter(|f| f.0 == key).count() < valence(key) {
                    continue;
                }
            }
            if m < MAX_CONTACTS {
                out[m] = MeshContact { key, overlap, normal };
                kept[m] = q;
                m += 1;
            }
        }
        m
    }

    /// A sphere's contacts as [`MeshWall::contacts`] finds them among the triangles near it.
    pub fn contacts_near(&self, x: &Vec3, r: f64, reach: f64, out: &mut [MeshContact; MAX_CONTACTS]) -> usize {
        let mut near = Vec::new();
        self.triangles_near(&Aabb::new(*x, *x), r + reach, |t| near.push(t));
        self.contacts(x, r, reach, &near, out)
    }

    /// The radius of the largest sphere that fits inside, estimated on a grid of `k^3` points
    /// over the bounds (for the check that the particles fit).
    pub fn largest_fit(&self, k: usize) -> f64 {
        let s = self.bounds.size();
        let mut best: f64 = 0.0;
        for i in 0..k {
            for j in 0..k {
                for l in 0..k {
                    let f = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) / k as f64;
                    let x = self.bounds.lo + s.component_mul(&f);
                    best = best.max(self.signed_distance(&x));
                }
            }
        }
        best
    }
}

/// A regular `n`-gon prism about the z axis (radius `r` to its vertices, floor 0, top `h`),
/// closed and outward: a mesh cylinder for the tests.
#[cfg(test)]
pub(crate) fn polygon_cylinder(n: usize, r: f64, h: f64) -> MeshWall {
    let mut v = vec![Vec3::zeros(), Vec3::new(0.0, 0.0, h)];
    for z in [0.0, h] {
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            v.push(Vec3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    let (bot, top) = (|k: usize| (2 + k % n) as u32, |k: usize| (2 + n + k % n) as u32);
    let mut t = Vec::new();
    for k in 0..n {
        t.push([0, bot(k + 1), bot(k)]);
        t.push([bot(k), bot(k + 1), top(k + 1)]);
        t.push([bot(k), top(k + 1), top(k)]);
        t.push([1, top(k), top(k + 1)]);
    }
    MeshWall::new(v, t, "test", "polygon cylinder").unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_polygon_cylinder_has_the_polygons_volume_and_distances() {
        let (n, r, h) = (256, 1.0, 2.0);
        let m = polygon_cylinder(n, r, h);
        // The n-gon's area exactly; the circle's less its known deficit.
        let polygon = 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin();
        assert!((m.volume() / (polygon * h) - 1.0).abs() < 1e-12, "{}", m.volume());
        let deficit = 1.0 - polygon / (PI * r * r);
        assert!((m.volume() / (PI * r * r * h) - (1.0 - deficit)).abs() < 1e-12);
        // Signed distances: the cylinder's within the polygon's sagitta r (1 - cos(pi / n)).
        let sagitta = r * (1.0 - (PI / n as f64).cos());
        for x in
            [Vec3::new(0.3, 0.2, 1.0), Vec3::new(0.95, 0.0, 0.7), Vec3::new(-0.5, 0.5, 1.9), Vec3::new(1.2, 0.0, 1.0)]
        {
            let want = (r - x.xy().norm()).min(x.z).min(h - x.z);
            let got = m.signed_distance(&x);
            assert!((got - want).abs() <= sagitta + 1e-12, "{x:?}: {got} vs {want}");
        }
    }

    #[test]
    fn open_inconsistent_and_inverted_meshes_are_refused() {
        let m = polygon_cylinder(8, 1.0, 1.0);
        let (v, t) = (m.vertices().to_vec(), m.triangles().to_vec());
        let err = |t: Vec<[u32; 3]>| MeshWall::new(v.clone(), t, "container.mesh", "die.stl").unwrap_err().to_string();
        assert!(err(t[1..].to_vec()).contains("container.mesh: die.stl: the edge from"), "{}", err(t[1..].to_vec()));
        assert!(err(t[1..].to_vec()).contains("the mesh is not closed"));
        let mut one = t.clone();
        one[3] = [one[3][0], one[3][2], one[3][1]];
        assert!(err(one).contains("not consistently oriented"));
        let inverted: Vec<[u32; 3]> = t.iter().map(|x| [x[0], x[2], x[1]]).collect();
        assert!(err(inverted).contains("the normals point inwards"));
        let mut degenerate = t.clone();
        degenerate[0] = [degenerate[0][0], degenerate[0][0], degenerate[0][2]];
        assert!(err(degenerate).contains("degenerate"));
    }

    fn contacts(m: &MeshWall, x: Vec3, r: f64) -> Vec<MeshContact> {
        let mut out = [MeshContact { key: 0, overlap: 0.0, normal: Vec3::zeros() }; MAX_CONTACTS];
        let n = m.contacts_near(&x, r, 0.0, &mut out);
        out[..n].to_vec()
    }

    #[test]
    fn each_feature_touched_counts_once() {
        let m = polygon_cylinder(64, 1.0, 1.0);
        let r = 0.1;
        // On the floor away from everything: one face contact, overlap 0.01, normal -z.
        let c = contacts(&m, Vec3::new(0.2, 0.13, 0.09), r);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].overlap - 0.01).abs() < 1e-12 && (c[0].normal - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        // Over an edge of the floor's fan (flat, shared by two triangles): still one.
        let a = 2.0 * PI * 5.0 / 64.0;
        assert_eq!(contacts(&m, Vec3::new(0.5 * a.cos(), 0.5 * a.sin(), 0.09), r).len(), 1);
        // At and near the floor's centre, where its 64 triangles meet: one contact still (all
        // 64 are within reach; a list cut short dropped the one holding the sphere).
        for x in [Vec3::new(0.0, 0.0, 0.09), Vec3::new(0.01, 0.003, 0.09)] {
            let c = contacts(&m, x, r);
            assert_eq!(c.len(), 1, "{x:?}: {c:?}");
            assert!((c[0].overlap - 0.01).abs() < 1e-12, "{c:?}");
        }
        // In the floor's corner with the side wall (a concave edge): the floor and the wall.
        let c = contacts(&m, Vec3::new(0.0, 0.0, 0.09) + Vec3::new(1.0, 0.0, 0.0) * (1.0 - 0.095), r);
        assert!(c.len() >= 2 && c.iter().any(|c| c.normal.z < -0.99) && c.iter().any(|c| c.normal.x > 0.99), "{c:?}");
    }

    #[test]
    fn a_sphere_over_a_convex_ridge_touches_it_once() {
        // A stepped die (a 32-gon 0.5 up to 1, a 32-gon 1 up to 2): the step's inner rim is a
        // ridge seen from inside; a sphere resting on it, over the rim, touches it once.
        let mut v = Vec::new();
        let n = 32;
        let ring = |v: &mut Vec<Vec3>, r: f64, z: f64| {
            let first = v.len() as u32;
            for k in 0..n {
                let a = 2.0 * PI * k as f64 / n as f64;
                v.push(Vec3::new(r * a.cos(), r * a.sin(), z));
            }
            first
        };
        v.push(Vec3::zeros());
        v.push(Vec3::new(0.0, 0.0, 2.0));
        let (b, lt, so, tp) =
            (ring(&mut v, 0.5, 0.0), ring(&mut v, 0.5, 1.0), ring(&mut v, 1.0, 1.0), ring(&mut v, 1.0, 2.0));
        let mut t = Vec::new();
        for k in 0..n as u32 {
            let j = (k + 1) % n as u32;
            t.push([0, b + j, b + k]);
            t.extend([[b + k, b + j, lt + j], [b + k, lt + j, lt + k]]);
            t.extend([[lt + k, lt + j, so + j], [lt + k, so + j, so + k]]);
            t.extend([[so + k, so + j, tp + j], [so + k, tp + j, tp + k]]);
            t.push([1, tp + k, tp + j]);
        }
        let m = MeshWall::new(v, t, "test", "stepped").unwrap();
        let a = 2.0 * PI * 0.37 / n as f64;
        let rim = Vec3::new(0.5 * a.cos(), 0.5 * a.sin(), 1.0);
        let x = rim + Vec3::new(0.0, 0.0, 0.099);
        let c = contacts(&m, x, 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].overlap - 0.001).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn binary_and_ascii_stl_read_back() {
        let m = polygon_cylinder(16, 2.0, 3.0);
        let d = std::env::temp_dir().join(format!("dem-stl-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let b = d.join("c.stl");
        stl::write_binary(&b, m.vertices(), m.triangles()).unwrap();
        let (v, t) = stl::read(&b, 0.5, Vec3::new(1.0, 0.0, 0.0), "container.mesh").unwrap();
        let back = MeshWall::new(v, t, "container.mesh", "c.stl").unwrap();
        // f32 vertices: the volume to single precision; scaled by 0.5^3, moved by +x.
        assert!((back.volume() / (m.volume() / 8.0) - 1.0).abs() < 1e-6);
        assert!((back.bounds().lo.x - (1.0 - 1.0)).abs() < 1e-6);
        let mut ascii = String::from("solid c\n");
        for tri in m.triangles() {
            ascii += "  facet normal 0 0 0\n    outer loop\n";
            for &i in tri {
                let p = m.vertices()[i as usize];
                ascii += &format!("      vertex {:e} {:e} {:e}\n", p.x as f32, p.y as f32, p.z as f32);
            }
            ascii += "    endloop\n  endfacet\n";
        }
        ascii += "endsolid c\n";
        let a = d.join("a.stl");
        std::fs::write(&a, ascii).unwrap();
        let (v, t) = stl::read(&a, 1.0, Vec3::zeros(), "container.mesh").unwrap();
        assert!((MeshWall::new(v, t, "f", "a").unwrap().volume() / m.volume() - 1.0).abs() < 1e-6);
        let err = stl::read(&d.join("none.stl"), 1.0, Vec3::zeros(), "container.mesh").unwrap_err().to_string();
        assert!(err.starts_with("container.mesh: ") && err.contains("none.stl"), "{err}");
    }
}
