//! The degradation report on synthetic drift of known size and start: the trend, the
//! change sol and the alerts must find what was put in, and pure noise must raise nothing.

use epec::report::degradation::{Report, Sample, Settings, degradation};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Two workspace points in different 5 cm cells, metres.
const CELL_A: [f64; 3] = [1.02, -0.03, 0.31];
const CELL_B: [f64; 3] = [0.81, 0.22, 0.11];

/// Vectors along a fixed direction whose magnitude is `level(sol)` mm, `per_sol` of them
/// on every `every`-th sol of `sols`, each component with 0.5 mm σ of noise (the
/// stereo noise the EPEC paper's simulation uses is of that order).
fn field(
    seed: u64,
    at: [f64; 3],
    sols: std::ops::Range<i64>,
    every: usize,
    per_sol: usize,
    level: impl Fn(i64) -> f64,
    first_id: i64,
) -> Vec<Sample> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.5).expect("normal");
    let dir = [0.6, -0.64, 0.48]; // unit length
    let mut out = Vec::new();
    for sol in sols.step_by(every) {
        for _ in 0..per_sol {
            let m = level(sol);
            let c = dir.map(|d| (d * m + noise.sample(&mut rng)) / 1000.0);
            out.push(Sample {
                id: first_id + out.len() as i64,
                sol,
                location_m: at,
                correction_m: c,
            });
        }
    }
    out
}

fn report(samples: &[Sample]) -> Report {
    degradation(samples, &Settings::default()).expect("report")
}

fn kinds(r: &epec::report::degradation::Group) -> Vec<&str> {
    r.alerts.iter().map(|a| a.kind.as_str()).collect()
}

#[test]
fn a_drift_from_a_known_sol_gives_its_rate_and_its_start() {
    // Level 6 mm until sol 400, then growing 3 mm per 100 sols to sol 1000.
    let (start, rate) = (400, 3.0);
    let v = field(
        1,
        CELL_A,
        0..1000,
        1,
        3,
        |s| 6.0 + rate * (s - start).max(0) as f64 / 100.0,
        1,
    );
    let r = report(&v);
    let c = &r.overall.change;
    assert_eq!(c.kind.as_deref(), Some("slope"), "{c:?}");
    let sol = c.sol.expect("a change");
    assert!(
        (sol - start).abs() <= 5,
        "change at sol {sol}, drift began at {start}"
    );
    let after = c.slope_after_mm_per_100_sols.expect("slope");
    assert!((after - rate).abs() <= 0.1 * rate, "slope after {after}");
    // The bend rises 3 mm per 100 sols over the last 600 sols: 18 mm.
    let shift = c.shift_mm.expect("shift");
    assert!((shift - 18.0).abs() <= 1.8, "{shift}");
    assert!(
        kinds(&r.overall).contains(&"trend"),
        "{:?}",
        r.overall.alerts
    );
    assert!(kinds(&r.overall).contains(&"change"));
    // The recent level is 6 + 18 mm, above the 20 mm default.
    assert!(kinds(&r.overall).contains(&"level"));
    let alert = r
        .overall
        .alerts
        .iter()
        .find(|a| a.kind == "change")
        .expect("alert");
    assert_eq!(alert.sol, sol);
    assert_eq!(alert.cell, None);
}

#[test]
fn a_drift_over_the_whole_mission_gives_its_rate_with_intervals_that_hold_it_95_times_in_100() {
    // 200 missions, each of 1000 vectors (500 sols, every 4th of 2000, two a sol) drifting
    // 1.5 mm per 100 sols, under its own seed. One mission would say little: its 95 %
    // interval misses the true rate in 1 of 20 seeds. Counted instead:
    // * intervals missing 1.5: 10 expected, sd √(200·0.05·0.95) ≈ 3.1, held to [1, 19]
    //   (±3 sd). Two-sided: an interval too wide (one that never misses) fails too.
    // * a straight drift is not a change: the change test's false-alarm rate is at most
    //   `change_alpha` (1 %) a report, 2 expected of 200; P(Binomial(200, 0.01) ≥ 9) ≈ 2e-4,
    //   so at most 8.
    // * the slope itself is within 10 % of the rate in every mission: the per-sol medians
    //   of two vectors scatter by about 0.4 mm, so over 500 sols spread across 2000 the
    //   slope's sd is about 0.4/(√500·577)·100 ≈ 0.003 mm per 100 sols, fifty times under
    //   the 0.15 allowed.
    // * 1.5 is under the 2 mm per 100 sols threshold, so no mission raises a trend alert:
    //   that needs a slope 150 sd away.
    const SEEDS: u64 = 200;
    let rate = 1.5;
    let (mut misses, mut changes) = (0, 0);
    for seed in 0..SEEDS {
        let v = field(
            5000 + seed,
            CELL_A,
            0..2000,
            4,
            2,
            |s| 5.0 + rate * s as f64 / 100.0,
            1,
        );
        let r = report(&v);
        let t = &r.overall.trend;
        assert_eq!((t.sols, t.vectors), (500, 1000));
        let slope = t.slope_mm_per_100_sols.expect("slope");
        assert!((slope - rate).abs() <= 0.1 * rate, "seed {seed}: {slope}");
        let [lo, hi] = t.ci_mm_per_100_sols.expect("ci");
        assert!(lo > 0.0, "seed {seed}: [{lo}, {hi}]");
        misses += usize::from(!(lo <= rate && rate <= hi));
        changes += usize::from(r.overall.change.sol.is_some());
        assert!(
            !kinds(&r.overall).contains(&"trend"),
            "seed {seed}: {:?}",
            r.overall.alerts
        );
    }
    eprintln!("{SEEDS} drifting missions: intervals missing the rate {misses}, changes {changes}");
    assert!(
        (1..=19).contains(&misses),
        "{misses} of {SEEDS} intervals miss"
    );
    assert!(
        changes <= 8,
        "{changes} of {SEEDS} straight drifts called a change"
    );
}

#[test]
fn a_step_of_two_millimetres_is_found_at_its_sol() {
    let at = 600;
    let v = field(
        3,
        CELL_A,
        0..1000,
        2,
        2,
        |s| if s >= at { 9.0 } else { 7.0 },
        1,
    );
    let r = report(&v);
    let c = &r.overall.change;
    assert_eq!(c.kind.as_deref(), Some("step"), "{c:?}");
    let sol = c.sol.expect("a change");
    assert!((sol - at).abs() <= 5, "step found at {sol}, made at {at}");
    let shift = c.shift_mm.expect("shift");
    assert!((shift - 2.0).abs() <= 0.2, "{shift}");
    assert!(
        kinds(&r.overall).contains(&"change"),
        "{:?}",
        r.overall.alerts
    );
}

#[test]
fn pure_noise_raises_alerts_and_misses_zero_at_the_stated_rates_over_many_seeds() {
    // 300 reports, each of 1000 vectors (200 sols of 5, a constant 6 mm field with 0.5 mm
    // of noise per component) under its own seed. One seed would say little: a report
    // carries four 95 % intervals (the magnitude and three components), so all four hold
    // zero in only about 0.95⁴ ≈ 81 % of seeds. Counted instead:
    // * intervals missing zero: 95 % intervals miss 5 %. The magnitude's 300 intervals:
    //   15 expected, sd √(300·0.05·0.95) ≈ 3.8, held to [4, 26] (±3 sd). The components'
    //   900: 45 expected, sd 6.5, held to [25, 65]. Two-sided: an interval too wide (one
    //   that never misses) fails as well as one too narrow.
    // * reports with any alert: at most the stated rates, 5 % for trends and 1 % for
    //   changes (docs/reports.md), so 6 %: 18 of 300, sd 4.1; at most 30 (+3 sd).
    // * the recent level is the field's 6 mm within 0.3 mm in every report (the noise
    //   adds about tr Σ/(2|c|) = 0.06 mm to a magnitude; the level's own sd over its
    //   recent sols is a few hundredths of a millimetre).
    const SEEDS: u64 = 300;
    let (mut magnitude_misses, mut component_misses, mut alerted) = (0, 0, 0);
    let mut component_intervals = 0;
    for seed in 0..SEEDS {
        let v = field(1000 + seed, CELL_A, 0..400, 2, 5, |_| 6.0, 1);
        assert_eq!(v.len(), 1000);
        let r = report(&v);
        alerted += usize::from(!r.overall.alerts.is_empty());
        let [lo, hi] = r.overall.trend.ci_mm_per_100_sols.expect("ci");
        magnitude_misses += usize::from(!(lo <= 0.0 && 0.0 <= hi));
        for t in &r.overall.component_trends {
            let [lo, hi] = t.ci_mm_per_100_sols.expect("ci");
            component_misses += usize::from(!(lo <= 0.0 && 0.0 <= hi));
            component_intervals += 1;
        }
        let level = r.overall.recent_level_mm.expect("level");
        assert!((level - 6.0).abs() < 0.3, "seed {seed}: level {level}");
    }
    eprintln!(
        "{SEEDS} reports of pure noise: magnitude intervals missing 0: {magnitude_misses}; component intervals: {component_misses} of {component_intervals}; reports with an alert: {alerted}"
    );
    assert_eq!(component_intervals, 900);
    assert!((4..=26).contains(&magnitude_misses), "{magnitude_misses}");
    assert!((25..=65).contains(&component_misses), "{component_misses}");
    assert!(alerted <= 30, "{alerted}");
}

#[test]
fn a_drift_in_one_cell_shows_there_and_not_in_the_other() {
    // Cell A drifts 4 mm per 100 sols, cell B is steady, 400 vectors each. The drift in A
    // is found in every report (its slope, 4 mm per 100 sols, is hundreds of sd from 0).
    // What B shows is a matter of chance, so it is counted over 200 seeds:
    // * B alerted: at most the stated rates, 5 % for trends and 1 % for changes (the
    //   step-up keeps each true null's chance of discovery at or under its rate), so 6 %:
    //   12 of 200, sd 3.4; at most 22 (+3 sd).
    // * B's 95 % interval missing 0: 10 expected, sd 3.1, held to [1, 19] (±3 sd).
    const SEEDS: u64 = 200;
    let key_a = epec::store::cell_key(&CELL_A);
    let key_b = epec::store::cell_key(&CELL_B);
    let (mut b_alerted, mut b_misses) = (0, 0);
    for seed in 0..SEEDS {
        let mut v = field(
            7000 + 2 * seed,
            CELL_A,
            0..800,
            2,
            2,
            |s| 6.0 + 4.0 * s as f64 / 100.0,
            1,
        );
        let n = v.len() as i64;
        v.extend(field(7001 + 2 * seed, CELL_B, 0..800, 2, 2, |_| 6.0, n + 1));
        let r = report(&v);
        assert_eq!(r.cells.len(), 2);
        let a = r.cells.iter().find(|c| c.key == key_a).expect("cell A");
        let b = r.cells.iter().find(|c| c.key == key_b).expect("cell B");
        let slope_a = a.group.trend.slope_mm_per_100_sols.expect("slope");
        assert!((slope_a - 4.0).abs() <= 0.4, "seed {seed}: {slope_a}");
        assert!(kinds(&a.group).contains(&"trend"), "seed {seed}");
        assert!(a.group.alerts.iter().all(|x| x.cell == Some(key_a)));
        assert!(b.group.alerts.iter().all(|x| x.cell == Some(key_b)));
        for (c, p) in a.centre_m.iter().zip(CELL_A) {
            assert!((c - p).abs() <= 0.025);
        }
        b_alerted += usize::from(!b.group.alerts.is_empty());
        let [lo, hi] = b.group.trend.ci_mm_per_100_sols.expect("ci");
        b_misses += usize::from(!(lo <= 0.0 && 0.0 <= hi));
    }
    eprintln!(
        "{SEEDS} reports: steady cell alerted {b_alerted}, its interval missing 0 {b_misses}"
    );
    assert!(b_alerted <= 22, "{b_alerted} of {SEEDS}");
    assert!((1..=19).contains(&b_misses), "{b_misses} of {SEEDS}");
}

#[test]
fn the_plot_marks_the_change_and_shows_every_panel() {
    let v = field(
        7,
        CELL_A,
        0..600,
        2,
        3,
        |s| 6.0 + 3.0 * (s - 250).max(0) as f64 / 100.0,
        1,
    );
    let s = Settings {
        include_series: true,
        ..Settings::default()
    };
    let r = degradation(&v, &s).expect("report");
    let sol = r.overall.change.sol.expect("change");
    let svg = epec::report::plots::degradation_svg("mer-b test", &r.overall).expect("svg");
    assert!(svg.starts_with("<svg"));
    for text in [
        "magnitude (mm)",
        "x component (mm)",
        "y component (mm)",
        "z component (mm)",
        "per-sol median",
        &format!("change from sol {sol}"),
    ] {
        assert!(svg.contains(text), "{text}");
    }
    // EPEC_PLOT_DIR keeps the figure for a look.
    if let Ok(dir) = std::env::var("EPEC_PLOT_DIR") {
        std::fs::write(std::path::Path::new(&dir).join("degradation.svg"), &svg).expect("write");
    }
}

#[test]
fn a_small_fields_drift_reads_low_in_its_magnitude_by_the_noise_bias_and_true_in_its_components() {
    // A field growing from 8 mm by 3 mm per 100 sols over 400 sols, 5 vectors a sol every
    // 2nd sol, each component with 2 mm of noise. The noise lengthens |c| by about
    // tr Σ_across/(2|c|) = 8/(2|c|) mm (two axes across the vector, 4 mm² each), 0.5 mm
    // at 8 mm and 0.2 mm at 20 mm, so the magnitude's slope reads low: the Theil–Sen slope
    // of 4/(8 + 3t) over t in [0, 4] hundred sols is −0.065 mm per 100 sols (worked out
    // apart, on a fine grid). The components carry no such bias, so the x component's
    // slope reads its true 0.6 × 3 = 1.8. One report's slopes scatter by about 1.1 mm
    // (the per-sol median of 5) / (√200 · 116 sols) · 100 ≈ 0.07 mm per 100 sols, so the
    // means over 100 seeds by about 0.007: each is held within 0.025 (3.5 of those) of
    // its prediction. docs/reports.md states the attenuation and why the magnitude is not
    // debiased with the vectors' stated covariances.
    const SEEDS: u64 = 100;
    let rate = 3.0;
    let noise = Normal::new(0.0, 2.0).expect("normal");
    let dir = [0.6, -0.64, 0.48];
    let (mut magnitude, mut x) = (0.0, 0.0);
    for seed in 0..SEEDS {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9000 + seed);
        let mut v = Vec::new();
        for sol in (0..400i64).step_by(2) {
            for _ in 0..5 {
                let m = 8.0 + rate * sol as f64 / 100.0;
                let c = dir.map(|d| (d * m + noise.sample(&mut rng)) / 1000.0);
                v.push(Sample {
                    id: v.len() as i64 + 1,
                    sol,
                    location_m: CELL_A,
                    correction_m: c,
                });
            }
        }
        let r = report(&v);
        magnitude += r.overall.trend.slope_mm_per_100_sols.expect("slope");
        x += r.overall.component_trends[0]
            .slope_mm_per_100_sols
            .expect("slope");
    }
    let (magnitude, x) = (magnitude / SEEDS as f64, x / SEEDS as f64);
    eprintln!(
        "mean slopes over {SEEDS} seeds: magnitude {magnitude:.4}, x {x:.4} (true {rate}, {})",
        0.6 * rate
    );
    assert!((magnitude - (rate - 0.065)).abs() <= 0.025, "{magnitude}");
    assert!((x - 0.6 * rate).abs() <= 0.025, "{x}");
}
