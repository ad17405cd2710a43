//! Hertz (paper eq 8, elastic part): F = 4/3 E* sqrt(R*) delta^(3/2) = 4/3 E* a delta, with
//! contact radius a = sqrt(R* delta) and normal stiffness S_n = 2 E* a (SPEC: the square
//! root over delta that the paper's typesetting drops is restored). The dashpot sees
//! sqrt(S_n) = sqrt(2 E* sqrt(R*)) delta^(1/4).

use super::linear::edge_window_reach;
use super::{NormalEval, NormalModel, window_mean};
use crate::material::PairParams;

/// Hertz's elastic sphere contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hertz;

impl NormalModel for Hertz {
    type History = ();
    const ADHESIVE: bool = false;
    const NAME: &'static str = "hertz";

    fn reach(_: &PairParams, r_eff: f64) -> f64 {
        edge_window_reach(r_eff)
    }

    #[inline(always)]
    fn eval(p: &PairParams, overlap: f64, h: f64, r_eff: f64, _: f64, _: &mut ()) -> Option<NormalEval> {
        if overlap <= -h || (h == 0.0 && overlap <= 0.0) {
            return None;
        }
        let sr = r_eff.sqrt();
        let p15 = window_mean(overlap, h, 1.5, |x| x * x.sqrt(), |x| x * x * x.sqrt());
        let p025 = window_mean(overlap, h, 0.25, |x| x.sqrt().sqrt(), |x| x * x.sqrt().sqrt());
        let a = (r_eff * overlap.max(0.0)).sqrt();
        Some(NormalEval {
            force: 4.0 / 3.0 * p.e_star * sr * p15,
            stiffness: 2.0 * p.e_star * a,
            sqrt_damping_stiffness: (2.0 * p.e_star * sr).sqrt() * p025,
            contact_radius: a,
        })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, _: f64, _: &()) -> f64 {
        if overlap <= 0.0 {
            0.0
        } else {
            8.0 / 15.0 * p.e_star * r_eff.sqrt() * overlap.powf(2.5)
        }
    }
}
