//! The paper's Hertz-Mindlin and linear spring-dashpot laws ([`HertzLaw`], [`LinearLaw`])
//! four pairs at a time in AVX2 registers: geometry, normal force, dashpot and tangential
//! spring with its Coulomb cap, one pair a lane, for pass 1's batches.
//!
//! The pairs' bodies are loaded as rows ([pos radius] [vel mass] [omega -]) and turned into
//! lanes by a 4 x 4 transpose; every quantity of the pair-by-pair code
//! (`super::pairs::batch_geometry`, then the law's `evaluate` on its interior path) is then
//! one register for four pairs, computed by the same operations in the same order (no
//! fused multiply-add), so each lane's result is that pair's bits (tested). Branches become
//! masks: a lane out of reach or apart gets no force and a cleared history; the tangential
//! spring's rotation into the tangent plane and the Coulomb cap are blends, their square
//! roots and divisions taken only when a lane needs them. A lane in its edge window (a
//! pair touching or parting within this step, whose force is a window mean) is rare and is
//! left to the pair-by-pair code: the kernel then reports that it did nothing.

use std::arch::x86_64::*;

use super::body::Body;
use super::forces::Inputs;
use super::pairs::{BATCH, PairOut, Reach};
use crate::contact::normal::{JkrHistory, StiffnessCache};
use crate::contact::{
    ContactLaw, FrictionlessHertzLaw, FrictionlessJkrLaw, FrictionlessLinearLaw, HertzLaw, Jkr, JkrLaw, LinearLaw,
    TangentialHistory,
};
use crate::material::{PairParams, PairTable};
use crate::math::Vec3;
use std::any::TypeId;
use std::f64::consts::PI;

/// The histories of `L`'s pairs as `K`'s, when `L` is `K` (a test the compiler settles for
/// each `L`).
#[inline(always)]
pub(super) fn as_law<L: ContactLaw, K: ContactLaw>(h: &mut [L::History]) -> Option<&mut [K::History]> {
    if TypeId::of::<L>() == TypeId::of::<K>() {
        // SAFETY: `L` is `K`, so `L::History` is `K::History`: same type, same layout.
        Some(unsafe { &mut *(h as *mut [L::History] as *mut [K::History]) })
    } else {
        None
    }
}

/// Whether `L` has a lane kernel.
#[inline(always)]
pub(super) fn has_lanes<L: ContactLaw>() -> bool {
    windowed::<L>() || is::<L, JkrLaw>() || is::<L, FrictionlessJkrLaw>()
}

/// Whether `L` has a lane kernel whose contacts start at the edge of their window
/// ([`LaneLaw::WINDOWED`]).
#[inline(always)]
pub(super) fn windowed<L: ContactLaw>() -> bool {
    is::<L, HertzLaw>() || is::<L, LinearLaw>() || is::<L, FrictionlessHertzLaw>() || is::<L, FrictionlessLinearLaw>()
}

/// Whether `L` is `K`.
#[inline(always)]
fn is<L: ContactLaw, K: ContactLaw>() -> bool {
    TypeId::of::<L>() == TypeId::of::<K>()
}

/// Runs the groups of four of a batch of pairs (at most [`BATCH`]) through `K`'s kernel,
/// marking in `done` the pairs it evaluated (see [`law4`]).
///
/// # Safety
/// AVX2 and FMA.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) unsafe fn groups<K: LaneLaw>(
    inp: &Inputs,
    reach: Reach,
    is: &[u32],
    js: &[u32],
    hk: &[usize; BATCH],
    hist: &mut [K::History],
    out: &mut [PairOut; BATCH],
    near: &mut [bool; BATCH],
    done: &mut [bool; BATCH],
) {
    let n = is.len();
    // Inlined always: left to the compiler, whether it was depended on where the code
    // around fell into codegen units, and a call here cost the dense step 5%.
    #[inline(always)]
    fn quad_of(is: &[u32], js: &[u32], hk: &[usize; BATCH], g: usize) -> Quad {
        let (g0, m) = (4 * g, (is.len() - 4 * g).min(4));
        // Lanes beyond the batch repeat its first pair (computed, not written).
        let pick = |l: usize| if l < m { g0 + l } else { g0 };
        Quad {
            is: std::array::from_fn(|l| is[pick(l)]),
            js: std::array::from_fn(|l| js[pick(l)]),
            hk: std::array::from_fn(|l| hk[pick(l)]),
            n: m,
        }
    }
    let quad = |g: usize| quad_of(is, js, hk, g);
    // Two quads side by side where the law's core is short enough for both to overlap in
    // the processor (JKR's, with its Newton loop, measured 5% slower so).
    let left = if n > 4 && K::WINDOWED {
        // SAFETY: the caller has AVX2 and FMA.
        unsafe { law8::<K>(inp.bodies, &[quad(0), quad(1)], reach, inp.table, hist, inp.dt, out, near) }
    } else {
        let mut left = 0;
        for g in 0..n.div_ceil(4) {
            let (g0, m) = (4 * g, (n - 4 * g).min(4));
            let (out, near) = (&mut out[g0..g0 + m], &mut near[g0..g0 + m]);
            // SAFETY: as above.
            left |= unsafe { law4::<K>(inp.bodies, &quad(g), reach, inp.table, hist, inp.dt, out, near) } << g0;
        }
        left
    };
    for (l, d) in done[..n].iter_mut().enumerate() {
        *d = left >> l & 1 == 0;
    }
}

/// What differs between the laws the kernel runs: the normal force inside the contact, its
/// dashpot's tension rule, the tangential spring's coefficients and the history they keep.
pub(super) trait LaneLaw: ContactLaw {
    /// Whether the dashpot may not pull (`Viscous<true>`).
    const NO_TENSION: bool;
    /// Whether the normal part averages over the edge window (Hertz, linear: a contact
    /// exists from overlap -h on, and its window mean is taken pair by pair); else the
    /// part says itself which lanes touch ([`LaneLaw::touching`]).
    const WINDOWED: bool;
    /// Whether the law has a tangential spring (else: no tangential force, no torque).
    const FRICTION: bool = true;
    /// The normal part's history.
    type NormalHistory;
    /// A contact's normal-part history.
    fn normal_history(h: &Self::History) -> &Self::NormalHistory;
    /// For a law that is not windowed: which of the lanes `within` reach are in contact
    /// (`nh`: each lane's normal-part history).
    ///
    /// # Safety
    /// AVX2 and FMA.
    unsafe fn touching(_: &Params, _: &Inside, within: __m256d, _: &[&Self::NormalHistory; 4]) -> __m256d {
        within
    }
    /// The normal part inside the contact, for the lanes of `g` (`live`: those in use).
    ///
    /// # Safety
    /// AVX2 and FMA.
    unsafe fn normal(p: &Params, g: &Inside, live: __m256d, nh: &[&Self::NormalHistory; 4]) -> Normal;
    /// The tangential spring's stored stretch (zero without one).
    fn stretch(h: &Self::History) -> &[f64; 3];
    /// A live contact's history: its new stretch, and lane `l` of the normal part's state.
    fn keep(h: &mut Self::History, xi: [f64; 3], n: &Normal, l: usize);
}

/// The stretch of a law without a tangential spring.
const NO_STRETCH: [f64; 3] = [0.0; 3];

/// The lane kernel of a frictionless composition (`$free`), the normal part of `$law`'s.
macro_rules! frictionless {
    ($free:ty, $law:ty, |$h:ident, $n:ident, $l:ident| $keep:expr) => {
        impl LaneLaw for $free {
            const NO_TENSION: bool = <$law as LaneLaw>::NO_TENSION;
            const WINDOWED: bool = <$law as LaneLaw>::WINDOWED;
            const FRICTION: bool = false;
            type NormalHistory = <$law as LaneLaw>::NormalHistory;

            #[inline(always)]
            fn normal_history(h: &Self::History) -> &Self::NormalHistory {
                &h.0
            }

            #[inline(always)]
            unsafe fn touching(p: &Params, g: &Inside, within: __m256d, nh: &[&Self::NormalHistory; 4]) -> __m256d {
                // SAFETY: the caller's AVX2 context.
                unsafe { <$law as LaneLaw>::touching(p, g, within, nh) }
            }

            #[inline(always)]
            unsafe fn normal(p: &Params, g: &Inside, live: __m256d, nh: &[&Self::NormalHistory; 4]) -> Normal {
                // SAFETY: the caller's AVX2 context.
                unsafe { <$law as LaneLaw>::normal(p, g, live, nh) }
            }

            #[inline(always)]
            fn stretch(_: &Self::History) -> &[f64; 3] {
                &NO_STRETCH
            }

            #[inline(always)]
            #[allow(unused_variables)]
            fn keep($h: &mut Self::History, _: [f64; 3], $n: &Normal, $l: usize) {
                $keep
            }
        }
    };
}

frictionless!(FrictionlessHertzLaw, HertzLaw, |h, n, l| ());
frictionless!(FrictionlessLinearLaw, LinearLaw, |h, n, l| h.0 = StiffnessCache::new(n.state[0][l], n.state[1][l]));
frictionless!(FrictionlessJkrLaw, JkrLaw, |h, n, l| h.0 = JkrHistory { engaged: true, sqrt_a: n.state[0][l] });

/// What the normal part hands on, four lanes of each.
pub(super) struct Normal {
    /// Elastic force (positive repulsive).
    f_el: __m256d,
    /// sqrt(S m*) of the dashpot.
    scale: __m256d,
    /// Tangential stiffness and dashpot coefficient.
    kt: __m256d,
    ct: __m256d,
    /// State the part keeps per contact (the linear law's stiffness and its argument).
    state: [[f64; 4]; 2],
}

/// The geometry of four contacts, as the normal part sees it.
pub(super) struct Inside {
    overlap: __m256d,
    r_eff: __m256d,
    m_eff: __m256d,
    /// Hertz's contact radius sqrt(R* delta) and sqrt(a m*).
    a: __m256d,
    sam: __m256d,
    /// Half the overlap change of this step.
    h: __m256d,
}

impl LaneLaw for HertzLaw {
    const NO_TENSION: bool = true;
    const WINDOWED: bool = true;
    type NormalHistory = ();

    #[inline(always)]
    fn normal_history(h: &Self::History) -> &() {
        &h.0
    }

    #[inline(always)]
    unsafe fn normal(p: &Params, g: &Inside, live: __m256d, _: &[&(); 4]) -> Normal {
        // SAFETY: register operations only, in the caller's AVX2 context.
        unsafe {
            let zero = _mm256_setzero_pd();
            let (h2, o2) = (_mm256_mul_pd(g.h, g.h), _mm256_mul_pd(g.overlap, g.overlap));
            let corrected = _mm256_cmp_pd::<_CMP_GT_OQ>(h2, _mm256_mul_pd(_mm256_set1_pd(1e-8), o2));
            let q = if _mm256_movemask_pd(_mm256_and_pd(corrected, live)) != 0 {
                _mm256_and_pd(_mm256_div_pd(h2, o2), corrected)
            } else {
                zero
            };
            let c15 = series(q, 0.125, 0.004_687_5);
            let c025 = series(q, -0.031_25, -0.007_519_531_25);
            let stiffness = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), p.e_star), g.a);
            let f_el =
                _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(2.0 / 3.0), stiffness), g.overlap), c15);
            Normal {
                f_el,
                scale: _mm256_mul_pd(_mm256_mul_pd(p.sqrt_2e_star, g.sam), c025),
                kt: _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(8.0), p.g_star), g.a),
                ct: _mm256_mul_pd(_mm256_mul_pd(p.eta_t, p.sqrt_8g_star), g.sam),
                state: [[0.0; 4]; 2],
            }
        }
    }

    #[inline(always)]
    fn stretch(h: &Self::History) -> &[f64; 3] {
        &h.1.xi
    }

    #[inline(always)]
    fn keep(h: &mut Self::History, xi: [f64; 3], _: &Normal, _: usize) {
        h.1 = TangentialHistory { xi };
    }
}

impl LaneLaw for LinearLaw {
    const NO_TENSION: bool = false;
    const WINDOWED: bool = true;
    type NormalHistory = StiffnessCache;

    #[inline(always)]
    fn normal_history(h: &Self::History) -> &StiffnessCache {
        &h.0
    }

    #[inline(always)]
    unsafe fn normal(p: &Params, g: &Inside, live: __m256d, nh: &[&StiffnessCache; 4]) -> Normal {
        // SAFETY: register operations only, in the caller's AVX2 context.
        unsafe {
            // Eq 6's argument X, as `LinearSpring::stiffness_argument`; the stiffness from
            // the contact's cache where X is the one it holds, else X^(1/5) lane by lane.
            let e2 = _mm256_mul_pd(p.e_star, p.e_star);
            let v2 = _mm256_mul_pd(p.impact_velocity, p.impact_velocity);
            let x = _mm256_mul_pd(_mm256_set1_pd(15.0 / 16.0), _mm256_mul_pd(e2, e2));
            let x = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(x, v2), _mm256_mul_pd(g.r_eff, g.r_eff)), g.m_eff);
            let x = lanes(x);
            let live = _mm256_movemask_pd(live);
            let k: [f64; 4] = std::array::from_fn(|l| {
                let (cx, ck) = nh[l].get();
                if live >> l & 1 == 0 || x[l] == cx { ck } else { 16.0 / 15.0 * x[l].powf(0.2) }
            });
            let kv = _mm256_loadu_pd(k.as_ptr());
            // Inside the contact the window means of delta_+ and of the step are delta and 1.
            let root = _mm256_sqrt_pd(_mm256_mul_pd(kv, g.m_eff));
            Normal {
                f_el: _mm256_mul_pd(kv, g.overlap),
                scale: root,
                kt: _mm256_mul_pd(p.kt_ratio, kv),
                ct: _mm256_mul_pd(_mm256_mul_pd(p.ct_ratio, p.eta_n), root),
                state: [x, k],
            }
        }
    }

    #[inline(always)]
    fn stretch(h: &Self::History) -> &[f64; 3] {
        &h.1.xi
    }

    #[inline(always)]
    fn keep(h: &mut Self::History, xi: [f64; 3], n: &Normal, l: usize) {
        *h = (StiffnessCache::new(n.state[0][l], n.state[1][l]), TangentialHistory { xi });
    }
}

impl LaneLaw for JkrLaw {
    const NO_TENSION: bool = true;
    const WINDOWED: bool = false;
    type NormalHistory = JkrHistory;

    #[inline(always)]
    fn normal_history(h: &Self::History) -> &JkrHistory {
        &h.0
    }

    #[inline(always)]
    unsafe fn touching(p: &Params, g: &Inside, within: __m256d, nh: &[&JkrHistory; 4]) -> __m256d {
        // As `Jkr::eval`: a pair without a neck touches from overlap 0 on; a neck holds
        // down to the break overlap (taken lane by lane, where a neck is under tension).
        // SAFETY: register operations only, in the caller's AVX2 context.
        unsafe {
            let (overlap, r_eff) = (lanes(g.overlap), lanes(g.r_eff));
            let c = lanes(p.jkr_c);
            let within = _mm256_movemask_pd(within);
            let mut bits = 0;
            for l in 0..4 {
                let h = nh[l];
                let apart = if !h.engaged {
                    overlap[l] < 0.0
                } else {
                    overlap[l] < 0.0 && overlap[l] < Jkr::break_overlap_of(c[l], r_eff[l])
                };
                bits |= (((within >> l & 1 == 1) && !apart) as i32) << l;
            }
            mask_of(bits)
        }
    }

    #[inline(always)]
    unsafe fn normal(p: &Params, g: &Inside, live: __m256d, nh: &[&JkrHistory; 4]) -> Normal {
        // SAFETY: register operations only, in the caller's AVX2 context.
        unsafe {
            // The contact radius: Newton on x^4 - c R x - R delta from the last radius or the
            // upper bound, as `Jkr::solve_sqrt_radius`, every lane stopping where it would.
            let cr = _mm256_mul_pd(p.jkr_c, g.r_eff);
            let rd = _mm256_mul_pd(g.r_eff, g.overlap);
            let zero = _mm256_setzero_pd();
            let four = _mm256_set1_pd(4.0);
            let guess = _mm256_setr_pd(nh[0].sqrt_a, nh[1].sqrt_a, nh[2].sqrt_a, nh[3].sqrt_a);
            let slope = _mm256_sub_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(four, guess), guess), guess), cr);
            let usable = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(guess, zero),
                _mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(four, guess), guess), guess), cr),
            );
            let g4 = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(guess, guess), guess), guess);
            let fg = _mm256_sub_pd(_mm256_sub_pd(g4, _mm256_mul_pd(cr, guess)), rd);
            let stepped = _mm256_sub_pd(guess, _mm256_div_pd(fg, slope));
            let from_guess = _mm256_blendv_pd(guess, stepped, _mm256_cmp_pd::<_CMP_LT_OQ>(fg, zero));
            let fresh = _mm256_movemask_pd(_mm256_andnot_pd(usable, live));
            let mut x = from_guess;
            if fresh != 0 {
                let (cr, rd) = (lanes(cr), lanes(rd));
                let bound: [f64; 4] = std::array::from_fn(|l| Jkr::upper_bound(cr[l], rd[l]));
                x = _mm256_blendv_pd(_mm256_loadu_pd(bound.as_ptr()), from_guess, usable);
            }
            let mut active = _mm256_andnot_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(x, zero), live);
            for _ in 0..100 {
                if _mm256_movemask_pd(active) == 0 {
                    break;
                }
                let x3 = _mm256_mul_pd(_mm256_mul_pd(x, x), x);
                let f = _mm256_sub_pd(_mm256_sub_pd(_mm256_mul_pd(x3, x), _mm256_mul_pd(cr, x)), rd);
                let df = _mm256_sub_pd(_mm256_mul_pd(four, x3), cr);
                let stop = _mm256_or_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(df, zero), _mm256_cmp_pd::<_CMP_LE_OQ>(f, zero));
                active = _mm256_andnot_pd(stop, active);
                let dx = _mm256_div_pd(f, df);
                x = _mm256_blendv_pd(x, _mm256_sub_pd(x, dx), active);
                let small = _mm256_cmp_pd::<_CMP_LE_OQ>(dx, _mm256_mul_pd(_mm256_set1_pd(1e-15), x));
                active = _mm256_andnot_pd(small, active);
            }
            let a = _mm256_mul_pd(x, x);
            let sam = _mm256_sqrt_pd(_mm256_mul_pd(a, g.m_eff));
            // `Jkr::force_at_radius`.
            let a3 = _mm256_mul_pd(_mm256_mul_pd(a, a), a);
            let elastic = _mm256_div_pd(
                _mm256_mul_pd(_mm256_mul_pd(four, p.e_star), a3),
                _mm256_mul_pd(_mm256_set1_pd(3.0), g.r_eff),
            );
            let surface = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(8.0 * PI), p.work_of_adhesion), p.e_star);
            let f_el = _mm256_sub_pd(elastic, _mm256_sqrt_pd(_mm256_mul_pd(surface, a3)));
            Normal {
                f_el,
                scale: _mm256_mul_pd(p.sqrt_2e_star, sam),
                kt: _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(8.0), p.g_star), a),
                ct: _mm256_mul_pd(_mm256_mul_pd(p.eta_t, p.sqrt_8g_star), sam),
                state: [lanes(x), [0.0; 4]],
            }
        }
    }

    #[inline(always)]
    fn stretch(h: &Self::History) -> &[f64; 3] {
        &h.1.xi
    }

    #[inline(always)]
    fn keep(h: &mut Self::History, xi: [f64; 3], n: &Normal, l: usize) {
        *h = (JkrHistory { engaged: true, sqrt_a: n.state[0][l] }, TangentialHistory { xi });
    }
}

/// The stored stretches of the four lanes' contacts, as x, y and z lanes: two doubles of each
/// loaded at once and transposed. (Built from four arrays copied through the stack, each
/// load waited on the two stores it straddled: the dense and `mid20` steps ran 11-15%
/// slower.)
#[inline(always)]
fn stretch4<K: LaneLaw>(hist: &[K::History], hk: &[usize; 4]) -> (__m256d, __m256d, __m256d) {
    let s = hk.map(|k| K::stretch(&hist[k]));
    // SAFETY: each load reads two of an array's three doubles; register operations
    // otherwise, in the caller's AVX2 context.
    unsafe {
        let xy = |l: usize| _mm_loadu_pd(s[l].as_ptr());
        let even = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(xy(0)), xy(2));
        let odd = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(xy(1)), xy(3));
        (
            _mm256_unpacklo_pd(even, odd),
            _mm256_unpackhi_pd(even, odd),
            _mm256_setr_pd(s[0][2], s[1][2], s[2][2], s[3][2]),
        )
    }
}

/// Lanes set where bit l of `bits` is.
#[inline(always)]
fn mask_of(bits: i32) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe {
        let each = _mm256_setr_epi64x(1, 2, 4, 8);
        _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(bits as i64), each), each))
    }
}

/// 1 + q (c2 + q c4), as `Hertz::eval` writes its window-mean series.
#[inline(always)]
fn series(q: __m256d, c2: f64, c4: f64) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe {
        _mm256_add_pd(
            _mm256_set1_pd(1.0),
            _mm256_mul_pd(q, _mm256_add_pd(_mm256_set1_pd(c2), _mm256_mul_pd(q, _mm256_set1_pd(c4)))),
        )
    }
}

/// Four pairs: their particles and, for each, the index of its history.
#[derive(Clone, Copy, Debug)]
pub(super) struct Quad {
    pub is: [u32; 4],
    pub js: [u32; 4],
    pub hk: [usize; 4],
    /// Lanes in use (1..=4); the others repeat lane 0 and write nothing.
    pub n: usize,
}

/// Evaluates the four pairs of `q`: writes their outputs into `out[..q.n]`, their
/// within-reach flags into `near[..q.n]` and their histories, except for the pairs within
/// reach in their edge window, which it leaves as they are and returns as bits (lane l:
/// bit l) for the caller to take pair by pair.
///
/// # Safety
/// The processor must have AVX2 and FMA (`crate::isa::avx2`).
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn law4<K: LaneLaw>(
    bodies: &[Body],
    q: &Quad,
    reach: Reach,
    table: &PairTable,
    hist: &mut [K::History],
    dt: f64,
    out: &mut [PairOut],
    near: &mut [bool],
) -> u32 {
    // SAFETY: the caller has AVX2 and FMA.
    let (g, p) = unsafe { quad_geometry(bodies, q, reach, table, Reach::by_travels::<K>(), K::ROTATES) };
    // SAFETY: as above.
    unsafe { contact4::<K>(&g, &p, hist, &q.hk, q.n, dt, out, near) }.left
}

/// [`law4`] for two quads, the second's lanes in `out[4..]`, `near[4..]` and bits 4.. of
/// what it returns. Both geometries come first: each is a chain of roots and divisions
/// (distance, its inverse, the contact radius, the dashpot's root), and side by side the
/// second runs while the first waits.
///
/// # Safety
/// The processor must have AVX2 and FMA (`crate::isa::avx2`).
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn law8<K: LaneLaw>(
    bodies: &[Body],
    q: &[Quad; 2],
    reach: Reach,
    table: &PairTable,
    hist: &mut [K::History],
    dt: f64,
    out: &mut [PairOut],
    near: &mut [bool],
) -> u32 {
    let travels = Reach::by_travels::<K>();
    // SAFETY (both): the caller has AVX2 and FMA.
    let ((g0, p0), (g1, p1)) = unsafe {
        (
            quad_geometry(bodies, &q[0], reach, table, travels, K::ROTATES),
            quad_geometry(bodies, &q[1], reach, table, travels, K::ROTATES),
        )
    };
    let (out0, out1) = out.split_at_mut(4);
    let (near0, near1) = near.split_at_mut(4);
    // SAFETY: as above.
    let left0 = unsafe { contact4::<K>(&g0, &p0, hist, &q[0].hk, q[0].n, dt, out0, near0) }.left;
    let left1 = unsafe { contact4::<K>(&g1, &p1, hist, &q[1].hk, q[1].n, dt, out1, near1) }.left;
    left0 | left1 << 4
}

/// The geometry and constants of the four pairs of `q`.
///
/// # Safety
/// AVX2 and FMA.
#[inline(always)]
unsafe fn quad_geometry(
    bodies: &[Body],
    q: &Quad,
    reach: Reach,
    table: &PairTable,
    travels: bool,
    rotates: bool,
) -> (Geometry4, Params) {
    let (bi, bj) = (q.is.map(|i| &bodies[i as usize]), q.js.map(|j| &bodies[j as usize]));
    // SAFETY: the caller has AVX2 and FMA.
    (unsafe { pair_geometry(&bi, &bj, q.n, reach, travels, rotates) }, Params::of(table, &bi, &bj))
}

/// Four contacts of particles with one flat wall (a box face), each the wall as a body of
/// infinite radius and mass, as [`super::side::flat_wall_contact`] has it.
pub(super) struct WallQuad<'a> {
    pub bodies: [&'a Body; 4],
    /// Overlap of each particle with the wall (all within reach).
    pub overlap: [f64; 4],
    /// The unit normal from the particles towards the wall, and the wall's velocity.
    pub normal: Vec3,
    pub wall_vel: Vec3,
    pub params: [&'a PairParams; 4],
    /// Index of each contact's history.
    pub hk: [usize; 4],
    /// Lanes in use (1..=4); the others repeat lane 0 and write nothing.
    pub n: usize,
}

/// Evaluates the four wall contacts of `w`, as [`law4`] its pairs: `out[..w.n]` and the
/// histories, except for the contacts in their edge window (returned as `left`); `live`
/// says which of the others are in contact (the rest exert nothing).
///
/// # Safety
/// The processor must have AVX2 and FMA (`crate::isa::avx2`).
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn wall4<K: LaneLaw>(w: &WallQuad, hist: &mut [K::History], dt: f64, out: &mut [PairOut]) -> Lanes4 {
    // SAFETY: each row is 4 doubles of a 32-byte aligned `Body` (see `rows`).
    let [_, _, _, r] = unsafe { rows(&w.bodies, 0) };
    let [vx, vy, vz, m] = unsafe { rows(&w.bodies, 4) };
    let [wx, wy, wz, _] = unsafe { rows(&w.bodies, 8) };
    let zero = _mm256_setzero_pd();
    // SAFETY: four doubles.
    let overlap = unsafe { _mm256_loadu_pd(w.overlap.as_ptr()) };
    // `ContactGeometry::new` with R* = r, m* = m.
    let a = _mm256_sqrt_pd(_mm256_mul_pd(r, _mm256_max_pd(overlap, zero)));
    let sam = _mm256_sqrt_pd(_mm256_mul_pd(a, m));
    let (nx, ny, nz) = (_mm256_set1_pd(w.normal.x), _mm256_set1_pd(w.normal.y), _mm256_set1_pd(w.normal.z));
    let wv = |c: usize| _mm256_set1_pd(w.wall_vel[c]);
    let l = _mm256_sub_pd(r, _mm256_mul_pd(_mm256_set1_pd(0.5), overlap));
    let (cx, cy, cz) = cross(_mm256_mul_pd(l, wx), _mm256_mul_pd(l, wy), _mm256_mul_pd(l, wz), nx, ny, nz);
    let g = Geometry4 {
        nx,
        ny,
        nz,
        vrx: _mm256_add_pd(_mm256_sub_pd(vx, wv(0)), cx),
        vry: _mm256_add_pd(_mm256_sub_pd(vy, wv(1)), cy),
        vrz: _mm256_add_pd(_mm256_sub_pd(vz, wv(2)), cz),
        l_i: l,
        l_j: l,
        overlap,
        r_eff: r,
        m_eff: m,
        a,
        sam,
        within: valid(w.n),
    };
    let p = Params::of_each(w.params);
    // SAFETY: the caller has AVX2 and FMA.
    unsafe { contact4::<K>(&g, &p, hist, &w.hk, w.n, dt, out, &mut [false; 4]) }
}

/// What the law's core says of its lanes (lane l: bit l).
#[derive(Clone, Copy, Debug)]
pub(super) struct Lanes4 {
    /// Within reach in the edge window: left as they were, for the caller.
    pub left: u32,
    /// In contact (and not left).
    pub live: u32,
}

/// Lanes `0..n` set.
#[inline(always)]
fn valid(n: usize) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe { _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_set1_epi64x(n as i64), _mm256_setr_epi64x(0, 1, 2, 3))) }
}

/// The geometry of four contacts, as the law's core ([`contact4`]) takes it.
#[derive(Clone, Copy)]
struct Geometry4 {
    /// The unit normal, from the first body towards the second.
    nx: __m256d,
    ny: __m256d,
    nz: __m256d,
    /// The first body's contact point's velocity relative to the second's.
    vrx: __m256d,
    vry: __m256d,
    vrz: __m256d,
    /// The distances from the centres to the contact point.
    l_i: __m256d,
    l_j: __m256d,
    overlap: __m256d,
    r_eff: __m256d,
    m_eff: __m256d,
    /// Hertz's contact radius sqrt(R* delta) and sqrt(a m*).
    a: __m256d,
    sam: __m256d,
    /// The lanes in use within the law's reach.
    within: __m256d,
}

/// The geometry of four pairs of bodies, as `batch_geometry` computes it; lanes `n..`
/// are out of reach. `travels`: whether the pairs' reach is bounded by their travels
/// ([`Reach::by_travels`]).
///
/// # Safety
/// AVX2 and FMA.
#[inline(always)]
unsafe fn pair_geometry(
    bi: &[&Body; 4],
    bj: &[&Body; 4],
    n: usize,
    reach: Reach,
    travels: bool,
    rotates: bool,
) -> Geometry4 {
    // SAFETY: each row is 4 doubles of a 32-byte aligned `Body` (repr(C): pos, radius,
    // vel, mass, omega, material and travel).
    let [xi, yi, zi, ri] = unsafe { rows(bi, 0) };
    let [vxi, vyi, vzi, mi] = unsafe { rows(bi, 4) };
    let [wxi, wyi, wzi, ei] = unsafe { rows(bi, 8) };
    let [xj, yj, zj, rj] = unsafe { rows(bj, 0) };
    let [vxj, vyj, vzj, mj] = unsafe { rows(bj, 4) };
    let [wxj, wyj, wzj, ej] = unsafe { rows(bj, 8) };
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe {
        let (dx, dy, dz) = (_mm256_sub_pd(xj, xi), _mm256_sub_pd(yj, yi), _mm256_sub_pd(zj, zi));
        let dist2 = dot(dx, dy, dz, dx, dy, dz);
        let touch = _mm256_add_pd(ri, rj);
        let rr = _mm256_mul_pd(ri, rj);
        let (mm, msum) = (_mm256_mul_pd(mi, mj), _mm256_add_pd(mi, mj));
        let one = _mm256_set1_pd(1.0);
        let zero = _mm256_setzero_pd();
        let dist = _mm256_sqrt_pd(dist2);
        let inv = _mm256_div_pd(one, dist);
        let r_eff = _mm256_div_pd(rr, touch);
        let m_eff = _mm256_div_pd(mm, msum);
        let overlap = _mm256_sub_pd(touch, dist);
        let a = _mm256_sqrt_pd(_mm256_mul_pd(r_eff, _mm256_max_pd(overlap, zero)));
        let sam = _mm256_sqrt_pd(_mm256_mul_pd(a, m_eff));
        // Coincident centres have no line of centres; any direction pushes them apart.
        let apart = _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero);
        let nx = _mm256_blendv_pd(one, _mm256_mul_pd(dx, inv), apart);
        let ny = _mm256_and_pd(_mm256_mul_pd(dy, inv), apart);
        let nz = _mm256_and_pd(_mm256_mul_pd(dz, inv), apart);
        let half = _mm256_set1_pd(0.5);
        let l_i = _mm256_sub_pd(ri, _mm256_mul_pd(half, overlap));
        let l_j = _mm256_sub_pd(rj, _mm256_mul_pd(half, overlap));
        let sx = _mm256_add_pd(_mm256_mul_pd(l_i, wxi), _mm256_mul_pd(l_j, wxj));
        let sy = _mm256_add_pd(_mm256_mul_pd(l_i, wyi), _mm256_mul_pd(l_j, wyj));
        let sz = _mm256_add_pd(_mm256_mul_pd(l_i, wzi), _mm256_mul_pd(l_j, wzj));
        let (vrx, vry, vrz) = (_mm256_sub_pd(vxi, vxj), _mm256_sub_pd(vyi, vyj), _mm256_sub_pd(vzi, vzj));
        // Spin adds to the sliding velocity only where bodies turn, as `batch_geometry` has it.
        let (vrx, vry, vrz) = if rotates {
            let (cx, cy, cz) = cross(sx, sy, sz, nx, ny, nz);
            (_mm256_add_pd(vrx, cx), _mm256_add_pd(vry, cy), _mm256_add_pd(vrz, cz))
        } else {
            (vrx, vry, vrz)
        };
        let cap = _mm256_set1_pd(reach.cap);
        // `Reach::of`: min keeps the cap where the sum is NaN, as `f64::min` does.
        let reach = if travels {
            let sum = _mm256_add_pd(travel(ei), travel(ej));
            _mm256_max_pd(_mm256_min_pd(sum, cap), _mm256_set1_pd(reach.floor))
        } else {
            cap
        };
        let far = _mm256_add_pd(touch, reach);
        Geometry4 {
            nx,
            ny,
            nz,
            vrx,
            vry,
            vrz,
            l_i,
            l_j,
            overlap,
            r_eff,
            m_eff,
            a,
            sam,
            within: _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(dist2, _mm256_mul_pd(far, far)), valid(n)),
        }
    }
}

/// The law of four contacts of geometry `g` (lanes `0..n` in use, their histories at `hk`
/// in `hist`): writes `out[..n]`, `near[..n]` and the histories of the lanes it takes.
///
/// # Safety
/// AVX2 and FMA.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn contact4<K: LaneLaw>(
    g: &Geometry4,
    p: &Params,
    hist: &mut [K::History],
    hk: &[usize; 4],
    n: usize,
    dt: f64,
    out: &mut [PairOut],
    near: &mut [bool],
) -> Lanes4 {
    // SAFETY: register operations only, in the caller's AVX2 context, and the law's parts,
    // which need no more.
    unsafe {
        let Geometry4 { nx, ny, nz, vrx, vry, vrz, l_i, l_j, overlap, r_eff, m_eff, a, sam, within } = *g;
        let zero = _mm256_setzero_pd();
        let half = _mm256_set1_pd(0.5);
        // The law's cases, as `Law::evaluate` and the normal part's `eval` (Hertz's and the
        // linear spring's are the same).
        let vn = dot(vrx, vry, vrz, nx, ny, nz);
        let abs = _mm256_andnot_pd(_mm256_set1_pd(-0.0), vn);
        let h = _mm256_mul_pd(_mm256_mul_pd(half, abs), _mm256_set1_pd(dt));
        let inside = Inside { overlap, r_eff, m_eff, a, sam, h };
        let (live, left) = if K::WINDOWED {
            let none = _mm256_or_pd(
                _mm256_cmp_pd::<_CMP_LE_OQ>(overlap, neg(h)),
                _mm256_and_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(h, zero), _mm256_cmp_pd::<_CMP_LE_OQ>(overlap, zero)),
            );
            let interior = _mm256_cmp_pd::<_CMP_GE_OQ>(overlap, _mm256_mul_pd(_mm256_set1_pd(8.0), h));
            let touching = _mm256_andnot_pd(none, within);
            let left = _mm256_movemask_pd(_mm256_andnot_pd(interior, touching)) as u32;
            if left == (1 << n) - 1 {
                return Lanes4 { left, live: 0 };
            }
            (_mm256_and_pd(touching, interior), left)
        } else {
            (K::touching(p, &inside, within, &hk.map(|k| K::normal_history(&hist[k]))), 0)
        };
        let normal = K::normal(p, &inside, live, &hk.map(|k| K::normal_history(&hist[k])));
        let f_d = _mm256_mul_pd(_mm256_mul_pd(p.eta_n, normal.scale), vn);
        let f_total = _mm256_add_pd(normal.f_el, f_d);
        let fn_total = if K::NO_TENSION { _mm256_max_pd(f_total, _mm256_min_pd(normal.f_el, zero)) } else { f_total };
        let push = neg(fn_total);
        let (mut fx, mut fy, mut fz) = (_mm256_mul_pd(push, nx), _mm256_mul_pd(push, ny), _mm256_mul_pd(push, nz));

        // Lanes with friction; a frictionless one (the paper's walls) gets no tangential
        // force and an unstretched spring, as `Law::evaluate` has it.
        let sticky = _mm256_cmp_pd::<_CMP_GT_OQ>(p.friction, zero);
        let (ex, ey, ez, ux, uy, uz) = if !K::FRICTION || _mm256_movemask_pd(_mm256_and_pd(sticky, live)) == 0 {
            (zero, zero, zero, zero, zero, zero)
        } else {
            // The tangential spring, dashpot and Coulomb cap (`spring_dashpot_coulomb`).
            let vtx = _mm256_sub_pd(vrx, _mm256_mul_pd(vn, nx));
            let vty = _mm256_sub_pd(vry, _mm256_mul_pd(vn, ny));
            let vtz = _mm256_sub_pd(vrz, _mm256_mul_pd(vn, nz));
            let (kt, ct) = (normal.kt, normal.ct);
            let (mut ex, mut ey, mut ez) = stretch4::<K>(hist, hk);
            let len2 = dot(ex, ey, ez, ex, ey, ez);
            let xn = dot(ex, ey, ez, nx, ny, nz);
            let px = _mm256_sub_pd(ex, _mm256_mul_pd(xn, nx));
            let py = _mm256_sub_pd(ey, _mm256_mul_pd(xn, ny));
            let pz = _mm256_sub_pd(ez, _mm256_mul_pd(xn, nz));
            let stored = _mm256_cmp_pd::<_CMP_GT_OQ>(len2, zero);
            let turned = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_mul_pd(xn, xn), _mm256_mul_pd(_mm256_set1_pd(1e-12), len2)),
                stored,
            );
            // Rescaled to the stored length where the normal turned enough to matter (none of it
            // left: zero).
            let (px, py, pz) = if _mm256_movemask_pd(_mm256_and_pd(turned, live)) != 0 {
                let plen2 = dot(px, py, pz, px, py, pz);
                let s = _mm256_sqrt_pd(_mm256_div_pd(len2, plen2));
                let kept = _mm256_cmp_pd::<_CMP_GT_OQ>(plen2, zero);
                (rescaled(px, s, kept, turned), rescaled(py, s, kept, turned), rescaled(pz, s, kept, turned))
            } else {
                (px, py, pz)
            };
            ex = _mm256_blendv_pd(ex, px, stored);
            ey = _mm256_blendv_pd(ey, py, stored);
            ez = _mm256_blendv_pd(ez, pz, stored);
            let dtv = _mm256_set1_pd(dt);
            ex = _mm256_add_pd(ex, _mm256_mul_pd(vtx, dtv));
            ey = _mm256_add_pd(ey, _mm256_mul_pd(vty, dtv));
            ez = _mm256_add_pd(ez, _mm256_mul_pd(vtz, dtv));
            let nkt = neg(kt);
            let (ctx, cty, ctz) = (_mm256_mul_pd(ct, vtx), _mm256_mul_pd(ct, vty), _mm256_mul_pd(ct, vtz));
            let mut tx = _mm256_sub_pd(_mm256_mul_pd(nkt, ex), ctx);
            let mut ty = _mm256_sub_pd(_mm256_mul_pd(nkt, ey), cty);
            let mut tz = _mm256_sub_pd(_mm256_mul_pd(nkt, ez), ctz);
            let cap = _mm256_mul_pd(p.friction, _mm256_andnot_pd(_mm256_set1_pd(-0.0), fn_total));
            let f2 = dot(tx, ty, tz, tx, ty, tz);
            let sliding = _mm256_cmp_pd::<_CMP_GT_OQ>(f2, _mm256_mul_pd(cap, cap));
            if _mm256_movemask_pd(_mm256_and_pd(sliding, live)) != 0 {
                let s = _mm256_div_pd(cap, _mm256_sqrt_pd(f2));
                tx = _mm256_blendv_pd(tx, _mm256_mul_pd(tx, s), sliding);
                ty = _mm256_blendv_pd(ty, _mm256_mul_pd(ty, s), sliding);
                tz = _mm256_blendv_pd(tz, _mm256_mul_pd(tz, s), sliding);
                let springy = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(kt, zero), sliding);
                ex = _mm256_blendv_pd(ex, spring_back(tx, ctx, kt, springy), sliding);
                ey = _mm256_blendv_pd(ey, spring_back(ty, cty, kt, springy), sliding);
                ez = _mm256_blendv_pd(ez, spring_back(tz, ctz, kt, springy), sliding);
            }
            fx = _mm256_blendv_pd(fx, _mm256_add_pd(fx, tx), sticky);
            fy = _mm256_blendv_pd(fy, _mm256_add_pd(fy, ty), sticky);
            fz = _mm256_blendv_pd(fz, _mm256_add_pd(fz, tz), sticky);
            let (ux, uy, uz) = cross(nx, ny, nz, tx, ty, tz);
            let keep = |v| _mm256_and_pd(v, sticky);
            (keep(ex), keep(ey), keep(ez), keep(ux), keep(uy), keep(uz))
        };

        let (force, torque_dir) = (Vec3s::of(fx, fy, fz), Vec3s::of(ux, uy, uz));
        let (ex, ey, ez, l_i, l_j) = (lanes(ex), lanes(ey), lanes(ez), lanes(l_i), lanes(l_j));
        let (live, within) = (_mm256_movemask_pd(live) as u32, _mm256_movemask_pd(within));
        for l in (0..n).filter(|l| left >> l & 1 == 0) {
            near[l] = within >> l & 1 == 1;
            let h = &mut hist[hk[l]];
            if live >> l & 1 == 1 {
                let o = &mut out[l];
                force.write(l, &mut o.force);
                torque_dir.write(l, &mut o.torque_dir);
                (o.rolling, o.l_i, o.l_j) = (Vec3::zeros(), l_i[l], l_j[l]);
                K::keep(h, [ex[l], ey[l], ez[l]], &normal, l);
            } else {
                out[l] = PairOut::default();
                *h = Default::default();
            }
        }
        Lanes4 { left, live: live & !left & ((1 << n) - 1) }
    }
}

/// The pair constants the kernel uses, a lane per pair.
pub(super) struct Params {
    work_of_adhesion: __m256d,
    impact_velocity: __m256d,
    kt_ratio: __m256d,
    ct_ratio: __m256d,
    e_star: __m256d,
    g_star: __m256d,
    eta_n: __m256d,
    eta_t: __m256d,
    friction: __m256d,
    sqrt_2e_star: __m256d,
    sqrt_8g_star: __m256d,
    jkr_c: __m256d,
}

impl Params {
    /// The constants of each lane's pair of materials.
    #[inline(always)]
    fn of(table: &PairTable, bi: &[&Body; 4], bj: &[&Body; 4]) -> Self {
        Self::of_each(std::array::from_fn(|l| table.pair(bi[l].material, bj[l].material)))
    }

    /// The constants `p` of each lane; one broadcast when all four lanes have the same (a
    /// one-material bed).
    #[inline(always)]
    fn of_each(p: [&PairParams; 4]) -> Self {
        let same = p.iter().all(|&x| std::ptr::eq(x, p[0]));
        macro_rules! lane {
            ($f:ident) => {
                // SAFETY: register operations only, in the caller's AVX2 context.
                unsafe {
                    if same { _mm256_set1_pd(p[0].$f) } else { _mm256_setr_pd(p[0].$f, p[1].$f, p[2].$f, p[3].$f) }
                }
            };
        }
        Params {
            work_of_adhesion: lane!(work_of_adhesion),
            impact_velocity: lane!(impact_velocity),
            kt_ratio: lane!(kt_ratio),
            ct_ratio: lane!(ct_ratio),
            e_star: lane!(e_star),
            g_star: lane!(g_star),
            eta_n: lane!(eta_n),
            eta_t: lane!(eta_t),
            friction: lane!(friction),
            sqrt_2e_star: lane!(sqrt_2e_star),
            sqrt_8g_star: lane!(sqrt_8g_star),
            jkr_c: lane!(jkr_c),
        }
    }
}

/// Four bodies' rows at `offset` (0: pos radius, 4: vel mass, 8: omega -), as lanes.
///
/// # Safety
/// AVX2; `offset` is 0, 4 or 8.
#[inline(always)]
unsafe fn rows(b: &[&Body; 4], offset: usize) -> [__m256d; 4] {
    // SAFETY: a Body is 12 doubles, 32-byte aligned (see `Body`).
    unsafe {
        let row = |k: usize| _mm256_load_pd((b[k] as *const Body as *const f64).add(offset));
        let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
        let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }
}

/// Four bodies' travels (`Body::travel`, as f64) from their third rows' last lanes.
#[inline(always)]
fn travel(last: __m256d) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context. The travel is the
    // high half of each lane.
    unsafe {
        let high = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(last), _mm256_setr_epi32(1, 3, 5, 7, 1, 3, 5, 7));
        _mm256_cvtps_pd(_mm_castsi128_ps(_mm256_castsi256_si128(high)))
    }
}

/// The spring's stretch back from the capped force `t` (and the dashpot's share `c`):
/// -(t + c) / kt where `springy`, else zero.
#[inline(always)]
fn spring_back(t: __m256d, c: __m256d, kt: __m256d, springy: __m256d) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe { _mm256_and_pd(_mm256_div_pd(neg(_mm256_add_pd(t, c)), kt), springy) }
}

/// A projected component `p` rescaled by `s` where `turned` (zero where not `kept`).
#[inline(always)]
fn rescaled(p: __m256d, s: __m256d, kept: __m256d, turned: __m256d) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe { _mm256_blendv_pd(p, _mm256_and_pd(_mm256_mul_pd(p, s), kept), turned) }
}

/// -v, exactly (the sign flipped, as Rust's `-`).
#[inline(always)]
fn neg(v: __m256d) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe { _mm256_xor_pd(v, _mm256_set1_pd(-0.0)) }
}

/// Four lanes' vectors, each as its (x, y) half and its z, for stores as wide as the
/// loads that read them back: the pair pass sums a force as an (x, y) load and a z load,
/// and a load spanning two narrower stores is not forwarded from them (measured: the
/// first add of each pair's force waited for its stores to retire).
struct Vec3s {
    xy: [__m128d; 4],
    z: [f64; 4],
}

impl Vec3s {
    #[inline(always)]
    fn of(x: __m256d, y: __m256d, z: __m256d) -> Self {
        // SAFETY: register operations only, in the caller's AVX2 context.
        unsafe {
            let (even, odd) = (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y));
            Vec3s {
                xy: [
                    _mm256_castpd256_pd128(even),
                    _mm256_castpd256_pd128(odd),
                    _mm256_extractf128_pd::<1>(even),
                    _mm256_extractf128_pd::<1>(odd),
                ],
                z: lanes(z),
            }
        }
    }

    /// Lane `l` into `v`.
    #[inline(always)]
    fn write(&self, l: usize, v: &mut Vec3) {
        let p = v.as_mut_ptr();
        // SAFETY: a `Vec3` is three contiguous doubles.
        unsafe {
            _mm_storeu_pd(p, self.xy[l]);
            *p.add(2) = self.z[l];
        }
    }
}

/// Four lanes as an array.
#[inline(always)]
fn lanes(v: __m256d) -> [f64; 4] {
    let mut a = [0.0f64; 4];
    // SAFETY: `a` holds four doubles.
    unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
    a
}

/// `a . b` as nalgebra sums it: (ax bx + ay by) + az bz.
#[inline(always)]
fn dot(ax: __m256d, ay: __m256d, az: __m256d, bx: __m256d, by: __m256d, bz: __m256d) -> __m256d {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe { _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ax, bx), _mm256_mul_pd(ay, by)), _mm256_mul_pd(az, bz)) }
}

/// `a x b` as nalgebra computes it.
#[inline(always)]
fn cross(ax: __m256d, ay: __m256d, az: __m256d, bx: __m256d, by: __m256d, bz: __m256d) -> (__m256d, __m256d, __m256d) {
    // SAFETY: register operations only, in the caller's AVX2 context.
    unsafe {
        (
            _mm256_sub_pd(_mm256_mul_pd(ay, bz), _mm256_mul_pd(az, by)),
            _mm256_sub_pd(_mm256_mul_pd(az, bx), _mm256_mul_pd(ax, bz)),
            _mm256_sub_pd(_mm256_mul_pd(ax, by), _mm256_mul_pd(ay, bx)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, MixingOptions, WallMaterial};
    use crate::step::lanes::tests::uniform;
    use crate::step::pairs::{Pre, batch_geometry, evaluate};

    fn bits<H: std::fmt::Debug>(o: &PairOut, h: &H) -> (Vec<u64>, String) {
        let v = [o.force, o.torque_dir].into_iter().flat_map(|v| [v.x, v.y, v.z]);
        (v.chain([o.l_i, o.l_j]).map(f64::to_bits).collect(), format!("{h:?}"))
    }

    #[test]
    fn the_windowed_laws_are_those_that_say_so() {
        assert!(windowed::<HertzLaw>() == HertzLaw::WINDOWED && windowed::<LinearLaw>() == LinearLaw::WINDOWED);
        assert!(windowed::<JkrLaw>() == JkrLaw::WINDOWED);
        assert!(windowed::<FrictionlessHertzLaw>() == FrictionlessHertzLaw::WINDOWED);
        assert!(windowed::<FrictionlessLinearLaw>() == FrictionlessLinearLaw::WINDOWED);
        assert!(windowed::<FrictionlessJkrLaw>() == FrictionlessJkrLaw::WINDOWED);
        assert!(!has_lanes::<crate::contact::Rolled<HertzLaw, crate::contact::Cdt>>());
    }

    #[test]
    fn four_lanes_are_the_pair_by_pair_law_bit_for_bit() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 here: nothing to compare");
            return;
        }
        same_bits::<HertzLaw>(0.0, 1e-9, |xi, _| ((), TangentialHistory { xi }));
        same_bits::<LinearLaw>(0.0, 1e-9, |xi, _| (StiffnessCache::default(), TangentialHistory { xi }));
        // Necks formed or not, Newton started from nothing, from below the root, from the
        // unstable branch and from above.
        same_bits::<JkrLaw>(0.02, 3e-9, |xi, k| {
            let sqrt_a = [0.0, 4e-4, 1e-6, 1e-3, 6e-4][k % 5];
            (JkrHistory { engaged: k % 3 != 0, sqrt_a }, TangentialHistory { xi })
        });
        // Friction off: the same normal parts, no tangential spring.
        same_bits::<FrictionlessHertzLaw>(0.0, 1e-9, |_, _| ((), ()));
        same_bits::<FrictionlessLinearLaw>(0.0, 1e-9, |_, _| (StiffnessCache::default(), ()));
        same_bits::<FrictionlessJkrLaw>(0.02, 3e-9, |_, k| {
            let sqrt_a = [0.0, 4e-4, 1e-6, 1e-3, 6e-4][k % 5];
            (JkrHistory { engaged: k % 3 != 0, sqrt_a }, ())
        });
    }

    /// Pairs of every kind the pass meets (deep, ordinary, barely touching, apart within
    /// reach, beyond it, coincident, in the edge window), two materials, stored springs
    /// along the tangent plane, turned out of it and long enough to slide, in full and
    /// partial quads, each quad twice (the second time with the histories the first left,
    /// so the linear law's stiffness comes from its cache): each lane's force, torque arms
    /// and history are the pair-by-pair code's bit for bit, and the kernel leaves to the
    /// caller exactly the pairs in their edge window, untouched.
    fn same_bits<K: LaneLaw>(surface_energy: f64, cap: f64, history: impl Fn([f64; 3], usize) -> K::History) {
        let reach = Reach { cap, floor: 1e-6 * cap };
        let hard = Material { surface_energy, ..Material::paper() };
        let soft = Material { youngs_modulus: 1e8, friction: 0.5, ..hard };
        // Frictionless pairs too (no tangential force, an unstretched spring), in quads
        // beside pairs with friction.
        let slick = Material { friction: 0.0, ..hard };
        let table =
            PairTable::new(&[hard, soft, slick], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
                (0.3, 0.3)
            })
            .unwrap();
        let (dt, r) = (1e-8, 1e-5);
        let mut u = uniform(0x9e37_79b9_7f4a_7c15);
        let mut unit = || {
            let v = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5);
            v / v.norm()
        };
        let (mut bodies, mut hist) = (Vec::new(), Vec::new());
        let n_pairs = 400;
        let mut w = uniform(0x2545_f491_4f6c_dd1d);
        for k in 0..n_pairs {
            let (ri, rj) = (r * (1.0 + 0.3 * w()), r * (1.0 + 0.3 * w()));
            let (vi, vj) = (unit() * 1e-2 * w(), unit() * 1e-2 * w());
            let (wi, wj) = (unit() * 30.0 * w(), unit() * 30.0 * w());
            let dir = unit();
            // Separation beyond touch, by kind; an edge-window pair only now and then.
            let kind = k % 9;
            let overlap = match kind {
                0 => 2e-2 * r,
                1 | 2 => 1e-3 * r * (0.1 + w()),
                3 if k % 27 == 3 => 1e-9 * r,
                3 => 1e-4 * r,
                // Apart within the travels' bound, and within the cap beyond it.
                4 if k % 18 == 13 => -0.5 * (vi.norm() + vj.norm()) * dt,
                4 => -0.5 * cap,
                5 => -2.0 * cap,
                6 => ri + rj,
                7 if k % 45 == 7 => 1e-13,
                _ => 3e-4 * r,
            };
            let pi = Vec3::new(w(), w(), w()) * 1e-3;
            let pj = pi + dir * (ri + rj - overlap);
            let (mi, mj) = (1e-11 * (1.0 + w()), 1e-11 * (1.0 + w()));
            let (ma, mb) = if k % 11 == 0 { (2, 2) } else { ((k % 5 == 0) as u16, (k % 7 == 0) as u16) };
            bodies.push(Body::new(pi, ri, vi, mi, wi, ma, dt));
            bodies.push(Body::new(pj, rj, vj, mj, wj, mb, dt));
            let t = unit();
            let tangent = t - t.dot(&dir) * dir;
            let xi = match k % 4 {
                0 => Vec3::zeros(),
                1 => tangent * 1e-9,
                2 => t * 1e-9,
                _ => t * 1e-5,
            };
            hist.push(history(xi.into(), k));
        }
        let (mut taken, mut declined, mut culled) = (0, 0, 0);
        let mut k0 = 0;
        while k0 < n_pairs {
            let m = 1 + (k0 / 4) % 4;
            let m = m.min(n_pairs - k0);
            let pick = |l: usize| k0 + if l < m { l } else { 0 };
            let q = Quad {
                is: std::array::from_fn(|l| 2 * pick(l) as u32),
                js: std::array::from_fn(|l| 2 * pick(l) as u32 + 1),
                hk: std::array::from_fn(pick),
                n: m,
            };
            for _ in 0..2 {
                let before = hist.clone();
                let mut lanes_hist = hist.clone();
                let (mut out, mut near) = ([PairOut::default(); 4], [false; 4]);
                // SAFETY: AVX2 and FMA checked above.
                let left = unsafe {
                    law4::<K>(&bodies, &q, reach, &table, &mut lanes_hist, dt, &mut out[..m], &mut near[..m])
                };
                let mut pre = [Pre::default(); BATCH];
                batch_geometry::<K>(&bodies, &q.is[..m], &q.js[..m], reach, &mut pre);
                // In its edge window: within reach, not apart by more than half its overlap
                // change this step, and touching by less than four times it.
                let in_window = |p: &Pre| {
                    let h = 0.5 * p.g.v_rel.dot(&p.g.normal).abs() * dt;
                    let o = p.g.overlap;
                    p.near && o > -h && !(h == 0.0 && o <= 0.0) && o < 8.0 * h
                };
                let name = K::name();
                for l in 0..m {
                    let edge = K::WINDOWED && in_window(&pre[l]);
                    culled += (!pre[l].near && pre[l].g.overlap > -cap) as usize;
                    let done = left >> l & 1 == 0;
                    assert_eq!(done, !edge, "{name}, pair {}: left to the caller iff in its edge window", k0 + l);
                    let k = k0 + l;
                    let want = if pre[l].near {
                        evaluate::<K>(&pre[l], Default::default(), &table, &mut hist[k], dt)
                    } else {
                        hist[k] = Default::default();
                        PairOut::default()
                    };
                    if done {
                        taken += 1;
                        assert_eq!(near[l], pre[l].near, "{name}, pair {k}: within reach");
                        assert_eq!(
                            bits(&out[l], &lanes_hist[k]),
                            bits(&want, &hist[k]),
                            "{name}, pair {k} (kind {})",
                            k % 9
                        );
                    } else {
                        declined += 1;
                        assert_eq!(
                            format!("{:?}", lanes_hist[k]),
                            format!("{:?}", before[k]),
                            "{name}, pair {k}: a pair left to the caller keeps its history"
                        );
                    }
                }
            }
            k0 += m;
        }
        let name = K::name();
        assert!(taken > 500 && (declined > 0) == K::WINDOWED, "{name}: {taken} pairs in lanes, {declined} left");
        // Within the cap, beyond the travels' bound: only a law that is not adhesive culls.
        assert_eq!(culled > 0, !K::ADHESIVE, "{name}: {culled} pairs culled by their travels");
    }
}
