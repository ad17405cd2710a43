//! Initial states of a run: the particles (positions, radii and optionally velocities,
//! densities, types) and the box, read from or written to two text formats:
//!
//! - CSV `x,y,z,r[,vx,vy,vz]`: an optional header line, `#` comments, blank lines; 4 or 7
//!   columns, the same on every row;
//! - LAMMPS/LIGGGHTS data files of atom style `sphere` (`id type diameter density x y z`,
//!   optionally followed by three image flags), with the box from the header and an optional
//!   `Velocities` section. These are the files of the shared anchors, so a state can go to
//!   and come from the peer engines unchanged.
//!
//! Guarantees: every value read is finite, every radius is > 0, the optional vectors have
//! one entry per particle, and LAMMPS atoms come out sorted by id. Any violation is an
//! [`IoError`] naming the file, the 1-based line and the reason; nothing panics. Writers
//! emit Rust's shortest round-trip form of each `f64`, so write-then-read is exact.

use super::atomic::write_atomic;
use super::{IoError, IoResult};
use crate::math::{Aabb, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// The particles and box a run starts from.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct InitialState {
    /// Centre of each particle (m).
    pub positions: Vec<Vec3>,
    /// Radius of each particle (m), > 0.
    pub radii: Vec<f64>,
    /// Translational velocity of each particle (m/s), where the file gives them.
    pub velocities: Option<Vec<Vec3>>,
    /// Density of each particle (kg/m^3), where the file gives them.
    pub densities: Option<Vec<f64>>,
    /// Type (material) index of each particle, as numbered in the file (LAMMPS: from 1).
    pub types: Option<Vec<u32>>,
    /// The simulation box, where the file gives one.
    pub bounds: Option<Aabb>,
}

impl InitialState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Checks the invariants the readers guarantee; writers call it so that a file they
    /// produce is always readable again. The error is the reason, without a path.
    pub fn check(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.radii.len() != n {
            return Err(format!("{} positions but {} radii", n, self.radii.len()));
        }
        let opt_len = |name: &str, len: Option<usize>| match len {
            Some(l) if l != n => Err(format!("{n} particles but {l} {name}")),
            _ => Ok(()),
        };
        opt_len("velocities", self.velocities.as_ref().map(Vec::len))?;
        opt_len("densities", self.densities.as_ref().map(Vec::len))?;
        opt_len("types", self.types.as_ref().map(Vec::len))?;
        for (i, (p, &r)) in self.positions.iter().zip(&self.radii).enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(format!("particle {i}: position {p:?} is not finite"));
            }
            if !(r.is_finite() && r > 0.0) {
                return Err(format!("particle {i}: radius {r} is not a finite number > 0"));
            }
        }
        if let Some(v) = &self.velocities
            && let Some(i) = v.iter().position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(format!("particle {i}: velocity is not finite"));
        }
        if let Some(d) = &self.densities
            && let Some(i) = d.iter().position(|d| !(d.is_finite() && *d > 0.0))
        {
            return Err(format!("particle {i}: density {} is not a finite number > 0", d[i]));
        }
        if let Some(b) = &self.bounds
            && !(0..3).all(|k| b.lo[k].is_finite() && b.hi[k].is_finite() && b.lo[k] < b.hi[k])
        {
            return Err(format!("box {:?} .. {:?} is not finite with lo < hi", b.lo, b.hi));
        }
        Ok(())
    }
}

/// Reads a whole text file, mapping OS errors (not found, permission, not UTF-8) to
/// [`IoError::Unreadable`].
fn read_text(path: &Path) -> IoResult<String> {
    std::fs::read_to_string(path).map_err(|e| IoError::unreadable(path, &e))
}

/// The part of a line before any `#` comment, trimmed.
fn strip_comment(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// Parses one field as a finite `f64`; `what` names the column in the message.
fn parse_f64(path: &Path, line: usize, what: &str, field: &str) -> IoResult<f64> {
    let v: f64 = field.parse().map_err(|_| IoError::parse(path, line, format!("{what}: '{field}' is not a number")))?;
    if !v.is_finite() {
        return Err(IoError::parse(path, line, format!("{what}: '{field}' is not a finite number")));
    }
    Ok(v)
}

fn parse_positive(path: &Path, line: usize, what: &str, field: &str) -> IoResult<f64> {
    let v = parse_f64(path, line, what, field)?;
    if v <= 0.0 {
        return Err(IoError::parse(path, line, format!("{what} must be > 0, got {field}")));
    }
    Ok(v)
}

fn parse_uint<T: std::str::FromStr>(path: &Path, line: usize, what: &str, field: &str) -> IoResult<T> {
    field.parse().map_err(|_| IoError::parse(path, line, format!("{what}: '{field}' is not a non-negative integer")))
}

const CSV_COLUMNS: [&str; 7] = ["x", "y", "z", "r", "vx", "vy", "vz"];

/// Reads a CSV initial state `x,y,z,r[,vx,vy,vz]`.
///
/// The first non-comment line may be a header (it is one when any of its fields is not a
/// number; its names are not checked, only its column count). `#` starts a comment anywhere
/// on a line; blank lines are skipped. Every row must have the column count of the first
/// row, 4 (at rest) or 7 (with velocities).
pub fn read_csv(path: impl AsRef<Path>) -> IoResult<InitialState> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut state = InitialState::default();
    let mut velocities = Vec::new();
    let mut columns: Option<(usize, usize)> = None; // (count, line where it was fixed)
    let mut seen_content = false;
    let mut last_line = 0;
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        last_line = line;
        let content = strip_comment(raw);
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split(',').map(str::trim).collect();
        let first_content = !seen_content;
        seen_content = true;
        if first_content && fields.iter().any(|f| f.parse::<f64>().is_err()) {
            // A header: only its width matters, so that a header of the wrong width is
            // reported at its own line rather than at the first data row.
            if fields.len() != 4 && fields.len() != 7 {
                return Err(IoError::parse(
                    path,
                    line,
                    format!("header has {} columns, expected 4 (x,y,z,r) or 7 (x,y,z,r,vx,vy,vz)", fields.len()),
                ));
            }
            columns = Some((fields.len(), line));
            continue;
        }
        match columns {
            None => {
                if fields.len() != 4 && fields.len() != 7 {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!("{} columns, expected 4 (x,y,z,r) or 7 (x,y,z,r,vx,vy,vz)", fields.len()),
                    ));
                }
                columns = Some((fields.len(), line));
            }
            Some((n, at)) if n != fields.len() => {
                return Err(IoError::parse(
                    path,
                    line,
                    format!("{} columns, but line {at} set {n} columns", fields.len()),
                ));
            }
            Some(_) => {}
        }
        let mut vals = [0.0; 7];
        for (k, f) in fields.iter().enumerate() {
            vals[k] = parse_f64(path, line, &format!("column {} ({})", k + 1, CSV_COLUMNS[k]), f)?;
        }
        if vals[3] <= 0.0 {
            return Err(IoError::parse(path, line, format!("column 4 (r): radius must be > 0, got {}", fields[3])));
        }
        state.positions.push(Vec3::new(vals[0], vals[1], vals[2]));
        state.radii.push(vals[3]);
        if fields.len() == 7 {
            velocities.push(Vec3::new(vals[4], vals[5], vals[6]));
        }
    }
    if state.positions.is_empty() {
        return Err(IoError::parse(
            path,
            last_line.max(1),
            "file is empty: no particle row (x,y,z,r[,vx,vy,vz]) found",
        ));
    }
    if matches!(columns, Some((7, _))) {
        state.velocities = Some(velocities);
    }
    Ok(state)
}

/// Writes `state` as CSV with a header (`x,y,z,r` or `x,y,z,r,vx,vy,vz`); densities, types
/// and the box are not part of this format and are dropped.
pub fn write_csv(path: impl AsRef<Path>, state: &InitialState) -> IoResult<()> {
    let path = path.as_ref();
    state.check().map_err(|r| IoError::invalid(path, r))?;
    let mut out = String::with_capacity(state.len() * 80);
    let vel = state.velocities.as_deref();
    out.push_str(if vel.is_some() { "x,y,z,r,vx,vy,vz\n" } else { "x,y,z,r\n" });
    for i in 0..state.len() {
        let p = state.positions[i];
        // `{:e}` is Rust's shortest representation that parses back to the same f64.
        let _ = write!(out, "{:e},{:e},{:e},{:e}", p.x, p.y, p.z, state.radii[i]);
        if let Some(v) = vel {
            let _ = write!(out, ",{:e},{:e},{:e}", v[i].x, v[i].y, v[i].z);
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

/// Which section of a LAMMPS data file the reader is in.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Section {
    Header,
    Atoms,
    Velocities,
}

/// One row of the `Atoms` section, kept with its line for later messages.
struct AtomRow {
    id: u64,
    ty: u32,
    radius: f64,
    density: f64,
    pos: Vec3,
    line: usize,
}

/// Reads a LAMMPS/LIGGGHTS data file of atom style `sphere`.
///
/// Header: the first line is a title; then `N atoms`, `N atom types` and the box lines
/// `lo hi xlo xhi` (and `ylo yhi`, `zlo zhi`) are read; other count lines (`0 bonds`...)
/// are accepted and ignored, a tilted box (`xy xz yz`) is refused. Sections: `Atoms`
/// (optionally `Atoms # sphere`), rows `id type diameter density x y z [ix iy iz]` (image
/// flags unwrap the position by whole box lengths), and `Velocities`, rows
/// `id vx vy vz [wx wy wz]` (the angular part is not part of [`InitialState`] and is
/// dropped). Atoms are returned sorted by id; every id must be unique, and when a
/// `Velocities` section is present it must cover every atom once.
pub fn read_lammps_data(path: impl AsRef<Path>) -> IoResult<InitialState> {
    let path = path.as_ref();
    let text = read_text(path)?;
    if text.trim().is_empty() {
        return Err(IoError::parse(path, 1, "file is empty: expected a LAMMPS data file"));
    }
    let mut n_atoms: Option<(usize, usize)> = None; // (count, line)
    let mut n_types: Option<u32> = None;
    let mut lohi: [Option<(f64, f64)>; 3] = [None; 3];
    let mut atoms: Vec<AtomRow> = Vec::new();
    let mut vels: Vec<(u64, Vec3, usize)> = Vec::new();
    let mut section = Section::Header;
    let mut saw_atoms = false;
    let mut saw_vels = false;
    let mut total_lines = 0;
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        total_lines = line;
        if idx == 0 {
            continue; // the title line, free text by definition of the format
        }
        // The style hint of `Atoms # sphere` lives in the comment, so look at it first.
        let trimmed = raw.trim();
        let content = strip_comment(raw);
        if content.is_empty() {
            continue;
        }
        let first = content.split_whitespace().next().unwrap_or("");
        if first.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            // A section keyword.
            match content {
                "Atoms" => {
                    if saw_atoms {
                        return Err(IoError::parse(path, line, "second 'Atoms' section"));
                    }
                    if let Some(style) = trimmed.split_once('#').map(|(_, s)| s.trim())
                        && !style.is_empty()
                        && style != "sphere"
                    {
                        return Err(IoError::parse(
                            path,
                            line,
                            format!("atom style '{style}' is not supported, only 'sphere'"),
                        ));
                    }
                    if n_atoms.is_none() {
                        return Err(IoError::parse(path, line, "'Atoms' section before the 'N atoms' header line"));
                    }
                    saw_atoms = true;
                    section = Section::Atoms;
                }
                "Velocities" => {
                    if saw_vels {
                        return Err(IoError::parse(path, line, "second 'Velocities' section"));
                    }
                    saw_vels = true;
                    section = Section::Velocities;
                }
                other => {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!("section '{other}' is not supported (only 'Atoms' and 'Velocities')"),
                    ));
                }
            }
            continue;
        }
        let f: Vec<&str> = content.split_whitespace().collect();
        match section {
            Section::Header => parse_header_line(path, line, &f, &mut n_atoms, &mut n_types, &mut lohi)?,
            Section::Atoms => {
                if f.len() != 7 && f.len() != 10 {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!(
                            "Atoms row has {} columns, expected 7 (id type diameter density x y z) \
                             or 10 (with image flags)",
                            f.len()
                        ),
                    ));
                }
                let id: u64 = parse_uint(path, line, "atom id", f[0])?;
                if id == 0 {
                    return Err(IoError::parse(path, line, "atom id must be >= 1, got 0"));
                }
                let ty: u32 = parse_uint(path, line, "atom type", f[1])?;
                if ty == 0 || n_types.is_some_and(|nt| ty > nt) {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!("atom type {ty} is outside 1..={}", n_types.map_or("N".into(), |n| n.to_string())),
                    ));
                }
                let diameter = parse_positive(path, line, "diameter", f[2])?;
                let density = parse_positive(path, line, "density", f[3])?;
                let mut pos = Vec3::new(
                    parse_f64(path, line, "x", f[4])?,
                    parse_f64(path, line, "y", f[5])?,
                    parse_f64(path, line, "z", f[6])?,
                );
                if f.len() == 10 {
                    for k in 0..3 {
                        let img: i64 = f[7 + k].parse().map_err(|_| {
                            IoError::parse(path, line, format!("image flag '{}' is not an integer", f[7 + k]))
                        })?;
                        if img != 0 {
                            let Some((lo, hi)) = lohi[k] else {
                                return Err(IoError::parse(
                                    path,
                                    line,
                                    "non-zero image flag but the header gives no box",
                                ));
                            };
                            pos[k] += img as f64 * (hi - lo);
                        }
                    }
                }
                atoms.push(AtomRow { id, ty, radius: 0.5 * diameter, density, pos, line });
            }
            Section::Velocities => {
                if f.len() != 4 && f.len() != 7 {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!(
                            "Velocities row has {} columns, expected 4 (id vx vy vz) or 7 \
                             (id vx vy vz wx wy wz)",
                            f.len()
                        ),
                    ));
                }
                let id: u64 = parse_uint(path, line, "atom id", f[0])?;
                let mut v = Vec3::zeros();
                for (k, name) in ["vx", "vy", "vz"].iter().enumerate() {
                    v[k] = parse_f64(path, line, name, f[1 + k])?;
                }
                for (k, name) in ["wx", "wy", "wz"].iter().enumerate().take(f.len() - 4) {
                    parse_f64(path, line, name, f[4 + k])?;
                }
                vels.push((id, v, line));
            }
        }
    }
    let Some((n_expected, header_line)) = n_atoms else {
        return Err(IoError::parse(path, total_lines, "no 'N atoms' header line found"));
    };
    if !saw_atoms {
        return Err(IoError::Truncated {
            path: path.to_path_buf(),
            reason: format!(
                "ends at line {total_lines} without an 'Atoms' section (header line {header_line} \
                 announces {n_expected} atoms)"
            ),
        });
    }
    if atoms.len() != n_expected {
        let last = atoms.last().map_or(total_lines, |a| a.line);
        // Fewer rows at the very end of the file is a cut-off file; anything else is a
        // file whose header disagrees with its body.
        if atoms.len() < n_expected && !saw_vels {
            return Err(IoError::Truncated {
                path: path.to_path_buf(),
                reason: format!(
                    "Atoms section ends at line {last} after {} of the {n_expected} atoms \
                     announced on line {header_line}",
                    atoms.len()
                ),
            });
        }
        return Err(IoError::parse(
            path,
            last,
            format!("Atoms section has {} rows but line {header_line} announces {n_expected} atoms", atoms.len()),
        ));
    }
    atoms.sort_by_key(|a| a.id);
    for w in atoms.windows(2) {
        if w[0].id == w[1].id {
            let (a, b) = if w[0].line < w[1].line { (&w[0], &w[1]) } else { (&w[1], &w[0]) };
            return Err(IoError::parse(path, b.line, format!("duplicate atom id {} (first on line {})", b.id, a.line)));
        }
    }
    let bounds = match lohi {
        [Some(x), Some(y), Some(z)] => Some(Aabb::new(Vec3::new(x.0, y.0, z.0), Vec3::new(x.1, y.1, z.1))),
        [None, None, None] => None,
        _ => {
            return Err(IoError::parse(
                path,
                header_line,
                "the header gives only some of the xlo xhi, ylo yhi, zlo zhi lines",
            ));
        }
    };
    let velocities = if saw_vels { Some(match_velocities(path, &atoms, vels, total_lines)?) } else { None };
    Ok(InitialState {
        positions: atoms.iter().map(|a| a.pos).collect(),
        radii: atoms.iter().map(|a| a.radius).collect(),
        velocities,
        densities: Some(atoms.iter().map(|a| a.density).collect()),
        types: Some(atoms.iter().map(|a| a.ty).collect()),
        bounds,
    })
}

/// One header line of a LAMMPS data file (counts and box bounds).
fn parse_header_line(
    path: &Path,
    line: usize,
    f: &[&str],
    n_atoms: &mut Option<(usize, usize)>,
    n_types: &mut Option<u32>,
    lohi: &mut [Option<(f64, f64)>; 3],
) -> IoResult<()> {
    // Counts read `N keyword...`, box lines `lo hi xlo xhi`: the keyword follows the numbers.
    let keyword = f[1..].join(" ");
    let box_keyword = if f.len() == 4 { f[2..].join(" ") } else { String::new() };
    match (keyword.as_str(), box_keyword.as_str()) {
        ("atoms", _) => {
            *n_atoms = Some((parse_uint(path, line, "atom count", f[0])?, line));
        }
        ("atom types", _) => {
            *n_types = Some(parse_uint(path, line, "atom type count", f[0])?);
        }
        (_, "xlo xhi" | "ylo yhi" | "zlo zhi") => {
            let k = match f[2] {
                "xlo" => 0,
                "ylo" => 1,
                _ => 2,
            };
            let axis = &f[2][..1];
            let lo = parse_f64(path, line, &format!("{axis}lo"), f[0])?;
            let hi = parse_f64(path, line, &format!("{axis}hi"), f[1])?;
            if lo >= hi {
                return Err(IoError::parse(path, line, format!("box {axis}lo {lo} is not below {axis}hi {hi}")));
            }
            lohi[k] = Some((lo, hi));
        }
        _ if f.len() >= 4 && f[f.len() - 3..] == ["xy", "xz", "yz"] => {
            return Err(IoError::parse(path, line, "tilted (triclinic) boxes are not supported"));
        }
        // Other count lines ("0 bonds", "0 extra bond per atom"...) do not concern spheres.
        _ if f[0].parse::<f64>().is_ok() => {}
        _ => {
            return Err(IoError::parse(path, line, format!("unrecognised header line '{}'", f.join(" "))));
        }
    }
    Ok(())
}

/// Orders the `Velocities` rows like the (sorted) atoms, checking each atom appears once.
fn match_velocities(
    path: &Path,
    atoms: &[AtomRow],
    mut vels: Vec<(u64, Vec3, usize)>,
    total_lines: usize,
) -> IoResult<Vec<Vec3>> {
    vels.sort_by_key(|v| v.0);
    for w in vels.windows(2) {
        if w[0].0 == w[1].0 {
            let line = w[0].2.max(w[1].2);
            return Err(IoError::parse(
                path,
                line,
                format!("duplicate velocity for atom id {} (first on line {})", w[0].0, w[0].2.min(w[1].2)),
            ));
        }
    }
    let mut out = Vec::with_capacity(atoms.len());
    let mut j = 0;
    for a in atoms {
        if j < vels.len() && vels[j].0 < a.id {
            // Ids are sorted on both sides, so a smaller velocity id has no atom.
            return Err(IoError::parse(
                path,
                vels[j].2,
                format!("velocity given for atom id {} which is not in the Atoms section", vels[j].0),
            ));
        }
        if j < vels.len() && vels[j].0 == a.id {
            out.push(vels[j].1);
            j += 1;
        } else {
            let last = vels.iter().map(|v| v.2).max().unwrap_or(total_lines);
            return Err(IoError::parse(
                path,
                last,
                format!("Velocities section has no row for atom id {} (Atoms line {})", a.id, a.line),
            ));
        }
    }
    if let Some(extra) = vels.get(j) {
        return Err(IoError::parse(
            path,
            extra.2,
            format!("velocity given for atom id {} which is not in the Atoms section", extra.0),
        ));
    }
    Ok(out)
}

/// Writes `state` as a LAMMPS/LIGGGHTS data file of atom style `sphere`, in the layout of the
/// shared anchors (ids from 1 in the order of `state`). Needs `densities` and `bounds`
/// (LAMMPS has no default for either); `types` default to 1. Velocities, when present, are
/// written with zero angular velocity.
pub fn write_lammps_data(path: impl AsRef<Path>, state: &InitialState) -> IoResult<()> {
    let path = path.as_ref();
    state.check().map_err(|r| IoError::invalid(path, r))?;
    let densities = state
        .densities
        .as_deref()
        .ok_or_else(|| IoError::invalid(path, "atom style sphere needs a density per particle"))?;
    let bounds = state.bounds.ok_or_else(|| IoError::invalid(path, "a LAMMPS data file needs a box (bounds)"))?;
    if let Some(t) = &state.types
        && let Some(i) = t.iter().position(|&t| t == 0)
    {
        return Err(IoError::invalid(path, format!("particle {i}: LAMMPS types start at 1, got 0")));
    }
    let n_types = state.types.as_ref().and_then(|t| t.iter().copied().max()).unwrap_or(1);
    let mut out = String::with_capacity(state.len() * 100 + 256);
    let _ = write!(
        out,
        "dem-core initial state, atom style sphere (id type diameter density x y z)\n\n\
         {} atoms\n{} atom types\n\n",
        state.len(),
        n_types
    );
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(out, "{:e} {:e} {axis}lo {axis}hi", bounds.lo[k], bounds.hi[k]);
    }
    out.push_str("\nAtoms # sphere\n\n");
    for i in 0..state.len() {
        let p = state.positions[i];
        let ty = state.types.as_ref().map_or(1, |t| t[i]);
        let _ =
            writeln!(out, "{} {ty} {:e} {:e} {:e} {:e} {:e}", i + 1, 2.0 * state.radii[i], densities[i], p.x, p.y, p.z);
    }
    if let Some(v) = &state.velocities {
        out.push_str("\nVelocities\n\n");
        for (i, v) in v.iter().enumerate() {
            let _ = writeln!(out, "{} {:e} {:e} {:e} 0 0 0", i + 1, v.x, v.y, v.z);
        }
    }
    write_atomic(path, out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fresh directory per test, so tests can run in parallel.
    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dem-io-state-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// The shared anchors: `shared/` lies beside the repository (developers, CI) or, in
    /// some checkouts, inside it.
    fn anchors() -> PathBuf {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let inside = root.join("shared/anchors/data");
        if inside.exists() { inside } else { root.join("../shared/anchors/data") }
    }

    fn sample(with_extras: bool) -> InitialState {
        let n = 5;
        let positions: Vec<Vec3> =
            (0..n).map(|i| Vec3::new(0.1 * i as f64 + 1e-17, 1.0 / 3.0, -2.5e-6 * i as f64)).collect();
        let radii: Vec<f64> = (0..n).map(|i| 1.25e-5 * (1.0 + 0.1 * i as f64)).collect();
        let velocities = Some((0..n).map(|i| Vec3::new(i as f64, -0.5, 1e-300)).collect());
        InitialState {
            positions,
            radii,
            velocities,
            densities: with_extras.then(|| vec![2500.0, 2500.0, 7800.0, 1.0 / 7.0, 2500.0]),
            types: with_extras.then(|| vec![1, 2, 2, 1, 3]),
            bounds: with_extras.then(|| Aabb::new(Vec3::new(-1.0, 0.0, -1e-3), Vec3::new(1.0, 2.0, 4.746e-4))),
        }
    }

    #[test]
    fn csv_round_trip_with_and_without_velocities() {
        let d = tmp_dir("csv-rt");
        let s = sample(false);
        write_csv(d.join("a.csv"), &s).unwrap();
        assert_eq!(read_csv(d.join("a.csv")).unwrap(), s);
        let mut at_rest = s.clone();
        at_rest.velocities = None;
        write_csv(d.join("b.csv"), &at_rest).unwrap();
        assert_eq!(read_csv(d.join("b.csv")).unwrap(), at_rest);
    }

    #[test]
    fn csv_comments_blank_lines_and_no_header() {
        let d = tmp_dir("csv-lenient");
        let p = write(&d, "c.csv", "# a comment\n\n1, 2, 3, 0.5  # trailing\n\n4,5,6,0.25\n");
        let s = read_csv(&p).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.positions[1], Vec3::new(4.0, 5.0, 6.0));
        assert_eq!(s.radii, vec![0.5, 0.25]);
        assert!(s.velocities.is_none() && s.bounds.is_none());
    }

    fn err_text(r: IoResult<InitialState>) -> String {
        r.expect_err("should fail").to_string()
    }

    #[test]
    fn csv_errors_name_line_and_reason() {
        let d = tmp_dir("csv-err");
        let cases: [(&str, &str, &str); 8] = [
            ("cols", "x,y,z,r\n1,2,3,0.5\n1,2,3\n", "line 3: 3 columns, but line 1 set 4"),
            ("cols5", "1,2,3,0.5,1\n", "line 1: 5 columns, expected 4"),
            ("mixed", "1,2,3,0.5\n1,2,3,0.5,0,0,0\n", "line 2: 7 columns, but line 1 set 4"),
            ("nonnum", "x,y,z,r\n1,2,3,0.5\n1,abc,3,0.5\n", "line 3: column 2 (y): 'abc' is not a number"),
            ("radius", "1,2,3,0.5\n\n1,2,3,-1\n", "line 3: column 4 (r): radius must be > 0"),
            ("zero", "1,2,3,0\n", "line 1: column 4 (r): radius must be > 0"),
            ("nan", "1,2,3,0.5\n1,NaN,3,0.5\n", "line 2: column 2 (y): 'NaN' is not a finite number"),
            ("header", "x,y,z\n1,2,3\n", "line 1: header has 3 columns"),
        ];
        for (name, text, expected) in cases {
            let p = write(&d, &format!("{name}.csv"), text);
            let msg = err_text(read_csv(&p));
            assert!(msg.contains(expected), "{name}: '{msg}' lacks '{expected}'");
            assert!(msg.contains(&format!("{name}.csv")), "{name}: '{msg}' lacks the file name");
        }
        let p = write(&d, "empty.csv", "");
        assert!(err_text(read_csv(&p)).contains("line 1: file is empty"));
        let p = write(&d, "only-comments.csv", "# nothing\n\nx,y,z,r\n");
        assert!(err_text(read_csv(&p)).contains("line 3: file is empty"));
        let msg = err_text(read_csv(d.join("missing.csv")));
        assert!(msg.contains("cannot read") && msg.contains("missing.csv"), "{msg}");
    }

    #[test]
    fn lammps_round_trip() {
        let d = tmp_dir("lmp-rt");
        let s = sample(true);
        write_lammps_data(d.join("a.data"), &s).unwrap();
        assert_eq!(read_lammps_data(d.join("a.data")).unwrap(), s);
        let mut no_vel = s.clone();
        no_vel.velocities = None;
        write_lammps_data(d.join("b.data"), &no_vel).unwrap();
        assert_eq!(read_lammps_data(d.join("b.data")).unwrap(), no_vel);
        let mut no_density = s;
        no_density.densities = None;
        let msg = write_lammps_data(d.join("c.data"), &no_density).unwrap_err().to_string();
        assert!(msg.contains("density"), "{msg}");
    }

    #[test]
    fn reads_the_three_anchor_files() {
        let cases = [
            ("dilute_ff.data", 12.5e-6, 1.675e-3),
            ("dense_gp1.data", 12.5e-6, 4.746e-4),
            ("gp1_init.data", 1.25e-7, 4.746e-4),
        ];
        for (name, radius, height) in cases {
            let p = anchors().join(name);
            if !p.exists() {
                // shared/ sits beside the repository on developers' machines and in CI;
                // a lone checkout without it cannot run this test.
                eprintln!("skipping {name}: {} not found", p.display());
                continue;
            }
            let s = read_lammps_data(&p).unwrap();
            assert_eq!(s.len(), 5000, "{name}");
            assert!(s.radii.iter().all(|&r| (r - radius).abs() <= 1e-12 * radius), "{name}");
            assert!(s.densities.as_ref().unwrap().iter().all(|&d| d == 2500.0));
            assert!(s.types.as_ref().unwrap().iter().all(|&t| t == 1));
            assert!(s.velocities.is_none());
            let b = s.bounds.unwrap();
            assert_eq!(b.lo, Vec3::zeros(), "{name}");
            assert!((b.hi - Vec3::new(3.75e-4, 3.75e-4, height)).norm() < 1e-15, "{name}: {b:?}");
            assert!(s.positions.iter().all(|p| b.contains(p)), "{name}");
        }
    }

    #[test]
    fn lammps_sorts_by_id_and_reads_velocities_and_images() {
        let d = tmp_dir("lmp-sort");
        let text = "title\n\n3 atoms\n2 atom types\n0 bonds\n0 2 xlo xhi\n0 2 ylo yhi\n0 2 zlo zhi\n\n\
                    Atoms # sphere\n\n3 2 1.0 1000 0.5 0.5 0.5\n1 1 2.0 2000 1.0 1.0 1.0 1 0 -1\n\
                    2 1 0.5 3000 1.5 1.5 1.5\n\nVelocities\n\n2 0 0 2 0 0 0\n1 0 0 1\n3 0 0 3 1 1 1\n";
        let s = read_lammps_data(write(&d, "s.data", text)).unwrap();
        assert_eq!(s.radii, vec![1.0, 0.25, 0.5]);
        assert_eq!(s.positions[0], Vec3::new(3.0, 1.0, -1.0));
        assert_eq!(s.types, Some(vec![1, 1, 2]));
        assert_eq!(s.densities, Some(vec![2000.0, 3000.0, 1000.0]));
        let vz: Vec<f64> = s.velocities.unwrap().iter().map(|v| v.z).collect();
        assert_eq!(vz, vec![1.0, 2.0, 3.0]);
    }

    #[test]
    fn lammps_errors_name_line_and_reason() {
        let d = tmp_dir("lmp-err");
        let head = "title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms\n\n";
        let cases: Vec<(&str, String, &str)> = vec![
            (
                "cols",
                format!("{head}1 1 0.1 2500 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n"),
                "line 11: Atoms row has 6 columns",
            ),
            (
                "nonnum",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 zz 0.5\n"),
                "line 12: y: 'zz' is not a number",
            ),
            (
                "radius",
                format!("{head}1 1 -0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n"),
                "line 11: diameter must be > 0",
            ),
            (
                "nan",
                format!("{head}1 1 0.1 2500 nan 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n"),
                "line 11: x: 'nan' is not a finite number",
            ),
            (
                "dup",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n1 1 0.1 2500 0.5 0.5 0.5\n"),
                "line 12: duplicate atom id 1 (first on line 11)",
            ),
            (
                "count",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n3 1 0.1 2500 0.5 0.5 0.5\n"),
                "line 13: Atoms section has 3 rows but line 3 announces 2 atoms",
            ),
            (
                "type",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 2 0.1 2500 0.5 0.5 0.5\n"),
                "line 12: atom type 2 is outside 1..=1",
            ),
            (
                "trunc",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n"),
                "truncated: Atoms section ends at line 11 after 1 of the 2 atoms announced on line 3",
            ),
            ("nosec", "title\n\n2 atoms\n".to_string(), "truncated: ends at line 3 without an 'Atoms' section"),
            (
                "noheader",
                "title\n\nAtoms\n\n1 1 0.1 2500 0.5 0.5 0.5\n".to_string(),
                "line 3: 'Atoms' section before the 'N atoms' header",
            ),
            (
                "style",
                "title\n\n1 atoms\n\nAtoms # atomic\n\n1 1 0.5 0.5 0.5\n".to_string(),
                "line 5: atom style 'atomic' is not supported",
            ),
            (
                "section",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n\nBonds\n\n1 1 1 2\n"),
                "line 14: section 'Bonds' is not supported",
            ),
            (
                "velmissing",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n\nVelocities\n\n1 0 0 0\n"),
                "line 16: Velocities section has no row for atom id 2",
            ),
            (
                "velcols",
                format!("{head}1 1 0.1 2500 0.5 0.5 0.5\n2 1 0.1 2500 0.5 0.5 0.5\n\nVelocities\n\n1 0 0\n"),
                "line 16: Velocities row has 3 columns",
            ),
            ("box", "title\n\n1 atoms\n1 0 xlo xhi\n".to_string(), "line 4: box xlo 1 is not below xhi 0"),
        ];
        for (name, text, expected) in cases {
            let p = write(&d, &format!("{name}.data"), &text);
            let msg = err_text(read_lammps_data(&p));
            assert!(msg.contains(expected), "{name}: '{msg}' lacks '{expected}'");
            assert!(msg.contains(&format!("{name}.data")), "{name}: '{msg}' lacks the file name");
        }
        let p = write(&d, "empty.data", "\n\n");
        assert!(err_text(read_lammps_data(&p)).contains("line 1: file is empty"));
    }

    #[test]
    fn lammps_truncated_copy_of_an_anchor_is_reported() {
        let p = anchors().join("dense_gp1.data");
        let Ok(text) = std::fs::read_to_string(&p) else {
            eprintln!("skipping: {} not found", p.display());
            return;
        };
        let d = tmp_dir("lmp-trunc");
        // Cut in the middle of a row: the last row then has too few columns.
        let cut = write(&d, "cut.data", &text[..text.len() / 2]);
        // Depending on where the cut falls, the last row lacks columns, holds a cut number
        // or still parses (then the count is short): any of them, never a success.
        let msg = err_text(read_lammps_data(&cut));
        assert!(msg.contains("cut.data") && (msg.contains(", line ") || msg.contains("is truncated")), "{msg}");
        // Cut at a row boundary: the count is short.
        let at_row = &text[..text[..text.len() / 2].rfind('\n').unwrap() + 1];
        let cut = write(&d, "cut-row.data", at_row);
        let msg = err_text(read_lammps_data(&cut));
        assert!(msg.contains("is truncated") && msg.contains("of the 5000 atoms"), "{msg}");
    }
}
