//! The full default simulation run (9 sets × 100 members, at-target and locality), the
//! issue's ≤ 3 s wall-time target on 2 cores, without and with image noise.

use criterion::{Criterion, criterion_group, criterion_main};
use epec::sim::{SimModels, TABLE1, run, target_grid};

fn full_run(c: &mut Criterion) {
    let models = SimModels::mer_b();
    let mut group = c.benchmark_group("simulation");
    group.sample_size(10);
    group.bench_function("full_default_run_including_grid", |b| {
        b.iter(|| {
            let grid = target_grid(&models);
            run(&models, &grid, &TABLE1, 100, 1, |_| {})
        })
    });
    // The same run with 0.3 px image noise: one more triangulation per look.
    let noisy = SimModels::mer_b()
        .with_pixel_sigma(0.3)
        .unwrap_or_else(|e| unreachable!("0.3 px is valid: {e}"));
    group.bench_function("full_run_with_0_3_px_noise_including_grid", |b| {
        b.iter(|| {
            let grid = target_grid(&noisy);
            run(&noisy, &grid, &TABLE1, 100, 1, |_| {})
        })
    });
    group.finish();
}

criterion_group!(benches, full_run);
criterion_main!(benches);
