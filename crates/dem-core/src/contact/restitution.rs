//! Restitution of a 1-D normal impact, integrated once at setup (RK4 in dimensionless
//! form), and the inverse map from a requested e to the damping factor eta_n.
//!
//! With the dashpot `eta sqrt(S m*) v` both laws are scale-free: the linear law obeys
//! x'' = -x - eta x' and Hertz x'' = -x^(3/2) - eta sqrt(3/2) x^(1/4) x' (overlap in units
//! of (m v0^2 / K)^(2/5), time in that over v0), so e depends on eta alone, not on the
//! velocity, size or stiffness: one solve serves every contact of a material pair.

/// The elastic law of the impact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImpactLaw {
    /// F = k delta.
    Linear,
    /// F = K delta^(3/2).
    Hertz,
}

/// Measured restitution of a head-on impact for damping factor `eta`; `no_tension` clips
/// the total normal force at zero as [`super::Viscous`] does.
pub fn rebound(law: ImpactLaw, eta: f64, no_tension: bool) -> f64 {
    let accel = |x: f64, v: f64| -> f64 {
        let x = x.max(0.0);
        let f = match law {
            ImpactLaw::Linear => x + eta * v,
            ImpactLaw::Hertz => x * x.sqrt() + eta * 1.5f64.sqrt() * x.sqrt().sqrt() * v,
        };
        if no_tension { -f.max(0.0) } else { -f }
    };
    let h = 5.0e-5;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    // tau = 40 covers ~10 contact durations; a pair still inside by then is over-damped.
    for _ in 0..800_000 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            // Interpolate the exit velocity at x = 0.
            let s = x / (x - xn);
            return -(v + s * (vn - v));
        }
        x = xn;
        v = vn;
    }
    0.0 // over-damped: the pair never separates
}

/// The damping factor that makes [`rebound`] return `e` (bisection, to 1e-9 in eta).
pub fn solve_eta(law: ImpactLaw, e: f64, no_tension: bool) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while rebound(law, hi, no_tension) > e && hi < 1e3 {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rebound(law, mid, no_tension) > e {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-9 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::beta;

    #[test]
    fn linear_eq7_is_exact_without_limit() {
        for e in [0.95, 0.8, 0.5, 0.3] {
            let got = rebound(ImpactLaw::Linear, -2.0 * beta(e), false);
            assert!((got - e).abs() < 1e-4, "e={e}: got {got}");
        }
    }

    #[test]
    fn hertz_paper_damping_matches_spec_figures() {
        // SPEC section 2.2: 0.9505, 0.808, 0.550, 0.397 for 0.95, 0.8, 0.5, 0.3.
        let eta = |e: f64| -2.0 * (5.0f64 / 6.0).sqrt() * beta(e);
        for (e, want) in [(0.95, 0.9505), (0.8, 0.808), (0.5, 0.550), (0.3, 0.397)] {
            let got = rebound(ImpactLaw::Hertz, eta(e), true);
            assert!((got - want).abs() < 0.002, "e={e}: got {got}, spec {want}");
        }
    }

    #[test]
    fn solved_eta_gives_back_e() {
        for law in [ImpactLaw::Linear, ImpactLaw::Hertz] {
            for e in [0.95, 0.5, 0.1] {
                let eta = solve_eta(law, e, true);
                let got = rebound(law, eta, true);
                assert!((got - e).abs() < 1e-6, "{law:?} e={e}: got {got}");
            }
        }
    }
}
