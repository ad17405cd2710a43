//! Containers beyond the box: a side wall that replaces the box's four x/y faces (a
//! [`Cylinder`]) or all six (a closed triangle [`mesh`]). The box stays: it is the
//! container's bounding box, its floor and top plate are the cylinder's floor and lid, and
//! everything that works on the box (the neighbour grid, the plate's motion, the result's
//! `bounds`) works on it unchanged. A box case has no [`Shape`] and pays for none: the step
//! matches the shape once per force pass, outside the particle loop (`crate::step`).
//!
//! The domain is what is inside the side wall and inside the box (above the floor, below
//! the plate): placement puts spheres wholly inside it, the analysis measures it.

pub mod cylinder;
pub mod mesh;

pub use cylinder::Cylinder;
pub use mesh::MeshWall;

use crate::math::{Aabb, Vec3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The side wall of a container that is not a plain box (serialised as its
/// [`ShapeRecord`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "ShapeRecord", try_from = "ShapeRecord")]
pub enum Shape {
    /// A vertical cylinder; the box's floor and top are its floor and lid.
    Cylinder(Cylinder),
    /// A closed triangle mesh; the box is its bounding box, every face off.
    Mesh(Arc<MeshWall>),
}

impl Shape {
    /// Name of the kind, as the case file spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Cylinder(_) => "cylinder",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// Distance from `p` to the side wall, positive inside (the box's faces aside).
    #[inline]
    pub fn clearance(&self, p: &Vec3) -> f64 {
        match self {
            Shape::Cylinder(c) => c.clearance(p),
            Shape::Mesh(m) => m.signed_distance(p),
        }
    }

    /// Distance from `p` to the nearest wall of the container in `bounds` whose faces
    /// `active` are walls (the side wall and the box's), positive inside.
    pub fn wall_distance(&self, p: &Vec3, bounds: &Aabb, active: &[bool; 6]) -> f64 {
        let mut d = self.clearance(p);
        for (face, &(axis, side)) in crate::walls::FACES.iter().enumerate() {
            if active[face] {
                let plane = if side < 0.0 { bounds.lo[axis] } else { bounds.hi[axis] };
                d = d.min(side * (plane - p[axis]));
            }
        }
        d
    }

    /// Whether a sphere at `p` of radius `r` lies wholly inside the side wall.
    #[inline]
    pub fn holds(&self, p: &Vec3, r: f64) -> bool {
        self.clearance(p) >= r
    }

    /// Volume of the domain inside the box `bounds`, m^3: closed form for a cylinder; a mesh's
    /// signed volume when `bounds` holds it, else by octree ([`crate::analysis::domain`]).
    pub fn volume(&self, bounds: &Aabb) -> f64 {
        match self {
            Shape::Cylinder(c) => {
                let h = (bounds.hi.z - bounds.lo.z).max(0.0);
                c.rectangle_area(bounds.lo.x, bounds.hi.x, bounds.lo.y, bounds.hi.y) * h
            }
            Shape::Mesh(m) => {
                let mb = m.bounds();
                if (0..3).all(|k| bounds.lo[k] <= mb.lo[k] && bounds.hi[k] >= mb.hi[k]) {
                    m.volume()
                } else {
                    crate::analysis::domain::octree_volume(self, bounds, crate::analysis::domain::CELL_DEPTH).0
                }
            }
        }
    }

    /// Area over which the plate presses, m^2 (the domain's cross-section under it).
    pub fn plate_area(&self, bounds: &Aabb) -> f64 {
        match self {
            Shape::Cylinder(c) => c.rectangle_area(bounds.lo.x, bounds.hi.x, bounds.lo.y, bounds.hi.y),
            // No plate presses on a mesh (its walls are all triangles): its mean cross-section.
            Shape::Mesh(m) => m.volume() / m.bounds().size().z,
        }
    }

    /// What the result file and the reports say of it.
    pub fn describe(&self, bounds: &Aabb) -> ContainerInfo {
        match self {
            Shape::Cylinder(c) => ContainerInfo {
                kind: "cylinder".into(),
                center: Some(c.center),
                radius: Some(c.radius),
                floor: bounds.lo.z,
                height: bounds.hi.z - bounds.lo.z,
                volume: self.volume(bounds),
                mesh_file: None,
                triangles: None,
            },
            Shape::Mesh(m) => ContainerInfo {
                kind: "mesh".into(),
                center: None,
                radius: None,
                floor: bounds.lo.z,
                height: bounds.hi.z - bounds.lo.z,
                volume: self.volume(bounds),
                mesh_file: Some(m.file().to_string()),
                triangles: Some(m.triangles().len()),
            },
        }
    }
}

/// A side wall as a file stores it: its geometry (JSON) and, for a mesh, its vertices and
/// triangles (datasets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeRecord {
    /// The geometry.
    pub geometry: ShapeGeometry,
    /// A mesh's vertices (m) and triangles (vertex indices, outward by the right hand).
    #[serde(default)]
    pub mesh: Option<(Vec<Vec3>, Vec<[u32; 3]>)>,
}

impl From<Shape> for ShapeRecord {
    fn from(s: Shape) -> Self {
        s.record()
    }
}

impl TryFrom<ShapeRecord> for Shape {
    type Error = crate::error::DemError;
    fn try_from(r: ShapeRecord) -> crate::error::Result<Shape> {
        Shape::from_record(r)
    }
}

/// The geometry of a side wall, less a mesh's arrays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ShapeGeometry {
    /// A cylinder.
    Cylinder(Cylinder),
    /// A mesh, with the file it was read from.
    Mesh {
        /// The STL file.
        file: String,
    },
}

impl Shape {
    /// The record a file stores.
    pub fn record(&self) -> ShapeRecord {
        match self {
            Shape::Cylinder(c) => ShapeRecord { geometry: ShapeGeometry::Cylinder(*c), mesh: None },
            Shape::Mesh(m) => ShapeRecord {
                geometry: ShapeGeometry::Mesh { file: m.file().to_string() },
                mesh: Some((m.vertices().to_vec(), m.triangles().to_vec())),
            },
        }
    }

    /// The side wall of a record, checked as when it was made.
    pub fn from_record(r: ShapeRecord) -> crate::error::Result<Shape> {
        match r.geometry {
            ShapeGeometry::Cylinder(c) => {
                crate::error::require_positive("container.radius", c.radius)?;
                Ok(Shape::Cylinder(c))
            }
            ShapeGeometry::Mesh { file } => {
                let Some((vertices, triangles)) = r.mesh else {
                    return Err(crate::error::DemError::invalid(
                        "container.mesh",
                        "a mesh record without its triangles",
                    ));
                };
                Ok(Shape::Mesh(Arc::new(MeshWall::new(vertices, triangles, "container.mesh", &file)?)))
            }
        }
    }
}

/// The kind and dimensions of a container, as `dem check`, the result file and Python give
/// them (a box: its corners are `bounds`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContainerInfo {
    /// `box`, `cylinder` or `mesh`.
    pub kind: String,
    /// Cylinder: the axis's x, y, m.
    #[serde(default)]
    pub center: Option<[f64; 2]>,
    /// Cylinder: inner radius, m.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Height of the floor (the box's, or the mesh's lowest point), m.
    pub floor: f64,
    /// Height from the floor to the top (lid, plate or the mesh's highest point), m.
    pub height: f64,
    /// Volume of the domain, m^3.
    pub volume: f64,
    /// Mesh: the STL file it was read from.
    #[serde(default)]
    pub mesh_file: Option<String>,
    /// Mesh: number of triangles.
    #[serde(default)]
    pub triangles: Option<usize>,
}

impl ContainerInfo {
    /// A box container.
    pub fn of_box(bounds: &Aabb) -> Self {
        ContainerInfo {
            kind: "box".into(),
            center: None,
            radius: None,
            floor: bounds.lo.z,
            height: bounds.hi.z - bounds.lo.z,
            volume: bounds.volume(),
            mesh_file: None,
            triangles: None,
        }
    }
}
