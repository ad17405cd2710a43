//! [`Law`]: a contact law composed of a normal, a damping, a tangential and a rolling part,
//! and the named compositions of the paper.

use super::{
    ContactForce, ContactGeometry, Damping, Frictionless, Hertz, Jkr, LinearSpring, LinearTangential, Mindlin,
    NoRolling, NormalModel, Rolling, RollingInput, Spin, Tangential, Viscous, damping,
    restitution::{ImpactLaw, solve_eta},
};
use crate::material::{DampingMapping, PairParams, beta};
use crate::math::Vec3;
use std::marker::PhantomData;

/// A complete contact law, as the force loop sees it.
pub trait ContactLaw: Copy + Send + Sync + Default + 'static {
    /// Per-contact history (a zero-sized type when no part keeps any).
    type History: crate::contact::HistoryData;
    /// Whether contacts exert torques (a tangential part is on).
    const ROTATES: bool;
    /// Whether contacts act beyond touch (adhesion).
    const ADHESIVE: bool;
    /// Whether contacts resist rolling (a rolling part is on): the force pass then hands
    /// each contact its bodies' [`Spin`] and adds the rolling couple to their torques.
    const ROLLS: bool;

    /// Name for results and messages, e.g. `hertz+viscous-no-tension+mindlin` (and
    /// `+cdt` or `+epsd2` with rolling resistance).
    fn name() -> String;
    /// Separation beyond touch (m, >= 0) within which a pair may feel a force.
    fn reach(p: &PairParams, r_eff: f64) -> f64;
    /// Force of one contact, or `None` (and a reset history) when the bodies do not touch.
    /// `spin` is read only by a law that [`ContactLaw::ROLLS`] (others take the default).
    fn evaluate(
        p: &PairParams,
        g: &ContactGeometry,
        spin: &Spin,
        h: &mut Self::History,
        dt: f64,
    ) -> Option<ContactForce>;
    /// Energy stored in a contact (normal, tangential and rolling springs, surface), J.
    fn energy(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64, h: &Self::History) -> f64;
    /// Damping factors (eta_n, eta_t) for restitution `e` under `mapping`.
    fn damping_factors(e: f64, mapping: DampingMapping) -> (f64, f64);
    /// Normal stiffness S (N/m) of a fresh contact at `overlap` > 0 (what the time-step
    /// policy sizes the step by; JKR: its neck's, 2 E* a).
    fn stiffness(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64) -> f64;
}

/// Composition of a normal part `N`, a damping part `D`, a tangential part `T` and a
/// rolling part `R` (none unless named).
#[derive(Clone, Copy, Debug)]
pub struct Law<N, D, T, R = NoRolling>(PhantomData<(N, D, T, R)>);

impl<N, D, T, R> Default for Law<N, D, T, R> {
    fn default() -> Self {
        Law(PhantomData)
    }
}

/// Which 1-D impact calibrates a normal part's damping, and the paper's closed form.
pub trait ImpactCalibration {
    /// Elastic law of the calibration impact.
    const IMPACT: ImpactLaw;
    /// The paper's closed-form eta_n over |beta| (eq 7: 2; eq 8: 2 sqrt(5/6)).
    const PAPER_FACTOR: f64;
}

impl ImpactCalibration for LinearSpring {
    const IMPACT: ImpactLaw = ImpactLaw::Linear;
    const PAPER_FACTOR: f64 = 2.0;
}
impl ImpactCalibration for Hertz {
    const IMPACT: ImpactLaw = ImpactLaw::Hertz;
    const PAPER_FACTOR: f64 = 1.825_741_858_350_553_8; // 2 sqrt(5/6)
}
impl ImpactCalibration for Jkr {
    // The dashpot of the JKR law is Hertz-Mindlin's (SPEC 2.3); calibrated without
    // adhesion, since with it the rebound depends on the impact velocity.
    const IMPACT: ImpactLaw = ImpactLaw::Hertz;
    const PAPER_FACTOR: f64 = 1.825_741_858_350_553_8;
}

impl<N, D, T, R> ContactLaw for Law<N, D, T, R>
where
    N: NormalModel + ImpactCalibration,
    D: Damping,
    T: Tangential,
    R: Rolling,
{
    type History = R::History<(N::History, T::History)>;
    const ROTATES: bool = T::ON;
    const ADHESIVE: bool = N::ADHESIVE;
    // Rolling acts on rotations, which only a tangential part lets contacts start.
    const ROLLS: bool = R::ON && T::ON;

    fn name() -> String {
        let d = match (D::ON, D::NO_TENSION) {
            (false, _) => "elastic",
            (true, true) => "viscous-no-tension",
            (true, false) => "viscous",
        };
        let t = if T::ON { std::any::type_name::<T>().rsplit("::").next().unwrap_or("?") } else { "frictionless" };
        let name = format!("{}+{}+{}", N::NAME, d, t.to_lowercase());
        if R::ON { format!("{name}+{}", R::NAME) } else { name }
    }

    #[inline(always)]
    fn reach(p: &PairParams, r_eff: f64) -> f64 {
        N::reach(p, r_eff)
    }

    #[inline(always)]
    fn evaluate(
        p: &PairParams,
        g: &ContactGeometry,
        spin: &Spin,
        h: &mut Self::History,
        dt: f64,
    ) -> Option<ContactForce> {
        let vn = g.v_rel.dot(&g.normal);
        // Half the overlap change of one step: the window the normal part averages over.
        let half_window = 0.5 * vn.abs() * dt;
        let b = R::base(h);
        let Some(ne) = N::eval(p, g, half_window, &mut b.0) else {
            *h = Default::default();
            return None;
        };
        let f_d = if D::ON { D::coefficient(p, ne.damping_scale) * vn } else { 0.0 };
        let fn_total = damping::total::<D>(&ne, f_d);
        let mut force = -fn_total * g.normal;
        let mut torque_dir = Vec3::zeros();
        let mut rolling_torque = Vec3::zeros();
        if T::ON && !N::ADHESIVE && g.overlap <= 0.0 {
            // Edge window before touch or after separation: no tangential or rolling spring.
            b.1 = Default::default();
            R::clear(h);
        } else if T::ON {
            if p.friction > 0.0 {
                let v_t = g.v_rel - vn * g.normal;
                let ft = T::force(p, &ne, fn_total, g.m_eff, &g.normal, &v_t, &mut b.1, dt);
                force += ft;
                torque_dir = g.normal.cross(&ft);
            } else {
                // Frictionless (the paper's walls): the Coulomb cap holds the tangential force
                // at zero, so the spring is never stretched and costs nothing.
                b.1 = Default::default();
            }
            if R::ON {
                let kt = T::stiffness(p, &ne);
                let load = N::rolling_load(p, &ne, fn_total, g.r_eff);
                let c = RollingInput { normal: &g.normal, r_eff: g.r_eff, load, kt, spin };
                rolling_torque = R::torque(p, &c, h, dt);
            }
        }
        Some(ContactForce { force, torque_dir, rolling_torque, normal_force: fn_total })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64, h: &Self::History) -> f64 {
        let b = R::base_of(h);
        let mut hn = b.0;
        let mut e = N::energy(p, overlap, r_eff, m_eff, &b.0);
        if T::ON
            && let Some(ne) =
                N::eval(p, &ContactGeometry::new(overlap, Vec3::x(), r_eff, m_eff, Vec3::zeros()), 0.0, &mut hn)
        {
            e += T::energy(p, &ne, &b.1);
            if R::ON {
                e += R::energy(T::stiffness(p, &ne), r_eff, h);
            }
        }
        e
    }

    fn stiffness(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64) -> f64 {
        let g = ContactGeometry::new(overlap, Vec3::x(), r_eff, m_eff, Vec3::zeros());
        N::eval(p, &g, 0.0, &mut Default::default()).map_or(0.0, |e| e.stiffness)
    }

    fn damping_factors(e: f64, mapping: DampingMapping) -> (f64, f64) {
        if !D::ON {
            return (0.0, 0.0);
        }
        let paper = -N::PAPER_FACTOR * beta(e);
        let eta_t = -Hertz::PAPER_FACTOR * beta(e);
        match mapping {
            DampingMapping::Paper => (paper, eta_t),
            DampingMapping::RestitutionExact => (solve_eta(N::IMPACT, e, D::NO_TENSION), eta_t),
        }
    }
}

/// Linear spring-dashpot with Coulomb friction (paper eq 4-7).
pub type LinearLaw = Law<LinearSpring, Viscous<false>, LinearTangential>;
/// Hertz-Mindlin with the paper's damping (eq 8-9).
pub type HertzLaw = Law<Hertz, Viscous<true>, Mindlin>;
/// Hertz-Mindlin + JKR adhesion (eq 10).
pub type JkrLaw = Law<Jkr, Viscous<true>, Mindlin>;
/// Linear spring-dashpot without friction.
pub type FrictionlessLinearLaw = Law<LinearSpring, Viscous<false>, Frictionless>;
/// Hertz without friction.
pub type FrictionlessHertzLaw = Law<Hertz, Viscous<true>, Frictionless>;
/// JKR without friction.
pub type FrictionlessJkrLaw = Law<Jkr, Viscous<true>, Frictionless>;
/// A composed law with its rolling slot filled by `R`.
pub trait WithRolling<R: Rolling> {
    /// The law with rolling part `R`.
    type Law: ContactLaw;
}

impl<N, D, T, R0, R> WithRolling<R> for Law<N, D, T, R0>
where
    N: NormalModel + ImpactCalibration,
    D: Damping,
    T: Tangential,
    R: Rolling,
{
    type Law = Law<N, D, T, R>;
}

/// `L` with rolling part `R`, e.g. `Rolled<HertzLaw, Epsd2>`.
pub type Rolled<L, R> = <L as WithRolling<R>>::Law;
