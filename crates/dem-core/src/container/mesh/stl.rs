//! STL files (binary and ASCII) read with `stl_io`, scaled to metres and moved.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use std::path::Path;

/// The vertices (m: the file's times `scale`, plus `origin`) and triangles of the STL file at
/// `path`; `field` names it in errors.
pub fn read(path: &Path, scale: f64, origin: Vec3, field: &str) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
    let name = path.display();
    let mut f = std::fs::File::open(path).map_err(|e| DemError::invalid(field, format!("{name}: {e}")))?;
    let mesh = stl_io::read_stl(&mut f)
        .map_err(|e| DemError::invalid(field, format!("{name}: not a readable STL file: {e}")))?;
    let vertices: Vec<Vec3> =
        mesh.vertices.iter().map(|v| Vec3::new(v[0] as f64, v[1] as f64, v[2] as f64) * scale + origin).collect();
    if let Some(v) = vertices.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(DemError::invalid(field, format!("{name}: a vertex is not finite: {:?}", [v.x, v.y, v.z])));
    }
    let triangles = mesh.faces.iter().map(|f| f.vertices.map(|v| v as u32)).collect::<Vec<_>>();
    if triangles.is_empty() {
        return Err(DemError::invalid(field, format!("{name}: no triangles")));
    }
    Ok((vertices, triangles))
}

/// Writes the triangles as a binary STL (f32 vertices, normals from the vertex order).
pub fn write_binary(path: &Path, vertices: &[Vec3], triangles: &[[u32; 3]]) -> std::io::Result<()> {
    let v = |i: u32| {
        let p = vertices[i as usize];
        stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
    };
    let tris: Vec<stl_io::Triangle> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(&(c - a)).normalize();
            stl_io::Triangle { normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]), vertices: t.map(v) }
        })
        .collect();
    let mut f = std::fs::File::create(path)?;
    stl_io::write_stl(&mut f, tris.iter())
}
