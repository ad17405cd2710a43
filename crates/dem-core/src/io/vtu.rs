//! VTK XML files of particle states, for ParaView (and meshio, VTK, VisIt): one state as an
//! UnstructuredGrid of vertex cells (`.vtu`), a series as a collection (`.pvd`) naming one
//! `.vtu` per time.
//!
//! A `.vtu` holds the centres as its points, one vertex cell per particle, and the point data
//! `radius`, `velocity`, `angular_velocity`, `material`, `coordination` (when given) and
//! `contact_force` (when the state has it); its field data `TimeValue` is the state's time,
//! which ParaView shows. Data are ASCII in Rust's shortest round-trip form, so every value reads
//! back as the same f64. Both writers go through [`AtomicFile`]: a file under its name is
//! complete.

use super::atomic::AtomicFile;
use super::result_file::Snapshot;
use super::{IoError, IoResult, xml_escape};
use crate::math::Vec3;
use std::fmt::Write as _;
use std::path::Path;

/// VTK's cell type of a vertex.
const VTK_VERTEX: u8 = 1;

/// A `<DataArray>` of ASCII values, one tuple per line. Scalars get no `NumberOfComponents`
/// (VTK's default is 1): meshio reads an explicit 1 as an (N, 1) array.
fn data_array<T>(
    out: &mut String,
    ty: &str,
    name: &str,
    components: usize,
    values: &[T],
    fmt: impl Fn(&mut String, &T),
) {
    let components = if components == 1 { String::new() } else { format!(" NumberOfComponents=\"{components}\"") };
    let _ =
        writeln!(out, "        <DataArray type=\"{ty}\" Name=\"{}\"{components} format=\"ascii\">", xml_escape(name));
    for v in values {
        out.push_str("          ");
        fmt(out, v);
        out.push('\n');
    }
    out.push_str("        </DataArray>\n");
}

fn float(out: &mut String, v: &f64) {
    let _ = write!(out, "{v:e}");
}

fn vec3(out: &mut String, v: &Vec3) {
    let _ = write!(out, "{:e} {:e} {:e}", v.x, v.y, v.z);
}

/// Writes state `s` as a `.vtu` at `path`, with `coordination` (one count per particle) when
/// given.
pub fn write_vtu(path: impl AsRef<Path>, s: &Snapshot, coordination: Option<&[usize]>) -> IoResult<()> {
    let path = path.as_ref();
    let n = s.len();
    let forces = s.contact_forces.as_deref();
    for (name, len) in [
        ("radii", Some(s.radii.len())),
        ("velocities", Some(s.velocities.len())),
        ("angular_velocities", Some(s.angular_velocities.len())),
        ("materials", Some(s.materials.len())),
        ("coordination", coordination.map(<[usize]>::len)),
        ("contact_forces", forces.map(<[Vec3]>::len)),
    ] {
        if let Some(len) = len.filter(|&l| l != n) {
            return Err(IoError::invalid(path, format!("{n} positions but {len} {name}")));
        }
    }
    let mut x = String::with_capacity(n * 220 + 1024);
    x.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n",
    );
    x.push_str("  <UnstructuredGrid>\n    <FieldData>\n");
    data_array(&mut x, "Float64", "TimeValue", 1, &[s.time], float);
    let _ = writeln!(x, "    </FieldData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    x.push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    data_array(&mut x, "Float64", "radius", 1, &s.radii, float);
    data_array(&mut x, "Float64", "velocity", 3, &s.velocities, vec3);
    data_array(&mut x, "Float64", "angular_velocity", 3, &s.angular_velocities, vec3);
    data_array(&mut x, "UInt16", "material", 1, &s.materials, |o, m| {
        let _ = write!(o, "{m}");
    });
    if let Some(cn) = coordination {
        data_array(&mut x, "Int32", "coordination", 1, cn, |o, c| {
            let _ = write!(o, "{c}");
        });
    }
    if let Some(f) = forces {
        data_array(&mut x, "Float64", "contact_force", 3, f, vec3);
    }
    x.push_str("      </PointData>\n      <Points>\n");
    data_array(&mut x, "Float64", "positions", 3, &s.positions, vec3);
    x.push_str("      </Points>\n      <Cells>\n");
    let ids: Vec<usize> = (0..n).collect();
    let whole = |o: &mut String, i: &usize| {
        let _ = write!(o, "{i}");
    };
    data_array(&mut x, "Int64", "connectivity", 1, &ids, whole);
    data_array(&mut x, "Int64", "offsets", 1, &ids, |o, i| whole(o, &(i + 1)));
    data_array(&mut x, "UInt8", "types", 1, &vec![VTK_VERTEX; n], |o, t| {
        let _ = write!(o, "{t}");
    });
    x.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    let mut f = AtomicFile::create(path)?;
    f.put(x.as_bytes())?;
    f.commit().map(|_| ())
}

/// Writes a `.pvd` collection at `path`: one dataset per `(time, file)`, `file` relative to the
/// `.pvd`'s folder (as ParaView resolves it).
pub fn write_pvd(path: impl AsRef<Path>, frames: &[(f64, String)]) -> IoResult<()> {
    let path = path.as_ref();
    if frames.is_empty() {
        return Err(IoError::invalid(path, "a collection needs at least one dataset"));
    }
    let mut x =
        String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
    for (t, file) in frames {
        let _ = writeln!(x, "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>", xml_escape(file));
    }
    x.push_str("  </Collection>\n</VTKFile>\n");
    let mut f = AtomicFile::create(path)?;
    f.put(x.as_bytes())?;
    f.commit().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Aabb;

    fn state(n: usize) -> Snapshot {
        Snapshot {
            step: 5,
            time: 2.5e-3,
            stage: "settle".into(),
            positions: (0..n).map(|i| Vec3::new(1e-5 * i as f64, 1.0 / 3.0, -0.0)).collect(),
            radii: (0..n).map(|i| 1.25e-5 + 1e-9 * i as f64).collect(),
            velocities: (0..n).map(|i| Vec3::new(-(i as f64), 0.1, 1e-300)).collect(),
            angular_velocities: vec![Vec3::new(1.0, 2.0, 3.0); n],
            materials: vec![0; n],
            contact_forces: Some(vec![Vec3::new(0.0, 0.0, 1e-9); n]),
            bounds: Aabb::from_size(1e-4, 1e-4, 1e-4),
            shape: None,
        }
    }

    fn tmp_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("dem-io-vtu-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The ASCII values of the DataArray named `name`.
    fn values(x: &str, name: &str) -> Vec<String> {
        let start = x.find(&format!("Name=\"{name}\"")).unwrap();
        let body = &x[start..];
        let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        body.split_whitespace().map(str::to_string).collect()
    }

    #[test]
    fn a_state_is_written_with_every_array() {
        let d = tmp_dir("state");
        let p = d.join("s.vtu");
        write_vtu(&p, &state(3), Some(&[0, 4, 12])).unwrap();
        let x = std::fs::read_to_string(&p).unwrap();
        assert!(x.contains("<Piece NumberOfPoints=\"3\" NumberOfCells=\"3\">"));
        assert_eq!(values(&x, "TimeValue"), ["2.5e-3"]);
        let radii: Vec<f64> = values(&x, "radius").iter().map(|v| v.parse().unwrap()).collect();
        assert_eq!(radii, state(3).radii, "radii read back exactly");
        assert_eq!(values(&x, "velocity")[3..6], ["-1e0", "1e-1", "1e-300"]);
        assert_eq!(values(&x, "coordination"), ["0", "4", "12"]);
        assert_eq!(values(&x, "offsets"), ["1", "2", "3"]);
        assert_eq!(values(&x, "types"), ["1", "1", "1"]);
        assert_eq!(values(&x, "contact_force").len(), 9);
        assert!(
            x.contains("Name=\"velocity\" NumberOfComponents=\"3\" format") && x.contains("Name=\"radius\" format")
        );
        let y = &values(&x, "positions")[4];
        assert_eq!(y.parse::<f64>().unwrap(), 1.0 / 3.0, "{y} reads back exactly");
    }

    #[test]
    fn inconsistent_states_and_empty_collections_are_refused() {
        let d = tmp_dir("refuse");
        let e = write_vtu(d.join("a.vtu"), &state(3), Some(&[1, 2])).unwrap_err().to_string();
        assert!(e.contains("3 positions but 2 coordination"), "{e}");
        assert!(!d.join("a.vtu").exists() && !d.join("a.vtu.partial").exists());
        let e = write_pvd(d.join("a.pvd"), &[]).unwrap_err().to_string();
        assert!(e.contains("at least one dataset"), "{e}");
        write_pvd(d.join("b.pvd"), &[(0.0, "b/frame_0000.vtu".into()), (1e-3, "b/a&b.vtu".into())]).unwrap();
        let x = std::fs::read_to_string(d.join("b.pvd")).unwrap();
        assert!(x.contains("timestep=\"1e-3\" group=\"\" part=\"0\" file=\"b/a&amp;b.vtu\""), "{x}");
    }
}
