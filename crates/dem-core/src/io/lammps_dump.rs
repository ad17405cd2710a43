//! LAMMPS / LIGGGHTS text dumps (`dump custom` or `write_dump custom`): reading the last
//! frame, so a peer's packing can be analysed and compared like one of ours, and writing
//! states as frames ([`DumpWriter`]), so OVITO or a peer reads ours.
//!
//! A frame is `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS` (three lines
//! `lo hi`, orthogonal boxes only) and `ITEM: ATOMS col...` with one row per atom. The
//! columns `x y z` and `radius` (or `diameter`) are required; `vx vy vz` and `fx fy fz` are
//! read when present (LAMMPS's `f` is the total force: contacts, walls and fixes such as
//! gravity). Rows are returned sorted by `id` when it is present.

use super::atomic::AtomicFile;
use super::result_file::Snapshot;
use super::{IoError, IoResult};
use crate::math::{Aabb, Vec3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The columns [`DumpWriter`] writes, in LAMMPS's names for them (OVITO maps each to its
/// particle property: Radius, Velocity, Angular Velocity); `type` is the material + 1.
pub const DUMP_COLUMNS: &str = "id type x y z radius vx vy vz omegax omegay omegaz";

/// Writes states as the frames of one text dump, through `NAME.partial` (renamed by
/// [`finish`](Self::finish)). Numbers are written in the shortest form that reads back to the
/// same f64; ids run from 1 in the order of the state; the box is written with fixed
/// (`ff`) boundaries.
#[derive(Debug)]
pub struct DumpWriter {
    file: AtomicFile,
    frames: usize,
}

impl DumpWriter {
    /// Starts a dump at `path` (written as `path.partial` until finished).
    pub fn create(path: impl AsRef<Path>) -> IoResult<DumpWriter> {
        Ok(DumpWriter { file: AtomicFile::create(path)?, frames: 0 })
    }

    /// Appends `s` as a frame of timestep `s.step`.
    pub fn push(&mut self, s: &Snapshot) -> IoResult<()> {
        let n = s.len();
        if let Some(why) = s.length_mismatch() {
            return Err(IoError::invalid(self.file.path(), why));
        }
        let mut t = String::with_capacity(n * 200 + 256);
        let _ = write!(t, "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n", s.step);
        for k in 0..3 {
            let _ = writeln!(t, "{:e} {:e}", s.bounds.lo[k], s.bounds.hi[k]);
        }
        let _ = writeln!(t, "ITEM: ATOMS {DUMP_COLUMNS}");
        for i in 0..n {
            let (x, v, w) = (s.positions[i], s.velocities[i], s.angular_velocities[i]);
            let _ = writeln!(
                t,
                "{} {} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                i + 1,
                u32::from(s.materials[i]) + 1,
                x.x,
                x.y,
                x.z,
                s.radii[i],
                v.x,
                v.y,
                v.z,
                w.x,
                w.y,
                w.z
            );
        }
        self.file.put(t.as_bytes())?;
        self.frames += 1;
        Ok(())
    }

    /// Moves the finished dump into place; a dump of no frame is refused.
    pub fn finish(self) -> IoResult<PathBuf> {
        if self.frames == 0 {
            return Err(IoError::invalid(self.file.path(), "a dump needs at least one frame"));
        }
        self.file.commit()
    }
}

/// The last frame of a dump.
#[derive(Clone, Debug, PartialEq)]
pub struct DumpFrame {
    /// The frame's timestep.
    pub timestep: u64,
    /// The box.
    pub bounds: Aabb,
    /// Centres, m.
    pub positions: Vec<Vec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// Velocities, m/s, when dumped.
    pub velocities: Option<Vec<Vec3>>,
    /// Total forces, N, when dumped.
    pub forces: Option<Vec<Vec3>>,
}

fn parse_f64(path: &Path, line: usize, what: &str, s: &str) -> IoResult<f64> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| IoError::parse(path, line, format!("{what}: expected a finite number, got '{s}'")))
}

/// Whether `path` looks like a LAMMPS text dump (its first line is `ITEM: TIMESTEP`).
pub fn is_lammps_dump(path: impl AsRef<Path>) -> bool {
    std::fs::read(path.as_ref()).is_ok_and(|b| b.starts_with(b"ITEM: TIMESTEP"))
}

/// Reads the last frame of the dump at `path`.
pub fn read_lammps_dump(path: impl AsRef<Path>) -> IoResult<DumpFrame> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| IoError::Unreadable { path: path.to_path_buf(), reason: e.to_string() })?;
    let lines: Vec<&str> = text.lines().collect();
    let starts: Vec<usize> =
        lines.iter().enumerate().filter(|(_, l)| l.trim() == "ITEM: TIMESTEP").map(|(i, _)| i).collect();
    let Some(&start) = starts.last() else {
        return Err(IoError::parse(path, 1, "not a LAMMPS dump: no 'ITEM: TIMESTEP' line"));
    };
    let mut k = start;
    let need = |k: usize, what: &str| -> IoResult<&str> {
        lines.get(k).copied().ok_or_else(|| IoError::Truncated {
            path: path.to_path_buf(),
            reason: format!("the last frame ends before {what}"),
        })
    };
    let timestep = need(k + 1, "its timestep")?.trim();
    let timestep = timestep
        .parse::<u64>()
        .map_err(|_| IoError::parse(path, k + 2, format!("timestep: expected a whole number, got '{timestep}'")))?;
    k += 2;
    if need(k, "NUMBER OF ATOMS")?.trim() != "ITEM: NUMBER OF ATOMS" {
        return Err(IoError::parse(path, k + 1, "expected 'ITEM: NUMBER OF ATOMS'"));
    }
    let n_text = need(k + 1, "the number of atoms")?.trim();
    let n = n_text.parse::<usize>().map_err(|_| {
        IoError::parse(path, k + 2, format!("number of atoms: expected a whole number, got '{n_text}'"))
    })?;
    k += 2;
    let bounds_line = need(k, "BOX BOUNDS")?.trim();
    if !bounds_line.starts_with("ITEM: BOX BOUNDS") {
        return Err(IoError::parse(path, k + 1, "expected 'ITEM: BOX BOUNDS'"));
    }
    if bounds_line.contains("xy") {
        return Err(IoError::parse(path, k + 1, "a triclinic box is not supported"));
    }
    let mut lo = Vec3::zeros();
    let mut hi = Vec3::zeros();
    for axis in 0..3 {
        let l = need(k + 1 + axis, "the box bounds")?;
        let v: Vec<&str> = l.split_whitespace().collect();
        if v.len() < 2 {
            return Err(IoError::parse(path, k + 2 + axis, "box bounds: expected 'lo hi'"));
        }
        lo[axis] = parse_f64(path, k + 2 + axis, "box lower bound", v[0])?;
        hi[axis] = parse_f64(path, k + 2 + axis, "box upper bound", v[1])?;
        if lo[axis] >= hi[axis] {
            return Err(IoError::parse(
                path,
                k + 2 + axis,
                format!("box bounds: lo {} is not below hi {}", lo[axis], hi[axis]),
            ));
        }
    }
    k += 4;
    let header = need(k, "ITEM: ATOMS")?.trim();
    let Some(cols) = header.strip_prefix("ITEM: ATOMS") else {
        return Err(IoError::parse(path, k + 1, "expected 'ITEM: ATOMS col...'"));
    };
    let cols: Vec<&str> = cols.split_whitespace().collect();
    let col = |name: &str| cols.iter().position(|c| *c == name);
    let triple = |a: &str, b: &str, c: &str| match (col(a), col(b), col(c)) {
        (Some(i), Some(j), Some(k)) => Some([i, j, k]),
        _ => None,
    };
    let xyz = triple("x", "y", "z").ok_or_else(|| IoError::parse(path, k + 1, "the columns x y z are required"))?;
    let (size_col, scale) = match (col("radius"), col("diameter")) {
        (Some(c), _) => (c, 1.0),
        (None, Some(c)) => (c, 0.5),
        _ => return Err(IoError::parse(path, k + 1, "a column radius or diameter is required")),
    };
    let (vcols, fcols, idcol) = (triple("vx", "vy", "vz"), triple("fx", "fy", "fz"), col("id"));
    let mut rows: Vec<(u64, Vec3, f64, Vec3, Vec3)> = Vec::with_capacity(n);
    for a in 0..n {
        let line = k + 2 + a;
        let l = lines.get(k + 1 + a).ok_or_else(|| IoError::Truncated {
            path: path.to_path_buf(),
            reason: format!("the last frame has {a} of its {n} atom rows"),
        })?;
        let v: Vec<&str> = l.split_whitespace().collect();
        if v.len() < cols.len() {
            return Err(IoError::parse(
                path,
                line,
                format!("{} values, the header names {} columns", v.len(), cols.len()),
            ));
        }
        let get3 = |c: [usize; 3], what: &str| -> IoResult<Vec3> {
            Ok(Vec3::new(
                parse_f64(path, line, what, v[c[0]])?,
                parse_f64(path, line, what, v[c[1]])?,
                parse_f64(path, line, what, v[c[2]])?,
            ))
        };
        let r = scale * parse_f64(path, line, "radius", v[size_col])?;
        if r <= 0.0 {
            return Err(IoError::parse(path, line, format!("radius must be > 0, got {r}")));
        }
        let id = match idcol {
            Some(c) => v[c]
                .parse::<u64>()
                .map_err(|_| IoError::parse(path, line, format!("id: expected a whole number, got '{}'", v[c])))?,
            None => a as u64,
        };
        let vel = vcols.map(|c| get3(c, "velocity")).transpose()?.unwrap_or_default();
        let f = fcols.map(|c| get3(c, "force")).transpose()?.unwrap_or_default();
        rows.push((id, get3(xyz, "position")?, r, vel, f));
    }
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(IoError::parse(path, k + 1, format!("atom id {} appears twice in the frame below", w[0].0)));
    }
    Ok(DumpFrame {
        timestep,
        bounds: Aabb::new(lo, hi),
        positions: rows.iter().map(|r| r.1).collect(),
        radii: rows.iter().map(|r| r.2).collect(),
        velocities: vcols.map(|_| rows.iter().map(|r| r.3).collect()),
        forces: fcols.map(|_| rows.iter().map(|r| r.4).collect()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("dem-dump-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const FRAME: &str = "ITEM: TIMESTEP\n{T}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1e-3\n0 1e-3\n0 2e-3\n\
ITEM: ATOMS id diameter x y z vx vy vz fx fy fz\n2 2e-5 1e-4 2e-4 3e-4 0 0 -1 0 0 1e-9\n1 2.5e-5 5e-4 5e-4 5e-4 1 2 3 4 5 6\n";

    #[test]
    fn reads_the_last_frame_sorted_by_id() {
        let text = format!("{}{}", FRAME.replace("{T}", "0"), FRAME.replace("{T}", "500"));
        let f = read_lammps_dump(write("two.dump", &text)).unwrap();
        assert_eq!(f.timestep, 500);
        assert_eq!(f.radii, vec![1.25e-5, 1e-5]);
        assert_eq!(f.positions[1], Vec3::new(1e-4, 2e-4, 3e-4));
        assert_eq!(f.forces.unwrap()[1], Vec3::new(0.0, 0.0, 1e-9));
        assert_eq!(f.velocities.unwrap()[0], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(f.bounds.hi, Vec3::new(1e-3, 1e-3, 2e-3));
        assert!(is_lammps_dump(write("one.dump", &FRAME.replace("{T}", "0"))));
    }

    fn state(step: u64, n: usize) -> Snapshot {
        let f = step as f64;
        Snapshot {
            step,
            time: 1e-6 * f,
            stage: "grow".into(),
            positions: (0..n).map(|i| Vec3::new(1e-5 * i as f64, 1.0 / 3.0, f)).collect(),
            radii: (0..n).map(|i| 1.25e-5 + 1e-9 * i as f64).collect(),
            velocities: (0..n).map(|i| Vec3::new(-(i as f64), 0.1, 1e-300)).collect(),
            angular_velocities: (0..n).map(|i| Vec3::new(i as f64, -7.5, 3e5)).collect(),
            materials: (0..n).map(|i| (i % 2) as u16).collect(),
            contact_forces: None,
            bounds: Aabb::from_size(1e-4, 2e-4, 3e-4 + f),
            shape: None,
        }
    }

    #[test]
    fn written_frames_read_back_exactly() {
        let dir = std::env::temp_dir().join(format!("dem-dump-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.dump");
        let mut w = DumpWriter::create(&p).unwrap();
        w.push(&state(0, 3)).unwrap();
        w.push(&state(700, 3)).unwrap();
        assert!(!p.exists(), "the name appears at finish only");
        w.finish().unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.matches("ITEM: TIMESTEP").count(), 2);
        assert!(text.contains(&format!("ITEM: ATOMS {DUMP_COLUMNS}\n1 1 ")) && text.contains("\n2 2 "));
        let last = read_lammps_dump(&p).unwrap();
        let s = state(700, 3);
        assert_eq!(last.timestep, 700);
        assert_eq!((last.positions, last.radii, last.bounds), (s.positions, s.radii, s.bounds));
        assert_eq!(last.velocities, Some(s.velocities));
        let mut bad = state(1, 3);
        bad.materials.pop();
        let mut w = DumpWriter::create(dir.join("bad.dump")).unwrap();
        assert!(w.push(&bad).unwrap_err().to_string().contains("3 positions but 2 materials"));
        assert!(w.finish().unwrap_err().to_string().contains("at least one frame"));
        assert!(!dir.join("bad.dump").exists() && !dir.join("bad.dump.partial").exists());
    }

    #[test]
    fn bad_dumps_name_the_line() {
        let ok = FRAME.replace("{T}", "0");
        let err = |name: &str, text: String| read_lammps_dump(write(name, &text)).unwrap_err().to_string();
        assert!(err("a", ok.replace("x y z", "x q z")).contains("x y z are required"));
        assert!(err("b", ok.replace("diameter", "mass")).contains("radius or diameter"));
        assert!(err("c", ok.replace("5e-4 5e-4 5e-4", "5e-4 nan 5e-4")).contains("line 11"));
        assert!(err("d", ok.replace("\n1 2.5e-5 5e-4 5e-4 5e-4 1 2 3 4 5 6\n", "\n")).contains("1 of its 2"));
        assert!(err("e", ok.replace("0 2e-3", "3e-3 2e-3")).contains("not below"));
        assert!(err("f", ok.replace("\n1 2.5e-5", "\n2 2.5e-5")).contains("twice"));
        assert!(err("g", "hello\n".into()).contains("no 'ITEM: TIMESTEP'"));
    }
}
