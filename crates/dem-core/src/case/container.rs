//! The `[container]` table resolved: the box (the container itself, or the bounding box of
//! a cylinder or mesh), which of its faces are walls, the side wall, and every wall's
//! material, each refusal naming its field.

use super::schema::{ContainerSpec, ShapeKind};
use crate::container::mesh::{MeshWall, stl};
use crate::container::{Cylinder, Shape};
use crate::error::{DemError, Result, require_positive};
use crate::material::WallMaterial;
use crate::math::{Aabb, Vec3};
use crate::walls::{BOTTOM, TOP};
use std::path::Path;
use std::sync::Arc;

/// A resolved container.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedContainer {
    /// The box: the container, or the side wall's bounding box from floor to top.
    pub bounds: Aabb,
    /// Which of the box's faces are walls (-x, +x, -y, +y, floor, top).
    pub active: [bool; 6],
    /// The side wall, if the container is not a plain box.
    pub shape: Option<Shape>,
    /// Materials of the box's faces.
    pub faces: [WallMaterial; 6],
    /// Material of the side wall.
    pub side: Option<WallMaterial>,
}

const FACE_NAMES: [&str; 6] = ["x_min", "x_max", "y_min", "y_max", "floor", "top"];

/// Resolves `c`; `height` reads the final plate height of a result file (`height_from`),
/// `dir` is the case's folder.
pub fn resolve_container(
    c: &ContainerSpec,
    dir: &Path,
    height: super::resolve::HeightReader,
) -> Result<ResolvedContainer> {
    crate::error::require_non_negative("container.wall_friction", c.wall_friction)?;
    crate::error::require_non_negative("container.wall_rolling_friction", c.wall_rolling_friction)?;
    if !c.origin.iter().all(|v| v.is_finite()) {
        return Err(DemError::invalid("container.origin", "must be finite"));
    }
    let base = WallMaterial {
        friction: c.wall_friction,
        rolling_friction: c.wall_rolling_friction,
        ..WallMaterial::default()
    };
    let f = &c.faces;
    let given = [f.x_min, f.x_max, f.y_min, f.y_max, f.floor, f.top];
    let faces = given.map(|w| w.unwrap_or(base));
    for (k, w) in faces.iter().enumerate() {
        w.validate(&format!("container.faces.{}", FACE_NAMES[k]))?;
    }
    let side = f.side.unwrap_or(base);
    side.validate("container.faces.side")?;
    let kind = c.shape;
    refuse_keys_of_other_kinds(c, kind)?;
    let read_height = |floor: f64| -> Result<Option<f64>> {
        c.height_from
            .as_ref()
            .map(|h| {
                height(&dir.join(h))
                    .map(|top| top - floor)
                    .map_err(|e| DemError::invalid("container.height_from", e.to_string()))
            })
            .transpose()
    };
    match kind {
        ShapeKind::Box => {
            if f.side.is_some() {
                return Err(DemError::invalid("container.faces.side", "a box has no side wall: give its faces"));
            }
            let size = c.size.ok_or_else(|| DemError::invalid("container.size", "is missing ([L, W, H], m)"))?;
            let mut size = Vec3::from(size);
            if let Some(h) = read_height(c.origin[2])? {
                size.z = h;
            }
            for (k, axis) in ["L", "W", "H"].iter().enumerate() {
                require_positive(&format!("container.size ({axis})"), size[k])?;
            }
            let lo = Vec3::from(c.origin);
            Ok(ResolvedContainer {
                bounds: Aabb::new(lo, lo + size),
                active: [true; 6],
                shape: None,
                faces,
                side: None,
            })
        }
        ShapeKind::Cylinder => {
            if let Some(axis) = &c.axis
                && axis != "z"
            {
                return Err(DemError::invalid(
                    "container.axis",
                    format!("a cylinder's axis is z (gravity and the lid act along z), got \"{axis}\""),
                ));
            }
            for (k, w) in given.iter().enumerate().take(4) {
                if w.is_some() {
                    return Err(DemError::invalid(
                        format!("container.faces.{}", FACE_NAMES[k]),
                        "a cylinder has no x or y faces: its walls are floor, top (the lid) and side",
                    ));
                }
            }
            let radius = c.radius.ok_or_else(|| DemError::invalid("container.radius", "is missing (m)"))?;
            require_positive("container.radius", radius)?;
            let center = c.center.unwrap_or([0.0, 0.0]);
            if !center.iter().all(|v| v.is_finite()) {
                return Err(DemError::invalid("container.center", "must be finite"));
            }
            let floor = c.floor.unwrap_or(0.0);
            if !floor.is_finite() {
                return Err(DemError::invalid("container.floor", "must be finite"));
            }
            let height = match (read_height(floor)?, c.height) {
                (Some(_), Some(_)) => {
                    return Err(DemError::invalid("container.height", "give height or height_from, not both"));
                }
                (Some(h), None) => h,
                (None, Some(h)) => h,
                (None, None) => return Err(DemError::invalid("container.height", "is missing (m; or height_from)")),
            };
            require_positive("container.height", height)?;
            let lid = c.lid.unwrap_or(true);
            if !lid && f.top.is_some() {
                return Err(DemError::invalid("container.faces.top", "is the lid's material, and lid = false"));
            }
            let cyl = Cylinder { center, radius };
            let mut active = [false; 6];
            active[BOTTOM] = true;
            active[TOP] = lid;
            Ok(ResolvedContainer {
                bounds: cyl.bounds(floor, floor + height),
                active,
                shape: Some(Shape::Cylinder(cyl)),
                faces,
                side: Some(side),
            })
        }
        ShapeKind::Mesh => {
            for (k, w) in given.iter().enumerate() {
                if w.is_some() {
                    return Err(DemError::invalid(
                        format!("container.faces.{}", FACE_NAMES[k]),
                        "a mesh's walls are its triangles: give their material as container.faces.side",
                    ));
                }
            }
            if c.height_from.is_some() {
                return Err(DemError::invalid("container.height_from", "a mesh's height is its own"));
            }
            let file =
                c.mesh.as_ref().ok_or_else(|| DemError::invalid("container.mesh", "is missing (an STL file)"))?;
            let scale = c.mesh_scale.unwrap_or(1.0);
            require_positive("container.mesh_scale", scale)?;
            let path = dir.join(file);
            let (vertices, triangles) = stl::read(&path, scale, Vec3::from(c.origin), "container.mesh")?;
            let mesh = MeshWall::new(vertices, triangles, "container.mesh", &path.display().to_string())?;
            Ok(ResolvedContainer {
                bounds: mesh.bounds(),
                active: [false; 6],
                shape: Some(Shape::Mesh(Arc::new(mesh))),
                faces,
                side: Some(side),
            })
        }
    }
}

/// Refuses the keys of another kind of container than `kind`, naming the first.
fn refuse_keys_of_other_kinds(c: &ContainerSpec, kind: ShapeKind) -> Result<()> {
    let keys: [(&str, bool, &[ShapeKind]); 9] = [
        ("size", c.size.is_some(), &[ShapeKind::Box]),
        ("center", c.center.is_some(), &[ShapeKind::Cylinder]),
        ("axis", c.axis.is_some(), &[ShapeKind::Cylinder]),
        ("radius", c.radius.is_some(), &[ShapeKind::Cylinder]),
        ("floor", c.floor.is_some(), &[ShapeKind::Cylinder]),
        ("height", c.height.is_some(), &[ShapeKind::Cylinder]),
        ("lid", c.lid.is_some(), &[ShapeKind::Cylinder]),
        ("mesh", c.mesh.is_some(), &[ShapeKind::Mesh]),
        ("mesh_scale", c.mesh_scale.is_some(), &[ShapeKind::Mesh]),
    ];
    let name = |k: ShapeKind| match k {
        ShapeKind::Box => "box",
        ShapeKind::Cylinder => "cylinder",
        ShapeKind::Mesh => "mesh",
    };
    for (key, given, kinds) in keys {
        if given && !kinds.contains(&kind) {
            return Err(DemError::invalid(
                format!("container.{key}"),
                format!("is a setting of a {} container, and this one is a {}", name(kinds[0]), name(kind)),
            ));
        }
    }
    if kind == ShapeKind::Cylinder && c.origin != [0.0; 3] {
        return Err(DemError::invalid("container.origin", "a cylinder is placed by center and floor"));
    }
    Ok(())
}
