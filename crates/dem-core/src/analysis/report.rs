//! The whole SPEC section 4 analysis in one call: [`analyze`] runs every measure on a packing
//! and gathers the results in a serde-serialisable [`AnalysisReport`].
//!
//! Options are validated before any work (each error names the option); the measures are the
//! module functions, so the report carries their guarantees (exact porosity up to the stated
//! lens bounds, exact cell pieces, cell list CN, wall-corrected g(r)).

use super::coordination::{CoordinationOptions, coordination};
use super::porosity::porosity;
use super::rdf::{NO_REFERENCES, PEAK_WINDOWS, RdfOptions, RdfPeak, RdfResult, rdf};
use super::size_profile::{SizeProfile, size_profile};
use super::spatial_coordination::spatial_coordination;
use super::spatial_porosity::spatial_porosity;
use super::{AnalysisError, Packing};
use serde::{Deserialize, Serialize};

/// Options of [`analyze`]; `Default` gives the SPEC values, the one place the CLI's flags,
/// the Python module's keywords and a run's stored analysis take their defaults from (the
/// CN and RDF ones from [`CoordinationOptions`] and [`RdfOptions`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisOptions {
    /// CN cutoff factor (contact when distance `<= cn_cutoff (r_i + r_j)`); default 1.01.
    pub cn_cutoff: f64,
    /// Cuboid grid `[nx, ny, nz]` of the spatial measures; default `[10, 10, 14]`.
    pub grid: [usize; 3],
    /// RDF range in mean diameters; default 3.0.
    pub rdf_max: f64,
    /// RDF bins; default 300.
    pub rdf_bins: usize,
    /// RDF local maxima below this are not peaks; default 1.2.
    pub rdf_peak_threshold: f64,
    /// CN statistics only over particles farther than this from every wall; default 0 (all).
    pub wall_exclusion: f64,
    /// Thickness of the mid-height band of the CN map; `None`: one cell height `H / nz`.
    pub mid_band: Option<f64>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        let (cn, rdf) = (CoordinationOptions::default(), RdfOptions::default());
        Self {
            cn_cutoff: cn.cutoff_factor,
            grid: [10, 10, 14],
            rdf_max: rdf.r_max,
            rdf_bins: rdf.bins,
            rdf_peak_threshold: rdf.peak_threshold,
            wall_exclusion: cn.wall_exclusion,
            mid_band: None,
        }
    }
}

/// Everything [`analyze`] measures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisReport {
    /// Number of particles.
    pub n_particles: usize,
    /// Global porosity.
    pub porosity: f64,
    /// Bound on the global porosity error from lenses cut by walls.
    pub porosity_lens_error_bound: f64,
    /// Number of overlapping pairs.
    pub n_overlaps: usize,
    /// Cell porosities, nested `[nx][ny][nz]`.
    /// (NaN, `null` in JSON, for a cell wholly outside a cylinder or mesh.)
    #[serde(deserialize_with = "null_as_nan::cells")]
    pub porosity_cells: Vec<Vec<Vec<f64>>>,
    /// Mean of the cell porosities.
    pub porosity_cells_mean: f64,
    /// Mid-height x-y slice of the cell porosities, `[nx][ny]`.
    #[serde(deserialize_with = "null_as_nan::slice")]
    pub porosity_cells_mid: Vec<Vec<f64>>,
    /// Largest per-cell porosity error bound from lenses straddling cell faces.
    pub porosity_cells_lens_error_bound: f64,
    /// Mean coordination number (over particles passing the wall exclusion).
    pub cn_mean: f64,
    /// Its population standard deviation.
    pub cn_std: f64,
    /// `cn_histogram[c]`: particles with `c` contacts.
    pub cn_histogram: Vec<usize>,
    /// Particles in the CN statistics.
    pub cn_n_included: usize,
    /// Particle-wall contacts (all particles).
    pub cn_wall_contacts: usize,
    /// Mean CN per x-y cell in the mid-height band, `[nx][ny]`.
    pub cn_map_mid: Vec<Vec<Option<f64>>>,
    /// Mean CN per x-y column, `[nx][ny]`.
    pub cn_map_column: Vec<Vec<Option<f64>>>,
    /// RDF bin centres in mean diameters.
    pub rdf_r: Vec<f64>,
    /// g(r).
    pub rdf_g: Vec<f64>,
    /// Local maxima of g above the threshold.
    pub rdf_peaks: Vec<RdfPeak>,
    /// Highest g in [0.9, 1.1], [1.6, 1.8], [1.9, 2.1] d.
    pub rdf_window_peaks: Vec<Option<RdfPeak>>,
    /// Mean diameter (the RDF unit) of the particles inside the container.
    pub mean_diameter: f64,
    /// Size segregation with height over the grid's `nz` layers (volume-weighted mean
    /// diameters, the segregation index); empty in reports written before it was measured.
    #[serde(default)]
    pub size_profile: SizeProfile,
    /// What this packing cannot give, each as `quantity: why` (the RDF of fewer than two
    /// particles); its fields are then empty (`rdf_r`, `rdf_g`, `rdf_peaks`) or `None`.
    #[serde(default)]
    pub absent: Vec<String>,
}

/// JSON writes NaN as `null`; these read it back as NaN (a cell outside the domain).
mod null_as_nan {
    use serde::{Deserialize, Deserializer};

    pub fn slice<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        let v: Vec<Vec<Option<f64>>> = Deserialize::deserialize(d)?;
        Ok(v.into_iter().map(|r| r.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()).collect())
    }

    pub fn cells<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<Vec<f64>>>, D::Error> {
        let v: Vec<Vec<Vec<Option<f64>>>> = Deserialize::deserialize(d)?;
        Ok(v.into_iter()
            .map(|p| p.into_iter().map(|r| r.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()).collect())
            .collect())
    }
}

/// Run every analysis of SPEC section 4 on `packing`.
pub fn analyze(packing: &Packing, o: &AnalysisOptions) -> Result<AnalysisReport, AnalysisError> {
    let cn_opts = CoordinationOptions { cutoff_factor: o.cn_cutoff, wall_exclusion: o.wall_exclusion };
    let rdf_opts = RdfOptions { r_max: o.rdf_max, bins: o.rdf_bins, peak_threshold: o.rdf_peak_threshold };
    let band = o.mid_band.unwrap_or(packing.container().size().z / o.grid[2].max(1) as f64);
    let cells = spatial_porosity(packing, o.grid)?;
    let cn = coordination(packing, &cn_opts)?;
    let maps = spatial_coordination(packing, &cn, [o.grid[0], o.grid[1]], band)?;
    let inside: Vec<f64> =
        packing.positions().iter().zip(packing.radii()).filter(|(x, _)| packing.holds(x)).map(|(_, &r)| r).collect();
    let mut absent = Vec::new();
    let none = |inside: &[f64]| RdfResult {
        r: vec![],
        g: vec![],
        mean_diameter: 2.0 * inside.iter().sum::<f64>() / inside.len().max(1) as f64,
        peaks: vec![],
        window_peaks: vec![None; PEAK_WINDOWS.len()],
    };
    let g = if inside.len() >= 2 {
        match rdf(packing, &rdf_opts) {
            Err(AnalysisError::Invalid { arg: NO_REFERENCES, reason }) => {
                // A cylinder or mesh narrower than two RDF ranges: no shell lies inside.
                absent.push(format!("rdf: {reason}"));
                none(&inside)
            }
            g => g?,
        }
    } else {
        // A pair distribution needs a pair: one particle has none (a scene, not an error).
        absent.push(format!("rdf: needs two particles inside the container, has {}", inside.len()));
        none(&inside)
    };
    let global = porosity(packing);
    Ok(AnalysisReport {
        n_particles: packing.len(),
        porosity: global.porosity,
        porosity_lens_error_bound: global.lens_error_bound,
        n_overlaps: global.n_overlaps,
        porosity_cells: cells.porosity,
        porosity_cells_mean: cells.mean,
        porosity_cells_mid: cells.mid_slice,
        porosity_cells_lens_error_bound: cells.lens_error_bound,
        cn_mean: cn.mean,
        cn_std: cn.std,
        cn_histogram: cn.histogram,
        cn_n_included: cn.n_included,
        cn_wall_contacts: cn.wall_contacts,
        cn_map_mid: maps.mid,
        cn_map_column: maps.column,
        rdf_r: g.r,
        rdf_g: g.g,
        rdf_peaks: g.peaks,
        rdf_window_peaks: g.window_peaks,
        mean_diameter: g.mean_diameter,
        size_profile: size_profile(packing, o.grid[2]),
        absent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::test_lattices::{Lattice, lattice_packing};
    use crate::math::{Aabb, Vec3};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn fcc_report() {
        let (pos, rad, c) = lattice_packing(Lattice::FaceCentredCubic, 1.0, [10, 10, 14], [0.37, 0.21, 0.13]);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let o = AnalysisOptions { wall_exclusion: Lattice::FaceCentredCubic.constant(1.0), ..Default::default() };
        let r = analyze(&p, &o).unwrap();
        assert_eq!(r.n_particles, pos.len());
        assert_eq!(r.cn_mean, 12.0);
        let want = 1.0 - Lattice::FaceCentredCubic.packing_fraction();
        assert!((r.porosity_cells[5][5][7] - want).abs() < 1e-10);
        assert!((r.porosity_cells_mid[4][4] - want).abs() < 1e-10);
        assert!(r.porosity > want, "walls loosen the packing");
        assert_eq!(r.porosity_cells.len(), 10);
        assert_eq!(r.porosity_cells[0].len(), 10);
        assert_eq!(r.porosity_cells[0][0].len(), 14);
        assert!((r.rdf_peaks[0].r - 1.0).abs() <= 0.015);
        assert_eq!(r.cn_map_mid[5][5], Some(12.0));
        assert!(r.cn_map_column[0][0].unwrap() < 12.0);
    }

    #[test]
    fn one_particle_has_a_report_with_the_rdf_absent() {
        let c = Aabb::new(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0));
        let one = [Vec3::new(0.5, 0.5, 0.1)];
        let p = Packing::new(&one, &[0.1], c).unwrap();
        let r = analyze(&p, &AnalysisOptions::default()).unwrap();
        let solid = 4.0 / 3.0 * std::f64::consts::PI * 1e-3;
        assert!((r.porosity - (1.0 - solid)).abs() < 1e-12, "{}", r.porosity);
        assert_eq!((r.cn_mean, r.cn_n_included, r.cn_wall_contacts), (0.0, 1, 1));
        assert!(r.rdf_r.is_empty() && r.rdf_g.is_empty() && r.rdf_peaks.is_empty());
        assert_eq!(r.rdf_window_peaks, vec![None; 3]);
        assert_eq!(r.mean_diameter, 0.2);
        assert_eq!(r.absent.len(), 1);
        assert!(r.absent[0].starts_with("rdf: needs two particles"), "{:?}", r.absent);
        // Two particles have an RDF, and nothing is absent.
        let two = [Vec3::new(0.5, 0.5, 0.1), Vec3::new(0.5, 0.5, 0.5)];
        let p = Packing::new(&two, &[0.1, 0.1], c).unwrap();
        let r = analyze(&p, &AnalysisOptions::default()).unwrap();
        assert!(r.absent.is_empty() && r.rdf_g.len() == 300);
    }

    #[test]
    fn bad_options_are_errors() {
        let pos = [Vec3::new(0.5, 0.5, 0.5), Vec3::new(0.2, 0.2, 0.2)];
        let rad = [0.1, 0.1];
        let p = Packing::new(&pos, &rad, Aabb::from_size(1.0, 1.0, 1.0)).unwrap();
        let bad = |o: AnalysisOptions| analyze(&p, &o).unwrap_err();
        assert!(matches!(
            bad(AnalysisOptions { grid: [10, 10, 0], ..Default::default() }),
            AnalysisError::TooFew { .. }
        ));
        assert!(matches!(
            bad(AnalysisOptions { cn_cutoff: -1.0, ..Default::default() }),
            AnalysisError::NonPositive { arg: "cn_cutoff", .. }
        ));
        assert!(matches!(
            bad(AnalysisOptions { rdf_max: f64::NAN, ..Default::default() }),
            AnalysisError::NotFinite { arg: "rdf_max", .. }
        ));
        assert!(matches!(
            bad(AnalysisOptions { mid_band: Some(0.0), ..Default::default() }),
            AnalysisError::NonPositive { arg: "mid_band", .. }
        ));
        assert!(analyze(&p, &AnalysisOptions::default()).is_ok());
    }

    /// Jittered FCC of `~n` spheres of diameter about 1, few small overlaps.
    fn jittered_fcc(n_target: usize, seed: u64) -> (Vec<Vec3>, Vec<f64>, Aabb) {
        let m = ((n_target as f64 / 4.0).cbrt()).ceil() as usize;
        let (mut pos, _, c) = lattice_packing(Lattice::FaceCentredCubic, 1.0, [m, m, m], [0.25, 0.25, 0.25]);
        let mut rng = StdRng::seed_from_u64(seed);
        for x in &mut pos {
            *x +=
                Vec3::new(rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03));
        }
        let rad = (0..pos.len()).map(|_| rng.random_range(0.46..0.5)).collect();
        (pos, rad, c)
    }

    #[test]
    fn jittered_report_is_consistent() {
        let (pos, rad, c) = jittered_fcc(4000, 3);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let r = analyze(&p, &AnalysisOptions { grid: [4, 4, 5], ..Default::default() }).unwrap();
        assert!(r.n_overlaps > 0);
        assert!(
            (r.porosity_cells_mean - r.porosity).abs()
                < 1e-12 + r.porosity_lens_error_bound + r.porosity_cells_lens_error_bound
        );
        assert!(r.cn_mean > 0.0 && r.cn_mean < 12.0);
        let json_ok =
            r.rdf_g.iter().all(|g| g.is_finite()) && r.porosity_cells.iter().flatten().flatten().all(|v| v.is_finite());
        assert!(json_ok);
    }

    #[test]
    #[ignore = "timing: run with --release -- --ignored --nocapture"]
    fn analysis_100k_cost() {
        let (pos, rad, c) = jittered_fcc(100_000, 1);
        let p = Packing::new(&pos, &rad, c).unwrap();
        let o = AnalysisOptions::default();
        let t = std::time::Instant::now();
        let r = analyze(&p, &o).unwrap();
        let total = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let cn = coordination(&p, &CoordinationOptions::default()).unwrap();
        let t_cn = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let _ = spatial_porosity(&p, o.grid).unwrap();
        let t_sp = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let _ = rdf(&p, &RdfOptions::default()).unwrap();
        let t_rdf = t.elapsed().as_secs_f64();
        println!(
            "analysis_100k_cost: {} particles, {} threads: analyze {total:.3} s (coordination {t_cn:.3} s, spatial porosity {t_sp:.3} s, rdf {t_rdf:.3} s); porosity {:.4}, cn {:.3}, overlaps {}",
            pos.len(),
            rayon::current_num_threads(),
            r.porosity,
            cn.mean,
            r.n_overlaps
        );
    }
}
