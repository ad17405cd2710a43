//! The orthographic camera of `dem render`: a direction of view and the scale and offset
//! that fit a box into a rectangle of the image.

use clap::ValueEnum;
use dem_core::math::{Aabb, Vec3};

/// Where the box is seen from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum View {
    /// From the front (-y), right (+x) and above: three faces of the box at once.
    Iso,
    /// Along +y: x to the right, z up.
    Front,
    /// Along -x: y to the right, z up.
    Side,
    /// Down -z: x to the right, y up.
    Top,
}

impl View {
    /// The unit vector from the scene toward the viewer.
    fn toward_viewer(self) -> Vec3 {
        match self {
            View::Iso => Vec3::new(1.0, -1.6, 0.9).normalize(),
            View::Front => Vec3::new(0.0, -1.0, 0.0),
            View::Side => Vec3::new(1.0, 0.0, 0.0),
            View::Top => Vec3::new(0.0, 0.0, 1.0),
        }
    }
}

/// Maps world points (m) to image pixels (x right, y down) and a depth (m, smaller is nearer).
#[derive(Clone, Debug)]
pub struct Camera {
    right: Vec3,
    up: Vec3,
    /// Into the scene.
    forward: Vec3,
    /// Pixels per metre.
    scale: f64,
    /// Pixel of the world origin's projection.
    origin: (f64, f64),
}

impl Camera {
    /// The camera of `view` that shows all of `bounds` as large as fits the rectangle at
    /// `(x0, y0)` of `w` x `h` pixels, centred in it.
    pub fn fit(view: View, bounds: &Aabb, (x0, y0, w, h): (f64, f64, f64, f64)) -> Camera {
        let back = view.toward_viewer();
        let forward = -back;
        let z = Vec3::new(0.0, 0.0, 1.0);
        // Up is +z except looking along z, where it is +y.
        let right =
            if forward.cross(&z).norm() < 1e-9 { Vec3::new(1.0, 0.0, 0.0) } else { forward.cross(&z).normalize() };
        let up = right.cross(&forward);
        let corners = (0..8).map(|k| {
            Vec3::new(
                if k & 1 == 0 { bounds.lo.x } else { bounds.hi.x },
                if k & 2 == 0 { bounds.lo.y } else { bounds.hi.y },
                if k & 4 == 0 { bounds.lo.z } else { bounds.hi.z },
            )
        });
        let (mut u0, mut u1, mut v0, mut v1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for c in corners {
            let (u, v) = (c.dot(&right), c.dot(&up));
            (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
        }
        let span = |a: f64, b: f64| (b - a).max(f64::MIN_POSITIVE);
        let scale = (w / span(u0, u1)).min(h / span(v0, v1));
        // The box's projected centre at the rectangle's centre.
        let origin = (x0 + 0.5 * w - scale * 0.5 * (u0 + u1), y0 + 0.5 * h + scale * 0.5 * (v0 + v1));
        Camera { right, up, forward, scale, origin }
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The pixel position (x, y) and depth of `p`.
    pub fn project(&self, p: &Vec3) -> (f64, f64, f64) {
        (
            self.origin.0 + self.scale * p.dot(&self.right),
            self.origin.1 - self.scale * p.dot(&self.up),
            p.dot(&self.forward),
        )
    }

    /// The same camera for an image `factor` times larger in each direction.
    pub fn scaled(&self, factor: f64) -> Camera {
        Camera { scale: self.scale * factor, origin: (self.origin.0 * factor, self.origin.1 * factor), ..self.clone() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_view_fits_the_box_with_z_up() {
        let b = Aabb::from_size(1.0, 2.0, 2.0);
        let c = Camera::fit(View::Front, &b, (10.0, 20.0, 100.0, 100.0));
        // x spans 1, z spans 2: z limits the scale to 50 px/m; the box is centred.
        assert!((c.scale() - 50.0).abs() < 1e-12);
        let (x, y, _) = c.project(&Vec3::new(0.0, 0.0, 0.0));
        assert!((x - 35.0).abs() < 1e-9 && (y - 120.0).abs() < 1e-9, "{x} {y}");
        let (x, y, _) = c.project(&Vec3::new(1.0, 0.0, 2.0));
        assert!((x - 85.0).abs() < 1e-9 && (y - 20.0).abs() < 1e-9, "{x} {y}");
        // Nearer (smaller y) is smaller depth.
        assert!(c.project(&Vec3::new(0.5, 0.0, 1.0)).2 < c.project(&Vec3::new(0.5, 2.0, 1.0)).2);
    }

    #[test]
    fn every_view_keeps_the_box_inside_its_rectangle() {
        let b = Aabb::new(Vec3::new(-1.0, 0.5, 0.0), Vec3::new(2.0, 1.5, 4.0));
        for v in [View::Iso, View::Front, View::Side, View::Top] {
            let c = Camera::fit(v, &b, (0.0, 0.0, 200.0, 100.0));
            for k in 0..8 {
                let p = Vec3::new([b.lo.x, b.hi.x][k & 1], [b.lo.y, b.hi.y][(k >> 1) & 1], [b.lo.z, b.hi.z][k >> 2]);
                let (x, y, _) = c.project(&p);
                assert!((-1e-9..=200.0 + 1e-9).contains(&x) && (-1e-9..=100.0 + 1e-9).contains(&y), "{v:?} {x} {y}");
            }
            let big = c.scaled(2.0);
            let (x1, y1, _) = c.project(&b.hi);
            let (x2, y2, _) = big.project(&b.hi);
            assert!((x2 - 2.0 * x1).abs() < 1e-9 && (y2 - 2.0 * y1).abs() < 1e-9);
        }
        // Top: x right, y up (pixels grow downwards).
        let c = Camera::fit(View::Top, &b, (0.0, 0.0, 100.0, 100.0));
        assert!(c.project(&Vec3::new(2.0, 0.5, 0.0)).0 > c.project(&Vec3::new(-1.0, 0.5, 0.0)).0);
        assert!(c.project(&Vec3::new(0.0, 1.5, 0.0)).1 < c.project(&Vec3::new(0.0, 0.5, 0.0)).1);
    }
}
