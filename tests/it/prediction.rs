//! The locality model and its 95 % bound on data that break its assumptions the way a
//! workspace does: a smooth random correction field (whose differences grow with distance
//! and then saturate, not as `k1·d + k2·d²`), two looks of range-dominated stereo noise in
//! every final error, few verifications. The generator below knows nothing of the model's
//! form. Coverage is held to a two-sided band, so a bound that is too wide fails as well
//! as one that is too narrow.

use epec::epec::locality::fit_locality;
use epec::sim::grid::target_grid;
use epec::sim::{SimModels, error_set, run_set};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The correction field's rms per axis: the 5 mm of the EPEC paper's Table 3 vector.
const FIELD_RMS_M: f64 = 0.005;
/// Its correlation length: a quarter of the arm's reach. Joint-offset and link errors
/// change the tool's error over the arm's own lengths (its links are about half a metre),
/// camera errors over a fraction of the image; the difference over d then grows about
/// linearly in d and starts to saturate within the 10 cm reuse radius, which the model's
/// non-negative `k2` cannot follow.
const FIELD_LENGTH_M: f64 = 0.25;

/// A smooth random vector field: a sum of random Fourier features, stationary, with
/// `amplitude_m` rms per axis and correlation length `length_m`.
struct Field {
    waves: Vec<(Vector3<f64>, f64, Vector3<f64>)>,
}

impl Field {
    fn new(rng: &mut ChaCha8Rng, amplitude_m: f64, length_m: f64) -> Self {
        const WAVES: usize = 12;
        let mut normal = || -> f64 { StandardNormal.sample(&mut *rng) };
        let waves = (0..WAVES)
            .map(|_| {
                let omega = Vector3::new(normal(), normal(), normal()) / length_m;
                let amp = Vector3::new(normal(), normal(), normal())
                    * (amplitude_m * (2.0 / WAVES as f64).sqrt());
                (omega, 0.0, amp)
            })
            .collect::<Vec<_>>();
        let waves = waves
            .into_iter()
            .map(|(o, _, a)| (o, rng.random_range(0.0..std::f64::consts::TAU), a))
            .collect();
        Field { waves }
    }

    fn at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.waves
            .iter()
            .map(|(o, phase, a)| a * (o.dot(x) + phase).cos())
            .sum()
    }
}

/// One look's stereo noise: 1.8 mm along the range axis (z), 0.5 mm across, so that the
/// two looks of a verification make the 2.5 mm floor of `docs/simulation.md`.
fn look_noise(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut n = || -> f64 { StandardNormal.sample(&mut *rng) };
    Vector3::new(0.5e-3 * n(), 0.5e-3 * n(), 1.8e-3 * n())
}

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut n = || -> f64 { StandardNormal.sample(&mut *rng) };
    Vector3::new(n(), n(), n()).normalize()
}

/// The final error of one reuse at distance `d`: the vector measured at a random anchor
/// with one look's noise, applied `d` away in a random direction, verified with another.
fn reuse_error(rng: &mut ChaCha8Rng, field: &Field, d: f64) -> f64 {
    let anchor = Vector3::new(
        rng.random_range(-0.3..0.3),
        rng.random_range(-0.3..0.3),
        rng.random_range(-0.3..0.3),
    );
    let target = anchor + d * unit(rng);
    (field.at(&target) - field.at(&anchor) + look_noise(rng) + look_noise(rng)).norm()
}

/// The band a coverage measured over `trials` independent trials must fall in: 95 % ±
/// 3 binomial standard errors. A conformal bound's coverage lies between 95 % and
/// 95 % + 1/(n + 1) (0.95 ≤ ⌈0.95·(n + 1)⌉/(n + 1) < 0.95 + 1/(n + 1)), within a standard
/// error of 95 % at these n and trials for the exact method; a fit that sees its own
/// points, or a bound wider than it needs, falls outside.
fn band(trials: usize) -> (f64, f64) {
    let se = (0.95 * 0.05 / trials as f64).sqrt();
    (0.95 - 3.0 * se, 0.95 + 3.0 * se)
}

/// The distance of a reuse: anywhere within the 10 cm the service reuses vectors over.
fn distance(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(0.0..0.1)
}

#[test]
fn the_bound_covers_95_percent_of_new_reuses_at_19_40_and_100_verifications() {
    const TRIALS: usize = 3000;
    for n in [19usize, 40, 100] {
        let mut rng = ChaCha8Rng::seed_from_u64(2700 + n as u64);
        let mut covered = 0usize;
        for _ in 0..TRIALS {
            let field = Field::new(&mut rng, FIELD_RMS_M, FIELD_LENGTH_M);
            let history: Vec<(f64, f64)> = (0..n)
                .map(|_| {
                    let d = distance(&mut rng);
                    (d, reuse_error(&mut rng, &field, d))
                })
                .collect();
            let model = fit_locality(&history).expect("fits");
            let d = distance(&mut rng);
            let e = reuse_error(&mut rng, &field, d);
            let upper = model
                .predicted_error_upper_m(d)
                .expect("a bound from 19 on");
            covered += usize::from(e <= upper);
        }
        let coverage = covered as f64 / TRIALS as f64;
        let (lo, hi) = band(TRIALS);
        eprintln!("n = {n}: coverage {coverage}");
        assert!(
            (lo..=hi).contains(&coverage),
            "n = {n}: coverage {coverage} outside [{lo}, {hi}]"
        );
    }
}

#[test]
fn the_bound_covers_95_percent_near_a_vector_midway_and_far() {
    // Coverage at a given distance is not what a conformal bound guarantees (that is over
    // the distances the history has); the misfit's scale is fitted against distance so
    // that it nearly holds at each. Over 6,000 trials (n = 100) its coverage at fixed
    // distances from 5 mm to 9 cm ranged 94.7–95.7 %: the fit cannot bend down where the
    // field saturates, and over-covers at the far end of the history. So each distance is
    // held to 95 % ± 3 binomial SE of 1,200 trials (±1.9 %), which a bound 0.7 % off
    // passes and one 2 % off does not.
    const TRIALS: usize = 1200;
    const N: usize = 100;
    let mut rng = ChaCha8Rng::seed_from_u64(2727);
    let distances = [0.01, 0.05, 0.09];
    let mut covered = [0usize; 3];
    for _ in 0..TRIALS {
        let field = Field::new(&mut rng, FIELD_RMS_M, FIELD_LENGTH_M);
        let history: Vec<(f64, f64)> = (0..N)
            .map(|_| {
                let d = distance(&mut rng);
                (d, reuse_error(&mut rng, &field, d))
            })
            .collect();
        let model = fit_locality(&history).expect("fits");
        for (k, &d) in distances.iter().enumerate() {
            let e = reuse_error(&mut rng, &field, d);
            covered[k] += usize::from(e <= model.predicted_error_upper_m(d).expect("bound"));
        }
    }
    let (lo, hi) = band(TRIALS);
    for (k, &d) in distances.iter().enumerate() {
        let coverage = covered[k] as f64 / TRIALS as f64;
        eprintln!("at {d} m: coverage {coverage}");
        assert!(
            (lo..=hi).contains(&coverage),
            "at {d} m: coverage {coverage} outside [{lo}, {hi}]"
        );
    }
}

#[test]
fn a_noise_floor_is_predicted_near_a_vector_not_a_growth_through_zero() {
    // The case: a true k1 of 0.02, 3.1 mm of range noise (0.8 mm across) in every
    // final error, 23 verifications at 0.5–5 cm. The true rms error at 1 cm is
    // √(3.1² + 2·0.8² + 0.2²) = 3.31 mm; the fit through zero predicted 0.47 mm there and
    // a 1 mm reuse radius of 2.1 cm.
    const SEEDS: u64 = 400;
    let floor2 = (3.1e-3f64).powi(2) + 2.0 * (0.8e-3f64).powi(2);
    let rms = |d: f64| (floor2 + (0.02 * d).powi(2)).sqrt();
    let mut ratios = Vec::new();
    let mut unreachable = 0usize;
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let history: Vec<(f64, f64)> = (0..23)
            .map(|_| {
                let d: f64 = rng.random_range(0.005..0.05);
                let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
                let noise = Vector3::new(0.8e-3 * n(), 0.8e-3 * n(), 3.1e-3 * n());
                let growth = 0.02 * d * unit(&mut rng);
                (d, (noise + growth).norm())
            })
            .collect();
        let model = fit_locality(&history).expect("fits");
        ratios.push(model.predicted_error_m(0.01) / rms(0.01));
        unreachable += usize::from(model.reuse_radius_m(0.001) == 0.0);
    }
    // The fitted floor² is a weighted least-squares intercept of 23 squared, range-
    // dominated errors: a plain mean of them has relative SD √(2/23) = 0.29, and fitting
    // the d² and d⁴ terms beside it inflates its variance by at most 4.8 (the intercept's
    // variance inflation for d uniform on 0.5–5 cm), so its relative SD is at most 0.64.
    // The radius is non-zero only when the fitted floor² falls below 1 mm², 91 % under its
    // expectation, 1.42 SD: by Cantelli's inequality in at most 1/(1 + 1.42²) = 33 % of
    // seeds. 60 % leaves three binomial SEs (2.4 % each at 400 seeds) below 67 %.
    let share = unreachable as f64 / SEEDS as f64;
    assert!(
        share >= 0.60,
        "no distance reaches 1 mm in only {share} of seeds"
    );
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    // The prediction at 1 cm is nearly √(floor²): relative SD at most 0.32, so the median
    // of 400 seeds scatters by 1.25·0.32/√400 = 2 %. ±8 % is four of those; the fit
    // through zero (0.14) is far outside.
    assert!((0.92..=1.08).contains(&median), "median ratio {median}");
}

#[test]
fn a_blend_is_covered_as_one_reuse_at_its_weighted_distance() {
    // Inverse-distance blends of three vectors, verified and stored at their weighted
    // distance (as the service stores them), then a new blend: the bound at its weighted
    // distance covers it as it covers any reuse exchangeable with the history.
    const TRIALS: usize = 3000;
    const N: usize = 40;
    let mut rng = ChaCha8Rng::seed_from_u64(2799);
    let blend = |rng: &mut ChaCha8Rng, field: &Field| -> (f64, f64) {
        let target = Vector3::new(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
        );
        let sources: Vec<(f64, Vector3<f64>)> = (0..3)
            .map(|_| {
                let d: f64 = rng.random_range(0.005..0.1);
                let at = target + d * unit(rng);
                (d, field.at(&at) + look_noise(rng))
            })
            .collect();
        let w: Vec<f64> = sources.iter().map(|s| 1.0 / s.0).collect();
        let total: f64 = w.iter().sum();
        let applied: Vector3<f64> = sources.iter().zip(&w).map(|(s, w)| s.1 * (w / total)).sum();
        let d_eff: f64 = sources.iter().zip(&w).map(|(s, w)| s.0 * w / total).sum();
        let error = (field.at(&target) + look_noise(rng) - applied).norm();
        (d_eff, error)
    };
    let mut covered = 0usize;
    for _ in 0..TRIALS {
        let field = Field::new(&mut rng, FIELD_RMS_M, FIELD_LENGTH_M);
        let history: Vec<(f64, f64)> = (0..N).map(|_| blend(&mut rng, &field)).collect();
        let model = fit_locality(&history).expect("fits");
        let (d, e) = blend(&mut rng, &field);
        covered += usize::from(e <= model.predicted_error_upper_m(d).expect("bound"));
    }
    let coverage = covered as f64 / TRIALS as f64;
    let (lo, hi) = band(TRIALS);
    eprintln!("blends: coverage {coverage}");
    assert!((lo..=hi).contains(&coverage), "blends: coverage {coverage}");
}

#[test]
fn the_95_percent_bound_covers_held_out_final_errors_of_the_paper_simulation() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    for (index, name) in ["Arm1", "Cam2", "All2"].iter().enumerate() {
        let set = error_set(name).expect("a paper set");
        let result = run_set(&models, &grid, &set, index, 12, 2007);
        let (mut covered, mut total) = (0usize, 0usize);
        for member in 0..result.members {
            let pairs: Vec<(f64, f64)> = result
                .samples
                .iter()
                .filter(|s| s.member == member)
                .map(|s| (s.distance_m, s.error_m))
                .collect();
            let fit: Vec<(f64, f64)> = pairs.iter().step_by(2).copied().collect();
            let model = fit_locality(&fit).expect("fits");
            for &(d, e) in pairs.iter().skip(1).step_by(2) {
                let upper = model.predicted_error_upper_m(d).expect("bounded");
                total += 1;
                if e <= upper {
                    covered += 1;
                }
            }
        }
        let coverage = covered as f64 / total as f64;
        // About 2,000 held-out pairs, correlated within a member (one arm, one field), so
        // fewer independent ones: the scatter of the coverage is about half a percent, and
        // the alternate halves are only nearly exchangeable (the samples are ordered by
        // anchor and target). 93 % leaves room for both.
        eprintln!("{name}: held-out coverage {coverage}");
        assert!(coverage >= 0.93, "{name}: coverage {coverage}");
    }
}
