//! The fused kick-drift-pack pass (`super::drift::kick_drift_pack`) four particles at a
//! time in AVX2 registers, for its common forms: with rotation and the displacements
//! checked, sizes fixed or grown by one factor (the paper's growth).
//!
//! The particles' vectors are stored as consecutive triples, so four particles' x, y, z are
//! three registers: [x0 y0 z0 x1] [y1 z1 x2 y2] [z2 x3 y3 z3]. Every operation of the pass is
//! componentwise except the scaling by each particle's 1/m and h/I, whose factors are spread
//! over the same pattern by three permutes; so the pass is a dozen register operations for
//! four particles where the one-particle loop spends two (a pair and a scalar) per vector
//! operation per particle. The same operations in the same order: the same bits
//! (`tests/isa.rs`).

use super::body::Body;
use crate::math::Vec3;
use crate::neighbor::Moved;

/// Over the particles a kick-drift pass moved: the largest displacements since the
/// neighbour list's build (`list`) and since the inner list's recording (`inner`), and the
/// largest square of a contact speed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Maxima {
    pub list: Moved,
    pub inner: Moved,
    pub speed2: f64,
}

impl Maxima {
    /// Each one's largest; as [`Moved::max`], a NaN already held stays and a new one does
    /// not displace it (the speed as `f64::max` does).
    #[inline(always)]
    pub(crate) fn max(self, o: Maxima) -> Maxima {
        let speed2 = if o.speed2 > self.speed2 { o.speed2 } else { self.speed2 };
        Maxima { list: self.list.max(o.list), inner: self.inner.max(o.inner), speed2 }
    }
}

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// What one call moves: the arrays of a run of particles, cut to one length.
pub(crate) struct Lanes<'a> {
    pub pos: &'a mut [Vec3],
    pub vel: &'a mut [Vec3],
    pub omega: &'a mut [Vec3],
    /// Without `ROTATE`: the spins the bodies are packed with (the omegas stay as they are).
    pub omega_pred: &'a [Vec3],
    pub bodies: &'a mut [Body],
    pub force: &'a [Vec3],
    pub torque: &'a [Vec3],
    pub radius: &'a mut [f64],
    pub mass: &'a mut [f64],
    pub inv_mass: &'a mut [f64],
    pub inv_inertia: &'a mut [f64],
    pub material: &'a [u16],
    pub ref_pos: &'a [Vec3],
    pub ref_radius: &'a [f64],
    /// The inner list's recording (empty without).
    pub inner_pos: &'a [Vec3],
    pub inner_radius: &'a [f64],
    /// With growth: the factor, each particle's target radius and density (else empty).
    pub growth: (f64, &'a [f64], &'a [f64]),
}

/// Runs the pass over the first multiple of four particles of `s`, with half step `h`, step
/// `dt` and body acceleration `g` (None: no body force, so none is added), and when `GROW`
/// sets each radius to its target times the factor after the kick (as `Sphere::new`, with
/// mass and inverses); returns how many it moved and their maxima (the displacements from
/// the inner list's recording only with `INNER`). Without `ROTATE` (a law whose bodies do not
/// turn) the spins stay and the bodies carry `omega_pred`. The caller moves the rest one at a time.
///
/// # Safety
/// The processor must have AVX2 (`crate::isa::avx2`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn kick_drift_pack4<const ROTATE: bool, const GROW: bool, const INNER: bool>(
    s: Lanes,
    h: f64,
    dt: f64,
    g: Option<Vec3>,
) -> (usize, Maxima) {
    let n = s.pos.len();
    let (factor, target, density) = s.growth;
    assert!(!GROW || (target.len() == n && density.len() == n), "a target and a density per particle");
    assert!(!INNER || (s.inner_pos.len() == n && s.inner_radius.len() == n), "a recorded place per particle");
    assert!(
        [s.vel.len(), s.omega.len(), s.bodies.len(), s.force.len(), s.torque.len(), s.ref_pos.len()]
            .iter()
            .all(|&m| m == n)
            && [s.radius.len(), s.mass.len(), s.inv_mass.len(), s.inv_inertia.len(), s.ref_radius.len()]
                .iter()
                .all(|&m| m == n)
            && s.material.len() == n
            && (ROTATE || s.omega_pred.len() == n),
        "one entry per particle in every array"
    );
    let quads = n / 4;
    // SAFETY (all loads and stores below): quad q covers particles 4q..4q + 4 < n + 1, i.e.
    // doubles 12q..12q + 12 of the triple arrays and 4q..4q + 4 of the scalar ones, within
    // the lengths checked above; Vec3 is three contiguous f64 and Body is repr(C).
    let (x, v, w) = (s.pos.as_mut_ptr() as *mut f64, s.vel.as_mut_ptr() as *mut f64, s.omega.as_mut_ptr() as *mut f64);
    let (f, t, xr) =
        (s.force.as_ptr() as *const f64, s.torque.as_ptr() as *const f64, s.ref_pos.as_ptr() as *const f64);
    let xi = s.inner_pos.as_ptr() as *const f64;
    let wp = s.omega_pred.as_ptr() as *const f64;
    let bodies = s.bodies.as_mut_ptr() as *mut f64;
    let (hv, dtv, zero) = (_mm256_set1_pd(h), _mm256_set1_pd(dt), _mm256_setzero_pd());
    let gp = g.map(|g| pattern(g));
    let (mut worst_d, mut worst_g) = (zero, zero);
    let (mut inner_d, mut inner_g, mut speed2) = (zero, zero, zero);
    for q in 0..quads {
        let (k, p) = (12 * q, 4 * q);
        unsafe {
            let (im, hii) = kick_factors(s.inv_mass, s.inv_inertia, p, hv);
            let mut xs = [zero; 3];
            let mut vps = [zero; 3];
            let mut wps = [zero; 3];
            for c in 0..3 {
                let o = k + 4 * c;
                let ha = _mm256_mul_pd(hv, acceleration(_mm256_loadu_pd(f.add(o)), im[c], gp.map(|g| g[c])));
                let vn = _mm256_add_pd(_mm256_loadu_pd(v.add(o)), ha);
                _mm256_storeu_pd(v.add(o), vn);
                vps[c] = _mm256_add_pd(vn, ha);
                let xn = _mm256_add_pd(_mm256_loadu_pd(x.add(o)), _mm256_mul_pd(dtv, vn));
                _mm256_storeu_pd(x.add(o), xn);
                xs[c] = xn;
                wps[c] = if ROTATE {
                    let dw = _mm256_mul_pd(hii[c], _mm256_loadu_pd(t.add(o)));
                    let wn = _mm256_add_pd(_mm256_loadu_pd(w.add(o)), dw);
                    _mm256_storeu_pd(w.add(o), wn);
                    _mm256_add_pd(wn, dw)
                } else {
                    _mm256_loadu_pd(wp.add(o))
                };
            }
            let (r, m) = if GROW {
                // Sphere::new, operation for operation.
                let r = _mm256_mul_pd(_mm256_loadu_pd(target.as_ptr().add(p)), _mm256_set1_pd(factor));
                let d = _mm256_mul_pd(_mm256_loadu_pd(density.as_ptr().add(p)), _mm256_set1_pd(4.0));
                let d = _mm256_mul_pd(_mm256_div_pd(d, _mm256_set1_pd(3.0)), _mm256_set1_pd(std::f64::consts::PI));
                let m = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(d, r), r), r);
                let one = _mm256_set1_pd(1.0);
                let inertia = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(0.4), m), r), r);
                _mm256_storeu_pd(s.radius.as_mut_ptr().add(p), r);
                _mm256_storeu_pd(s.mass.as_mut_ptr().add(p), m);
                _mm256_storeu_pd(s.inv_mass.as_mut_ptr().add(p), _mm256_div_pd(one, m));
                _mm256_storeu_pd(s.inv_inertia.as_mut_ptr().add(p), _mm256_div_pd(one, inertia));
                (r, m)
            } else {
                (_mm256_loadu_pd(s.radius.as_ptr().add(p)), _mm256_loadu_pd(s.mass.as_ptr().add(p)))
            };
            let vp2 = norm_squared4(vps);
            let xq = quads_of(xs, r);
            let vq = quads_of(vps, m);
            let wq = quads_of(wps, material_travel(s.material.as_ptr().add(p), vp2, dtv));
            for j in 0..4 {
                // A body is 12 doubles: [pos radius] [vel mass] [omega material+travel].
                let b = bodies.add(12 * (p + j));
                _mm256_store_pd(b, xq[j]);
                _mm256_store_pd(b.add(4), vq[j]);
                _mm256_store_pd(b.add(8), wq[j]);
            }
            // Moved::max: b > a ? b : a, so a NaN already held stays.
            let (dist2, growth) = displacement4(xs, xr.add(k), r, s.ref_radius.as_ptr().add(p));
            worst_d = _mm256_max_pd(dist2, worst_d);
            worst_g = _mm256_max_pd(growth, worst_g);
            if INNER {
                let (dist2, growth) = displacement4(xs, xi.add(k), r, s.inner_radius.as_ptr().add(p));
                inner_d = _mm256_max_pd(dist2, inner_d);
                inner_g = _mm256_max_pd(growth, inner_g);
            }
            speed2 = _mm256_max_pd(vp2, speed2);
        }
    }
    let lanes = |a: __m256d| {
        let mut l = [0.0; 4];
        // SAFETY: four doubles into an array of four.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), a) };
        l
    };
    let (dl, gl, il, jl, sl) = (lanes(worst_d), lanes(worst_g), lanes(inner_d), lanes(inner_g), lanes(speed2));
    let most = (0..4).fold(Maxima::default(), |acc, j| {
        acc.max(Maxima {
            list: Moved { dist2: dl[j], growth: gl[j] },
            inner: Moved { dist2: il[j], growth: jl[j] },
            speed2: sl[j],
        })
    });
    (4 * quads, most)
}

/// The last double of four bodies' third row: the material (bytes 0-1) and the travel
/// (bytes 4-7, an f32; 2-3 zero) of each, from four materials at `material` and the
/// squares of the speeds `speed2`, as `super::body::travel` one at a time.
///
/// # Safety
/// `material` must point to four u16.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn material_travel(material: *const u16, speed2: __m256d, dt: __m256d) -> __m256d {
    let travel = _mm256_cvtpd_ps(_mm256_mul_pd(_mm256_sqrt_pd(speed2), dt));
    let travel = _mm256_slli_epi64::<32>(_mm256_cvtepu32_epi64(_mm_castps_si128(travel)));
    // SAFETY: four u16 are the eight bytes loaded.
    let material = _mm256_cvtepu16_epi64(unsafe { _mm_loadl_epi64(material as *const __m128i) });
    _mm256_castsi256_pd(_mm256_or_si256(travel, material))
}

/// Four particles' squared norms of a triple-pattern vector, (x^2 + y^2) + z^2 as
/// `Vec3::norm_squared`: the three squared registers transposed to one per component.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn norm_squared4(v: [__m256d; 3]) -> __m256d {
    let [x, y, z] = components(v.map(|c| _mm256_mul_pd(c, c)));
    _mm256_add_pd(_mm256_add_pd(x, y), z)
}

/// `crate::neighbor::displacement` of four particles at `xs` (triple pattern) and radii `r`
/// from the reference places at `x_ref` (twelve doubles) and radii at `r_ref` (four).
///
/// # Safety
/// `x_ref` must be readable for twelve doubles and `r_ref` for four.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn displacement4(xs: [__m256d; 3], x_ref: *const f64, r: __m256d, r_ref: *const f64) -> (__m256d, __m256d) {
    // SAFETY: the caller's guarantee.
    let (d, r_ref) = unsafe {
        (std::array::from_fn(|c| _mm256_sub_pd(xs[c], _mm256_loadu_pd(x_ref.add(4 * c)))), _mm256_loadu_pd(r_ref))
    };
    (norm_squared4(d), _mm256_max_pd(_mm256_sub_pd(r, r_ref), _mm256_setzero_pd()))
}

/// The second half kick of pass 2 (`super::gather`) over the first multiple of four
/// particles: v += h (f / m + g) (no g when None), omega += (h / I) t (with `ROTATE`), as
/// the one-particle code computes them. Returns how many it kicked; the caller kicks the rest.
///
/// # Safety
/// The processor must have AVX2 (`crate::isa::avx2`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn kick4<const ROTATE: bool>(
    vel: &mut [Vec3],
    omega: &mut [Vec3],
    force: &[Vec3],
    torque: &[Vec3],
    inv_mass: &[f64],
    inv_inertia: &[f64],
    h: f64,
    g: Option<Vec3>,
) -> usize {
    let n = vel.len();
    assert!(
        omega.len() == n && force.len() == n && torque.len() == n && inv_mass.len() == n && inv_inertia.len() == n,
        "one entry per particle in every array"
    );
    let (v, w) = (vel.as_mut_ptr() as *mut f64, omega.as_mut_ptr() as *mut f64);
    let (f, t) = (force.as_ptr() as *const f64, torque.as_ptr() as *const f64);
    let hv = _mm256_set1_pd(h);
    let gp = g.map(|g| pattern(g));
    let quads = n / 4;
    for q in 0..quads {
        let (k, p) = (12 * q, 4 * q);
        // SAFETY: as in `kick_drift_pack4`, within the lengths checked above.
        unsafe {
            let (im, hii) = kick_factors(inv_mass, inv_inertia, p, hv);
            for c in 0..3 {
                let o = k + 4 * c;
                let ha = _mm256_mul_pd(hv, acceleration(_mm256_loadu_pd(f.add(o)), im[c], gp.map(|g| g[c])));
                _mm256_storeu_pd(v.add(o), _mm256_add_pd(_mm256_loadu_pd(v.add(o)), ha));
                if ROTATE {
                    let dw = _mm256_mul_pd(hii[c], _mm256_loadu_pd(t.add(o)));
                    _mm256_storeu_pd(w.add(o), _mm256_add_pd(_mm256_loadu_pd(w.add(o)), dw));
                }
            }
        }
    }
    4 * quads
}

/// Whether none of the four bodies `b[..4]` is near a wall of the reach-free box `inner`: the
/// comparisons of `super::gather::near_wall`, four particles at a time (their centres and radii, the
/// first 32 bytes of each body, transposed to one register per component).
///
/// # Safety
/// The processor must have AVX2 (`crate::isa::avx2`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(crate) unsafe fn none_near_wall4(b: &[Body], inner: &crate::math::Aabb) -> bool {
    assert!(b.len() >= 4, "four bodies");
    let p = b.as_ptr() as *const f64;
    // SAFETY: four bodies, each 12 doubles from a 32-byte boundary (Body is repr(C, align(32))).
    let (q0, q1, q2, q3) =
        unsafe { (_mm256_load_pd(p), _mm256_load_pd(p.add(12)), _mm256_load_pd(p.add(24)), _mm256_load_pd(p.add(36))) };
    let (t0, t1) = (_mm256_unpacklo_pd(q0, q1), _mm256_unpackhi_pd(q0, q1)); // [x0 x1 z0 z1] [y0 y1 r0 r1]
    let (t2, t3) = (_mm256_unpacklo_pd(q2, q3), _mm256_unpackhi_pd(q2, q3)); // [x2 x3 z2 z3] [y2 y3 r2 r3]
    let (x, z) = (_mm256_permute2f128_pd::<0x20>(t0, t2), _mm256_permute2f128_pd::<0x31>(t0, t2));
    let (y, r) = (_mm256_permute2f128_pd::<0x20>(t1, t3), _mm256_permute2f128_pd::<0x31>(t1, t3));
    let near = |c: __m256d, lo: f64, hi: f64| {
        let below = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_sub_pd(c, r), _mm256_set1_pd(lo));
        let above = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_add_pd(c, r), _mm256_set1_pd(hi));
        _mm256_or_pd(below, above)
    };
    let any = _mm256_or_pd(
        _mm256_or_pd(near(x, inner.lo.x, inner.hi.x), near(y, inner.lo.y, inner.hi.y)),
        near(z, inner.lo.z, inner.hi.z),
    );
    _mm256_movemask_pd(any) == 0
}

/// `g` spread over the three registers' component pattern.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn pattern(g: Vec3) -> [__m256d; 3] {
    [_mm256_setr_pd(g.x, g.y, g.z, g.x), _mm256_setr_pd(g.y, g.z, g.x, g.y), _mm256_setr_pd(g.z, g.x, g.y, g.z)]
}

/// The kick's factors of particles `p..p + 4` spread over the triple pattern: 1/m, and h/I
/// (h times 1/I first, as the one-particle code multiplies).
///
/// # Safety
/// `p + 4` must not exceed the slices' lengths (not checked here: the callers check them).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn kick_factors(inv_mass: &[f64], inv_inertia: &[f64], p: usize, hv: __m256d) -> ([__m256d; 3], [__m256d; 3]) {
    // SAFETY: p + 4 <= the lengths (the caller's guarantee).
    unsafe {
        let im = spread(_mm256_loadu_pd(inv_mass.as_ptr().add(p)));
        (im, spread(_mm256_mul_pd(hv, _mm256_loadu_pd(inv_inertia.as_ptr().add(p)))))
    }
}

/// One component register's acceleration f / m, plus g's register of that pattern when
/// there is a body force.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn acceleration(f: __m256d, im: __m256d, g: Option<__m256d>) -> __m256d {
    let a = _mm256_mul_pd(f, im);
    match g {
        Some(g) => _mm256_add_pd(a, g),
        None => a,
    }
}

/// Four particles' factors [a0 a1 a2 a3] spread over the triple pattern:
/// [a0 a0 a0 a1] [a1 a1 a2 a2] [a2 a3 a3 a3].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn spread(a: __m256d) -> [__m256d; 3] {
    [
        _mm256_permute4x64_pd::<0b01_00_00_00>(a),
        _mm256_permute4x64_pd::<0b10_10_01_01>(a),
        _mm256_permute4x64_pd::<0b11_11_11_10>(a),
    ]
}

/// Four particles' triples as one register each, [x y z e] with e the particle's lane of
/// `extra`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn quads_of(r: [__m256d; 3], extra: __m256d) -> [__m256d; 4] {
    let [r0, r1, r2] = r;
    // [x0 y0 z0 x1] -> particle 0 is lanes 0-2 of r0.
    let p0 = r0;
    // [x1 | y1 z1] from r0's lane 3 and r1's lanes 0-1: [z0 x1 y1 z1] = r0.hi, r1.lo, then shifted.
    let p1 = _mm256_permute4x64_pd::<0b11_11_10_01>(_mm256_permute2f128_pd::<0x21>(r0, r1));
    // [x2 y2 | z2] = r1's lanes 2-3, r2's lane 0: [x2 y2 z2 x3] = r1.hi, r2.lo.
    let p2 = _mm256_permute2f128_pd::<0x21>(r1, r2);
    // [x3 y3 z3] = r2's lanes 1-3.
    let p3 = _mm256_permute4x64_pd::<0b11_11_10_01>(r2);
    let e = [
        _mm256_permute4x64_pd::<0b00_00_00_00>(extra),
        _mm256_permute4x64_pd::<0b01_01_01_01>(extra),
        _mm256_permute4x64_pd::<0b10_10_10_10>(extra),
        _mm256_permute4x64_pd::<0b11_11_11_11>(extra),
    ];
    [
        _mm256_blend_pd::<0b1000>(p0, e[0]),
        _mm256_blend_pd::<0b1000>(p1, e[1]),
        _mm256_blend_pd::<0b1000>(p2, e[2]),
        _mm256_blend_pd::<0b1000>(p3, e[3]),
    ]
}

/// The triple pattern of four particles transposed: [x0 x1 x2 x3] [y0 ..] [z0 ..].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn components(r: [__m256d; 3]) -> [__m256d; 3] {
    let [r0, r1, r2] = r;
    // r0 = [x0 y0 z0 x1], r1 = [y1 z1 x2 y2], r2 = [z2 x3 y3 z3].
    // x: x0 = r0[0], x1 = r0[3], x2 = r1[2], x3 = r2[1].
    // y: y0 = r0[1], y1 = r1[0], y2 = r1[3], y3 = r2[2].
    // z: z0 = r0[2], z1 = r1[1], z2 = r2[0], z3 = r2[3].
    let a = _mm256_blend_pd::<0b0100>(r0, r1); // [x0 y0 x2 x1]
    let a = _mm256_blend_pd::<0b0010>(a, r2); // [x0 x3 x2 x1]
    let x = _mm256_permute4x64_pd::<0b01_10_11_00>(a); // [x0 x1 x2 x3]
    let b = _mm256_blend_pd::<0b1000>(r0, r1); // [x0 y0 z0 y2]
    let b = _mm256_blend_pd::<0b0001>(b, r1); // [y1 y0 z0 y2]
    let b = _mm256_blend_pd::<0b0100>(b, r2); // [y1 y0 y3 y2]
    let y = _mm256_permute4x64_pd::<0b10_11_00_01>(b); // [y0 y1 y2 y3]
    let c = _mm256_blend_pd::<0b0010>(r0, r1); // [x0 z1 z0 x1]
    let c = _mm256_blend_pd::<0b1001>(c, r2); // [z2 z1 z0 z3]
    let z = _mm256_permute4x64_pd::<0b11_00_01_10>(c); // [z0 z1 z2 z3]
    [x, y, z]
}

#[cfg(all(test, target_arch = "x86_64"))]
pub(super) mod tests {
    use super::*;

    /// The half kick's scalar definition (`super::super::kick`), with or without gravity.
    fn scalar_dv(f: Vec3, inv_mass: f64, h: f64, gravity: Option<Vec3>) -> Vec3 {
        use crate::effects::{Gravity, NoGravity};
        match gravity {
            Some(g) => crate::step::kick::velocity::<Gravity>(f, inv_mass, h, g),
            None => crate::step::kick::velocity::<NoGravity>(f, inv_mass, h, Vec3::zeros()),
        }
    }

    /// A body's fields as bits: 11 doubles (pos, radius, vel, mass, omega), the material
    /// and the travel.
    fn bits(b: &Body) -> ([u64; 11], u16, u32) {
        let p = b as *const Body as *const f64;
        // SAFETY: Body is repr(C): eleven f64 fields, then the u16 at byte 88.
        let fields = unsafe { (std::array::from_fn(|i| (*p.add(i)).to_bits()), *(p.add(11) as *const u16)) };
        (fields.0, fields.1, b.travel.to_bits())
    }

    /// Whether these tests can run here; says why not when they cannot.
    fn avx2_here() -> bool {
        let here = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        if !here {
            eprintln!("no AVX2 here: nothing to compare");
        }
        here
    }

    /// Uniform numbers in [0, 1) from `seed` (xorshift): scattered, and the same every run.
    pub(in crate::step) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The pass four at a time against the one-particle arithmetic it replaces, on 37
    /// particles of scattered values (so the last is left to the caller), with and without
    /// gravity and growth: every output bit for bit, the displacement maxima equal; and the
    /// second half kick likewise.
    #[test]
    fn four_at_a_time_is_the_one_particle_pass_bit_for_bit() {
        if !avx2_here() {
            return;
        }
        let mut u = uniform(0x2545_f491_4f6c_dd1d);
        let mut next = move || u() - 0.5;
        let n = 37;
        let mut vec3 = |scale: f64| (0..n).map(|_| Vec3::new(next(), next(), next()) * scale).collect::<Vec<_>>();
        let (pos0, vel0, omega0) = (vec3(1e-3), vec3(1e-2), vec3(10.0));
        let (force, torque, ref_pos, inner_pos) = (vec3(1e-6), vec3(1e-11), vec3(1e-3), vec3(1e-3));
        let omega_pred = vec3(10.0);
        let mut scalar = |scale: f64| (0..n).map(|_| scale * (1.5 + next())).collect::<Vec<_>>();
        let (radius, mass, inv_mass, inv_inertia) = (scalar(1e-5), scalar(1e-11), scalar(1e11), scalar(1e20));
        let (ref_radius, target, density) = (scalar(1e-5), scalar(1.2e-5), scalar(2500.0));
        let inner_radius = scalar(1e-5);
        let material: Vec<u16> = (0..n as u16).collect();
        let (h, dt, g) = (0.5e-8, 1e-8, Vec3::new(0.1, -0.2, -9.81));
        let cases = [(Some(g), false), (None, false), (Some(g), true), (None, true)];
        let cases = cases.into_iter().flat_map(|c| [(c, false), (c, true)]);
        for (((gravity, grow), inner), rotate) in cases.flat_map(|c| [(c, true), (c, false)]) {
            let (mut pos, mut vel, mut omega) = (pos0.clone(), vel0.clone(), omega0.clone());
            let (mut r, mut m, mut im, mut ii) = (radius.clone(), mass.clone(), inv_mass.clone(), inv_inertia.clone());
            let mut bodies = vec![Body::default(); n];
            let lanes = Lanes {
                pos: &mut pos,
                vel: &mut vel,
                omega: &mut omega,
                omega_pred: if rotate { &[] } else { &omega_pred },
                bodies: &mut bodies,
                force: &force,
                torque: &torque,
                radius: &mut r,
                mass: &mut m,
                inv_mass: &mut im,
                inv_inertia: &mut ii,
                material: &material,
                ref_pos: &ref_pos,
                ref_radius: &ref_radius,
                inner_pos: if inner { &inner_pos } else { &[] },
                inner_radius: if inner { &inner_radius } else { &[] },
                growth: if grow { (0.7, &target, &density) } else { (1.0, &[], &[]) },
            };
            // SAFETY: AVX2 and FMA checked above.
            let (done, most) = unsafe {
                match (rotate, grow, inner) {
                    (true, true, true) => kick_drift_pack4::<true, true, true>(lanes, h, dt, gravity),
                    (true, true, false) => kick_drift_pack4::<true, true, false>(lanes, h, dt, gravity),
                    (true, false, true) => kick_drift_pack4::<true, false, true>(lanes, h, dt, gravity),
                    (true, false, false) => kick_drift_pack4::<true, false, false>(lanes, h, dt, gravity),
                    (false, true, true) => kick_drift_pack4::<false, true, true>(lanes, h, dt, gravity),
                    (false, true, false) => kick_drift_pack4::<false, true, false>(lanes, h, dt, gravity),
                    (false, false, true) => kick_drift_pack4::<false, false, true>(lanes, h, dt, gravity),
                    (false, false, false) => kick_drift_pack4::<false, false, false>(lanes, h, dt, gravity),
                }
            };
            assert_eq!(done, 36);
            let mut expected = Maxima::default();
            for l in 0..done {
                let dv = scalar_dv(force[l], inv_mass[l], h, gravity);
                let v = vel0[l] + dv;
                let x = pos0[l] + dt * v;
                let dw = crate::step::kick::angular(torque[l], inv_inertia[l], h);
                let w = if rotate { omega0[l] + dw } else { omega0[l] };
                assert_eq!((pos[l], vel[l], omega[l]), (x, v, w), "particle {l}");
                let (radius, mass) = if grow {
                    let s = crate::particles::Sphere::new(density[l], target[l] * 0.7);
                    let sizes = (r[l].to_bits(), m[l].to_bits(), im[l].to_bits(), ii[l].to_bits());
                    let expected = (target[l] * 0.7, s.mass, s.inv_mass, s.inv_inertia);
                    let expected =
                        (expected.0.to_bits(), expected.1.to_bits(), expected.2.to_bits(), expected.3.to_bits());
                    assert_eq!(sizes, expected, "sizes of {l}");
                    (target[l] * 0.7, s.mass)
                } else {
                    (radius[l], mass[l])
                };
                let spin = if rotate { w + dw } else { omega_pred[l] };
                let body = Body::new(x, radius, v + dv, mass, spin, material[l], dt);
                assert!(body.travel > 0.0, "body {l} moves");
                assert_eq!(bits(&bodies[l]), bits(&body), "body {l}");
                let displacement = crate::neighbor::displacement;
                expected = expected.max(Maxima {
                    list: displacement(&x, &ref_pos[l], radius, ref_radius[l]),
                    inner: if inner {
                        displacement(&x, &inner_pos[l], radius, inner_radius[l])
                    } else {
                        Moved::default()
                    },
                    speed2: (v + dv).norm_squared(),
                });
            }
            assert!(expected.inner.dist2 > 0.0 || !inner, "the inner displacements measured");
            assert_eq!(most, expected);
            assert_eq!((pos[36], vel[36], omega[36]), (pos0[36], vel0[36], omega0[36]), "the last is the caller's");
            // The second half kick, same particles.
            let (mut vel, mut omega) = (vel0.clone(), omega0.clone());
            // SAFETY: AVX2 and FMA checked above.
            let done = unsafe {
                if rotate {
                    kick4::<true>(&mut vel, &mut omega, &force, &torque, &inv_mass, &inv_inertia, h, gravity)
                } else {
                    kick4::<false>(&mut vel, &mut omega, &force, &torque, &inv_mass, &inv_inertia, h, gravity)
                }
            };
            assert_eq!(done, 36);
            for l in 0..done {
                let dv = scalar_dv(force[l], inv_mass[l], h, gravity);
                let dw = crate::step::kick::angular(torque[l], inv_inertia[l], h);
                let (v, w) = (vel0[l] + dv, if rotate { omega0[l] + dw } else { omega0[l] });
                assert_eq!(
                    (vel[l].map(f64::to_bits), omega[l].map(f64::to_bits)),
                    (v.map(f64::to_bits), w.map(f64::to_bits))
                );
            }
            assert_eq!((vel[36], omega[36]), (vel0[36], omega0[36]), "the last is the caller's");
        }
    }

    /// The four-at-a-time wall check against `super::gather::near_wall` on bodies scattered over a
    /// box and its margins, in every window of four (each body in every lane), with two walls
    /// inactive (infinite bounds).
    #[test]
    fn four_bodies_near_no_wall_exactly_when_none_is_near_one() {
        if !avx2_here() {
            return;
        }
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let inner = crate::math::Aabb::new(Vec3::new(0.1, 0.1, f64::NEG_INFINITY), Vec3::new(0.9, 0.9, 0.9));
        // Mostly inside, some near each wall: centres over [-0.05, 1.05], radii up to 0.12.
        let bodies: Vec<Body> = (0..400)
            .map(|_| {
                let x = Vec3::new(next(), next(), next()) * 1.1 - Vec3::repeat(0.05);
                let x = if next() < 0.7 { Vec3::repeat(0.5) + (x - Vec3::repeat(0.5)) * 0.6 } else { x };
                Body::new(x, 0.12 * next(), Vec3::zeros(), 1.0, Vec3::zeros(), 0, 1.0)
            })
            .collect();
        let (mut quiet, mut busy) = (0, 0);
        for k in 0..bodies.len() - 3 {
            let four = &bodies[k..k + 4];
            let expected = !four.iter().any(|b| crate::step::gather::near_wall(b, &inner));
            // SAFETY: AVX2 and FMA checked above.
            assert_eq!(unsafe { none_near_wall4(four, &inner) }, expected, "bodies {k}..{}", k + 4);
            if expected { quiet += 1 } else { busy += 1 }
        }
        assert!(quiet > 50 && busy > 50, "both answers exercised ({quiet} quiet, {busy} busy)");
    }
}
