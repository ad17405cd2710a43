//! Hertz (paper eq 8, elastic part): F = 4/3 E* sqrt(R*) delta^(3/2) = 4/3 E* a delta, with
//! contact radius a = sqrt(R* delta) and normal stiffness S_n = 2 E* a (SPEC: the square
//! root over delta that the paper's typesetting drops is restored). The dashpot sees
//! sqrt(S_n) = sqrt(2 E* sqrt(R*)) delta^(1/4).

use super::linear::edge_window_reach;
use super::{NormalEval, NormalModel, window_mean};
use crate::contact::ContactGeometry;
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
    fn eval(p: &PairParams, g: &ContactGeometry, h: f64, _: &mut ()) -> Option<NormalEval> {
        let (overlap, r_eff) = (g.overlap, g.r_eff);
        if overlap <= -h || (h == 0.0 && overlap <= 0.0) {
            return None;
        }
        if overlap >= 8.0 * h {
            // Inside the contact (the common case): the series of `window_mean`, written
            // with a = sqrt(R* delta) and sqrt(a m*) (the geometry's two roots), which give
            // the force (4/3 E* a delta), the dashpot (sqrt(2 E*) sqrt(a m*)) and Mindlin's.
            let (a, sam) = (g.contact_radius, g.sqrt_radius_mass);
            // Below q = 1e-8 the correction (< 1.3e-9 relative) is dropped, and with it the
            // division: in a bed at rest it always is.
            let (h2, o2) = (h * h, overlap * overlap);
            let q = if h2 > 1e-8 * o2 { h2 / o2 } else { 0.0 };
            // c2 = p(p-1)/6 and c4 = c2 (p-2)(p-3)/20 for p = 3/2 and p = 1/4.
            let c15 = 1.0 + q * (0.125 + q * 0.004_687_5);
            let c025 = 1.0 + q * (-0.031_25 + q * -0.007_519_531_25);
            let stiffness = 2.0 * p.e_star * a;
            return Some(NormalEval {
                force: 2.0 / 3.0 * stiffness * overlap * c15,
                stiffness,
                damping_scale: p.sqrt_2e_star * sam * c025,
                contact_radius: a,
                sqrt_radius_mass: sam,
            });
        }
        let sr = r_eff.sqrt();
        let p15 = window_mean(overlap, h, 1.5, |x| x * x.sqrt(), |x| x * x * x.sqrt());
        let p025 = window_mean(overlap, h, 0.25, |x| x.sqrt().sqrt(), |x| x * x.sqrt().sqrt());
        let a = g.contact_radius;
        Some(NormalEval {
            force: 4.0 / 3.0 * p.e_star * sr * p15,
            stiffness: 2.0 * p.e_star * a,
            damping_scale: (2.0 * p.e_star * sr * g.m_eff).sqrt() * p025,
            contact_radius: a,
            sqrt_radius_mass: g.sqrt_radius_mass,
        })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, _: f64, _: &()) -> f64 {
        if overlap <= 0.0 { 0.0 } else { 8.0 / 15.0 * p.e_star * r_eff.sqrt() * overlap.powf(2.5) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};

    #[test]
    fn interior_fast_path_equals_the_window_mean() {
        let t = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
            (0.1, 0.1)
        })
        .unwrap();
        let p = t.pair(0, 0);
        let r = 6.25e-6;
        for (d, h) in [(1e-8, 0.0), (1e-8, 2.5e-9), (3e-9, 1e-10), (4e-9, 1e-9), (2e-8, 1e-11)] {
            let m = 1e-11;
            let g = ContactGeometry::new(d, crate::math::Vec3::x(), r, m, crate::math::Vec3::zeros());
            let e = Hertz::eval(p, &g, h, &mut ()).unwrap();
            let p15 = window_mean(d, h, 1.5, |x| x * x.sqrt(), |x| x * x * x.sqrt());
            let p025 = window_mean(d, h, 0.25, |x| x.sqrt().sqrt(), |x| x * x.sqrt().sqrt());
            assert!((e.force / (4.0 / 3.0 * p.e_star * r.sqrt() * p15) - 1.0).abs() < 1e-14, "d={d} h={h}");
            let sd = (2.0 * p.e_star * r.sqrt() * m).sqrt() * p025;
            assert!((e.damping_scale / sd - 1.0).abs() < 1e-14, "d={d} h={h}");
            assert!((e.sqrt_radius_mass / (e.contact_radius * m).sqrt() - 1.0).abs() < 1e-14);
            // And the window mean itself is the exact mean of x^p over [d-h, d+h].
            if h > 0.0 {
                let exact = ((d + h).powf(2.5) - (d - h).powf(2.5)) / (2.5 * 2.0 * h);
                assert!((p15 / exact - 1.0).abs() < 1e-8, "d={d} h={h}: {p15} vs {exact}");
            }
        }
    }
}
