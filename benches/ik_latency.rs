//! IK latency distribution: times 100,000 individual solves of random reachable targets
//! and prints the median, p99 and max (criterion reports batch means, not percentiles).
//!
//! Run: `cargo bench --bench ik_latency`.

use std::time::Instant;

use epec::geometry::kinematics::{IkSettings, IkTarget};
use epec::models::builtin::builtin_rover;

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing special. Keep
    // a quick mode for the latter so the test suite does not spend seconds here.
    let quick = !std::env::args().any(|a| a == "--bench");
    let n = if quick { 1_000 } else { 100_000 };
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let settings = IkSettings::default();
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * std::f64::consts::PI
    };
    let mut times_ns = Vec::with_capacity(n);
    let mut solved = 0usize;
    for _ in 0..n {
        let q = [next(), next(), next(), next(), next()];
        let p = arm.forward("mi", &q).expect("fk");
        let target = IkTarget {
            position_m: p.position_m,
            azimuth_rad: p.azimuth_rad,
            elevation_rad: p.elevation_rad,
        };
        let start = Instant::now();
        let result = arm.inverse("mi", &target, None, &settings);
        times_ns.push(start.elapsed().as_nanos() as f64);
        solved += usize::from(result.is_ok());
    }
    times_ns.sort_by(f64::total_cmp);
    let pct = |p: f64| times_ns[((times_ns.len() as f64 - 1.0) * p).round() as usize] / 1000.0;
    println!(
        "ik_latency: {n} solves, {solved} solved; median {:.2} us, p90 {:.2} us, p99 {:.2} us, max {:.2} us",
        pct(0.5),
        pct(0.9),
        pct(0.99),
        pct(1.0)
    );
}
