//! A space-filling-curve order of the particles, so that particles close in space are close
//! in memory: the force loop then finds a pair's second particle in cache, and a range of
//! particles is a compact region (what a parallel split of the work wants).
//!
//! Cells of about one particle diameter are ordered along the Morton (Z-order) curve, and
//! particles by cell; ties keep their input order, so the order is deterministic.

use crate::math::{Aabb, Vec3};

/// Bits per axis of the Morton code (2^21 cells per axis).
const BITS: u32 = 21;

/// Spreads the low 21 bits of `x` so that bit k lands on bit 3k.
fn spread(x: u64) -> u64 {
    let mut x = x & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Morton code of the cell of edge `cell` holding `p` (clamped into `bounds`).
fn morton(p: &Vec3, bounds: &Aabb, cell: f64) -> u64 {
    let max = ((1u64 << BITS) - 1) as f64;
    let c = |k: usize| (((p[k] - bounds.lo[k]) / cell).floor().clamp(0.0, max)) as u64;
    spread(c(0)) | (spread(c(1)) << 1) | (spread(c(2)) << 2)
}

/// The order (a permutation of `0..pos.len()`) in which to store particles at `pos` in
/// `bounds`, along the Z-order curve over cells of edge `cell` (about a diameter).
pub fn spatial_order(pos: &[Vec3], bounds: &Aabb, cell: f64) -> Vec<u32> {
    // Keep the code within 21 bits per axis whatever the box and the cell.
    let cell = cell.max(bounds.size().max() / ((1u64 << BITS) - 1) as f64);
    let cell = if cell.is_finite() && cell > 0.0 { cell } else { 1.0 };
    let mut keyed: Vec<(u64, u32)> = pos.iter().enumerate().map(|(i, p)| (morton(p, bounds, cell), i as u32)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_interleaves_bits() {
        assert_eq!(spread(0b1011), 0b1_000_001_001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
    }

    #[test]
    fn order_is_a_permutation_and_walks_space_locally() {
        let b = Aabb::from_size(1.0, 1.0, 1.0);
        // A 16^3 lattice listed in a scrambled order.
        let mut pos: Vec<Vec3> = (0..4096)
            .map(|k: usize| {
                let s = (k * 2459) % 4096;
                Vec3::new((s % 16) as f64 + 0.5, ((s / 16) % 16) as f64 + 0.5, (s / 256) as f64 + 0.5) / 16.0
            })
            .collect();
        pos.reverse();
        let order = spatial_order(&pos, &b, 1.0 / 16.0);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(k, &i)| k == i as usize));
        // Consecutive particles along the curve are mostly neighbours: the mean step is
        // about one lattice spacing (a random order averages ~0.66 of the box).
        let mean: f64 =
            order.windows(2).map(|w| (pos[w[1] as usize] - pos[w[0] as usize]).norm()).sum::<f64>() / 4095.0;
        assert!(mean < 2.0 / 16.0, "mean step {mean}");
    }
}
