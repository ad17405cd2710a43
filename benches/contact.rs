//! Nanoseconds per contact evaluation of each law (normal + damping + tangential with
//! history), on a fixed set of contacts with realistic overlaps and velocities.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem_core::Vec3;
use dem_core::contact::{ContactGeometry, ContactLaw, HertzLaw, JkrLaw, LinearLaw, Spin};
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use std::hint::black_box;

const N: usize = 10_000;

fn contacts() -> Vec<ContactGeometry> {
    let mut rng = StdRng::seed_from_u64(1);
    (0..N)
        .map(|_| {
            let n = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize();
            ContactGeometry::new(
                rng.random_range(1e-10..2e-8),
                n,
                6.25e-6,
                1.02e-11,
                Vec3::new(rng.random_range(-1e-2..1e-2), rng.random_range(-1e-2..1e-2), rng.random_range(-1e-2..1e-2)),
            )
        })
        .collect()
}

fn bench_law<L: ContactLaw>(c: &mut Criterion, name: &str) {
    let table = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |e| {
        L::damping_factors(e, DampingMapping::Paper)
    })
    .unwrap();
    let p = *table.pair(0, 0);
    let geo = contacts();
    let mut hist = [L::History::default(); N];
    let mut g = c.benchmark_group("contact");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function(name, |b| {
        b.iter(|| {
            let mut acc = Vec3::zeros();
            for (geo, h) in geo.iter().zip(hist.iter_mut()) {
                if let Some(f) = L::evaluate(&p, geo, &Spin::default(), h, 1e-8) {
                    acc += f.force;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

fn laws(c: &mut Criterion) {
    bench_law::<LinearLaw>(c, "linear");
    bench_law::<HertzLaw>(c, "hertz_mindlin");
    bench_law::<JkrLaw>(c, "jkr");
}

criterion_group!(benches, laws);
criterion_main!(benches);
