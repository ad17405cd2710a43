//! O(N^2) pair search: the oracle the cell list and Verlet list are tested against.

use crate::math::Vec3;

/// All pairs (i, j), i < j, with |x_i - x_j| < r_i + r_j + extra, sorted.
pub fn brute_force_pairs(pos: &[Vec3], radius: &[f64], extra: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let cut = radius[i] + radius[j] + extra;
            if (pos[j] - pos[i]).norm_squared() < cut * cut {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
