//! Criterion benchmark of the degradation report: a whole mission's vectors (issue
//! target: 100,000 vectors over 5,000 sols in at most 300 ms; figures in
//! benches/README.md).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use epec::report::degradation::{Sample, Settings, degradation};
use rand::{Rng, SeedableRng};

/// 100,000 vectors: 20 a sol over sols 0..5000, spread over a 40 cm × 40 cm × 20 cm
/// workspace (256 cells of 5 cm), a 7 mm field drifting by 1 mm per 1,000 sols with 0.5 mm
/// of noise per component.
fn mission() -> Vec<Sample> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let mut out = Vec::with_capacity(100_000);
    for sol in 0..5000i64 {
        for _ in 0..20 {
            let level = 0.007 + 0.001 * sol as f64 / 1000.0;
            let noise =
                |r: &mut rand_chacha::ChaCha8Rng| (r.random::<f64>() - 0.5) * 0.001 * 3f64.sqrt();
            out.push(Sample {
                id: out.len() as i64 + 1,
                sol,
                location_m: [
                    0.8 + rng.random::<f64>() * 0.4,
                    -0.2 + rng.random::<f64>() * 0.4,
                    0.2 + rng.random::<f64>() * 0.2,
                ],
                correction_m: [
                    level * 0.6 + noise(&mut rng),
                    -level * 0.64 + noise(&mut rng),
                    level * 0.48 + noise(&mut rng),
                ],
            });
        }
    }
    out
}

fn report(c: &mut Criterion) {
    let samples = mission();
    let settings = Settings::default();
    let mut group = c.benchmark_group("report");
    group.sample_size(10);
    group.bench_function("degradation/100k_vectors_5000_sols", |b| {
        b.iter(|| degradation(black_box(&samples), &settings).expect("report"))
    });
    group.bench_function("degradation_json/100k_vectors_5000_sols", |b| {
        b.iter(|| {
            let r = degradation(black_box(&samples), &settings).expect("report");
            serde_json::to_vec(&r).expect("json").len()
        })
    });
    group.finish();
}

criterion_group!(benches, report);
criterion_main!(benches);
