//! The inner list: a second, tighter Verlet level inside the neighbour list, for pass 1's
//! sparse blocks.
//!
//! In the middle of a growth most listed pairs are apart, and pass 1 spent its time reading
//! each one's second particle to find the few within reach. Of a sparse block's listed
//! pairs, the inner list keeps the *candidates*: those within touch + the law's reach +
//! `margin` when it was recorded. A pair left out was farther apart than that, so it cannot
//! come within reach before some particle has moved or grown by half the margin since the
//! recording; until then the block sorts out only its candidates, and the pairs left out
//! keep their cleared history and cross share. Which pairs are evaluated does not change,
//! nor their order, so the bits do not.
//!
//! The test is that of the neighbour list, on the actual positions and radii against a
//! copy taken at the recording: any change, from the step or from outside it, counts.

use super::body::Body;
use crate::math::Vec3;
use crate::neighbor::{Moved, displacement};

/// A candidate: its pair's index among its block's listed pairs and its cross slot among
/// the block's slots (or [`super::pairs::LOCAL`]).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Candidate {
    pub(super) k: u32,
    pub(super) slot: u32,
}

/// A block's candidate count when it has no inner list (it was not sparse when the list
/// was recorded).
pub(super) const NONE: u32 = u32::MAX;

/// The margin in steps of the fastest approach: the list is recorded anew about every half
/// this many steps (each recording costs one full sort of the sparse blocks' pairs; a
/// larger margin keeps more candidates).
const MARGIN_STEPS: f64 = 32.0;

/// Largest margin, as a share of the neighbour skin.
const MAX_MARGIN_OF_SKIN: f64 = 0.125;

/// What pass 1 does with the inner list this step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Mode {
    /// No inner list: every block sorts all its pairs (no block was sparse).
    Off,
    /// The sparse blocks sort all their pairs and record their candidates.
    Record,
    /// The sparse blocks with candidates sort those only.
    Use,
}

/// One pass's plan: its mode, the separation beyond touch within which a pair is evaluated
/// and, when recording, within which it is a candidate.
#[derive(Clone, Copy, Debug)]
pub(super) struct Plan {
    pub(super) mode: Mode,
    pub(super) reach: f64,
    pub(super) candidate_reach: f64,
    /// The square of the largest contact speed the reach was set by.
    pub(super) speed2: f64,
}

/// What the kick-drift pass measured of the bodies it packed
/// (`super::drift::kick_drift_pack`), so that the plan need not sweep them again: the
/// largest square of a contact speed and, when it was given a recording
/// ([`Reference::recorded`]), the largest displacements since, with that recording's number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Swept {
    pub(super) speed2: f64,
    pub(super) moved: Option<(Moved, u64)>,
}

/// The recording's positions and radii, and its number.
pub(super) struct Recorded<'a> {
    pub(super) pos: &'a [Vec3],
    pub(super) radius: &'a [f64],
    pub(super) number: u64,
}

/// The positions and radii at the last recording, and what its candidates cover.
#[derive(Clone, Debug, Default)]
pub(super) struct Reference {
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    /// Whether the recorded candidates are those of the current neighbour list.
    valid: bool,
    /// Counts the recordings and invalidations: a [`Swept`] measured against another
    /// recording than the current one is not used.
    number: u64,
    /// The largest pass reach the candidates cover, and the margin beyond it.
    reach: f64,
    margin: f64,
    /// Passes since the recording.
    passes: u32,
}

impl Reference {
    /// Forgets the recording (a new neighbour list, or histories written from outside).
    pub(super) fn invalidate(&mut self) {
        self.valid = false;
        self.number += 1;
    }

    /// The recording, while it holds for the current neighbour list and `n` bodies.
    pub(super) fn recorded(&self, n: usize) -> Option<Recorded<'_>> {
        (self.valid && self.pos.len() == n).then_some(Recorded {
            pos: &self.pos,
            radius: &self.radius,
            number: self.number,
        })
    }

    /// This pass's plan. `wanted`: whether the inner list pays (sparse blocks); `reach_of`
    /// the pass reach for the square of the largest body speed (read in the same sweep
    /// over the bodies as the displacements); `law_reach` its bound, the law's reach;
    /// `swept`: what the kick-drift pass measured of these bodies (else they are swept
    /// here, to the same numbers). Records the bodies as the new reference when the mode is
    /// [`Mode::Record`].
    pub(super) fn plan(
        &mut self,
        bodies: &[Body],
        (skin, dt, law_reach): (f64, f64, f64),
        wanted: bool,
        swept: Option<Swept>,
        reach_of: impl Fn(f64) -> f64,
    ) -> Plan {
        let fastest = |bodies: &[Body]| match swept {
            Some(s) => s.speed2,
            None => bodies.iter().fold(0.0, |m: f64, b| m.max(b.vel.norm_squared())),
        };
        if !wanted {
            self.invalidate();
            let speed2 = fastest(bodies);
            return Plan { mode: Mode::Off, reach: reach_of(speed2), candidate_reach: 0.0, speed2 };
        }
        // The approach of two surfaces per pass, at most: twice the fastest particle's
        // drift, and in the period just ended the worst measured (growth included).
        let (v2, mut motion) = if self.recorded(bodies.len()).is_some() {
            let (v2, worst) = match swept {
                Some(Swept { speed2, moved: Some((worst, number)) }) if number == self.number => (speed2, worst),
                _ => {
                    let (mut v2, mut worst) = (0.0f64, Moved::default());
                    for ((b, p), &r) in bodies.iter().zip(&self.pos).zip(&self.radius) {
                        v2 = v2.max(b.vel.norm_squared());
                        worst = worst.max(displacement(&b.pos, p, b.radius, r));
                    }
                    (v2, worst)
                }
            };
            let reach = reach_of(v2);
            if reach <= self.reach && within(worst, self.margin) {
                self.passes += 1;
                return Plan { mode: Mode::Use, reach, candidate_reach: 0.0, speed2: v2 };
            }
            (v2, 2.0 * (worst.dist2.sqrt() + worst.growth) / self.passes.max(1) as f64)
        } else {
            (fastest(bodies), 0.0)
        };
        let reach = reach_of(v2);
        motion = motion.max(2.0 * v2.sqrt() * dt);
        let most = MAX_MARGIN_OF_SKIN * skin;
        // Never none (a bed at rest would record every pass once it moved); a NaN takes the most.
        let margin = (MARGIN_STEPS * motion).max(1e-3 * most);
        self.margin = if margin < most { margin } else { most };
        // Room for the reach to double (a law that reaches only as far as the speeds do).
        self.reach = law_reach.min(2.0 * reach).max(reach);
        self.passes = 0;
        self.record(bodies);
        Plan { mode: Mode::Record, reach, candidate_reach: self.reach + self.margin, speed2: v2 }
    }

    fn record(&mut self, bodies: &[Body]) {
        self.pos.clear();
        self.pos.extend(bodies.iter().map(|b| b.pos));
        self.radius.clear();
        self.radius.extend(bodies.iter().map(|b| b.radius));
        self.valid = true;
        self.number += 1;
    }
}

/// Whether no surface can have come closer to another by the margin: each of the two moved
/// and grew by less than half of it (with a hundredth to spare for rounding). A NaN
/// records anew.
fn within(worst: Moved, margin: f64) -> bool {
    let half = 0.495 * margin - worst.growth;
    half >= 0.0 && worst.dist2 <= half * half
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_margin_test_bounds_the_approach_of_two_surfaces() {
        let m = 1e-6;
        let at = |d: f64, g: f64| Moved { dist2: d * d, growth: g };
        assert!(within(at(0.0, 0.0), m));
        assert!(within(at(0.2e-6, 0.2e-6), m));
        // Two particles each moving 0.3 and growing 0.2 close a gap by 1.0 margin.
        assert!(!within(at(0.3e-6, 0.2e-6), m));
        assert!(!within(at(0.0, 0.5e-6), m));
        assert!(!within(Moved { dist2: f64::NAN, growth: 0.0 }, m));
        assert!(!within(Moved { dist2: 0.0, growth: f64::NAN }, m));
    }
}
