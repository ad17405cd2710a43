//! The tangential slot: a spring stretched by the tangential displacement accumulated over
//! the contact's life (kept in the contact history), a dashpot, and the Coulomb cap
//! |F_t| <= mu |F_n|. Each step the stored displacement is first rotated into the current
//! tangent plane (projected, then rescaled to keep its length), so a rolling pair does not
//! accumulate a spurious normal component.

mod linear;
mod mindlin;

pub use linear::LinearTangential;
pub use mindlin::Mindlin;

use super::NormalEval;
use crate::material::PairParams;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// A tangential force law.
pub trait Tangential: Copy + Send + Sync + Default + 'static {
    /// Per-contact state (the spring's displacement); `()` when off.
    type History: crate::contact::HistoryData;
    /// Whether contacts exert tangential forces (and hence torques).
    const ON: bool;
    /// Tangential force on i. `fn_total` is the total normal force (positive repulsive).
    #[allow(clippy::too_many_arguments)]
    fn force(
        p: &PairParams,
        n: &NormalEval,
        fn_total: f64,
        m_eff: f64,
        normal: &Vec3,
        v_t: &Vec3,
        h: &mut Self::History,
        dt: f64,
    ) -> Vec3;
    /// Energy stored in the tangential spring, J.
    fn energy(p: &PairParams, n: &NormalEval, h: &Self::History) -> f64;
    /// Stiffness k_t of the tangential spring, N/m (0 when off).
    fn stiffness(p: &PairParams, n: &NormalEval) -> f64;
}

/// No tangential force: frictionless contacts, no history, no torques.
#[derive(Clone, Copy, Debug, Default)]
pub struct Frictionless;

impl Tangential for Frictionless {
    type History = ();
    const ON: bool = false;
    #[inline(always)]
    fn force(_: &PairParams, _: &NormalEval, _: f64, _: f64, _: &Vec3, _: &Vec3, _: &mut (), _: f64) -> Vec3 {
        Vec3::zeros()
    }
    fn energy(_: &PairParams, _: &NormalEval, _: &()) -> f64 {
        0.0
    }
    fn stiffness(_: &PairParams, _: &NormalEval) -> f64 {
        0.0
    }
}

/// Accumulated tangential displacement of a contact, m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TangentialHistory {
    /// Spring stretch, in the tangent plane.
    pub xi: [f64; 3],
}

/// A contact-history vector `x` (a spring's stretch, a rolling spring's torque) turned into
/// the current tangent plane of `normal`: projected, then rescaled to keep its length.
#[inline(always)]
pub(crate) fn into_tangent_plane(x: Vec3, normal: &Vec3) -> Vec3 {
    let len2 = x.norm_squared();
    if len2 > 0.0 {
        let xn = x.dot(normal);
        let proj = x - xn * normal;
        // Rescaling restores the length the projection removed, a relative 1/2 (xn/|x|)^2;
        // below 1e-12 of it (a contact whose normal turned by < 1e-6 rad in one step, i.e.
        // nearly every step) the projection alone is exact to 5e-13.
        if xn * xn <= 1e-12 * len2 {
            proj
        } else {
            let plen2 = proj.norm_squared();
            if plen2 > 0.0 { proj * (len2 / plen2).sqrt() } else { Vec3::zeros() }
        }
    } else {
        x
    }
}

/// The shared spring-dashpot-Coulomb update of both tangential laws, for stiffness `kt` and
/// dashpot coefficient `ct`. When the cap is hit the spring is reset to the length that
/// yields the capped force (LAMMPS GRANULAR's choice), so sliding does not wind it up.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn spring_dashpot_coulomb(
    kt: f64,
    ct: f64,
    mu: f64,
    fn_total: f64,
    normal: &Vec3,
    v_t: &Vec3,
    h: &mut TangentialHistory,
    dt: f64,
) -> Vec3 {
    let mut xi = into_tangent_plane(Vec3::from(h.xi), normal);
    xi += v_t * dt;
    let mut ft = -kt * xi - ct * v_t;
    let cap = mu * fn_total.abs();
    let f2 = ft.norm_squared();
    if f2 > cap * cap {
        ft *= cap / f2.sqrt();
        xi = if kt > 0.0 { -(ft + ct * v_t) / kt } else { Vec3::zeros() };
    }
    h.xi = xi.into();
    ft
}
