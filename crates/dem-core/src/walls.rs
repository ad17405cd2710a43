//! The container: the six faces of an axis-aligned box, each a flat wall with its own
//! material, and the top face (+z) as a plate that can move at a prescribed velocity and
//! stop at a prescribed height.
//!
//! A wall is a body of infinite radius and mass: a particle touching it has R* = r and
//! m* = m, and the contact uses the same law as particle pairs.

use crate::math::{Aabb, Vec3};
use serde::{Deserialize, Serialize};

/// Face indices, in the order of the wall materials: -x, +x, -y, +y, -z (floor), +z (plate).
pub const FACES: [(usize, f64); 6] = [(0, -1.0), (0, 1.0), (1, -1.0), (1, 1.0), (2, -1.0), (2, 1.0)];
/// Index of the top face, the plate.
pub const TOP: usize = 5;
/// Index of the floor.
pub const BOTTOM: usize = 4;

/// Motion of the top plate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct PlateMotion {
    /// Prescribed velocity along z, m/s (negative moves down).
    pub velocity: f64,
    /// Height at which the plate stops, if any.
    pub stop_at: Option<f64>,
}

/// The six walls of the container.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxWalls {
    /// Current extent of the container (the plate moves `hi.z`).
    pub bounds: Aabb,
    /// Which faces are walls (a face that is off exerts no force).
    pub active: [bool; 6],
    /// Motion of the plate.
    pub plate: PlateMotion,
}

impl BoxWalls {
    /// All six faces active, plate at rest.
    pub fn closed(bounds: Aabb) -> Self {
        BoxWalls { bounds, active: [true; 6], plate: PlateMotion::default() }
    }

    /// Height of the top plate, m.
    pub fn top(&self) -> f64 {
        self.bounds.hi.z
    }

    /// Moves the plate by one step; returns true when it reached its stop in this step.
    pub fn advance(&mut self, dt: f64) -> bool {
        let v = self.plate.velocity;
        if v == 0.0 {
            return false;
        }
        let mut z = self.bounds.hi.z + v * dt;
        let mut stopped = false;
        if let Some(stop) = self.plate.stop_at
            && ((v < 0.0 && z <= stop) || (v > 0.0 && z >= stop))
        {
            z = stop;
            self.plate.velocity = 0.0;
            stopped = true;
        }
        self.bounds.hi.z = z;
        stopped
    }

    /// Velocity of face `face`.
    #[inline(always)]
    pub fn velocity(&self, face: usize) -> Vec3 {
        if face == TOP { Vec3::new(0.0, 0.0, self.plate.velocity) } else { Vec3::zeros() }
    }

    /// Position of face `face` along its axis.
    #[inline(always)]
    pub fn position(&self, face: usize) -> f64 {
        let (axis, side) = FACES[face];
        if side < 0.0 { self.bounds.lo[axis] } else { self.bounds.hi[axis] }
    }
}
