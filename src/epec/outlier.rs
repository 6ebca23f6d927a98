//! Outlier test of a new correction vector against its neighbours by the median absolute
//! deviation (Hampel's robust z-score, Iglewicz & Hoaglin 1993: flag when
//! `|x − median| / (1.4826·MAD) > 3.5`).
//!
//! The arm's error is locally almost constant (EPEC paper §3), so a vector far from the
//! vectors measured near it is more likely a bad observation (Mars attempt 2, Table 3) than
//! a real change. With fewer than three neighbours there is no robust spread: the test
//! abstains.

use nalgebra::Vector3;

/// Default robust z-score above which a vector is an outlier.
pub const DEFAULT_OUTLIER_THRESHOLD: f64 = 3.5;

/// Default floor on the MAD, metres: neighbours that agree to the micrometre must not make
/// a 0.1 mm difference an outlier; stereo noise alone is about this size at hazcam range.
pub const DEFAULT_MIN_MAD_M: f64 = 0.0005;

/// The outcome of the test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierTest {
    /// Component-wise median of the neighbours' vectors, metres.
    pub median_m: Vector3<f64>,
    /// Median of the neighbours' distances from that median, metres (before the floor).
    pub mad_m: f64,
    /// `|c − median| / (1.4826·max(MAD, floor))`; `None` with fewer than 3 neighbours.
    pub score: Option<f64>,
    /// True when the score exceeds the threshold.
    pub is_outlier: bool,
    /// How many neighbours were compared.
    pub neighbours: usize,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Test `candidate_m` against `neighbours_m`.
pub fn outlier_test(
    candidate_m: &Vector3<f64>,
    neighbours_m: &[Vector3<f64>],
    threshold: f64,
    min_mad_m: f64,
) -> OutlierTest {
    let n = neighbours_m.len();
    if n == 0 {
        return OutlierTest {
            median_m: Vector3::zeros(),
            mad_m: 0.0,
            score: None,
            is_outlier: false,
            neighbours: 0,
        };
    }
    let mut med = Vector3::zeros();
    for k in 0..3 {
        let mut comp: Vec<f64> = neighbours_m.iter().map(|v| v[k]).collect();
        med[k] = median(&mut comp);
    }
    let mut dev: Vec<f64> = neighbours_m.iter().map(|v| (v - med).norm()).collect();
    let mad = median(&mut dev);
    let score = (n >= 3).then(|| (candidate_m - med).norm() / (1.4826 * mad.max(min_mad_m)));
    OutlierTest {
        median_m: med,
        mad_m: mad,
        score,
        is_outlier: score.is_some_and(|s| s > threshold),
        neighbours: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vector_far_from_consistent_neighbours_is_an_outlier() {
        let mm = 0.001;
        let neighbours = [
            Vector3::new(-5.0, -4.7, -1.0) * mm,
            Vector3::new(-5.2, -4.5, -1.2) * mm,
            Vector3::new(-4.8, -4.9, -0.9) * mm,
            Vector3::new(-5.1, -4.6, -1.1) * mm,
        ];
        let t = outlier_test(
            &(Vector3::new(-5.0, -4.6, -1.0) * mm),
            &neighbours,
            3.5,
            0.0005,
        );
        assert!(!t.is_outlier, "{t:?}");
        let t = outlier_test(
            &(Vector3::new(-9.0, -0.6, -7.0) * mm),
            &neighbours,
            3.5,
            0.0005,
        );
        assert!(t.is_outlier, "{t:?}");
    }

    #[test]
    fn the_test_abstains_with_fewer_than_three_neighbours() {
        let t = outlier_test(
            &Vector3::new(1.0, 0.0, 0.0),
            &[Vector3::zeros(), Vector3::zeros()],
            3.5,
            0.0005,
        );
        assert!(t.score.is_none() && !t.is_outlier);
    }

    #[test]
    fn the_mad_floor_keeps_tiny_differences_from_counting() {
        let same = [Vector3::new(0.001, 0.0, 0.0); 5];
        let t = outlier_test(&Vector3::new(0.0011, 0.0, 0.0), &same, 3.5, 0.0005);
        assert!(!t.is_outlier);
        // Distance 0.1 mm over a floor of 0.5 mm·1.4826.
        assert!((t.score.expect("scored") - 0.0001 / (1.4826 * 0.0005)).abs() < 1e-9);
    }
}
