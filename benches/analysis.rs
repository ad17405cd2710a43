//! Cost of the full analysis (coordination, exact porosity, 10x10x14 cells, spatial CN,
//! RDF) of a 108 000-particle packing: a jittered FCC lattice with overlaps, in a box.

use criterion::{Criterion, criterion_group, criterion_main};
use dem_core::analysis::{AnalysisOptions, Packing, analyze};
use dem_core::{Aabb, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

fn packing() -> (Vec<Vec3>, Vec<f64>, Aabb) {
    let mut rng = StdRng::seed_from_u64(5);
    let (r, cells) = (0.5, 30usize);
    let a = 2.0 * r * std::f64::consts::SQRT_2 * 1.002;
    let basis = [Vec3::zeros(), Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, 0.5, 0.5)];
    let mut pos = Vec::new();
    for i in 0..cells {
        for j in 0..cells {
            for k in 0..cells {
                for b in &basis {
                    let jit = Vec3::new(
                        rng.random_range(-0.02..0.02),
                        rng.random_range(-0.02..0.02),
                        rng.random_range(-0.02..0.02),
                    );
                    pos.push((Vec3::new(i as f64, j as f64, k as f64) + b) * a + Vec3::repeat(0.6) + jit);
                }
            }
        }
    }
    let n = pos.len();
    let side = cells as f64 * a + 1.2;
    (pos, vec![r; n], Aabb::from_size(side, side, side))
}

fn bench(c: &mut Criterion) {
    let (pos, rad, b) = packing();
    let p = Packing::new(&pos, &rad, b).unwrap();
    let mut g = c.benchmark_group("analysis");
    g.sample_size(10);
    g.bench_function(format!("analyze_{}", pos.len()), |bch| {
        bch.iter(|| analyze(&p, &AnalysisOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
