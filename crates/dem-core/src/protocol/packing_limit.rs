//! The densest random packing a set of sphere sizes can reach: a grow-in-place box whose
//! particles, at their final size, would fill more of it has to crush them, and is refused
//! before the run instead of failing in it with overlaps the time step is not to blame for.

/// Random close packing of equal spheres.
pub const RCP_EQUAL: f64 = 0.634;

/// Below the limit by less than this, a grow-in-place box is close to it: `dem check` says
/// so (the paper's box, 0.613 for equal spheres, is not).
pub const CLOSE: f64 = 0.01;

/// The random close packing fraction of spheres of `radii`, from the empirical formula of
/// Desmond & Weeks (Phys. Rev. E 90, 022204, 2014): phi = 0.634 + 0.0658 delta +
/// 0.0857 S delta^2, with delta the radii's standard deviation over their mean
/// (polydispersity) and S their skewness; fitted to packings of polydispersity up to ~0.4,
/// within ~0.01 of them. Equal radii give 0.634.
pub fn random_close_packing(radii: &[f64]) -> f64 {
    let n = radii.len() as f64;
    if radii.is_empty() {
        return RCP_EQUAL;
    }
    let mean = radii.iter().sum::<f64>() / n;
    let m2 = radii.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
    let m3 = radii.iter().map(|r| (r - mean).powi(3)).sum::<f64>() / n;
    // Equal radii up to rounding: no spread, no skew.
    if m2.is_nan() || m2 <= 1e-24 * mean * mean {
        return RCP_EQUAL;
    }
    let delta = m2.sqrt() / mean;
    let skew = m3 / m2.powf(1.5);
    RCP_EQUAL + 0.0658 * delta + 0.0857 * skew * delta * delta
}

/// Solid fraction of spheres of `radii` in a volume `volume`.
pub fn solid_fraction(radii: &[f64], volume: f64) -> f64 {
    radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum::<f64>() / volume
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_spheres_give_the_monodisperse_value_and_spread_raises_it() {
        assert_eq!(random_close_packing(&[1e-5; 100]), RCP_EQUAL);
        // Two sizes 1 : 1.4 in equal numbers: delta = 0.2 / 1.2, no skew.
        let bi: Vec<f64> = (0..1000).map(|k| if k % 2 == 0 { 1.0 } else { 1.4 }).collect();
        let d = 0.2 / 1.2;
        assert!((random_close_packing(&bi) - (RCP_EQUAL + 0.0658 * d)).abs() < 1e-12);
        // A few large spheres among many small: positive skew adds to the spread's gain.
        let skewed: Vec<f64> = (0..1000).map(|k| if k % 10 == 0 { 2.0 } else { 1.0 }).collect();
        let (mean, sd) = (1.1, 0.3);
        let s = (0.1 * 0.9f64.powi(3) + 0.9 * (-0.1f64).powi(3)) / 0.09f64.powf(1.5);
        let want = RCP_EQUAL + 0.0658 * sd / mean + 0.0857 * s * (sd / mean).powi(2);
        assert!((random_close_packing(&skewed) - want).abs() < 1e-12, "{}", random_close_packing(&skewed));
        assert!(random_close_packing(&skewed) > random_close_packing(&bi));
    }
}
