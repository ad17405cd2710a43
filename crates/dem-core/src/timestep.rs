//! Time-step helpers: the Rayleigh critical step (paper eq 11) and the durations of Hertz and
//! linear contacts, used to choose and check dt.

use crate::material::Material;
use std::f64::consts::PI;

/// Rayleigh step dt = pi r_min / Phi sqrt(rho / G), Phi = 0.163 nu + 0.8766 (eq 11), s.
pub fn rayleigh_time_step(r_min: f64, m: &Material) -> f64 {
    let phi = 0.163 * m.poisson_ratio + 0.8766;
    PI * r_min / phi * (m.density / m.shear_modulus()).sqrt()
}

/// Maximum overlap of an elastic Hertz impact at speed `v`:
/// (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), m.
pub fn hertz_max_overlap(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> f64 {
    (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4)
}

/// Duration of an elastic Hertz impact at speed `v`: 2.9432... delta_max / v, s; the factor
/// is 2 Gamma(7/5) Gamma(1/2) / Gamma(9/10).
pub fn hertz_contact_duration(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> f64 {
    2.943_275_184_324_706 * hertz_max_overlap(e_star, r_eff, m_eff, v) / v
}

/// Duration of a linear spring-dashpot contact, pi / sqrt(k/m* - (c / 2m*)^2), s.
pub fn linear_contact_duration(k: f64, c: f64, m_eff: f64) -> f64 {
    let w2 = k / m_eff - (c / (2.0 * m_eff)).powi(2);
    if w2 <= 0.0 { f64::INFINITY } else { PI / w2.sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rayleigh_step() {
        let dt = rayleigh_time_step(12.5e-6, &Material::paper());
        assert!((dt / 4.254e-8 - 1.0).abs() < 5e-4, "{dt}");
        assert!((1e-8 / dt - 0.235).abs() < 0.001);
    }
}
