//! Exact volume of a sphere clipped by an axis-aligned box, in closed form.
//!
//! The building block is the "corner" volume `W(a, b, c)` of the ball of radius `r` centred at
//! the origin intersected with the orthant `{x >= a, y >= b, z >= c}` for `a, b, c >= 0`.
//! Slicing at height `z` gives a disc of radius `rho = sqrt(r^2 - z^2)`, whose part in
//! `{x >= a, y >= b}` has the analytic area
//! `ab - b x*/2 - a y*/2 + rho^2 (pi/2 - asin(a/rho) - asin(b/rho)) / 2`;
//! every term of that area has an elementary antiderivative in `z` (the `asin` terms by parts,
//! which leaves an `atan`), so `W` is closed form with no quadrature. Negative arguments are
//! folded onto non-negative ones by mirror symmetry, and any box is an 8-term
//! inclusion-exclusion of orthants. Guarantees: the result is exact up to floating-point
//! rounding (tests check it against 1e-11 relative to the sphere volume with an independent
//! high-order quadrature), it lies in `[0, 4/3 pi r^3]`, and the pieces of one sphere cut by
//! a lattice of planes ([`sphere_lattice_volumes`]) sum to the whole by construction
//! (telescoping differences of the same orthant values).

use crate::math::Vec3;
use std::f64::consts::{FRAC_PI_2, PI};

/// Volume of a ball of radius `r`.
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// Volume of the cap of height `h` of a ball of radius `r` (`h` is clamped to `[0, 2r]`).
pub fn cap_volume(r: f64, h: f64) -> f64 {
    let h = h.clamp(0.0, 2.0 * r);
    PI * h * h * (3.0 * r - h) / 3.0
}

/// `asin` that tolerates arguments a rounding error outside `[-1, 1]`.
fn asin_c(x: f64) -> f64 {
    x.clamp(-1.0, 1.0).asin()
}

fn sqrt_c(x: f64) -> f64 {
    x.max(0.0).sqrt()
}

/// Antiderivative in `z` of `(r^2 - z^2) asin(a / sqrt(r^2 - z^2))`, valid on
/// `0 <= z <= sqrt(r^2 - a^2 - b^2)` for some `b >= 0` (so `r^2 - z^2 >= a^2`).
fn asin_term(r: f64, a: f64, z: f64) -> f64 {
    if a == 0.0 {
        return 0.0;
    }
    let r2 = r * r;
    let m2 = r2 - a * a;
    let m = m2.sqrt();
    let s = sqrt_c(m2 - z * z);
    let by_parts = (r2 * z - z * z * z / 3.0) * asin_c(a / sqrt_c(r2 - z * z));
    let rest =
        a * ((m2 / 6.0 - 2.0 * r2 / 3.0) * asin_c(z / m) - z * s / 6.0) + 2.0 * r2 * r / 3.0 * (a * z).atan2(r * s);
    by_parts - rest
}

/// Antiderivative in `z` of `sqrt(k2 - z^2)`.
fn sqrt_term(k2: f64, z: f64) -> f64 {
    if k2 <= 0.0 {
        return 0.0;
    }
    0.5 * (z * sqrt_c(k2 - z * z) + k2 * asin_c(z / k2.sqrt()))
}

/// Corner volume: ball(0, r) ∩ {x >= a, y >= b, z >= c} for `a, b, c >= 0`.
fn corner(r: f64, a: f64, b: f64, c: f64) -> f64 {
    let r2 = r * r;
    let zm2 = r2 - a * a - b * b;
    if zm2 <= c * c {
        return 0.0;
    }
    let zm = zm2.sqrt();
    let f = |z: f64| {
        a * b * z - 0.5 * b * sqrt_term(r2 - b * b, z) - 0.5 * a * sqrt_term(r2 - a * a, z)
            + 0.5 * (FRAC_PI_2 * (r2 * z - z * z * z / 3.0) - asin_term(r, a, z) - asin_term(r, b, z))
    };
    (f(zm) - f(c)).max(0.0)
}

/// ball(0, r) ∩ {x >= a}.
fn orth1(r: f64, a: f64) -> f64 {
    cap_volume(r, r - a)
}

/// ball(0, r) ∩ {x >= a, y >= b}.
fn orth2(r: f64, a: f64, b: f64) -> f64 {
    if a >= r || b >= r {
        return 0.0;
    }
    // {x >= a} with a < 0 is everything minus the mirror image of {x >= -a}.
    if a < 0.0 {
        return orth1(r, b) - orth2(r, -a, b);
    }
    if b < 0.0 {
        return orth1(r, a) - orth2(r, a, -b);
    }
    2.0 * corner(r, a, b, 0.0)
}

/// Volume of the ball of radius `r` centred at the origin intersected with the orthant
/// `{x >= a, y >= b, z >= c}`; any signs of `a, b, c`.
pub fn sphere_orthant_volume(r: f64, a: f64, b: f64, c: f64) -> f64 {
    if a >= r || b >= r || c >= r {
        return 0.0;
    }
    if a < 0.0 {
        return orth2(r, b, c) - sphere_orthant_volume(r, -a, b, c);
    }
    if b < 0.0 {
        return orth2(r, a, c) - sphere_orthant_volume(r, a, -b, c);
    }
    if c < 0.0 {
        return orth2(r, a, b) - sphere_orthant_volume(r, a, b, -c);
    }
    corner(r, a, b, c)
}

/// Volume of the ball (`center`, `r`) inside the box `[lo, hi]` (empty box gives 0).
///
/// Fast paths (sphere inside, one cut axis, pairwise disjoint cut-off caps) use the cap
/// formula; the general case is the 8-orthant inclusion-exclusion.
pub fn sphere_box_volume(center: &Vec3, r: f64, lo: &Vec3, hi: &Vec3) -> f64 {
    let mut l = [0.0; 3];
    let mut h = [0.0; 3];
    for k in 0..3 {
        l[k] = (lo[k] - center[k]).clamp(-r, r);
        h[k] = (hi[k] - center[k]).clamp(-r, r);
        if l[k] >= h[k] {
            return 0.0;
        }
    }
    // Cut-off caps written as {s x_k > t}: t = -l for a lower wall, t = h for an upper one.
    let mut cut = [(0usize, 0.0f64); 6];
    let mut n = 0;
    for k in 0..3 {
        if l[k] > -r {
            cut[n] = (k, -l[k]);
            n += 1;
        }
        if h[k] < r {
            cut[n] = (k, h[k]);
            n += 1;
        }
    }
    let full = sphere_volume(r);
    if n == 0 {
        return full;
    }
    let cut = &cut[..n];
    // Caps cut off on the same axis never overlap (l < h); caps on different axes are
    // disjoint iff both are at most hemispheres and their planes meet outside the ball.
    let disjoint = cut.iter().enumerate().all(|(i, &(ki, ti))| {
        cut[i + 1..].iter().all(|&(kj, tj)| ki == kj || (ti >= 0.0 && tj >= 0.0 && ti * ti + tj * tj >= r * r))
    });
    if disjoint {
        let removed: f64 = cut.iter().map(|&(_, t)| cap_volume(r, r - t)).sum();
        return (full - removed).clamp(0.0, full);
    }
    let mut v = 0.0;
    for (i, &x) in [l[0], h[0]].iter().enumerate() {
        for (j, &y) in [l[1], h[1]].iter().enumerate() {
            for (k, &z) in [l[2], h[2]].iter().enumerate() {
                let s = if (i + j + k) % 2 == 0 { 1.0 } else { -1.0 };
                v += s * sphere_orthant_volume(r, x, y, z);
            }
        }
    }
    v.clamp(0.0, full)
}

/// Pieces of the ball of radius `r` (centred at the origin) cut by the planes
/// `x = bx[i]`, `y = by[j]`, `z = bz[k]` (each list ascending, values in `[-r, r]`, at least
/// two entries). Calls `f(i, j, k, volume)` for the piece `[bx[i], bx[i+1]] x ...`.
///
/// The pieces are differences of one table of orthant volumes, so they sum exactly (up to
/// rounding) to the volume inside `[bx[0], bx[last]] x ...`.
pub fn sphere_lattice_volumes(r: f64, bx: &[f64], by: &[f64], bz: &[f64], mut f: impl FnMut(usize, usize, usize, f64)) {
    let (nx, ny, nz) = (bx.len(), by.len(), bz.len());
    if nx < 2 || ny < 2 || nz < 2 {
        return;
    }
    let mut u = vec![0.0; nx * ny * nz];
    for (i, &x) in bx.iter().enumerate() {
        for (j, &y) in by.iter().enumerate() {
            for (k, &z) in bz.iter().enumerate() {
                u[(i * ny + j) * nz + k] = sphere_orthant_volume(r, x, y, z);
            }
        }
    }
    let at = |i: usize, j: usize, k: usize| u[(i * ny + j) * nz + k];
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            for k in 0..nz - 1 {
                let v = at(i, j, k) - at(i + 1, j, k) - at(i, j + 1, k) - at(i, j, k + 1)
                    + at(i + 1, j + 1, k)
                    + at(i + 1, j, k + 1)
                    + at(i, j + 1, k + 1)
                    - at(i + 1, j + 1, k + 1);
                f(i, j, k, v.max(0.0));
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// Gauss-Legendre nodes and weights on [0, 1] (Newton on P_n).
    pub(crate) fn gauss_legendre01(n: usize) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            out.push((0.5 * (x + 1.0), 0.5 * w));
        }
        out
    }

    /// Area of the disc (0, rho) in [0, a] x [0, b], signed by sign(a) sign(b).
    fn quadrant_area(rho: f64, a: f64, b: f64) -> f64 {
        let s = a.signum() * b.signum();
        let (a, b) = (a.abs().min(rho), b.abs().min(rho));
        if a * a + b * b <= rho * rho {
            return s * a * b;
        }
        let p = |x: f64| 0.5 * (x * sqrt_c(rho * rho - x * x) + rho * rho * asin_c(x / rho));
        let xs = sqrt_c(rho * rho - b * b);
        s * (b * xs + p(a) - p(xs))
    }

    fn disc_rect_area(rho: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
        quadrant_area(rho, x1, y1) - quadrant_area(rho, x0, y1) - quadrant_area(rho, x1, y0)
            + quadrant_area(rho, x0, y0)
    }

    /// Independent oracle: integrate the disc-rectangle area over z, piecewise between the
    /// heights where the slice changes shape, with a cosine substitution that removes the
    /// square-root endpoint singularities, and 48-point Gauss-Legendre per piece.
    pub(crate) fn quadrature_volume(c: &Vec3, r: f64, lo: &Vec3, hi: &Vec3) -> f64 {
        let (x0, x1, y0, y1) = (lo.x - c.x, hi.x - c.x, lo.y - c.y, hi.y - c.y);
        let (za, zb) = ((lo.z - c.z).max(-r), (hi.z - c.z).min(r));
        if za >= zb || x0 >= x1 || y0 >= y1 {
            return 0.0;
        }
        let mut brk = vec![za, zb];
        let mut vals = vec![x0.abs(), x1.abs(), y0.abs(), y1.abs()];
        for x in [x0, x1] {
            for y in [y0, y1] {
                vals.push((x * x + y * y).sqrt());
            }
        }
        for v in vals {
            if v < r {
                let z = (r * r - v * v).sqrt();
                for z in [z, -z] {
                    if z > za && z < zb {
                        brk.push(z);
                    }
                }
            }
        }
        brk.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let gl = gauss_legendre01(48);
        let mut v = 0.0;
        for w in brk.windows(2) {
            let (a, b) = (w[0], w[1]);
            for &(s, ws) in &gl {
                let z = a + (b - a) * 0.5 * (1.0 - (PI * s).cos());
                let dz = (b - a) * 0.5 * PI * (PI * s).sin();
                v += ws * dz * disc_rect_area(sqrt_c(r * r - z * z), x0, x1, y0, y1);
            }
        }
        v
    }

    #[test]
    fn orthant_symmetries_and_octant() {
        let r = 1.3;
        let v = sphere_volume(r);
        assert!((sphere_orthant_volume(r, 0.0, 0.0, 0.0) - v / 8.0).abs() < 1e-14 * v);
        assert!((sphere_orthant_volume(r, -r, -r, -r) - v).abs() < 1e-13 * v);
        let mut rng = StdRng::seed_from_u64(7);
        for _ in 0..200 {
            let (a, b, c) = (rng.random_range(-r..r), rng.random_range(-r..r), rng.random_range(-r..r));
            let w = sphere_orthant_volume(r, a, b, c);
            for p in [(b, c, a), (c, a, b), (b, a, c), (a, c, b)] {
                assert!((sphere_orthant_volume(r, p.0, p.1, p.2) - w).abs() < 1e-12 * v);
            }
            // The orthant and its complement in the x direction add up to a 2-plane piece.
            let comp = sphere_orthant_volume(r, -a, b, c);
            assert!((w + comp - orth2(r, b, c)).abs() < 1e-12 * v);
        }
    }

    #[test]
    fn box_volume_matches_quadrature_oracle() {
        let mut rng = StdRng::seed_from_u64(11);
        let c = Vec3::new(0.1, -0.2, 0.3);
        let r = 0.7;
        let v = sphere_volume(r);
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            let mut lo = Vec3::zeros();
            let mut hi = Vec3::zeros();
            for k in 0..3 {
                let a = c[k] + rng.random_range(-1.2 * r..1.2 * r);
                let b = c[k] + rng.random_range(-1.2 * r..1.2 * r);
                lo[k] = a.min(b);
                hi[k] = a.max(b);
            }
            let exact = sphere_box_volume(&c, r, &lo, &hi);
            let quad = quadrature_volume(&c, r, &lo, &hi);
            worst = worst.max((exact - quad).abs() / v);
        }
        assert!(worst < 1e-11, "worst relative error {worst}");
    }

    #[test]
    fn corner_and_edge_boxes_match_oracle() {
        // Boxes whose corner or edge sits inside the sphere: two and three walls cut it.
        let c = Vec3::zeros();
        let r = 1.0;
        for &(x, y, z) in &[(0.3, 0.2, 0.1), (0.6, 0.6, 0.3), (-0.1, 0.5, -0.4), (0.0, 0.0, 0.0), (0.57, 0.57, 0.57)] {
            let lo = Vec3::new(x, y, z);
            let hi = Vec3::new(5.0, 5.0, 5.0);
            let exact = sphere_box_volume(&c, r, &lo, &hi);
            let quad = quadrature_volume(&c, r, &lo, &hi);
            assert!((exact - quad).abs() < 1e-12, "{x} {y} {z}: {exact} vs {quad}");
            let edge = sphere_box_volume(&c, r, &Vec3::new(x, y, -5.0), &hi);
            let quad_edge = quadrature_volume(&c, r, &Vec3::new(x, y, -5.0), &hi);
            assert!((edge - quad_edge).abs() < 1e-12);
        }
    }

    #[test]
    fn single_plane_is_the_cap() {
        let c = Vec3::new(1.0, 2.0, 3.0);
        let r = 0.5;
        for &t in &[-0.45, -0.1, 0.0, 0.2, 0.49] {
            // Independent: integrate pi (r^2 - z^2) from t to r.
            let cap = PI * ((r * r * r - r * r * r / 3.0) - (r * r * t - t * t * t / 3.0));
            let v = sphere_box_volume(&c, r, &Vec3::new(-9.0, -9.0, c.z + t), &Vec3::new(9.0, 9.0, 9.0));
            assert!((v - cap).abs() < 1e-14, "{t}: {v} vs {cap}");
            let vx = sphere_box_volume(&c, r, &Vec3::new(c.x + t, -9.0, -9.0), &Vec3::new(9.0, 9.0, 9.0));
            assert!((vx - cap).abs() < 1e-14);
            // Same cap through the general (orthant) route.
            assert!((sphere_orthant_volume(r, -r, t, -r) - cap).abs() < 1e-13);
        }
    }

    #[test]
    fn box_volume_matches_monte_carlo() {
        let c = Vec3::new(0.0, 0.0, 0.0);
        let r = 1.0;
        let lo = Vec3::new(-0.3, 0.2, -2.0);
        let hi = Vec3::new(0.8, 2.0, 0.4);
        let exact = sphere_box_volume(&c, r, &lo, &hi);
        let mut rng = StdRng::seed_from_u64(3);
        let n = 400_000;
        let box_v = (hi - lo).product();
        let hits = (0..n)
            .filter(|_| {
                let p =
                    Vec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z));
                p.norm_squared() <= r * r
            })
            .count();
        let p = hits as f64 / n as f64;
        let se = box_v * (p * (1.0 - p) / n as f64).sqrt();
        assert!((p * box_v - exact).abs() < 4.0 * se, "{exact} vs {}", p * box_v);
    }

    #[test]
    fn lattice_pieces_sum_and_match_boxes() {
        let r = 1.0;
        let bx = [-1.0, -0.3, 0.4, 1.0];
        let by = [-1.0, 0.1, 1.0];
        let bz = [-0.8, 0.0, 0.5, 0.9];
        let mut total = 0.0;
        sphere_lattice_volumes(r, &bx, &by, &bz, |i, j, k, v| {
            let lo = Vec3::new(bx[i], by[j], bz[k]);
            let hi = Vec3::new(bx[i + 1], by[j + 1], bz[k + 1]);
            let direct = sphere_box_volume(&Vec3::zeros(), r, &lo, &hi);
            assert!((v - direct).abs() < 1e-13, "{i}{j}{k}");
            total += v;
        });
        let whole = sphere_box_volume(&Vec3::zeros(), r, &Vec3::new(-1.0, -1.0, -0.8), &Vec3::new(1.0, 1.0, 0.9));
        assert!((total - whole).abs() < 1e-13);
    }
}
