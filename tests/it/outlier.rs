//! The calibrated outlier test: its false-alarm rate on clean vectors is the stated
//! probability, on fields whose offsets are independent from place to place, on smooth
//! fields whose neighbours share an offset, and before a locality model exists; its power
//! against a shift is what the noncentral χ²₃ predicts.

use epec::epec::outlier::{
    CalibratedSettings, FieldVariation, Neighbour, PRIOR_GROWTH_PER_M, calibrated_outlier_test,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{Continuous, ContinuousCDF, Normal as Gauss};

/// A hazcam-like covariance: 4.9 mm along a random "range" axis, under a millimetre
/// across it (the README vector's σ), scaled by `s`.
fn covariance(rng: &mut ChaCha8Rng, s: f64) -> Matrix3<f64> {
    let axis = Vector3::new(rng.random(), rng.random(), rng.random()) - Vector3::repeat(0.5);
    let r = Rotation3::new(axis * 6.0);
    let d = Matrix3::from_diagonal(&Vector3::new(4.9e-3, 0.8e-3, 0.58e-3).map(|x| (x * s).powi(2)));
    r.matrix() * d * r.matrix().transpose()
}

/// A draw from N(0, Σ).
fn draw(rng: &mut ChaCha8Rng, cov: &Matrix3<f64>) -> Vector3<f64> {
    let l = cov.cholesky().expect("positive definite").l();
    let z = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
    l * z
}

/// The fields the tests draw, each with the structure function the test is told.
#[derive(Clone, Copy)]
enum Field {
    /// No variation: every anchor sees the same correction.
    None,
    /// Independent from place to place, 2 mm per axis.
    Independent,
    /// Smooth: 5 mm per axis, correlation length 15 cm.
    Smooth,
    /// At the prior's level (see `prior_field`).
    Prior,
}

/// A field at the prior's level: Gaussian, correlation length 0.5 m (the arm's scale), and
/// growing as `k²h²` at small h with the prior's k, so σ = kℓ/√3 (from
/// `6σ²(1 − exp(−h²/2ℓ²)) ≈ 3σ²h²/ℓ²`), written out here from those figures.
fn prior_field() -> (f64, f64) {
    let length = 0.5;
    (PRIOR_GROWTH_PER_M * length / 3f64.sqrt(), length)
}

impl Field {
    /// What the test is told about the field.
    fn variation(self) -> Option<FieldVariation> {
        match self {
            Field::None => None,
            Field::Independent => Some(FieldVariation::Independent {
                rms_per_axis_m: 0.002,
            }),
            Field::Smooth => Some(FieldVariation::Gaussian {
                rms_per_axis_m: 0.005,
                length_m: 0.15,
            }),
            Field::Prior => Some(FieldVariation::PRIOR),
        }
    }

    /// One draw of the field at `points`: exactly Gaussian, each axis independent with
    /// the field's covariance between the points.
    fn draw(self, rng: &mut ChaCha8Rng, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let k = points.len();
        let cov = |i: usize, j: usize| -> f64 {
            let h2 = (points[i] - points[j]).norm_squared();
            match self {
                Field::None => 0.0,
                Field::Independent => {
                    if i == j {
                        0.002f64.powi(2)
                    } else {
                        0.0
                    }
                }
                Field::Smooth => 0.005f64.powi(2) * (-h2 / (2.0 * 0.15 * 0.15)).exp(),
                Field::Prior => {
                    let (s, l) = prior_field();
                    s * s * (-h2 / (2.0 * l * l)).exp()
                }
            }
        };
        if matches!(self, Field::None) {
            return vec![Vector3::zeros(); k];
        }
        // A jitter of 10⁻¹⁰ of the variance keeps the Cholesky factor of nearly coincident
        // points real; it is 10⁻⁵ of the field's rms, far below every noise here.
        let scale = cov(0, 0);
        let m = DMatrix::from_fn(k, k, |i, j| {
            cov(i, j) + if i == j { 1e-10 * scale } else { 0.0 }
        });
        let l = m.cholesky().expect("a covariance").l();
        let mut axes = Vec::new();
        for _ in 0..3 {
            let z = DVector::from_fn(k, |_, _| StandardNormal.sample(rng));
            axes.push(&l * z);
        }
        (0..k)
            .map(|i| Vector3::new(axes[0][i], axes[1][i], axes[2][i]))
            .collect()
    }
}

/// One scenario: a candidate at the origin and 3 to 12 neighbours within 10 cm, either
/// spread around it or clustered on one side (5 cm off, 1.5 cm across, so that they share
/// most of their offset from it), each with its own covariance, over one draw of `field`.
struct Scenario {
    truth: Vector3<f64>,
    candidate_cov: Matrix3<f64>,
    neighbours: Vec<Neighbour>,
    settings: CalibratedSettings,
}

fn scenario(rng: &mut ChaCha8Rng, field: Field, clustered: bool) -> Scenario {
    let k = rng.random_range(3..=12);
    let side = draw(rng, &Matrix3::identity()).normalize() * 0.05;
    let offsets: Vec<Vector3<f64>> = (0..k)
        .map(|_| {
            if clustered {
                side + draw(rng, &(Matrix3::identity() * 0.015f64.powi(2)))
            } else {
                // Uniform in a 10 cm ball.
                let dir = draw(rng, &Matrix3::identity()).normalize();
                dir * 0.1 * rng.random::<f64>().cbrt()
            }
        })
        .collect();
    let mut points = vec![Vector3::zeros()];
    points.extend(&offsets);
    let values = field.draw(rng, &points);
    let base = Vector3::new(-5e-3, -4.7e-3, -1e-3);
    let neighbours = offsets
        .iter()
        .zip(&values[1..])
        .map(|(offset, f)| {
            let scale = rng.random_range(0.5..2.0);
            let cov = covariance(rng, scale);
            Neighbour {
                correction_m: base + f + draw(rng, &cov),
                covariance_m2: cov,
                offset_m: *offset,
            }
        })
        .collect();
    let scale = rng.random_range(0.5..2.0);
    Scenario {
        truth: base + values[0],
        candidate_cov: covariance(rng, scale),
        neighbours,
        settings: CalibratedSettings {
            false_alarm_probability: 0.001,
            field: field.variation(),
        },
    }
}

/// The false-alarm rate over `trials` clean vectors of `field`, the test told `told`, and
/// how many it abstained on.
fn false_alarms_told(
    seed: u64,
    field: Field,
    told: Option<FieldVariation>,
    trials: usize,
) -> (f64, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut alarms, mut tested) = (0usize, 0usize);
    for i in 0..trials {
        let mut s = scenario(&mut rng, field, i % 2 == 0);
        s.settings.field = told;
        let c = s.truth + draw(&mut rng, &s.candidate_cov);
        let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &s.settings)
            .expect("runs");
        if t.mahalanobis_squared.is_some() {
            tested += 1;
            alarms += usize::from(t.is_outlier);
        }
    }
    (alarms as f64 / tested as f64, trials - tested)
}

/// The same, the test told the field's own structure function.
fn false_alarms(seed: u64, field: Field, trials: usize) -> (f64, usize) {
    false_alarms_told(seed, field, field.variation(), trials)
}

/// 40,000 clean vectors at 0.1 %: 40 alarms expected, binomial SE 0.0158 %, so the
/// two-sided band of three SEs is [0.053 %, 0.147 %]. The test abstains only when
/// screening leaves fewer than three neighbours: a clean one fails the 1 − 10⁻⁴ cut about
/// once in 10⁴ screenings, and only the tenth of the scenarios with exactly three
/// neighbours can drop below three, so on well under 0.1 % of them.
fn assert_calibrated(name: &str, (rate, abstained): (f64, usize), trials: usize) {
    let se = (0.001f64 * 0.999 / trials as f64).sqrt();
    eprintln!("{name}: false-alarm rate {rate}, abstained {abstained}");
    assert!(
        (0.001 - 3.0 * se..=0.001 + 3.0 * se).contains(&rate),
        "{name}: false-alarm rate {rate}"
    );
    assert!(
        abstained * 1000 < trials,
        "{name}: abstained {abstained} times"
    );
}

#[test]
fn clean_vectors_are_flagged_at_the_stated_rate_when_field_offsets_are_independent() {
    let trials = 40_000;
    assert_calibrated(
        "independent",
        false_alarms(2026, Field::Independent, trials),
        trials,
    );
}

#[test]
fn clean_vectors_are_flagged_at_the_stated_rate_in_a_smooth_field_whose_neighbours_share_an_offset()
{
    // Half the scenarios cluster the neighbours on one side of the candidate: taken as
    // independent, their shared offset made 0.5 % of clean vectors alarm.
    let trials = 40_000;
    assert_calibrated("smooth", false_alarms(2027, Field::Smooth, trials), trials);
}

#[test]
fn clean_vectors_are_flagged_at_the_stated_rate_before_a_locality_model_exists() {
    // A field at the level the prior assumes: with no variation assumed, as before,
    // 8 % of such vectors were flagged.
    let trials = 40_000;
    assert_calibrated("prior", false_alarms(2028, Field::Prior, trials), trials);
    // A field smoother than the prior (the smooth one) is tested conservatively: fewer
    // alarms than the setting, never more. Stated, and held to one side only.
    let (rate, _) = false_alarms_told(2029, Field::Smooth, Some(FieldVariation::PRIOR), trials);
    eprintln!("smooth field under the prior: false-alarm rate {rate}");
    assert!(rate <= 0.001 + 3.0 * (0.001f64 * 0.999 / trials as f64).sqrt());
}

/// The exact covariance of the centre, by ordinary kriging's bordered system, solved
/// independently of the service: weights `Λ` (3k × 3) minimizing the error variance
/// `ΛᵀCΛ` subject to `Σ Λᵢ = I`, from `[C E; Eᵀ 0][Λ; M] = [0; I]`, `E = 𝟙 ⊗ I₃`.
fn kriging_variance(s: &Scenario) -> Matrix3<f64> {
    let k = s.neighbours.len();
    let n = 3 * k;
    let g = |h: f64| s.settings.field.map_or(0.0, |f| f.structure_m2(h));
    let mut a = DMatrix::zeros(n + 3, n + 3);
    let mut b = DMatrix::zeros(n + 3, 3);
    for (i, ni) in s.neighbours.iter().enumerate() {
        for (j, nj) in s.neighbours.iter().enumerate() {
            let gamma = (g(ni.offset_m.norm()) + g(nj.offset_m.norm())
                - g((ni.offset_m - nj.offset_m).norm()))
                / 6.0;
            for axis in 0..3 {
                a[(3 * i + axis, 3 * j + axis)] += gamma;
            }
        }
        for r in 0..3 {
            for c in 0..3 {
                a[(3 * i + r, 3 * i + c)] += ni.covariance_m2[(r, c)];
            }
            a[(3 * i + r, n + r)] = 1.0;
            a[(n + r, 3 * i + r)] = 1.0;
        }
    }
    for r in 0..3 {
        b[(n + r, r)] = 1.0;
    }
    let x = a.clone().lu().solve(&b).expect("solvable");
    let lambda = x.rows(0, n).into_owned();
    let c = a.view((0, 0), (n, n)).into_owned();
    let v = lambda.transpose() * c * lambda;
    Matrix3::from_fn(|r, col| v[(r, col)])
}

/// P(χ²₃(δ²) > x): the noncentral χ²₃ survival function in closed form, from the
/// density of |Z + δe| in three dimensions.
fn power(delta: f64, threshold: f64) -> f64 {
    let g = Gauss::new(0.0, 1.0).expect("standard normal");
    let r = threshold.sqrt();
    let cdf = g.cdf(r - delta) - g.cdf(-r - delta) - (g.pdf(r - delta) - g.pdf(r + delta)) / delta;
    1.0 - cdf
}

#[test]
fn a_shifted_vector_is_caught_as_often_as_the_chi_square_says() {
    let threshold = {
        use statrs::distribution::ChiSquared;
        ChiSquared::new(3.0).unwrap().inverse_cdf(0.999)
    };
    // The issue asks for 99 % at a 5σ shift, which no test at a 0.1 % false-alarm rate
    // can give in three dimensions: a shift of δ σ along any direction makes the distance
    // noncentral χ²₃(δ²), and P(χ²₃(25) > 16.27) = 0.883. The test is held to that, and
    // to 99 % at 7σ (theory 0.9992), on a field of constant value and on a smooth one
    // under the prior, σ being that of the combined covariance with the centre's exact
    // kriging variance.
    let expected5 = power(5.0, threshold);
    assert!((expected5 - 0.883).abs() < 0.001, "{expected5}");
    assert!(power(7.0, threshold) > 0.999);
    let trials = 10_000;
    for (seed, field) in [(7u64, Field::None), (8, Field::Prior)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for (delta, low, high) in [
            // Binomial σ at 0.883 over 10,000 is 0.32 %; ±1.5 % is over four σ and room
            // for the 1 % of trials whose neighbours' scatter widens the test.
            (5.0, expected5 - 0.015, expected5 + 0.015),
            (7.0, 0.99, 1.0),
        ] {
            let (mut caught, mut shift_mm) = (0usize, 0.0);
            for i in 0..trials {
                let s = scenario(&mut rng, field, i % 2 == 0);
                let combined = s.candidate_cov + kriging_variance(&s);
                let dir = draw(&mut rng, &Matrix3::identity()).normalize();
                // δ σ of the combined covariance along a random direction.
                let l = combined.cholesky().unwrap().l();
                let shift = l * dir * delta;
                shift_mm += shift.norm() * 1e3;
                let c = s.truth + draw(&mut rng, &s.candidate_cov) + shift;
                let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &s.settings)
                    .expect("runs");
                caught += usize::from(t.is_outlier);
            }
            let rate = caught as f64 / trials as f64;
            eprintln!(
                "field {}: δ = {delta}: caught {rate}, mean shift {:.1} mm",
                seed,
                shift_mm / trials as f64
            );
            assert!((low..=high).contains(&rate), "δ = {delta}: caught {rate}");
        }
    }
}

#[test]
fn a_wrong_neighbour_is_left_out_and_few_neighbours_abstain() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut s = scenario(&mut rng, Field::None, false);
    while s.neighbours.len() < 6 {
        s = scenario(&mut rng, Field::None, false);
    }
    // One neighbour 5 cm off (a saturated fiducial): far beyond its covariance.
    s.neighbours[0].correction_m += Vector3::new(0.05, 0.0, 0.0);
    let c = s.truth;
    let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &s.settings).unwrap();
    assert_eq!(t.neighbours_dropped, 1);
    assert!(!t.is_outlier, "{t:?}");
    assert!((t.centre_m - s.truth).norm() < 0.005, "{t:?}");
    let few = &s.neighbours[1..3];
    let t = calibrated_outlier_test(&c, &s.candidate_cov, few, &s.settings).unwrap();
    assert!(t.mahalanobis_squared.is_none() && !t.is_outlier);
    for p in [0.0, 0.5, f64::NAN] {
        let bad = CalibratedSettings {
            false_alarm_probability: p,
            field: None,
        };
        assert!(calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &bad).is_err());
    }
    for field in [
        FieldVariation::from_growth(f64::NAN, 0.0),
        FieldVariation::Gaussian {
            rms_per_axis_m: 0.01,
            length_m: 0.0,
        },
        FieldVariation::Independent {
            rms_per_axis_m: -1.0,
        },
    ] {
        let bad = CalibratedSettings {
            false_alarm_probability: 0.001,
            field: Some(field),
        };
        assert!(calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &bad).is_err());
    }
}
