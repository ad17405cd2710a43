//! Pass 1 of the force pass: the listed pairs of each block's rows, into the block's
//! particles and the cross slots of the pairs that reach into later blocks.

use super::body::Body;
use super::forces::Inputs;
use super::inner::{self, Candidate, Plan};
#[cfg(target_arch = "x86_64")]
use super::law_lanes;
use super::plan::CrossOut;
use super::policy::BLOCK;
use super::threads::for_blocks;
use crate::contact::{ContactForce, ContactGeometry, ContactLaw, Spin};
use crate::material::PairTable;
use crate::math::Vec3;
use crate::neighbor::NeighborList;

/// Runs pass 1 over every block: forces and torques of the pairs (`span` holds the
/// particles' force and torque arrays, the pairs' histories, the cross slots and the inner
/// list's candidates; `inner` the inner list's reference, `swept` what the kick-drift pass
/// measured for it). Returns the square of the largest contact speed.
pub(super) fn pass<L: ContactLaw>(
    inp: &Inputs,
    span: Span<L::History>,
    inner: &mut inner::Reference,
    swept: Option<inner::Swept>,
    cross_start: &[u32],
    cuts: &[usize],
    parallel: bool,
) -> f64 {
    let forced = forced_way();
    let nl = inp.nl;
    let blocks = 0..inp.bodies.len().div_ceil(BLOCK);
    // The inner list where the sparse blocks held at least half the listed pairs in the
    // last pass: its sweep over every particle's displacement took 2% of a mid-growth step
    // (perf, `mid20`), and where few blocks are sparse it saves less.
    let sparse_pairs: usize = (blocks.clone().zip(span.near.iter()))
        .map(|(b, &near)| {
            let pairs = block_pair_count(nl, b, inp.bodies.len());
            if is_sparse(near, pairs as u32) { pairs } else { 0 }
        })
        .sum();
    let wanted = matches!(forced, 2 | 4) || forced == 0 && 2 * sparse_pairs >= nl.len().max(1);
    let swept = swept.filter(|_| forced != 4);
    let pass = inner.plan(inp.bodies, (nl.skin(), inp.dt, inp.reach), wanted, swept, |v2| pair_reach::<L>(inp, v2));
    for_blocks(
        span,
        blocks,
        &|s: Span<L::History>, mid| s.split(mid, nl, cross_start),
        &|s, _| block_pairs::<L>(inp, pass, s),
        &|(), ()| (),
        cuts,
        parallel,
    );
    pass.speed2
}

/// The listed pairs of block `b` of a bed of `n` particles.
fn block_pair_count(nl: &NeighborList, b: usize, n: usize) -> usize {
    nl.row_start(((b + 1) * BLOCK).min(n)) - nl.row_start(b * BLOCK)
}

/// The separation beyond touch within which a listed pair is evaluated this step (`v2`: the
/// square of the largest body speed): the law's reach, and for a law that acts only through
/// its edge window (not adhesive) no more than that window can be, dt times the largest
/// contact speed. The window of a pair is half its overlap change, 0.5 |v_n| dt, with
/// |v_n| <= |v_i| + |v_j| <= 2 v_max, and a pair farther apart than its window gets no
/// force; twice that bound leaves room for rounding. In a bed where particles move slowly
/// (a growth between collisions, a bed near rest) this culls the pairs that have just
/// parted, a third of the listed pairs in the middle of a GP1 growth.
fn pair_reach<L: ContactLaw>(inp: &Inputs, v2: f64) -> f64 {
    window_reach::<L>(inp, v2.sqrt())
}

/// The separation beyond touch within which a listed pair is evaluated this step: at most
/// the pass's reach `cap` ([`pair_reach`]), and for a law that is not adhesive at most the
/// two bodies' travels together (`Body::travel`), with the same floor. A pair's window
/// is 0.5 |v_n| dt <= 0.5 (|v_i| + |v_j|) dt, half that sum. In a growing bed the fastest
/// particle sets the cap, and at 20 ms of the paper-settings GP1 as many pairs lay apart
/// within it as touched; the travels of the slower pairs cull those (that state's step
/// 1.17x faster, a dense bed's 2-5% slower: the travels' sums cost in every lane).
#[derive(Clone, Copy, Debug)]
pub(super) struct Reach {
    pub(super) cap: f64,
    pub(super) floor: f64,
}

impl Reach {
    /// The pass's reach for the cap `cap`.
    #[inline(always)]
    pub(super) fn new(inp: &Inputs, cap: f64) -> Self {
        #[cfg(test)]
        if WIDE_PAIR_REACH.load(std::sync::atomic::Ordering::Relaxed) {
            return Reach { cap: inp.reach, floor: inp.reach };
        }
        Reach { cap, floor: FLOOR * inp.reach }
    }

    /// Whether the pairs of law `L` reach no farther than their travels: the rule for the
    /// scalar pairs ([`Reach::of`]) and the lanes (`super::law_lanes`) alike. A law that
    /// acts only through its edge window is; an adhesive one keeps the cap.
    #[inline(always)]
    pub(super) const fn by_travels<L: ContactLaw>() -> bool {
        !L::ADHESIVE
    }

    /// The reach of the pair (`bi`, `bj`) under the law `L`.
    #[inline(always)]
    pub(super) fn of<L: ContactLaw>(self, bi: &Body, bj: &Body) -> f64 {
        if Self::by_travels::<L>() {
            self.cap.min(f64::from(bi.travel) + f64::from(bj.travel)).max(self.floor)
        } else {
            self.cap
        }
    }
}

/// The smallest reach, as a share of the law's: it keeps a contact that touches by a
/// rounding error evaluated in a bed at rest, as the law's reach did.
const FLOOR: f64 = 1e-6;

/// The separation from a box face beyond which a particle's contact with it is not
/// evaluated this step (`v2`: as for [`pair_reach`]): as there, the law's reach, and for a
/// law that acts only through its edge window no more than that window can be. A wall
/// contact's window is 0.5 |v_n| dt, with |v_n| <= |v| + |v_wall| (the rotation adds
/// nothing along an axis normal), and the bound below is four times that. In the middle of
/// a GP1 growth a few hundred particles lie on the floor within the law's reach and two
/// dozen touch it: the others' six faces had cost 15% of a step.
pub(super) fn wall_reach<L: ContactLaw>(inp: &Inputs, v2: f64) -> f64 {
    #[cfg(test)]
    if WIDE_WALL_REACH.load(std::sync::atomic::Ordering::Relaxed) {
        return inp.reach;
    }
    let walls = inp.walls;
    let wall_speed = (0..6).filter(|&f| walls.active[f]).fold(0.0, |m: f64, f| m.max(walls.velocity(f).norm()));
    window_reach::<L>(inp, v2.sqrt() + wall_speed)
}

/// The law's reach, and for a law that is not adhesive at most 2 `speed` dt.
#[inline]
fn window_reach<L: ContactLaw>(inp: &Inputs, speed: f64) -> f64 {
    if L::ADHESIVE {
        return inp.reach;
    }
    // A NaN speed leaves the law's reach (`f64::max` drops NaN; `min` keeps the finite side).
    inp.reach.min(2.0 * speed * inp.dt).max(FLOOR * inp.reach)
}

/// A run of whole blocks of pass 1's outputs.
pub(super) struct Span<'a, H> {
    pub(super) first_block: usize,
    pub(super) force: &'a mut [Vec3],
    pub(super) torque: &'a mut [Vec3],
    pub(super) history: &'a mut [H],
    pub(super) cross: &'a mut [CrossOut],
    /// Per cross slot: whether its share may be non-zero (`super::plan::ForcePlan::cross_live`).
    pub(super) live: &'a mut [bool],
    /// Per block of the span: its pairs within reach in the last pass.
    pub(super) near: &'a mut [u32],
    /// The inner list's candidates of the span's pairs, and per block their count.
    pub(super) candidates: &'a mut [Candidate],
    pub(super) candidate_count: &'a mut [u32],
}

impl<H> Span<'_, H> {
    /// Splits before block `mid`.
    fn split(self, mid: usize, nl: &NeighborList, cross_start: &[u32]) -> (Self, Self) {
        let a = self.first_block;
        let first = (mid - a) * BLOCK;
        let pair = nl.row_start(mid * BLOCK) - nl.row_start(a * BLOCK);
        let slot = (cross_start[mid] - cross_start[a]) as usize;
        let (f0, f1) = self.force.split_at_mut(first);
        let (t0, t1) = self.torque.split_at_mut(first);
        let (h0, h1) = self.history.split_at_mut(pair);
        let (c0, c1) = self.cross.split_at_mut(slot);
        let (l0, l1) = self.live.split_at_mut(slot);
        let (n0, n1) = self.near.split_at_mut(mid - a);
        let (k0, k1) = self.candidates.split_at_mut(pair);
        let (m0, m1) = self.candidate_count.split_at_mut(mid - a);
        (
            Span {
                first_block: a,
                force: f0,
                torque: t0,
                history: h0,
                cross: c0,
                live: l0,
                near: n0,
                candidates: k0,
                candidate_count: m0,
            },
            Span {
                first_block: mid,
                force: f1,
                torque: t1,
                history: h1,
                cross: c1,
                live: l1,
                near: n1,
                candidates: k1,
                candidate_count: m1,
            },
        )
    }
}

/// Pairs evaluated per batch: their geometry first (square roots and divisions of several
/// pairs in flight at once), then their laws.
pub(super) const BATCH: usize = 8;

/// Pass 1 for one block: its rows' pairs, into its particles and its cross slots, in pair
/// order.
fn block_pairs<L: ContactLaw>(inp: &Inputs, pass: Plan, span: Span<L::History>) {
    let pairs = block_pair_count(inp.nl, span.first_block, inp.bodies.len());
    // Where few of the block's pairs were within reach in the last pass, they are sorted
    // out first. Both ways give the same bits (the other pairs add nothing either way).
    let sparse = match forced_way() {
        1 => false,
        2..=4 => true,
        _ => is_sparse(span.near[0], pairs as u32),
    };
    // Each way compiled apart: inlined into one function, the sparse way's code made the
    // dense way 4% slower.
    if sparse { sparse_block::<L>(inp, pass, span) } else { dense_block::<L>(inp, pass, span) }
}

crate::isa::multiversion! {
    /// [`block_pairs`] the dense way.
    fn dense_block<L: ContactLaw>(inp: &Inputs, pass: Plan, span: Span<L::History>) => dense_block_body
}

crate::isa::multiversion! {
    /// [`block_pairs`] the sparse way.
    fn sparse_block<L: ContactLaw>(inp: &Inputs, pass: Plan, span: Span<L::History>) => sparse_block_body
}

#[inline(always)]
fn dense_block_body<L: ContactLaw>(inp: &Inputs, pass: Plan, mut span: Span<L::History>) {
    let near = std::mem::take(&mut span.near);
    if pass.mode == inner::Mode::Record {
        span.candidate_count[0] = inner::NONE;
    }
    let (rows, span) = rows::<L>(inp, span);
    near[0] = dense_pairs::<L>(inp, Reach::new(inp, pass.reach), lanes::<L>(), rows, span);
}

#[inline(always)]
fn sparse_block_body<L: ContactLaw>(inp: &Inputs, pass: Plan, mut span: Span<L::History>) {
    let near = std::mem::take(&mut span.near);
    let (rows, span) = rows::<L>(inp, span);
    near[0] = sparse_pairs::<L>(inp, pass, lanes::<L>(), rows, span);
}

/// Whether the law's four-lane kernel serves: it has one and the processor the registers.
#[inline(always)]
fn lanes<L: ContactLaw>() -> bool {
    #[cfg(target_arch = "x86_64")]
    return law_lanes::has_lanes::<L>() && crate::isa::avx2();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Whether a block with `pairs` listed pairs, `near` of them within reach in the last pass
/// (u32::MAX: not known), takes the sparse way.
#[inline(always)]
fn is_sparse(near: u32, pairs: u32) -> bool {
    near != u32::MAX && SPARSE * near < pairs
}

/// For tests, which way pass 1's blocks take (`FORCED_WAY`); 0 (each block chooses) in a
/// build that is not a test.
#[inline(always)]
fn forced_way() -> u8 {
    #[cfg(test)]
    return FORCED_WAY.load(std::sync::atomic::Ordering::Relaxed);
    #[cfg(not(test))]
    0
}

/// A block's first particle, its end, and its rows' pairs (first and second particles).
struct Rows<'a> {
    a: usize,
    end: usize,
    is: &'a [u32],
    js: &'a [u32],
}

/// The block's rows, its forces (and torques) zeroed for the pass to add to.
#[inline(always)]
fn rows<'a, 's, L: ContactLaw>(inp: &Inputs<'a>, span: Span<'s, L::History>) -> (Rows<'a>, Span<'s, L::History>) {
    let a = span.first_block * BLOCK;
    let end = a + span.force.len();
    zero(span.force);
    if L::ROTATES {
        zero(span.torque);
    }
    let nl = inp.nl;
    let (k0, k1) = (nl.row_start(a), nl.row_start(end));
    (Rows { a, end, is: &nl.firsts()[k0..k1], js: &nl.seconds()[k0..k1] }, span)
}

/// Pass 1 for one block pair by pair, a batch of eight at a time (a batch all out of reach
/// costs its distances only). Returns how many were within reach.
#[inline(always)]
fn dense_pairs<L: ContactLaw>(inp: &Inputs, reach: Reach, wide: bool, rows: Rows, span: Span<L::History>) -> u32 {
    let (Rows { a, end, is, js }, Span { force, torque, history: hist, cross, live, .. }) = (rows, span);
    let mut cross = cross.iter_mut().zip(live.iter_mut());
    let mut pre = [Pre::default(); BATCH];
    let (mut within, mut row) = (0, RowSum::default());
    for ((is, js), hist) in is.chunks(BATCH).zip(js.chunks(BATCH)).zip(hist.chunks_mut(BATCH)) {
        // A batch of pairs all out of reach (most of them in a dilute state) costs its
        // distances only: no geometry, no law; its histories and cross shares are cleared.
        // (Short-circuited: in a dense state the first pair is near, and one check is all.)
        if !is.iter().zip(js).any(|(&i, &j)| within_reach::<L>(&inp.bodies[i as usize], &inp.bodies[j as usize], reach))
        {
            for (h, &j) in hist.iter_mut().zip(js) {
                *h = Default::default();
                if (j as usize) >= end
                    && let Some((c, live)) = cross.next()
                {
                    (*c, *live) = (CrossOut::default(), false);
                }
            }
            continue;
        }
        let (mut out, mut reached) = ([PairOut::default(); BATCH], [false; BATCH]);
        let hk: [usize; BATCH] = std::array::from_fn(|l| l);
        evaluate_batch::<L>(inp, reach, wide, is, js, hist, &hk, &mut pre, &mut out, &mut reached);
        within += reached[..is.len()].iter().filter(|&&n| n).count() as u32;
        for (((o, &i), &j), &in_reach) in out.iter().zip(is).zip(js).zip(&reached) {
            row.add::<L>(i as usize - a, o, force, torque);
            if (j as usize) < end {
                let lj = j as usize - a;
                force[lj] -= o.force;
                if L::ROTATES {
                    torque[lj] += o.torque_j::<L>();
                }
            } else if let Some((c, live)) = cross.next() {
                c.force = -o.force;
                if L::ROTATES {
                    c.torque = o.torque_j::<L>();
                }
                // Out of reach, the pair's share is zero.
                *live = in_reach;
            }
        }
    }
    row.flush::<L>(force, torque);
    within
}

/// The sums of the particle whose row of pairs is being added, held in registers while the
/// row lasts: through memory, each of its pairs' adds waited on the store of the one before
/// (the hottest instructions of the dense pass). The same adds in the same order, so the
/// same bits: a particle's share as a second one is added only outside its own row
/// (`i != j`), before its sums are read in or after they are written back.
struct RowSum {
    /// The particle (within its block), `usize::MAX` before the first.
    li: usize,
    force: Vec3,
    torque: Vec3,
}

impl Default for RowSum {
    fn default() -> Self {
        RowSum { li: usize::MAX, force: Vec3::zeros(), torque: Vec3::zeros() }
    }
}

impl RowSum {
    /// Adds pair output `o` to particle `li`'s sums, writing back the last particle's first
    /// if it is another.
    #[inline(always)]
    fn add<L: ContactLaw>(&mut self, li: usize, o: &PairOut, force: &mut [Vec3], torque: &mut [Vec3]) {
        if li != self.li {
            self.flush::<L>(force, torque);
            self.li = li;
            self.force = force[li];
            if L::ROTATES {
                self.torque = torque[li];
            }
        }
        self.force += o.force;
        if L::ROTATES {
            self.torque += o.torque_i::<L>();
        }
    }

    /// Writes the sums back.
    #[inline(always)]
    fn flush<L: ContactLaw>(&mut self, force: &mut [Vec3], torque: &mut [Vec3]) {
        if self.li != usize::MAX {
            force[self.li] = self.force;
            if L::ROTATES {
                torque[self.li] = self.torque;
            }
        }
        self.li = usize::MAX;
    }
}

/// A block whose pairs within reach are fewer than one in `SPARSE` takes them out first
/// (`sparse_pairs`): in the middle of a growth one in five to two in five are, and a batch
/// of eight pairs as they come held one or more nearly always, each costing the batch's
/// geometry and law. In a dense bed most are, and the sorting would cost more than it saves
/// (measured: `mid20` 13% faster sorted, the dense bed 12% slower). One in two, not one in
/// three: in a real growth, not a state frozen at rest, the pass's cap (set by the fastest
/// particle) held as many pairs about to touch as touching ones, and at 20 ms of the
/// paper-settings GP1 38% of the pairs were within it (its step 1.22x faster at one in two,
/// measured before each pair's reach was bounded by its travels, [`Reach`]).
const SPARSE: u32 = 2;

/// Pass 1 for one block whose pairs are mostly out of reach: those within it are found first,
/// in pair order, the others' histories and cross shares cleared; then only they are
/// evaluated, in full batches. With the inner list in use and recorded for the block, only
/// its candidates are looked at; when it is being recorded, the block's candidates are
/// noted on the way. Returns how many were within reach.
#[inline(always)]
fn sparse_pairs<L: ContactLaw>(inp: &Inputs, pass: Plan, wide: bool, rows: Rows, span: Span<L::History>) -> u32 {
    let Span { force, torque, history: hist, cross, live, candidates, candidate_count, .. } = span;
    let mut out = Out { a: rows.a, force, torque, cross, live };
    let count = &mut candidate_count[0];
    if pass.mode == inner::Mode::Use && *count != inner::NONE {
        let reach = Reach::new(inp, pass.reach);
        return sort_candidates::<L>(inp, reach, wide, rows, &mut out, hist, &candidates[..*count as usize]);
    }
    let mut total = 0;
    if pass.mode == inner::Mode::Record {
        *count = sort_all::<L, true>(inp, pass, wide, rows, &mut out, hist, candidates, &mut total) as u32;
    } else {
        sort_all::<L, false>(inp, pass, wide, rows, &mut out, hist, candidates, &mut total);
        *count = inner::NONE;
    }
    total
}

/// [`sparse_pairs`] over the block's `candidates` only. Returns how many were within reach.
#[inline(always)]
fn sort_candidates<L: ContactLaw>(
    inp: &Inputs,
    reach: Reach,
    wide: bool,
    rows: Rows,
    out: &mut Out,
    hist: &mut [L::History],
    candidates: &[Candidate],
) -> u32 {
    let (bodies, (is, js)) = (inp.bodies, (rows.is, rows.js));
    let (mut near_k, mut near_slot) = ([0u32; CHUNK], [0u32; CHUNK]);
    let mut pre = [Pre::default(); BATCH];
    let mut apart = Apart::default();
    let mut total = 0;
    for chunk in candidates.chunks(CHUNK) {
        let mut m = 0;
        for c in chunk {
            let k = c.k as usize;
            let within = within_reach::<L>(&bodies[is[k] as usize], &bodies[js[k] as usize], reach);
            (near_k[m], near_slot[m]) = (c.k, c.slot);
            m += within as usize;
            apart.note(c.k, c.slot, within);
        }
        apart.clear(hist, out);
        total += m as u32;
        evaluate_near::<L>(inp, reach, wide, is, js, &near_k[..m], &near_slot[..m], hist, out, &mut pre);
    }
    total
}

/// [`sparse_pairs`] over all the block's pairs, adding how many were within reach to
/// `total`; with `RECORD`, noting the candidates into `candidates` and returning their count.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sort_all<L: ContactLaw, const RECORD: bool>(
    inp: &Inputs,
    pass: Plan,
    wide: bool,
    rows: Rows,
    out: &mut Out,
    hist: &mut [L::History],
    candidates: &mut [Candidate],
    total: &mut u32,
) -> usize {
    let (reach, bodies, (is, js)) = (Reach::new(inp, pass.reach), inp.bodies, (rows.is, rows.js));
    let (mut near_k, mut near_slot) = ([0u32; CHUNK], [0u32; CHUNK]);
    let mut pre = [Pre::default(); BATCH];
    let mut apart = Apart::default();
    // The next cross slot: cross pairs take them in pair order.
    let (mut slot, mut listed) = (0usize, 0usize);
    for c0 in (0..is.len()).step_by(CHUNK) {
        let c1 = (c0 + CHUNK).min(is.len());
        let mut m = 0;
        for k in c0..c1 {
            let (bi, bj) = (&bodies[is[k] as usize], &bodies[js[k] as usize]);
            let crossing = js[k] as usize >= rows.end;
            let within = within_reach::<L>(bi, bj, reach);
            let s = if crossing { slot as u32 } else { LOCAL };
            (near_k[m], near_slot[m]) = (k as u32, s);
            m += within as usize;
            apart.note(k as u32, s, within);
            if RECORD {
                candidates[listed] = Candidate { k: k as u32, slot: s };
                listed += near(bi, bj, pass.candidate_reach) as usize;
            }
            slot += crossing as usize;
        }
        apart.clear(hist, out);
        *total += m as u32;
        evaluate_near::<L>(inp, reach, wide, is, js, &near_k[..m], &near_slot[..m], hist, out, &mut pre);
    }
    listed
}

/// The pairs of a chunk found out of reach, noted without a branch and cleared (histories
/// and cross slots) after the chunk: a branch on each pair's verdict was taken one time in
/// two to three in the middle of a growth, and mispredicted about as often.
struct Apart {
    pairs: [u32; CHUNK],
    pair_count: usize,
    slots: [u32; CHUNK],
    slot_count: usize,
}

impl Default for Apart {
    fn default() -> Self {
        Apart { pairs: [0; CHUNK], pair_count: 0, slots: [0; CHUNK], slot_count: 0 }
    }
}

impl Apart {
    /// Notes pair `k` (its cross slot `slot`, or [`LOCAL`]) if it is not `within` reach.
    #[inline(always)]
    fn note(&mut self, k: u32, slot: u32, within: bool) {
        self.pairs[self.pair_count] = k;
        self.pair_count += !within as usize;
        self.slots[self.slot_count] = slot;
        self.slot_count += (!within && slot != LOCAL) as usize;
    }

    /// Clears the histories and cross slots of the pairs noted, and forgets them.
    #[inline(always)]
    fn clear<H: Default>(&mut self, hist: &mut [H], out: &mut Out) {
        for &k in &self.pairs[..self.pair_count] {
            hist[k as usize] = H::default();
        }
        for &s in &self.slots[..self.slot_count] {
            out.clear(s as usize);
        }
        (self.pair_count, self.slot_count) = (0, 0);
    }
}

/// Where a sparse block's pairs add their forces: its particles (the first is `a`) and its
/// cross slots.
struct Out<'a> {
    a: usize,
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    cross: &'a mut [CrossOut],
    live: &'a mut [bool],
}

impl Out<'_> {
    /// Clears cross slot `slot`: its pair is out of reach.
    #[inline(always)]
    fn clear(&mut self, slot: usize) {
        (self.cross[slot], self.live[slot]) = (CrossOut::default(), false);
    }
}

/// The pairs `near_k` of a block's rows (`is`, `js`), all within reach, with their cross
/// slots `near_slot` ([`LOCAL`] for a local pair): their laws in full batches, their
/// forces into `out` in pair order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate_near<L: ContactLaw>(
    inp: &Inputs,
    reach: Reach,
    wide: bool,
    is: &[u32],
    js: &[u32],
    near_k: &[u32],
    near_slot: &[u32],
    hist: &mut [L::History],
    out: &mut Out,
    pre: &mut [Pre; BATCH],
) {
    for (ks, slots) in near_k.chunks(BATCH).zip(near_slot.chunks(BATCH)) {
        let n = ks.len();
        let (mut bi, mut bj) = ([0u32; BATCH], [0u32; BATCH]);
        for (l, &k) in ks.iter().enumerate() {
            (bi[l], bj[l]) = (is[k as usize], js[k as usize]);
        }
        let hk: [usize; BATCH] = std::array::from_fn(|l| if l < n { ks[l] as usize } else { 0 });
        let (mut po, mut within) = ([PairOut::default(); BATCH], [false; BATCH]);
        evaluate_batch::<L>(inp, reach, wide, &bi[..n], &bj[..n], hist, &hk, pre, &mut po, &mut within);
        for (l, o) in po[..n].iter().enumerate() {
            let li = bi[l] as usize - out.a;
            out.force[li] += o.force;
            if L::ROTATES {
                out.torque[li] += o.torque_i::<L>();
            }
            if slots[l] == LOCAL {
                let lj = bj[l] as usize - out.a;
                out.force[lj] -= o.force;
                if L::ROTATES {
                    out.torque[lj] += o.torque_j::<L>();
                }
            } else {
                let c = &mut out.cross[slots[l] as usize];
                c.force = -o.force;
                if L::ROTATES {
                    c.torque = o.torque_j::<L>();
                }
                out.live[slots[l] as usize] = true;
            }
        }
    }
}

/// For tests: 0 lets each block choose its way, 1 makes every block take the dense way, 2
/// the sparse one with the inner list, 3 the sparse one without, 4 the sparse one with the
/// inner list planned from its own sweep over the bodies rather than the kick-drift pass's
/// (safe beside other tests: every way gives the same bits).
#[cfg(test)]
pub(super) static FORCED_WAY: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// For tests: the box faces' contacts evaluated out to the law's reach, as before
/// [`wall_reach`] (safe beside other tests: both give the same bits).
#[cfg(test)]
pub(super) static WIDE_WALL_REACH: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// For tests: the pairs evaluated out to the law's reach, as before [`pair_reach`] and
/// [`Reach`] (safe beside other tests: both give the same bits).
#[cfg(test)]
pub(super) static WIDE_PAIR_REACH: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Pairs sorted out at a time in a sparse block.
const CHUNK: usize = 256;

/// The cross slot of a local pair.
const LOCAL: u32 = u32::MAX;

/// What a listed pair exerts.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairOut {
    /// Force on the first particle (the second gets its opposite).
    pub(super) force: Vec3,
    /// normal x tangential force; torques are l_i and l_j times it.
    pub(super) torque_dir: Vec3,
    /// Rolling couple on the first particle (the second gets its opposite); read only
    /// when the law rolls.
    pub(super) rolling: Vec3,
    pub(super) l_i: f64,
    pub(super) l_j: f64,
}

impl PairOut {
    /// Torque on the first particle.
    #[inline(always)]
    fn torque_i<L: ContactLaw>(&self) -> Vec3 {
        let t = self.l_i * self.torque_dir;
        if L::ROLLS { t + self.rolling } else { t }
    }

    /// Torque on the second particle.
    #[inline(always)]
    fn torque_j<L: ContactLaw>(&self) -> Vec3 {
        let t = self.l_j * self.torque_dir;
        if L::ROLLS { t - self.rolling } else { t }
    }
}

/// A pair's geometry, computed ahead of its law.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pre {
    pub(super) g: ContactGeometry,
    l_i: f64,
    l_j: f64,
    materials: (u16, u16),
    /// Within its reach this step.
    pub(super) near: bool,
}

impl Default for Pre {
    fn default() -> Self {
        let g = ContactGeometry::new(0.0, Vec3::x(), 0.0, 0.0, Vec3::zeros());
        Pre { g, l_i: 0.0, l_j: 0.0, materials: (0, 0), near: false }
    }
}

/// Whether the pair (i, j) is within `reach` beyond touch.
#[inline(always)]
fn near(bi: &Body, bj: &Body, reach: f64) -> bool {
    let far = bi.radius + bj.radius + reach;
    (bj.pos - bi.pos).norm_squared() < far * far
}

/// Whether the pair (i, j) is within its reach this step.
#[inline(always)]
fn within_reach<L: ContactLaw>(bi: &Body, bj: &Body, reach: Reach) -> bool {
    near(bi, bj, reach.of::<L>(bi, bj))
}

/// Geometry of a batch of pairs (is[k], js[k]), at most [`BATCH`]; branch-free. The square
/// roots and divisions of the batch (distance, 1/distance, R*, m*, the Hertzian contact
/// radius and sqrt(a m*): six per pair, on one divider) are taken lane by lane over arrays,
/// which the compiler packs two to an instruction; the arithmetic, hence every result, is
/// that of one pair at a time.
#[inline(always)]
pub(super) fn batch_geometry<L: ContactLaw>(
    bodies: &[Body],
    is: &[u32],
    js: &[u32],
    reach: Reach,
    pre: &mut [Pre; BATCH],
) {
    let k = is.len().min(BATCH);
    // Lanes beyond the batch hold harmless values (unit distance, unit masses).
    let (mut d, mut dist2) = ([Vec3::zeros(); BATCH], [1.0f64; BATCH]);
    let (mut touch, mut rr, mut mm, mut msum) = ([1.0f64; BATCH], [1.0f64; BATCH], [1.0f64; BATCH], [1.0f64; BATCH]);
    for l in 0..k {
        let (bi, bj) = (&bodies[is[l] as usize], &bodies[js[l] as usize]);
        d[l] = bj.pos - bi.pos;
        dist2[l] = d[l].norm_squared();
        touch[l] = bi.radius + bj.radius;
        rr[l] = bi.radius * bj.radius;
        mm[l] = bi.mass * bj.mass;
        msum[l] = bi.mass + bj.mass;
    }
    let (mut dist, mut inv, mut r_eff, mut m_eff) =
        ([0.0f64; BATCH], [0.0f64; BATCH], [0.0f64; BATCH], [0.0f64; BATCH]);
    for l in 0..BATCH {
        dist[l] = dist2[l].sqrt();
        inv[l] = 1.0 / dist[l];
        r_eff[l] = rr[l] / touch[l];
        m_eff[l] = mm[l] / msum[l];
    }
    let (mut overlap, mut radius) = ([0.0f64; BATCH], [0.0f64; BATCH]);
    for l in 0..BATCH {
        overlap[l] = touch[l] - dist[l];
        radius[l] = (r_eff[l] * overlap[l].max(0.0)).sqrt();
    }
    let mut radius_mass = [0.0f64; BATCH];
    for l in 0..BATCH {
        radius_mass[l] = (radius[l] * m_eff[l]).sqrt();
    }
    for l in 0..k {
        let (bi, bj) = (&bodies[is[l] as usize], &bodies[js[l] as usize]);
        // Coincident centres have no line of centres; any direction pushes them apart.
        let normal = if dist[l] > 0.0 { d[l] * inv[l] } else { Vec3::x() };
        let (l_i, l_j) = (bi.radius - 0.5 * overlap[l], bj.radius - 0.5 * overlap[l]);
        let mut v_rel = bi.vel - bj.vel;
        if L::ROTATES {
            v_rel += (l_i * bi.omega + l_j * bj.omega).cross(&normal);
        }
        let g = ContactGeometry {
            overlap: overlap[l],
            normal,
            r_eff: r_eff[l],
            m_eff: m_eff[l],
            v_rel,
            contact_radius: radius[l],
            sqrt_radius_mass: radius_mass[l],
        };
        let far = touch[l] + reach.of::<L>(bi, bj);
        pre[l] = Pre { g, l_i, l_j, materials: (bi.material, bj.material), near: dist2[l] < far * far };
    }
}

/// The outputs of a batch of pairs (at most [`BATCH`], their histories at `hk` in `hist`) and
/// whether each is within reach: with `wide`, four at a time in the law's lane kernel
/// ([`super::law_lanes`]), the pairs in their edge window and every pair of any other law
/// pair by pair. Both ways give the same bits.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate_batch<L: ContactLaw>(
    inp: &Inputs,
    reach: Reach,
    wide: bool,
    is: &[u32],
    js: &[u32],
    hist: &mut [L::History],
    hk: &[usize; BATCH],
    pre: &mut [Pre; BATCH],
    out: &mut [PairOut; BATCH],
    near: &mut [bool; BATCH],
) {
    let n = is.len();
    let mut done = [false; BATCH];
    #[cfg(target_arch = "x86_64")]
    if wide {
        use crate::contact::{
            FrictionlessHertzLaw, FrictionlessJkrLaw, FrictionlessLinearLaw, HertzLaw, JkrLaw, LinearLaw,
        };
        // SAFETY (every call): `wide` holds only where `crate::isa::avx2()` said the
        // processor has AVX2 and FMA.
        macro_rules! lanes_of {
            ($($law:ty),*) => {
                $(if let Some(hh) = law_lanes::as_law::<L, $law>(hist) {
                    unsafe { law_lanes::groups::<$law>(inp, reach, is, js, hk, hh, out, near, &mut done) };
                } else)* {}
            };
        }
        lanes_of!(HertzLaw, LinearLaw, JkrLaw, FrictionlessHertzLaw, FrictionlessLinearLaw, FrictionlessJkrLaw);
    }
    let one_by_one = |g0: usize,
                      g1: usize,
                      pre: &mut [Pre; BATCH],
                      out: &mut [PairOut; BATCH],
                      near: &mut [bool; BATCH],
                      hist: &mut [L::History]| {
        batch_geometry::<L>(inp.bodies, &is[g0..g1], &js[g0..g1], reach, pre);
        for (l, p) in pre[..g1 - g0].iter().enumerate() {
            let h = &mut hist[hk[g0 + l]];
            near[g0 + l] = p.near;
            out[g0 + l] = if p.near {
                evaluate::<L>(p, spin::<L>(inp.bodies, is[g0 + l], js[g0 + l]), inp.table, h, inp.dt)
            } else {
                *h = Default::default();
                PairOut::default()
            };
        }
    };
    // The pairs the lanes left (all of them without lanes), in runs.
    let mut k = 0;
    while k < n {
        if done[k] {
            k += 1;
            continue;
        }
        let end = (k..n).find(|&e| done[e]).unwrap_or(n);
        one_by_one(k, end, pre, out, near, hist);
        k = end;
    }
}

/// The relative rotation of the pair (i, j), for a law that rolls; nothing (no load) for
/// one that does not.
#[inline(always)]
fn spin<L: ContactLaw>(bodies: &[Body], i: u32, j: u32) -> Spin {
    if !L::ROLLS {
        return Spin::default();
    }
    let (bi, bj) = (&bodies[i as usize], &bodies[j as usize]);
    Spin::pair(bi.omega, bi.mass, bi.radius, bj.omega, bj.mass, bj.radius)
}

/// The law of a pair within reach.
#[inline(always)]
pub(super) fn evaluate<L: ContactLaw>(p: &Pre, spin: Spin, table: &PairTable, h: &mut L::History, dt: f64) -> PairOut {
    match L::evaluate(table.pair(p.materials.0, p.materials.1), &p.g, &spin, h, dt) {
        Some(ContactForce { force, torque_dir, rolling_torque, .. }) => {
            PairOut { force, torque_dir, rolling: rolling_torque, l_i: p.l_i, l_j: p.l_j }
        }
        None => PairOut::default(),
    }
}

/// Sets every vector of `v` to zero through `memset`: `fill(Vec3::zeros())` came out as
/// one 16-byte and one 8-byte store per vector in some builds (which of them depended on
/// unrelated code), making a dilute step 6% slower than in the builds that called memset.
#[inline(always)]
fn zero(v: &mut [Vec3]) {
    // SAFETY: the pointer and length are those of the slice, and all-zero bytes are a valid
    // Vec3 (three f64 zeros).
    unsafe { std::ptr::write_bytes(v.as_mut_ptr(), 0, v.len()) };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pair at a time, as the pass computed the geometry before it was batched.
    fn geometry(bi: &Body, bj: &Body, reach: f64) -> Pre {
        let d = bj.pos - bi.pos;
        let (ri, rj) = (bi.radius, bj.radius);
        let touch = ri + rj;
        let dist = d.norm_squared().sqrt();
        let normal = if dist > 0.0 { d * (1.0 / dist) } else { Vec3::x() };
        let overlap = touch - dist;
        let (l_i, l_j) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
        let v_rel = bi.vel - bj.vel + (l_i * bi.omega + l_j * bj.omega).cross(&normal);
        let (mi, mj) = (bi.mass, bj.mass);
        let g = ContactGeometry::new(overlap, normal, ri * rj / touch, mi * mj / (mi + mj), v_rel);
        Pre { g, l_i, l_j, materials: (bi.material, bj.material), near: near(bi, bj, reach) }
    }

    fn bits(p: &Pre) -> Vec<u64> {
        let g = &p.g;
        let mut v: Vec<u64> = [g.overlap, g.r_eff, g.m_eff, g.contact_radius, g.sqrt_radius_mass, p.l_i, p.l_j]
            .iter()
            .map(|x| x.to_bits())
            .collect();
        v.extend(g.normal.iter().chain(g.v_rel.iter()).map(|x| x.to_bits()));
        v.push(p.near as u64);
        v
    }

    #[test]
    fn batched_geometry_is_pair_geometry_bit_for_bit() {
        // Touching, apart, deep and coincident pairs of unequal bodies, in full and partial batches.
        let body = |k: usize| {
            let f = k as f64;
            let pos = Vec3::new((f * 0.37).sin(), (f * 0.71).cos(), 0.1 * f) * 1e-5;
            let pos = if k == 5 { Vec3::new(0.0, 1e-5, 0.0) } else { pos };
            let (vel, omega) = (Vec3::new(f, -2.0 * f, 0.5) * 1e-3, Vec3::new(0.3, f, -f) * 10.0);
            Body::new(pos, 1e-5 * (1.0 + 0.1 * (f * 1.3).sin()), vel, 1e-11 * (1.0 + 0.05 * f), omega, 0, 1e-8)
        };
        let bodies: Vec<Body> = (0..12).map(body).collect();
        let pairs: Vec<(u32, u32)> = (0..12u32).flat_map(|i| (i..12).map(move |j| (i, j))).collect();
        let (is, js): (Vec<u32>, Vec<u32>) = pairs.into_iter().unzip();
        let mut pre = [Pre::default(); BATCH];
        for (ic, jc) in is.chunks(BATCH).zip(js.chunks(BATCH)).chain([(&is[..3], &js[..3])]) {
            let reach = Reach { cap: 1e-7, floor: 1e-13 };
            batch_geometry::<crate::contact::HertzLaw>(&bodies, ic, jc, reach, &mut pre);
            for (p, (&i, &j)) in pre.iter().zip(ic.iter().zip(jc)) {
                let (bi, bj) = (&bodies[i as usize], &bodies[j as usize]);
                let travels = f64::from(bi.travel) + f64::from(bj.travel);
                let want = geometry(bi, bj, travels.clamp(1e-13, 1e-7));
                assert_eq!(bits(p), bits(&want), "pair ({i}, {j})");
            }
        }
    }
}
