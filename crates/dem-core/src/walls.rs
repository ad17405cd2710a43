//! The container: the six faces of an axis-aligned box, each a flat wall with its own
//! material, and the top face (+z) as a plate that can move at a prescribed velocity and
//! stop at a prescribed height, or be driven by a servo that holds a pressure.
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
    /// A servo that sets the velocity each step from the pressure on the plate (then
    /// `stop_at` is unused).
    #[serde(default)]
    pub servo: Option<Servo>,
}

/// A proportional servo on the plate, as LIGGGHTS's `servo` walls: each step the plate moves
/// at `v = -max_velocity clamp(gain (P - p) / P, -1, 1)`, `p` the pressure the particles exert
/// on it (their force over the plate's area), `P` the target. Below the target it moves down,
/// above it up; at full speed while the error is beyond `1 / gain` of the target, in
/// proportion to it within. The bed under it is a spring: the loop is first order and settles
/// without overshoot while `gain max_velocity dt` is small against the bed's stiffness, which
/// the stated limits keep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Servo {
    /// Target pressure, Pa.
    pub pressure: f64,
    /// Dimensionless gain on the relative pressure error.
    pub gain: f64,
    /// Largest plate speed, m/s.
    pub max_velocity: f64,
    /// Area of the plate, m^2.
    pub area: f64,
    /// Highest the plate may rise, m (the container's top).
    pub ceiling: f64,
}

impl Servo {
    /// The plate velocity for a force `force` (N, positive pushing the plate up).
    pub fn velocity(&self, force: f64) -> f64 {
        let error = (self.pressure - force / self.area) / self.pressure;
        -self.max_velocity * (self.gain * error).clamp(-1.0, 1.0)
    }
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

    /// Moves the plate by one step, `force` the particles' force on it (N, read by a servo
    /// only); returns true when it reached its stop in this step.
    pub fn advance(&mut self, dt: f64, force: impl FnOnce() -> f64) -> bool {
        if let Some(s) = self.plate.servo {
            self.plate.velocity = s.velocity(force());
            self.bounds.hi.z = (self.bounds.hi.z + self.plate.velocity * dt).min(s.ceiling);
            return false;
        }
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

/// Slots of contact history a particle keeps with a side wall: one for a cylinder; for a
/// mesh, one per face, edge or vertex it touches at once (a particle in a corner of a die
/// touches two or three; a contact beyond the slots acts without tangential history).
pub const SIDE_SLOTS: usize = 4;

/// A particle's contact histories with the side wall of its container, each under the key of
/// the feature it touches (a cylinder: 0; a mesh: its face, edge or vertex).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "H: crate::contact::HistoryData")]
pub struct SideContacts<H> {
    /// The feature of each slot; [`SideContacts::FREE`] when the slot is free.
    pub key: [u32; SIDE_SLOTS],
    /// The history of each slot.
    pub history: [H; SIDE_SLOTS],
}

impl<H: Default> Default for SideContacts<H> {
    fn default() -> Self {
        SideContacts { key: [u32::MAX; SIDE_SLOTS], history: Default::default() }
    }
}

impl<H: crate::contact::HistoryData> SideContacts<H> {
    /// Key of a free slot.
    pub const FREE: u32 = u32::MAX;

    /// Whether any slot holds a history.
    #[inline(always)]
    pub fn engaged(&self) -> bool {
        self.key.iter().any(|&k| k != Self::FREE)
    }

    /// The history kept under `key` (a fresh one when none is).
    #[inline(always)]
    pub fn get(&self, key: u32) -> H {
        self.key.iter().position(|&k| k == key).map_or_else(H::default, |s| self.history[s])
    }

    /// Keeps `h` under `key` when it is not the default (a contact that still has history)
    /// and a slot is free; `self` is being filled afresh for this step.
    #[inline(always)]
    pub fn put(&mut self, key: u32, h: H) {
        if h != H::default()
            && let Some(s) = self.key.iter().position(|&k| k == Self::FREE)
        {
            self.key[s] = key;
            self.history[s] = h;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_servo_moves_the_plate_against_the_pressure_error_within_its_limits() {
        let s = Servo { pressure: 100.0, gain: 2.0, max_velocity: 1e-3, area: 1e-6, ceiling: 1.0 };
        // No load: full speed down. At the target: still. Beyond 1 / gain above it: full
        // speed up. In between, in proportion.
        assert_eq!(s.velocity(0.0), -1e-3);
        assert_eq!(s.velocity(100.0 * 1e-6), 0.0);
        assert_eq!(s.velocity(1e3 * 1e-6), 1e-3);
        assert!((s.velocity(90.0 * 1e-6) + 2.0 * 0.1 * 1e-3).abs() < 1e-15);
        assert!((s.velocity(110.0 * 1e-6) - 2.0 * 0.1 * 1e-3).abs() < 1e-15);
        // The plate under it follows the velocity and stops at the ceiling.
        let mut w = BoxWalls::closed(Aabb::from_size(1.0, 1.0, 0.5));
        w.plate.servo = Some(Servo { ceiling: 0.5 + 1e-9, ..s });
        w.advance(1e-3, || 0.0);
        assert_eq!((w.top(), w.plate.velocity), (0.5 - 1e-6, -1e-3));
        for _ in 0..10 {
            w.advance(1e-3, || 1.0);
        }
        assert_eq!(w.top(), 0.5 + 1e-9);
    }
}
