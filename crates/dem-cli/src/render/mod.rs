//! `dem render`: a state of a result file as a PNG, the spheres as they sit in their box.
//!
//! Orthographic view ([`camera`]), a sphere per particle with a depth buffer and Lambert
//! shading ([`raster`]), drawn at twice the size and averaged down (smooth edges), coloured by
//! a quantity through viridis ([`colormap`], [`quantity`]), with the box's edges, a colour bar
//! and a caption ([`legend`]). With `--all-snapshots` every state becomes a frame of one
//! sequence: one colour range (over all the frames) and one framing (the union of their
//! boxes), so a growth or a compression plays as it happened.

mod camera;
mod colormap;
mod font;
mod legend;
mod quantity;
mod raster;

pub use camera::View;
pub use quantity::Quantity;

use crate::CliError;
use crate::frames;
use crate::states::{Selection, Source, describe, refuse_overwriting};
use camera::Camera;
use colormap::viridis;
use dem_core::io::{AtomicFile, IoError, Snapshot};
use dem_core::math::{Aabb, Vec3};
use legend::Legend;
use quantity::Range;
use raster::{Canvas, Image};
use std::path::{Path, PathBuf};

/// The background, where no particle is: RGB 245, 245, 245.
const BACKGROUND: [f32; 3] = [245.0 / 255.0; 3];
/// The box's edges.
const EDGE: [f32; 3] = [0.3, 0.3, 0.3];
/// Drawn this many times larger, then averaged down.
const SUPERSAMPLE: usize = 2;
/// Sizes `--size` accepts, per side (4096 x 4096 draws into 1.3 GB: 2x supersampled).
const SIZES: std::ops::RangeInclusive<usize> = 64..=4096;

/// The arguments of `dem render`.
pub struct Args {
    pub result: PathBuf,
    pub snapshot: Option<usize>,
    pub all_snapshots: bool,
    pub color: Quantity,
    pub view: View,
    pub size: String,
    pub output: PathBuf,
}

/// `N` or `WxH`, each side within [`SIZES`].
fn parse_size(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || {
        CliError::input(format!(
            "--size {s}: expected N (square) or WxH in pixels, each from {} to {}",
            SIZES.start(),
            SIZES.end()
        ))
    };
    let side = |t: &str| t.trim().parse::<usize>().ok().filter(|v| SIZES.contains(v)).ok_or_else(bad);
    match s.split_once(['x', 'X']) {
        Some((w, h)) => Ok((side(w)?, side(h)?)),
        None => side(s).map(|n| (n, n)),
    }
}

/// Where things go in a frame of `w` x `h`: the scene's rectangle and the legend's place.
struct Layout {
    width: usize,
    height: usize,
    margin: usize,
    scene: (f64, f64, f64, f64),
    legend_x: usize,
    bar: (usize, usize),
}

impl Layout {
    fn new(width: usize, height: usize, legend: &Legend) -> Layout {
        let margin = (width.min(height) / 40).max(6);
        let line = legend.line_height();
        // At most half the width for the legend, at most a third of the height for the caption.
        let panel = legend.width(margin).min(width / 2);
        let top = (margin + line).min(height / 3);
        let (scene_w, scene_h) = (width - panel - margin, height.saturating_sub(top + margin).max(1));
        let scene = (margin as f64, top as f64, scene_w as f64, scene_h as f64);
        let bar = ((height / 5 + line).min(height / 2), height - height / 5);
        Layout { width, height, margin, scene, legend_x: (width - panel + margin).min(width - 1), bar }
    }
}

/// One frame: the spheres of `s` coloured by `values` in `range`, the box, legend and caption.
fn draw(s: &Snapshot, values: &[f64], range: &Range, camera: &Camera, layout: &Layout, legend: &Legend) -> Image {
    let cam = camera.scaled(SUPERSAMPLE as f64);
    let mut canvas = Canvas::new(layout.width * SUPERSAMPLE, layout.height * SUPERSAMPLE, BACKGROUND);
    for (i, (p, &r)) in s.positions.iter().zip(&s.radii).enumerate() {
        let color = viridis(values.get(i).map_or(0.5, |&v| range.position(v)));
        canvas.sphere(cam.project(p), r * cam.scale(), r, color);
    }
    let (lo, hi) = (s.bounds.lo, s.bounds.hi);
    let corner = |k: usize| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let line_width = (1.5 * (layout.height as f64 / 800.0).max(1.0)) * SUPERSAMPLE as f64;
    for a in 0..8 {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                canvas.line(cam.project(&corner(a)), cam.project(&corner(a | bit)), line_width, EDGE);
            }
        }
    }
    let mut img = canvas.downsample(SUPERSAMPLE);
    legend.draw(&mut img, layout.legend_x, layout.bar);
    // The longest caption that fits the width.
    let time = format!("t = {:.4e} s", s.time);
    let captions = [format!("{time}   {}   {} particles", s.stage, s.len()), format!("{time}   {}", s.stage), time];
    let room = layout.width.saturating_sub(2 * layout.margin);
    if let Some(caption) = captions.iter().find(|c| font::text_width(c, legend.scale) <= room) {
        legend::text(&mut img, caption, (layout.margin, layout.margin / 2), legend.scale);
    }
    img
}

/// Encodes `img` as an 8-bit RGB PNG at `path`, through a temporary name.
fn write_png(path: &Path, img: &Image) -> Result<(), IoError> {
    let mut f = AtomicFile::create(path)?;
    let encoded = {
        let mut enc = png::Encoder::new(&mut f, img.width as u32, img.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().and_then(|mut w| {
            w.write_image_data(&img.bytes())?;
            w.finish()
        })
    };
    encoded.map_err(|e| f.error(e))?;
    f.commit().map(|_| ())
}

/// Checks `-o`: a `.png` file for one frame, a folder (created) for a sequence.
fn check_output(out: &Path, sequence: bool) -> Result<(), CliError> {
    if sequence {
        if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            return Err(CliError::input(format!(
                "-o {}: with --all-snapshots the output is a folder for frame_0000.png ...",
                out.display()
            )));
        }
        return frames::create_folder(out, "-o");
    }
    if out.is_dir() {
        return Err(CliError::input(format!(
            "-o {}: is a folder; give a .png file, or --all-snapshots to write frames into it",
            out.display()
        )));
    }
    if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(CliError::input(format!("-o {}: a frame is a PNG; name it .png", out.display())));
    }
    Ok(())
}

pub fn render_command(a: &Args) -> Result<(), CliError> {
    let (width, height) = parse_size(&a.size)?;
    let sel = Selection::from_flags(a.snapshot, a.all_snapshots);
    let sequence = sel == Selection::All;
    refuse_overwriting(&a.result, &a.output)?;
    let source = Source::open(&a.result)?;
    let states = source.select(sel)?;
    check_output(&a.output, sequence)?;
    // First pass: the colour range and the framing over every frame (a frame alone is kept).
    let mut range = Range::empty();
    let mut bounds: Option<Aabb> = None;
    let mut kept: Option<Snapshot> = None;
    for &s in &states {
        let state = source.read(s)?;
        range = range.with(&a.color.values(&state)?);
        let b = state.bounds;
        bounds = Some(bounds.map_or(b, |u| Aabb::new(u.lo.inf(&b.lo), u.hi.sup(&b.hi))));
        if states.len() == 1 {
            kept = Some(state);
        }
    }
    let bounds = bounds.ok_or_else(|| CliError::input("no state to render"))?;
    if range.lo > range.hi {
        range = Range { lo: 0.0, hi: 0.0 };
    }
    let legend = Legend::new(a.color, range, width.min(height));
    let layout = Layout::new(width, height, &legend);
    let camera = Camera::fit(a.view, &bounds, layout.scene);
    for (k, &s) in states.iter().enumerate() {
        let state = match kept.take() {
            Some(st) => st,
            None => source.read(s)?,
        };
        let img = draw(&state, &a.color.values(&state)?, &range, &camera, &layout, &legend);
        let path = if sequence { a.output.join(frames::frame_name(k, "png")) } else { a.output.clone() };
        write_png(&path, &img).map_err(|e| CliError::failure(format!("-o {}: {e}", a.output.display())))?;
    }
    let what = match states.len() {
        1 => describe(&states),
        n => format!("{}: frame_0000.png to {}", describe(&states), frames::frame_name(n - 1, "png")),
    };
    if sequence {
        let stale = frames::remove_stale(&a.output, states.len(), "png")?;
        if stale > 0 {
            println!("removed {stale} frames of an earlier, longer sequence from {}", a.output.display());
        }
    }
    println!("{}: {what} rendered ({width}x{height}, {:?} view) to {}", a.result.display(), a.view, a.output.display());
    println!(
        "  colour: {} from {} (dark blue) to {} (yellow), viridis",
        a.color.label(),
        a.color.format(range.lo),
        a.color.format(range.hi)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_n_or_w_by_h_within_bounds() {
        assert_eq!(parse_size("800").ok(), Some((800, 800)));
        assert_eq!(parse_size("1024x768").ok(), Some((1024, 768)));
        for bad in ["0", "10", "800x", "x", "5000", "-5", "1e3"] {
            let e = parse_size(bad).err().unwrap();
            assert!(e.message.starts_with(&format!("--size {bad}:")), "{}", e.message);
        }
    }
}
