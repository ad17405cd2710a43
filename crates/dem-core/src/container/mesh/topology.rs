//! What makes a triangle mesh a container: closed (every edge shared by exactly two
//! triangles), consistently oriented (the two traverse their edge in opposite directions),
//! no degenerate triangle, and outward normals (positive signed volume). Each refusal names
//! the field and the file, and where the mesh fails.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use std::collections::HashMap;

/// The mesh's edges: the id of each triangle's three edges (AB, BC, CA) and the number of
/// triangles around each vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct Edges {
    /// Per triangle, the ids of its edges AB, BC, CA.
    pub of_triangle: Vec<[u32; 3]>,
    /// Number of edges.
    pub count: usize,
    /// Per vertex, how many triangles hold it.
    pub vertex_valence: Vec<u32>,
}

/// Checks a mesh (`field` and `file` name it in errors) and numbers its edges.
pub fn check(vertices: &[Vec3], triangles: &[[u32; 3]], field: &str, file: &str) -> Result<Edges> {
    let bad = |why: String| DemError::invalid(field, format!("{file}: {why}"));
    if triangles.len() < 4 {
        return Err(bad(format!("{} triangles cannot close a volume (at least 4)", triangles.len())));
    }
    let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * triangles.len());
    let mut vertex_valence = vec![0u32; vertices.len()];
    for (t, tri) in triangles.iter().enumerate() {
        if tri.iter().any(|&v| v as usize >= vertices.len()) {
            return Err(bad(format!("triangle {t} names a vertex beyond the {} vertices", vertices.len())));
        }
        let [a, b, c] = tri.map(|v| vertices[v as usize]);
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || (b - a).cross(&(c - a)).norm() == 0.0 {
            return Err(bad(format!("triangle {t} is degenerate (zero area) at {:?}", [a.x, a.y, a.z])));
        }
        for v in tri {
            vertex_valence[*v as usize] += 1;
        }
        for (u, v) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])] {
            if let Some(other) = directed.insert((u, v), t) {
                let p = vertices[u as usize];
                return Err(bad(format!(
                    "triangles {other} and {t} run along their shared edge at {:?} in the same direction: \
                     the triangles are not consistently oriented (or the edge has more than two)",
                    [p.x, p.y, p.z]
                )));
            }
        }
    }
    let mut id: HashMap<(u32, u32), u32> = HashMap::with_capacity(directed.len() / 2 + 1);
    let mut of_triangle = Vec::with_capacity(triangles.len());
    for tri in triangles {
        let mut ids = [0u32; 3];
        for (k, (u, v)) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])].into_iter().enumerate() {
            if !directed.contains_key(&(v, u)) {
                let (p, q) = (vertices[u as usize], vertices[v as usize]);
                return Err(bad(format!(
                    "the edge from {:?} to {:?} belongs to one triangle only: the mesh is not closed (a hole, or \
                     vertices that do not match exactly)",
                    [p.x, p.y, p.z],
                    [q.x, q.y, q.z]
                )));
            }
            let key = (u.min(v), u.max(v));
            let next = id.len() as u32;
            ids[k] = *id.entry(key).or_insert(next);
        }
        of_triangle.push(ids);
    }
    let volume = signed_volume(vertices, triangles);
    if !volume.is_finite() {
        return Err(bad(format!("the enclosed volume is not finite ({volume}): coordinates too large")));
    }
    if volume <= 0.0 {
        return Err(bad(format!(
            "the normals point inwards (signed volume {volume:e} m^3): the triangles must turn counter-clockwise \
             seen from outside; reverse every triangle's vertex order"
        )));
    }
    Ok(Edges { of_triangle, count: id.len(), vertex_valence })
}

/// The volume the triangles enclose, positive when their normals point out (the divergence
/// theorem over tetrahedra from the origin, about the centroid of the vertices for rounding).
pub fn signed_volume(vertices: &[Vec3], triangles: &[[u32; 3]]) -> f64 {
    let o = vertices.iter().sum::<Vec3>() / vertices.len().max(1) as f64;
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| vertices[v as usize] - o);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}
