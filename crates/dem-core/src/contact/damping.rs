//! The damping slot: a dashpot along the normal, F_d = eta_n sqrt(S m*) v_n, where S is the
//! stiffness the normal part reports (k_n for the linear law, giving eq 7; 2 E* a for Hertz
//! and JKR, giving eq 8's 2 sqrt(5/6) beta sqrt(S_n m*)) and v_n > 0 on approach.

use super::NormalEval;
use crate::material::PairParams;

/// A normal damping law.
pub trait Damping: Copy + Send + Sync + Default + 'static {
    /// Whether the part does anything (false lets the compiler drop it).
    const ON: bool;
    /// Whether the dashpot may not pull (see [`Viscous`]).
    const NO_TENSION: bool;
    /// Dashpot coefficient c (N s/m) of a contact with sqrt(S m*) = `scale`.
    fn coefficient(p: &PairParams, scale: f64) -> f64;
}

/// No damping: perfectly elastic contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoDamping;

impl Damping for NoDamping {
    const ON: bool = false;
    const NO_TENSION: bool = false;
    #[inline(always)]
    fn coefficient(_: &PairParams, _: f64) -> f64 {
        0.0
    }
}

/// Viscous dashpot `eta_n sqrt(S m*) v_n`.
///
/// `NO_TENSION`: the dashpot may not pull. Without it the dashpot of a separating contact
/// drags the surfaces together at the end of every rebound; with it the total normal force
/// is kept at or above the elastic force where that is tensile (JKR necks) and at or above
/// zero otherwise. The linear law's eq 7 gives back e exactly without the limit; the
/// restitution figures of Hertz in SPEC section 2 are with it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Viscous<const NO_TENSION: bool>;

impl<const NO_TENSION: bool> Damping for Viscous<NO_TENSION> {
    const ON: bool = true;
    const NO_TENSION: bool = NO_TENSION;
    #[inline(always)]
    fn coefficient(p: &PairParams, scale: f64) -> f64 {
        p.eta_n * scale
    }
}

/// Total normal force from the elastic part `n`, the dashpot force `f_d` and the tension
/// rule of `D`.
#[inline(always)]
pub fn total<D: Damping>(n: &NormalEval, f_d: f64) -> f64 {
    let f = n.force + f_d;
    if D::NO_TENSION { f.max(n.force.min(0.0)) } else { f }
}
