//! What a rendered frame says in words: the colour bar (viridis from the lowest value at the
//! bottom to the highest at the top, both written beside it, the quantity above it) and the
//! caption (time and stage).

use super::colormap::viridis;
use super::font;
use super::quantity::{Quantity, Range};
use super::raster::{Image, to_u8};

/// Colour of text and of the bar's frame.
const INK: [u8; 3] = [40, 40, 40];

/// Draws `text` with its top-left corner at `(x, y)`.
pub fn text(img: &mut Image, text: &str, (x, y): (usize, usize), scale: usize) {
    font::for_each_pixel(text, x, y, scale, |px, py| img.set(px, py, INK));
}

/// The colour bar of one quantity and range, for images of a given height.
pub struct Legend {
    title: String,
    lo: String,
    hi: String,
    /// Font scale.
    pub scale: usize,
}

impl Legend {
    /// The legend of `q` over `r` for an image whose shorter side is `side` pixels.
    pub fn new(q: Quantity, r: Range, side: usize) -> Legend {
        Legend { title: q.label().to_string(), lo: q.format(r.lo), hi: q.format(r.hi), scale: (side / 400).max(1) }
    }

    /// Height of a line of text, with its spacing.
    pub fn line_height(&self) -> usize {
        (font::HEIGHT + 3) * self.scale
    }

    fn bar_width(&self) -> usize {
        10 * self.scale
    }

    fn gap(&self) -> usize {
        4 * self.scale
    }

    /// Width of the panel the legend takes at the right of the image, margins included.
    pub fn width(&self, margin: usize) -> usize {
        let labels = font::text_width(&self.lo, self.scale).max(font::text_width(&self.hi, self.scale));
        let bar = self.bar_width() + self.gap() + labels;
        bar.max(font::text_width(&self.title, self.scale)) + 2 * margin
    }

    /// Draws the legend in the panel starting at column `x0`, the bar from row `y0` to `y1`.
    pub fn draw(&self, img: &mut Image, x0: usize, (y0, y1): (usize, usize)) {
        let s = self.scale;
        let (bw, line) = (self.bar_width(), self.line_height());
        text(img, &self.title, (x0, y0.saturating_sub(line + s)), s);
        let inner = (y1 - y0).max(1);
        for y in y0..y1 {
            let t = 1.0 - (y - y0) as f64 / inner as f64;
            img.fill((x0, y), (x0 + bw, y + 1), to_u8(viridis(t)));
        }
        // A thin frame around the bar.
        let (left, top) = (x0.saturating_sub(1), y0.saturating_sub(1));
        img.fill((left, top), (x0 + bw + 1, y0), INK);
        img.fill((left, y1), (x0 + bw + 1, y1 + 1), INK);
        img.fill((left, y0), (x0, y1), INK);
        img.fill((x0 + bw, y0), (x0 + bw + 1, y1), INK);
        let lx = x0 + bw + self.gap();
        text(img, &self.hi, (lx, y0), s);
        text(img, &self.lo, (lx, (y1 + 1).saturating_sub(font::HEIGHT * s)), s);
    }
}
