//! The calibrated outlier test: its false-alarm rate on clean vectors is the stated
//! probability, and its power against a shift is what the noncentral χ²₃ predicts.

use epec::epec::outlier::{CalibratedSettings, Neighbour, calibrated_outlier_test};
use nalgebra::{Matrix3, Rotation3, Vector3};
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

/// One scenario: a true field value, 3 to 12 neighbours with their own covariances (and,
/// when `growth` is given, the field's variation at their distance), and a candidate.
struct Scenario {
    truth: Vector3<f64>,
    candidate_cov: Matrix3<f64>,
    neighbours: Vec<Neighbour>,
    growth: Option<(f64, f64)>,
}

fn scenario(rng: &mut ChaCha8Rng, with_growth: bool) -> Scenario {
    let truth = Vector3::new(-5e-3, -4.7e-3, -1e-3);
    let growth = with_growth.then_some((0.02, 0.3));
    let k = rng.random_range(3..=12);
    let neighbours = (0..k)
        .map(|_| {
            let scale = rng.random_range(0.5..2.0);
            let cov = covariance(rng, scale);
            let distance_m: f64 = rng.random_range(0.0..0.1);
            let field = growth.map_or(Vector3::zeros(), |(k1, k2)| {
                let g2: f64 = (k1 * distance_m).powi(2) + (k2 * distance_m * distance_m).powi(2);
                draw(rng, &(Matrix3::identity() * (g2 / 3.0)))
            });
            Neighbour {
                correction_m: truth + field + draw(rng, &cov),
                covariance_m2: cov,
                distance_m,
            }
        })
        .collect();
    let scale = rng.random_range(0.5..2.0);
    Scenario {
        truth,
        candidate_cov: covariance(rng, scale),
        neighbours,
        growth,
    }
}

/// The covariance of the centre for clean neighbours: `(Σ (Σᵢ + g²/3·I)⁻¹)⁻¹`, with
/// `g² = k1²d² + k2²d⁴`.
fn centre_covariance(s: &Scenario) -> Matrix3<f64> {
    let info = s.neighbours.iter().fold(Matrix3::zeros(), |a, n| {
        let g2 = s.growth.map_or(0.0, |(k1, k2)| {
            (k1 * n.distance_m).powi(2) + (k2 * n.distance_m.powi(2)).powi(2)
        });
        a + (n.covariance_m2 + Matrix3::identity() * (g2 / 3.0))
            .try_inverse()
            .expect("positive definite")
    });
    info.try_inverse().expect("positive definite")
}

fn settings(s: &Scenario) -> CalibratedSettings {
    CalibratedSettings {
        false_alarm_probability: 0.001,
        growth: s.growth,
    }
}

#[test]
fn clean_vectors_are_flagged_at_the_stated_rate() {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    // 40,000 clean vectors (half with field variation the locality model describes):
    // at 0.1 % that is 40 alarms expected, Poisson σ ≈ 6.3, so the band
    // [0.05 %, 0.2 %] = [20, 80] alarms is over three σ wide either side.
    let trials = 40_000;
    let (mut alarms, mut abstained) = (0, 0);
    for i in 0..trials {
        let s = scenario(&mut rng, i % 2 == 0);
        let c = s.truth + draw(&mut rng, &s.candidate_cov);
        let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &settings(&s))
            .expect("runs");
        if t.mahalanobis_squared.is_none() {
            abstained += 1;
        }
        if t.is_outlier {
            alarms += 1;
        }
    }
    let rate = f64::from(alarms) / f64::from(trials);
    assert!((0.0005..=0.002).contains(&rate), "false-alarm rate {rate}");
    // It abstains only when screening leaves fewer than three neighbours: a clean one
    // fails the 1 − 10⁻⁴ cut about once in 10⁴ screenings, and only the tenth of the
    // scenarios with exactly three neighbours can drop below three, so well under 0.1 %.
    assert!(abstained * 1000 < trials, "abstained {abstained} times");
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
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let threshold = {
        use statrs::distribution::ChiSquared;
        ChiSquared::new(3.0).unwrap().inverse_cdf(0.999)
    };
    // The issue asks for 99 % at a 5σ shift, which no test at a 0.1 % false-alarm rate
    // can give in three dimensions: a shift of δ σ along any direction makes the distance
    // noncentral χ²₃(δ²), and P(χ²₃(25) > 16.27) = 0.883. The test is held to that, and
    // to 99 % at 7σ (theory 0.9992).
    let expected5 = power(5.0, threshold);
    assert!((expected5 - 0.883).abs() < 0.001, "{expected5}");
    assert!(power(7.0, threshold) > 0.999);
    let trials = 10_000;
    for (delta, low, high) in [
        // Binomial σ at 0.883 over 10,000 is 0.32 %; ±1.5 % is over four σ and room for
        // the 1 % of trials whose neighbours' scatter widens the test.
        (5.0, expected5 - 0.015, expected5 + 0.015),
        (7.0, 0.99, 1.0),
    ] {
        let mut caught = 0;
        for _ in 0..trials {
            let s = scenario(&mut rng, false);
            let combined = s.candidate_cov + centre_covariance(&s);
            let dir = draw(&mut rng, &Matrix3::identity()).normalize();
            // δ σ of the combined covariance along a random direction.
            let l = combined.cholesky().unwrap().l();
            let c = s.truth + draw(&mut rng, &s.candidate_cov) + l * dir * delta;
            let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &settings(&s))
                .expect("runs");
            if t.is_outlier {
                caught += 1;
            }
        }
        let rate = f64::from(caught) / f64::from(trials);
        assert!((low..=high).contains(&rate), "δ = {delta}: caught {rate}");
    }
}

#[test]
fn a_wrong_neighbour_is_left_out_and_few_neighbours_abstain() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut s = scenario(&mut rng, false);
    while s.neighbours.len() < 6 {
        s = scenario(&mut rng, false);
    }
    // One neighbour 5 cm off (a saturated fiducial): far beyond its covariance.
    s.neighbours[0].correction_m += Vector3::new(0.05, 0.0, 0.0);
    let c = s.truth;
    let t = calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &settings(&s)).unwrap();
    assert_eq!(t.neighbours_dropped, 1);
    assert!(!t.is_outlier, "{t:?}");
    assert!((t.centre_m - s.truth).norm() < 0.005, "{t:?}");
    let few = &s.neighbours[1..3];
    let t = calibrated_outlier_test(&c, &s.candidate_cov, few, &settings(&s)).unwrap();
    assert!(t.mahalanobis_squared.is_none() && !t.is_outlier);
    for p in [0.0, 0.5, f64::NAN] {
        let bad = CalibratedSettings {
            false_alarm_probability: p,
            growth: None,
        };
        assert!(calibrated_outlier_test(&c, &s.candidate_cov, &s.neighbours, &bad).is_err());
    }
}
