//! Drawing spheres and lines into a colour and depth buffer, and the 8-bit image it becomes.
//!
//! A sphere is drawn per pixel: where the pixel's ray meets it, the depth of that point and the
//! normal there (Lambert diffuse light from the upper left, an ambient floor and a small
//! highlight). The depth buffer keeps the nearest surface, so spheres hide each other and
//! lines as they do in space, in any drawing order.

/// Light from the upper left, in front of the scene (camera axes: right, up, toward viewer).
const LIGHT: [f32; 3] = [-0.45, 0.55, 0.70];
/// Share of the colour that does not depend on the light.
const AMBIENT: f32 = 0.28;
/// Strength and sharpness of the highlight (Blinn-Phong).
const SPECULAR: (f32, i32) = (0.25, 40);

fn normalized(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `base` lit at a surface of unit normal `n` (camera axes).
pub fn shade(base: [f32; 3], n: [f32; 3]) -> [f32; 3] {
    let l = normalized(LIGHT);
    let h = normalized([l[0], l[1], l[2] + 1.0]);
    let diffuse = dot(n, l).max(0.0);
    let spec = SPECULAR.0 * dot(n, h).max(0.0).powi(SPECULAR.1);
    let k = AMBIENT + (1.0 - AMBIENT) * diffuse;
    [base[0] * k + spec, base[1] * k + spec, base[2] * k + spec]
}

/// A colour and depth buffer.
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    color: Vec<[f32; 3]>,
    depth: Vec<f64>,
}

impl Canvas {
    /// A canvas of `background` at infinite depth.
    pub fn new(width: usize, height: usize, background: [f32; 3]) -> Canvas {
        Canvas { width, height, color: vec![background; width * height], depth: vec![f64::INFINITY; width * height] }
    }

    /// Draws the sphere whose centre projects to pixel `(cx, cy)` at depth `cd`, of radius `r`
    /// pixels and `r_depth` depth units, coloured `base`. A sphere smaller than a pixel still
    /// covers the pixel of its centre.
    pub fn sphere(&mut self, (cx, cy, cd): (f64, f64, f64), r: f64, r_depth: f64, base: [f32; 3]) {
        if r.is_nan() || r <= 0.0 || !cx.is_finite() || !cy.is_finite() {
            return;
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let x_lo = ((cx - r).floor() as i64).max(0);
        let x_hi = ((cx + r).ceil() as i64).min(w - 1);
        let y_lo = ((cy - r).floor() as i64).max(0);
        let y_hi = ((cy + r).ceil() as i64).min(h - 1);
        let mut covered = false;
        for y in y_lo..=y_hi {
            for x in x_lo..=x_hi {
                let dx = (x as f64 + 0.5 - cx) / r;
                let dy = (cy - (y as f64 + 0.5)) / r;
                let q = dx * dx + dy * dy;
                if q > 1.0 {
                    continue;
                }
                covered = true;
                let nz = (1.0 - q).sqrt();
                self.put(x as usize, y as usize, cd - r_depth * nz, shade(base, [dx as f32, dy as f32, nz as f32]));
            }
        }
        if !covered && (0..w).contains(&(cx as i64)) && (0..h).contains(&(cy as i64)) {
            self.put(cx as usize, cy as usize, cd - r_depth, shade(base, [0.0, 0.0, 1.0]));
        }
    }

    /// Draws the segment from `a` to `b` (pixel x, y and depth) `width` pixels wide, where
    /// it is not behind what is already drawn.
    pub fn line(&mut self, a: (f64, f64, f64), b: (f64, f64, f64), width: f64, color: [f32; 3]) {
        let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (2.0 * length).ceil().max(1.0) as usize;
        let half = 0.5 * width;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (x, y, d) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2));
            let (x_lo, x_hi) = ((x - half).round().max(0.0) as usize, (x + half).round() as usize);
            let (y_lo, y_hi) = ((y - half).round().max(0.0) as usize, (y + half).round() as usize);
            for py in y_lo..y_hi.min(self.height) {
                for px in x_lo..x_hi.min(self.width) {
                    self.put(px, py, d, color);
                }
            }
        }
    }

    fn put(&mut self, x: usize, y: usize, depth: f64, c: [f32; 3]) {
        let i = y * self.width + x;
        if depth <= self.depth[i] {
            self.depth[i] = depth;
            self.color[i] = c;
        }
    }

    /// The canvas averaged over `factor` x `factor` blocks (anti-aliasing of a canvas drawn
    /// `factor` times larger), as 8-bit RGB.
    pub fn downsample(&self, factor: usize) -> Image {
        let (w, h) = (self.width / factor, self.height / factor);
        let mut px = vec![[0u8; 3]; w * h];
        let norm = 1.0 / (factor * factor) as f32;
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f32; 3];
                for sy in 0..factor {
                    for sx in 0..factor {
                        let c = self.color[(y * factor + sy) * self.width + x * factor + sx];
                        (0..3).for_each(|k| sum[k] += c[k]);
                    }
                }
                px[y * w + x] = sum.map(|s| (s * norm * 255.0).round().clamp(0.0, 255.0) as u8);
            }
        }
        Image { width: w, height: h, px }
    }
}

/// An 8-bit RGB image, rows from the top.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub px: Vec<[u8; 3]>,
}

impl Image {
    /// Sets pixel `(x, y)` when it is inside the image.
    pub fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width && y < self.height {
            self.px[y * self.width + x] = c;
        }
    }

    /// Fills the rectangle `[x0, x1) x [y0, y1)` (clipped to the image).
    pub fn fill(&mut self, (x0, y0): (usize, usize), (x1, y1): (usize, usize), c: [u8; 3]) {
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                self.px[y * self.width + x] = c;
            }
        }
    }

    /// The bytes of the image, row by row (what PNG's RGB8 expects).
    pub fn bytes(&self) -> Vec<u8> {
        self.px.iter().flatten().copied().collect()
    }
}

/// The 0..255 colour of a 0..1 one.
pub fn to_u8(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearer_sphere_hides_the_farther_in_either_order() {
        let (red, blue) = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        for near_first in [true, false] {
            let mut c = Canvas::new(40, 40, [1.0; 3]);
            let near = ((20.0, 20.0, 0.0), 10.0, 10.0, red);
            let far = ((24.0, 20.0, 5.0), 10.0, 10.0, blue);
            let order = if near_first { [near, far] } else { [far, near] };
            for (p, r, rd, col) in order {
                c.sphere(p, r, rd, col);
            }
            let img = c.downsample(1);
            let at = |x: usize, y: usize| img.px[y * 40 + x];
            // The highlight adds white to every channel: compare the channels.
            assert!(at(20, 20)[0] > at(20, 20)[2] + 100, "near sphere in front: {:?}", at(20, 20));
            assert!(at(33, 20)[2] > at(33, 20)[0] + 40, "far sphere where the near one is not: {:?}", at(33, 20));
            assert_eq!(at(1, 1), [255, 255, 255], "background");
        }
    }

    #[test]
    fn shading_is_brightest_toward_the_light_and_never_below_ambient() {
        let base = [0.5, 0.5, 0.5];
        let lit = shade(base, normalized(LIGHT))[0];
        let away = shade(base, [0.45, -0.55, 0.1])[0];
        assert!(lit > away && (away - base[0] * AMBIENT).abs() < 1e-6, "{lit} {away}");
        let mut c = Canvas::new(8, 8, [0.0; 3]);
        c.sphere((4.0, 4.0, 0.0), 0.1, 0.1, [1.0, 1.0, 1.0]);
        assert!(c.downsample(1).px[4 * 8 + 4][0] > 0, "a sub-pixel sphere still shows");
    }

    #[test]
    fn lines_are_hidden_behind_spheres_and_downsampling_averages() {
        let mut c = Canvas::new(20, 20, [0.0; 3]);
        c.sphere((10.0, 10.0, 0.0), 5.0, 5.0, [0.0, 1.0, 0.0]);
        c.line((0.0, 10.0, 10.0), (20.0, 10.0, 10.0), 2.0, [1.0, 0.0, 0.0]);
        let img = c.downsample(1);
        assert_eq!(img.px[10 * 20 + 1], [255, 0, 0], "line beside the sphere");
        assert_eq!(img.px[10 * 20 + 10][0], 0, "line behind the sphere is hidden");
        let half =
            Canvas { width: 2, height: 2, color: vec![[1.0; 3], [0.0; 3], [0.0; 3], [1.0; 3]], depth: vec![0.0; 4] };
        assert_eq!(half.downsample(2).px, vec![[128, 128, 128]]);
    }
}
