//! A cylindrical die: a vertical side wall of radius `R` about the axis through `(cx, cy)`,
//! parallel to z. The floor and the optional lid are the box's floor and top plate (the
//! box is the cylinder's bounding box, its four x/y faces switched off), so the lid moves
//! and compresses as the box's plate does.
//!
//! The side wall is met from inside, on its concave side: a particle of radius `r` whose
//! centre is at distance `s` from the axis is `R - s` from the wall and overlaps it by
//! `r - (R - s)`, along the outward radial direction; the contact is that of a flat wall
//! (a wall of infinite radius, `R* = r`, `m* = m`), as the box faces are. The wall's
//! curvature (`R` is many particle radii) changes the contact stiffness by `O(r / R)`,
//! which the flat-wall law, like LIGGGHTS's and LAMMPS's cylinder walls, leaves out.

use crate::math::{Aabb, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The side wall of a vertical cylinder.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    /// The axis's x and y, m.
    pub center: [f64; 2],
    /// Inner radius, m.
    pub radius: f64,
}

impl Cylinder {
    /// Distance of `p` from the axis, m.
    #[inline(always)]
    pub fn axis_distance(&self, p: &Vec3) -> f64 {
        let (dx, dy) = (p.x - self.center[0], p.y - self.center[1]);
        (dx * dx + dy * dy).sqrt()
    }

    /// Distance from `p` to the side wall, positive inside.
    #[inline(always)]
    pub fn clearance(&self, p: &Vec3) -> f64 {
        self.radius - self.axis_distance(p)
    }

    /// The overlap of a sphere at `p` of radius `r` with the wall (negative: apart) and the
    /// outward unit normal there; `None` on the axis, which no sphere thinner than the
    /// cylinder touches the wall from.
    #[inline(always)]
    pub fn contact(&self, p: &Vec3, r: f64) -> Option<(f64, Vec3)> {
        let (dx, dy) = (p.x - self.center[0], p.y - self.center[1]);
        let s = (dx * dx + dy * dy).sqrt();
        (s > 0.0).then(|| (r - (self.radius - s), Vec3::new(dx / s, dy / s, 0.0)))
    }

    /// Area of the cross-section, m^2 (the lid's, for its pressure).
    pub fn area(&self) -> f64 {
        PI * self.radius * self.radius
    }

    /// The bounding box of the cylinder between heights `floor` and `top`.
    pub fn bounds(&self, floor: f64, top: f64) -> Aabb {
        let [x, y] = self.center;
        let r = self.radius;
        Aabb::new(Vec3::new(x - r, y - r, floor), Vec3::new(x + r, y + r, top))
    }

    /// Area of the part of the rectangle `[x0, x1] x [y0, y1]` inside the circle (closed
    /// form: the circle's area between two abscissae below an ordinate, by inclusion and
    /// exclusion of the rectangle's corners).
    pub fn rectangle_area(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
        let [cx, cy] = self.center;
        let r = self.radius;
        // Area of {x in [a, b], 0 <= y' <= min(y, sqrt(r^2 - x^2))} for y >= 0, centred frame.
        let below = |a: f64, b: f64, y: f64| -> f64 {
            let (a, b) = (a.clamp(-r, r), b.clamp(-r, r));
            if b <= a || y <= 0.0 {
                return 0.0;
            }
            let y = y.min(r);
            // Where the circle's height sqrt(r^2 - x^2) equals y: |x| = w.
            let w = (r * r - y * y).max(0.0).sqrt();
            // Integral of sqrt(r^2 - x^2) from 0 to x.
            let arc = |x: f64| 0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).clamp(-1.0, 1.0).asin());
            let piece = |lo: f64, hi: f64| -> f64 {
                // Over [lo, hi]: the flat part at height y where |x| <= w, the arc beyond.
                let mut total = 0.0;
                let flat = (lo.max(-w), hi.min(w));
                if flat.1 > flat.0 {
                    total += y * (flat.1 - flat.0);
                }
                for (s, e) in [(lo, hi.min(-w)), (lo.max(w), hi)] {
                    if e > s {
                        total += arc(e) - arc(s);
                    }
                }
                total
            };
            piece(a, b)
        };
        // Split the rectangle at y = 0 (the circle is symmetric about it).
        let (a, b) = (x0 - cx, x1 - cx);
        let (c, d) = (y0 - cy, y1 - cy);
        let upper = |lo: f64, hi: f64| below(a, b, hi) - below(a, b, lo);
        let area = if c >= 0.0 {
            upper(c, d)
        } else if d <= 0.0 {
            upper(-d, -c)
        } else {
            below(a, b, d) + below(a, b, -c)
        };
        area.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_is_the_overlap_with_the_concave_wall_along_the_radius() {
        let c = Cylinder { center: [1.0, 2.0], radius: 0.5 };
        let (overlap, n) = c.contact(&Vec3::new(1.0, 2.45, 7.0), 0.1).unwrap();
        assert!((overlap - 0.05).abs() < 1e-12, "{overlap}");
        assert!((n - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((c.clearance(&Vec3::new(1.3, 2.4, 0.0)) - 0.0).abs() < 1e-12);
        assert!(c.contact(&Vec3::new(1.0, 2.0, 0.0), 0.1).is_none());
    }

    #[test]
    fn rectangle_areas_match_the_closed_forms() {
        let c = Cylinder { center: [0.3, -0.2], radius: 1.0 };
        // The whole circle, its quadrants, a rectangle wholly inside, one wholly outside.
        assert!((c.rectangle_area(-5.0, 5.0, -5.0, 5.0) - PI).abs() < 1e-12);
        assert!((c.rectangle_area(0.3, 5.0, -0.2, 5.0) - PI / 4.0).abs() < 1e-12);
        assert!((c.rectangle_area(0.0, 0.5, -0.4, 0.1) - 0.25).abs() < 1e-12);
        assert_eq!(c.rectangle_area(1.4, 2.0, 0.0, 1.0), 0.0);
        // A strip across the circle: the circular segment's closed form on each side.
        let h = 0.4;
        let segment = |d: f64| (d / 1.0f64).acos() - d * (1.0 - d * d).sqrt();
        let strip = c.rectangle_area(-5.0, 0.3 + h, -5.0, 5.0);
        assert!((strip - (PI - segment(h))).abs() < 1e-12, "{strip}");
        // Additivity over a split grid.
        let xs = [-0.9, -0.2, 0.35, 1.3];
        let ys = [-1.3, -0.6, 0.1, 0.9];
        let mut sum = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                sum += c.rectangle_area(xs[i], xs[i + 1], ys[j], ys[j + 1]);
            }
        }
        assert!((sum - c.rectangle_area(-0.9, 1.3, -1.3, 0.9)).abs() < 1e-12);
    }
}
