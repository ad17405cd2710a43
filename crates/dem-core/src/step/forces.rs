//! The contact-force pass: every listed pair and every wall contact, into the particles'
//! forces and torques, without atomics and with a summation order that does not depend on
//! the number of threads.
//!
//! Particles are split into fixed blocks of [`BLOCK`] consecutive indices (the particles
//! are stored along a space-filling curve, so a block is a compact region). A pair whose
//! two particles share a block is *local*: the block's pass adds its force to both. A pair
//! reaching into a later block is *cross*: the pass adds its force to the first particle
//! and leaves the second's share in a buffer, which the second particle's block gathers in
//! a second pass, before its wall contacts. Blocks are independent in both passes, so they
//! run in parallel; and since the blocks are fixed, every particle adds its contributions
//! in the same order whether one thread runs or many, so runs are bit-identical for any
//! thread count.
//!
//! The pass reads the particles through [`Body`], a packed copy of what a contact needs:
//! one cache line and a half per particle instead of six arrays, and one bounds check.

use super::body::Body;
use super::inner::Swept;
use super::plan::ForcePlan;
use super::side::SideWall;
use super::{gather, pairs};
use crate::contact::ContactLaw;
use crate::effects::BodyForce;
use crate::material::PairTable;
use crate::math::Vec3;
use crate::neighbor::NeighborList;
use crate::walls::{BoxWalls, SideContacts};

/// Everything the pass reads.
pub(crate) struct Inputs<'a> {
    pub bodies: &'a [Body],
    pub table: &'a PairTable,
    pub nl: &'a NeighborList,
    pub walls: &'a BoxWalls,
    pub dt: f64,
    /// Largest separation beyond touch at which the law may act (its `reach`).
    pub reach: f64,
}

/// Everything the pass writes.
pub(crate) struct Outputs<'a, H> {
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub history: &'a mut [H],
    pub wall_history: &'a mut [[H; 6]],
    /// Per particle: whether any of its wall histories is not the default (so the wall
    /// pass need not touch, or even read, the histories of the particles far from walls).
    pub wall_engaged: &'a mut [bool],
    /// Per particle: its contacts with the side wall (empty for a box).
    pub side_history: &'a mut [SideContacts<H>],
    pub plate_force: &'a mut [f64],
}

/// The second half kick of the step, fused into pass 2, where each particle's force
/// becomes final: v += h (F/m + g), omega += h T/I (the first half is
/// `super::drift::kick_drift`).
pub(crate) struct Kick<'a, B> {
    pub h: f64,
    pub body: &'a B,
    pub vel: &'a mut [Vec3],
    pub omega: &'a mut [Vec3],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
}

/// Runs the pass: contact forces, torques and plate forces of the current state, with the
/// container's side wall `side`, and the second half kick when `kick` is given; `swept`:
/// what the kick-drift pass measured of the bodies, if it packed them.
pub(crate) fn compute<L: ContactLaw, B: BodyForce, S: SideWall>(
    inp: &Inputs,
    side: &S,
    plan: &mut ForcePlan,
    out: Outputs<L::History>,
    kick: Option<Kick<B>>,
    swept: Option<Swept>,
    parallel: bool,
) {
    let n = inp.bodies.len();
    if parallel {
        plan.cuts(inp.nl, n);
    }
    let ForcePlan {
        cross_start,
        cross_col_start,
        cross_col,
        cross,
        cross_live,
        cuts,
        near,
        candidates,
        candidate_count,
        inner,
    } = plan;
    let span = pairs::Span {
        first_block: 0,
        force: &mut *out.force,
        torque: &mut *out.torque,
        history: out.history,
        cross,
        live: cross_live,
        near,
        candidates,
        candidate_count,
    };
    let speed2 = pairs::pass::<L>(inp, span, inner, swept, cross_start, cuts, parallel);
    let wall_reach = pairs::wall_reach::<L>(inp, speed2);
    let part = gather::Part {
        first: 0,
        force: out.force,
        torque: out.torque,
        wall_history: out.wall_history,
        wall_engaged: out.wall_engaged,
        side_history: out.side_history,
        plate_force: out.plate_force,
        kick: None,
    };
    gather::pass::<L, B, S>(
        inp,
        side,
        part,
        kick,
        wall_reach,
        cross_col_start,
        cross_col,
        cross,
        cross_live,
        near,
        cuts,
        parallel,
    );
}
