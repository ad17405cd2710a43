//! Johnson-Kendall-Roberts adhesive contact (paper eq 10, SPEC section 2.3).
//!
//! With work of adhesion w (= 2 gamma for identical surfaces) and contact radius a:
//!   F(a)     = 4 E* a^3 / (3 R*) - sqrt(8 pi w E* a^3)       (positive repulsive)
//!   delta(a) = a^2 / R* - sqrt(2 pi w a / E*)
//! For w = 2 gamma these are the paper's sqrt(16 pi gamma E* a^3) and sqrt(4 pi gamma a/E*).
//! Hysteresis: an approaching pair feels nothing until the surfaces touch (delta = 0), where
//! the neck jumps to a(0); the neck then holds under tension and breaks only at the
//! displacement-controlled limit delta_c < 0, where d delta / d a = 0. The largest tensile
//! force along the curve is the pull-off force 1.5 pi w R*; the zero-load radius is
//! a0 = (9 pi w R*^2 / (2 E*))^(1/3).
//!
//! The contact radius is the largest root of x^4 - c R x - R delta = 0 with x = sqrt(a),
//! c = sqrt(2 pi w / E*). The polynomial is convex for x > 0, so Newton's method started
//! at an upper bound decreases monotonically onto that root: no bracketing failure, no
//! jump to the unstable branch.

use super::{NormalEval, NormalModel};
use crate::contact::ContactGeometry;
use crate::material::PairParams;
use std::f64::consts::PI;

/// JKR normal law with the displacement-controlled break.
#[derive(Clone, Copy, Debug, Default)]
pub struct Jkr;

/// Per-contact JKR state: whether the neck exists, and its last radius (the start of the
/// next radius solve, which then takes two or three Newton steps instead of ten).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JkrHistory {
    /// True from touch-down until the neck breaks at delta_c.
    pub engaged: bool,
    /// sqrt of the contact radius at the last evaluation (0: none yet).
    pub sqrt_a: f64,
}

impl Jkr {
    #[inline(always)]
    fn c(p: &PairParams) -> f64 {
        p.jkr_c
    }

    /// Overlap at which the neck breaks (negative), m.
    pub fn break_overlap(p: &PairParams, r_eff: f64) -> f64 {
        Self::break_overlap_of(Self::c(p), r_eff)
    }

    /// [`Jkr::break_overlap`] for c = sqrt(2 pi w / E*) ([`PairParams::jkr_c`]).
    #[inline(always)]
    pub(crate) fn break_overlap_of(c: f64, r_eff: f64) -> f64 {
        // At d delta/d a = 0: x^3 = c R / 4, delta_c = -3/4 c x.
        let x = (c * r_eff / 4.0).cbrt();
        -0.75 * c * x
    }

    /// An upper bound of sqrt(a), where Newton starts without a usable guess: x0^4 >= 2 c R x0
    /// and x0^4 >= 2 R delta, so f(x0) >= 0.
    #[inline(always)]
    pub(crate) fn upper_bound(cr: f64, rd: f64) -> f64 {
        (2.0 * cr).cbrt().max((2.0 * rd.max(0.0)).sqrt().sqrt())
    }

    /// Contact radius on the stable branch for `overlap` >= the break overlap, m.
    #[inline]
    pub fn contact_radius(p: &PairParams, overlap: f64, r_eff: f64) -> f64 {
        let x = Self::solve_sqrt_radius(p, overlap, r_eff, 0.0);
        x * x
    }

    /// sqrt(a) for `overlap`, starting Newton from `guess` when it lies on the stable
    /// branch (f'(guess) > 0), else from the upper bound.
    #[inline]
    fn solve_sqrt_radius(p: &PairParams, overlap: f64, r_eff: f64, guess: f64) -> f64 {
        let c = Self::c(p);
        let cr = c * r_eff;
        let rd = r_eff * overlap;
        let f = |x: f64| x * x * x * x - cr * x - rd;
        let stable = |x: f64| 4.0 * x * x * x > cr;
        let mut x = if guess > 0.0 && stable(guess) {
            if f(guess) < 0.0 {
                // Left of the root on the stable branch: one Newton step lands right of it
                // (convexity), from where the iteration below decreases onto it.
                guess - f(guess) / (4.0 * guess * guess * guess - cr)
            } else {
                guess
            }
        } else {
            Self::upper_bound(cr, rd)
        };
        if x == 0.0 {
            return 0.0;
        }
        for _ in 0..100 {
            let x3 = x * x * x;
            let f = x3 * x - cr * x - rd;
            let df = 4.0 * x3 - cr;
            if df <= 0.0 || f <= 0.0 {
                break; // at (or a rounding step past) the fold or the root
            }
            let dx = f / df;
            x -= dx;
            if dx <= 1e-15 * x {
                break;
            }
        }
        x
    }

    /// Force of a contact with radius `a`, positive repulsive, N.
    #[inline(always)]
    pub fn force_at_radius(p: &PairParams, a: f64, r_eff: f64) -> f64 {
        let a3 = a * a * a;
        4.0 * p.e_star * a3 / (3.0 * r_eff) - (8.0 * PI * p.work_of_adhesion * p.e_star * a3).sqrt()
    }

    /// Overlap of a contact with radius `a`, m.
    pub fn overlap_at_radius(p: &PairParams, a: f64, r_eff: f64) -> f64 {
        a * a / r_eff - Self::c(p) * a.sqrt()
    }

    /// Energy of a formed contact at `overlap` (elastic minus surface), J; its derivative
    /// in the overlap is the force, so the energy a contact cycle dissipates follows.
    pub fn energy_engaged(p: &PairParams, overlap: f64, r_eff: f64) -> f64 {
        <Self as NormalModel>::energy(p, overlap, r_eff, 0.0, &JkrHistory { engaged: true, sqrt_a: 0.0 })
    }

    /// Pull-off force 1.5 pi w R*, N (magnitude of the largest tension).
    pub fn pull_off_force(p: &PairParams, r_eff: f64) -> f64 {
        1.5 * PI * p.work_of_adhesion * r_eff
    }
}

impl NormalModel for Jkr {
    type History = JkrHistory;
    const ADHESIVE: bool = true;
    const NAME: &'static str = "jkr";

    fn reach(p: &PairParams, r_eff: f64) -> f64 {
        -Self::break_overlap(p, r_eff)
    }

    /// |F_ne + 2 F_pulloff|, F_ne the JKR force (LAMMPS GRANULAR's F_n,0 for JKR, after
    /// Thornton 1991 and Marshall 2009 eq 43): a neck at zero load resists rolling as the
    /// adhesion that holds it, not as the net force, which is about zero in a bed at rest.
    #[inline(always)]
    fn rolling_load(p: &PairParams, n: &NormalEval, _: f64, r_eff: f64) -> f64 {
        (n.force + 2.0 * Self::pull_off_force(p, r_eff)).abs()
    }

    #[inline]
    fn eval(p: &PairParams, g: &ContactGeometry, _: f64, h: &mut JkrHistory) -> Option<NormalEval> {
        let (overlap, r_eff, m_eff) = (g.overlap, g.r_eff, g.m_eff);
        // The neck snaps on at touch and off at delta_c: real jumps, sampled as they come.
        if !h.engaged {
            if overlap < 0.0 {
                return None;
            }
            h.engaged = true;
        } else if overlap < 0.0 && overlap < Self::break_overlap(p, r_eff) {
            *h = JkrHistory::default();
            return None;
        }
        let x = Self::solve_sqrt_radius(p, overlap, r_eff, h.sqrt_a);
        h.sqrt_a = x;
        let a = x * x;
        let s = 2.0 * p.e_star * a;
        let sam = (a * m_eff).sqrt();
        Some(NormalEval {
            force: Self::force_at_radius(p, a, r_eff),
            stiffness: s,
            damping_scale: p.sqrt_2e_star * sam,
            contact_radius: a,
            sqrt_radius_mass: sam,
        })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, _: f64, h: &JkrHistory) -> f64 {
        if !h.engaged {
            return 0.0;
        }
        // Superposition at fixed contact radius a: the Hertz field (load P1, approach
        // d1 = a^2/R*) plus a flat punch of stiffness 2 E* a carrying the rest of the
        // approach. U_e = 8/15 E* a^5/R*^2 + P1 (delta - d1) + E* a (delta - d1)^2, and the
        // adhered area stores -pi a^2 w.
        let a = Self::contact_radius(p, overlap, r_eff);
        let es = p.e_star;
        let p1 = 4.0 * es * a * a * a / (3.0 * r_eff);
        let dd = overlap - a * a / r_eff;
        8.0 / 15.0 * es * a.powi(5) / (r_eff * r_eff) + p1 * dd + es * a * dd * dd - PI * a * a * p.work_of_adhesion
    }
}
