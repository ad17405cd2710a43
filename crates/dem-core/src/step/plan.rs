//! [`ForcePlan`]: which listed pairs cross force blocks and where their second particle's
//! shares go; rebuilt with the neighbour list.

use super::inner::{self, Candidate};
use super::policy::BLOCK;
use crate::math::Vec3;
use crate::neighbor::NeighborList;

/// The second particle's share of a cross pair.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CrossOut {
    pub(super) force: Vec3,
    pub(super) torque: Vec3,
}

/// Which pairs are cross and where their shares go; rebuilt with the neighbour list.
#[derive(Clone, Debug, Default)]
pub(crate) struct ForcePlan {
    /// Per block: its first slot in `cross` (one more entry than blocks).
    pub(super) cross_start: Vec<u32>,
    /// Per particle: `cross_col[cross_col_start[j]..cross_col_start[j + 1]]` are the slots
    /// of the cross pairs in which it is second, in pair order.
    pub(super) cross_col_start: Vec<u32>,
    pub(super) cross_col: Vec<u32>,
    pub(super) cross: Vec<CrossOut>,
    /// Per cross slot: whether its share may be non-zero (false: it is zero, and pass 2
    /// need not read it). Pass 1 sets it with every share it writes.
    pub(super) cross_live: Vec<bool>,
    /// Per block: how many of its pairs were within reach in the last pass (which of its
    /// two ways pass 1 takes next, `super::pairs`); u32::MAX after a rebuild.
    pub(super) near: Vec<u32>,
    /// The inner list (`super::inner`): per listed pair a candidate slot (each block's
    /// candidates first in its own pairs' range), per block its candidate count
    /// ([`inner::NONE`] for none), and the positions they were recorded at.
    pub(super) candidates: Vec<Candidate>,
    pub(super) candidate_count: Vec<u32>,
    pub(super) inner: inner::Reference,
    /// Block boundaries of each thread's run (`super::threads`), for the pool that last
    /// asked; empty until then and after each rebuild.
    pub(super) cuts: Vec<usize>,
}

impl ForcePlan {
    /// The threads' runs of blocks for the current pool: cut by pairs plus particles (a
    /// pair and a particle's streaming and wall work cost about the same), recomputed
    /// after a rebuild or for another pool.
    pub(crate) fn cuts(&mut self, nl: &NeighborList, n: usize) -> &[usize] {
        let threads = rayon::current_num_threads();
        if self.cuts.len() != threads + 1 && (2..=super::threads::MAX_THREADS).contains(&threads) {
            let cost = |b: usize| {
                let i = (b * BLOCK).min(n);
                nl.pairs_before(i) + i
            };
            super::threads::balanced_cuts(threads, n.div_ceil(BLOCK), cost, &mut self.cuts);
        }
        &self.cuts
    }

    /// Classifies the pairs of `nl` (built for `n` particles).
    pub(crate) fn build(&mut self, nl: &NeighborList, n: usize) {
        self.cuts.clear();
        let blocks = n.div_ceil(BLOCK);
        // Per particle: the first pair of its row whose second particle is in a later block
        // (rows are sorted, so the local pairs come first).
        let mut split = Vec::with_capacity(n);
        self.cross_start.clear();
        self.cross_start.push(0);
        self.cross_col_start.clear();
        self.cross_col_start.resize(n + 1, 0);
        let mut slots = 0u32;
        for b in 0..blocks {
            let end = ((b + 1) * BLOCK).min(n) as u32;
            for i in b * BLOCK..end as usize {
                let row = nl.row(i);
                let js = &nl.seconds()[row.clone()];
                let local = js.partition_point(|&j| j < end);
                split.push((row.start + local) as u32);
                for &j in &js[local..] {
                    self.cross_col_start[j as usize + 1] += 1;
                }
                slots += (js.len() - local) as u32;
            }
            self.cross_start.push(slots);
        }
        for j in 0..n {
            self.cross_col_start[j + 1] += self.cross_col_start[j];
        }
        self.cross_col.clear();
        self.cross_col.resize(slots as usize, 0);
        let mut fill = self.cross_col_start.clone();
        let mut slot = 0u32;
        for (i, &first_cross) in split.iter().enumerate() {
            for &j in &nl.seconds()[first_cross as usize..nl.row(i).end] {
                self.cross_col[fill[j as usize] as usize] = slot;
                fill[j as usize] += 1;
                slot += 1;
            }
        }
        self.cross.resize(slots as usize, CrossOut::default());
        self.cross_live.clear();
        self.cross_live.resize(slots as usize, true);
        self.near.clear();
        self.near.resize(blocks, u32::MAX);
        self.candidates.resize(nl.len(), Candidate::default());
        self.candidate_count.clear();
        self.candidate_count.resize(blocks, inner::NONE);
        self.inner.invalidate();
    }

    /// Share of the pairs that are cross (for benchmarks and tuning).
    pub(crate) fn cross_fraction(&self, pairs: usize) -> f64 {
        self.cross.len() as f64 / pairs.max(1) as f64
    }
}
