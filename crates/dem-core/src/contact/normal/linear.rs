//! Linear spring (paper eq 4, 6): F = k_n delta with k_n chosen so that an impact at the
//! characteristic velocity V stores the Hertzian strain energy (eq 6):
//! k_n = 16/15 sqrt(R*) E* (15 m* V^2 / (16 sqrt(R*) E*))^(1/5).

use super::{NormalEval, NormalModel, window_mean};
use crate::contact::ContactGeometry;
use crate::material::PairParams;

/// The linear spring of paper eq 4 with the stiffness of eq 6.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearSpring;

/// The stiffness of a contact and the argument it was computed from: eq 6 is
/// k_n = 16/15 X^(1/5) with X = 15/16 E*^4 V^2 R*^2 m*, a power that costs more than the
/// rest of the law; X only changes when the radii do (growth), so a contact keeps its k_n
/// and recomputes it when X differs. The result is the same bit for bit either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StiffnessCache {
    x: f64,
    k: f64,
}

impl StiffnessCache {
    /// A cache holding stiffness `k` for argument `x` (for the lane kernels, which compute
    /// both as [`LinearSpring`] does).
    pub(crate) fn new(x: f64, k: f64) -> Self {
        StiffnessCache { x, k }
    }

    /// The argument and the stiffness held.
    pub(crate) fn get(&self) -> (f64, f64) {
        (self.x, self.k)
    }
}

impl LinearSpring {
    /// X of eq 6 (see [`StiffnessCache`]).
    #[inline(always)]
    fn stiffness_argument(p: &PairParams, r_eff: f64, m_eff: f64) -> f64 {
        let (e2, v) = (p.e_star * p.e_star, p.impact_velocity);
        15.0 / 16.0 * (e2 * e2) * (v * v) * (r_eff * r_eff) * m_eff
    }

    /// k_n of eq 6 for a contact with effective radius `r_eff` and mass `m_eff`.
    #[inline(always)]
    pub fn stiffness(p: &PairParams, r_eff: f64, m_eff: f64) -> f64 {
        16.0 / 15.0 * Self::stiffness_argument(p, r_eff, m_eff).powf(0.2)
    }
}

impl NormalModel for LinearSpring {
    type History = StiffnessCache;
    const ADHESIVE: bool = false;
    const NAME: &'static str = "linear";

    fn reach(_: &PairParams, r_eff: f64) -> f64 {
        edge_window_reach(r_eff)
    }

    #[inline(always)]
    fn eval(p: &PairParams, g: &ContactGeometry, h: f64, cache: &mut StiffnessCache) -> Option<NormalEval> {
        let (overlap, r_eff, m_eff) = (g.overlap, g.r_eff, g.m_eff);
        if overlap <= -h || (h == 0.0 && overlap <= 0.0) {
            return None;
        }
        let x = Self::stiffness_argument(p, r_eff, m_eff);
        if x != cache.x {
            *cache = StiffnessCache { x, k: 16.0 / 15.0 * x.powf(0.2) };
        }
        let k = cache.k;
        // Window means of delta_+ (the spring) and of the step function (the dashpot).
        let mean1 = window_mean(overlap, h, 1.0, |x| x, |x| x * x);
        let mean0 = window_mean(overlap, h, 0.0, |_| 1.0, |x| x);
        let inside = overlap > 0.0;
        Some(NormalEval {
            force: k * mean1,
            stiffness: if inside { k } else { 0.0 },
            damping_scale: (k * m_eff).sqrt() * mean0,
            contact_radius: g.contact_radius,
            sqrt_radius_mass: g.sqrt_radius_mass,
        })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64, _: &StiffnessCache) -> f64 {
        if overlap <= 0.0 { 0.0 } else { 0.5 * Self::stiffness(p, r_eff, m_eff) * overlap * overlap }
    }
}

/// Separation within which a non-adhesive pair is evaluated, for the edge window: half a
/// step of approach up to 1% of R* (12 m/s for the paper's particles and dt). Faster
/// approaches only get a truncated window.
#[inline(always)]
pub(crate) fn edge_window_reach(r_eff: f64) -> f64 {
    0.01 * r_eff
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};
    use crate::math::Vec3;

    #[test]
    fn stiffness_is_eq_6_and_the_cache_changes_nothing() {
        let t = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
            (0.1, 0.1)
        })
        .unwrap();
        let p = t.pair(0, 0);
        for (r, m) in [(6.25e-6, 1.02e-11), (1e-7, 3e-20), (0.01, 2.0)] {
            let sr: f64 = f64::sqrt(r);
            let v = p.impact_velocity;
            let eq6 = 16.0 / 15.0 * sr * p.e_star * (15.0 * m * v * v / (16.0 * sr * p.e_star)).powf(0.2);
            assert!((LinearSpring::stiffness(p, r, m) / eq6 - 1.0).abs() < 1e-13, "r={r}");
            let g = ContactGeometry::new(1e-3 * r, Vec3::x(), r, m, Vec3::zeros());
            let fresh = LinearSpring::eval(p, &g, 0.0, &mut StiffnessCache::default()).unwrap();
            let mut cache = StiffnessCache::default();
            LinearSpring::eval(p, &g, 0.0, &mut cache);
            assert_eq!(cache.k, LinearSpring::stiffness(p, r, m));
            assert_eq!(LinearSpring::eval(p, &g, 0.0, &mut cache).unwrap(), fresh);
            // A contact whose radii changed recomputes.
            let grown = ContactGeometry::new(1e-3 * r, Vec3::x(), 1.01 * r, 1.03 * m, Vec3::zeros());
            let k = LinearSpring::eval(p, &grown, 0.0, &mut cache).unwrap().stiffness;
            assert_eq!(k, LinearSpring::stiffness(p, 1.01 * r, 1.03 * m));
        }
    }
}
