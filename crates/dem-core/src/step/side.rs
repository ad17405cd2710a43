//! The side wall of a container that is not a plain box ([`crate::container`]), as pass 2
//! of the force pass meets it: [`SideWall`] is a type parameter of the pass, so a box case
//! runs [`NoSide`], whose checks compile to nothing, and a cylinder or mesh case its own
//! code, chosen once per force pass (`super::Stepper::force_pass`), not per particle.

use super::body::Body;
use crate::contact::{ContactGeometry, ContactLaw, Spin};
use crate::container::Cylinder;
use crate::container::mesh::grid::TriangleGrid;
use crate::container::mesh::{MAX_CONTACTS, MeshContact, MeshWall};
use crate::material::{PairParams, PairTable};
use crate::math::Vec3;
use crate::walls::SideContacts;

/// A side wall in the force pass.
pub(crate) trait SideWall: Sync {
    /// Whether there is one (false: every method is dead code).
    const ON: bool;
    /// Whether a particle may touch the wall: its surface is within `reach` of it.
    fn near(&self, b: &Body, reach: f64) -> bool;
    /// Force and torque of a particle's contacts with the wall; `h` its histories, replaced
    /// by those of the contacts it still has.
    fn forces<L: ContactLaw>(
        &self,
        b: &Body,
        table: &PairTable,
        dt: f64,
        reach: f64,
        h: &mut SideContacts<L::History>,
    ) -> (Vec3, Vec3);
}

/// A box: no side wall.
pub(crate) struct NoSide;

impl SideWall for NoSide {
    const ON: bool = false;
    #[inline(always)]
    fn near(&self, _: &Body, _: f64) -> bool {
        false
    }
    #[inline(always)]
    fn forces<L: ContactLaw>(
        &self,
        _: &Body,
        _: &PairTable,
        _: f64,
        _: f64,
        _: &mut SideContacts<L::History>,
    ) -> (Vec3, Vec3) {
        (Vec3::zeros(), Vec3::zeros())
    }
}

/// One contact of a particle with a flat wall (a box face, a cylinder's side, a mesh
/// triangle) at `overlap` along the unit `normal` (from the particle towards the wall), the
/// wall moving at `wall_vel`: the law with the wall as a body of infinite radius and mass
/// (`R* = r`, `m* = m`). Returns the force, the torque of the tangential force and the
/// rolling couple (zero unless the law rolls), or `None` when apart.
#[inline(always)]
pub(crate) fn flat_wall_contact<L: ContactLaw>(
    b: &Body,
    overlap: f64,
    normal: Vec3,
    wall_vel: Vec3,
    params: &PairParams,
    h: &mut L::History,
    dt: f64,
) -> Option<(Vec3, Vec3, Vec3)> {
    let r = b.radius;
    let l = r - 0.5 * overlap;
    let mut v_rel = b.vel - wall_vel;
    if L::ROTATES {
        v_rel += (l * b.omega).cross(&normal);
    }
    let g = ContactGeometry::new(overlap, normal, r, b.mass, v_rel);
    let spin = if L::ROLLS { Spin::wall(b.omega, b.mass, r) } else { Spin::default() };
    L::evaluate(params, &g, &spin, h, dt).map(|c| {
        let arm = if L::ROTATES { l * c.torque_dir } else { Vec3::zeros() };
        (c.force, arm, if L::ROLLS { c.rolling_torque } else { Vec3::zeros() })
    })
}

/// A mesh with the grid of its triangles near each cell.
pub(crate) struct MeshSide<'a> {
    pub wall: &'a MeshWall,
    pub grid: &'a TriangleGrid,
}

impl SideWall for MeshSide<'_> {
    const ON: bool = true;
    #[inline(always)]
    fn near(&self, b: &Body, _: f64) -> bool {
        !self.grid.candidates(&b.pos).is_empty()
    }
    #[inline(never)]
    fn forces<L: ContactLaw>(
        &self,
        b: &Body,
        table: &PairTable,
        dt: f64,
        reach: f64,
        h: &mut SideContacts<L::History>,
    ) -> (Vec3, Vec3) {
        let mut found = [MeshContact { key: 0, overlap: 0.0, normal: Vec3::zeros() }; MAX_CONTACTS];
        let n = self.wall.contacts(&b.pos, b.radius, reach, self.grid.candidates(&b.pos), &mut found);
        let old = *h;
        *h = SideContacts::default();
        let (mut f, mut t) = (Vec3::zeros(), Vec3::zeros());
        let params = table.side(b.material);
        for c in &found[..n] {
            if c.overlap <= -reach {
                continue;
            }
            let mut hist = old.get(c.key);
            if let Some((cf, ct, cr)) =
                flat_wall_contact::<L>(b, c.overlap, c.normal, Vec3::zeros(), params, &mut hist, dt)
            {
                f += cf;
                t += ct;
                if L::ROLLS {
                    t += cr;
                }
            }
            h.put(c.key, hist);
        }
        (f, t)
    }
}

impl SideWall for Cylinder {
    const ON: bool = true;
    #[inline(always)]
    fn near(&self, b: &Body, reach: f64) -> bool {
        self.axis_distance(&b.pos) + b.radius + reach >= self.radius
    }
    #[inline(never)]
    fn forces<L: ContactLaw>(
        &self,
        b: &Body,
        table: &PairTable,
        dt: f64,
        reach: f64,
        h: &mut SideContacts<L::History>,
    ) -> (Vec3, Vec3) {
        let mut hist = h.get(0);
        *h = SideContacts::default();
        let Some((overlap, normal)) = self.contact(&b.pos, b.radius) else { return (Vec3::zeros(), Vec3::zeros()) };
        if overlap <= -reach {
            return (Vec3::zeros(), Vec3::zeros());
        }
        let out = flat_wall_contact::<L>(b, overlap, normal, Vec3::zeros(), table.side(b.material), &mut hist, dt);
        h.put(0, hist);
        out.map_or((Vec3::zeros(), Vec3::zeros()), |(f, t, r)| (f, if L::ROLLS { t + r } else { t }))
    }
}
