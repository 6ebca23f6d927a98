//! Choosing the correction for a new target from stored vectors: the EPEC paper (§3)
//! stores vectors by workspace location and reuses them feed-forward (`docs/method.md`).
//!
//! Policies: `nearest` (the default) takes the nearest accepted vector within
//! `max_distance_m`, ties going to the latest sol; `idw` blends the k nearest within range
//! by inverse distance; `none` applies nothing. The corrected target is `t + c`; pointing
//! is kept as designated.

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Default reuse radius, metres (EPEC paper §5: at ≤ 10 cm arm- and camera-error growth
/// nearly agree).
pub const DEFAULT_MAX_DISTANCE_M: f64 = 0.10;

/// Default k for `idw`.
pub const DEFAULT_IDW_K: usize = 4;

/// A stored correction vector as the engine sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StoredCorrection {
    /// Its id in the store.
    pub id: i64,
    /// The sol of its observation.
    pub sol: i64,
    /// Its anchor, `p_vis`, metres.
    pub location_m: Vector3<f64>,
    /// The vector, metres.
    pub correction_m: Vector3<f64>,
    /// False for rejected vectors, which are never applied.
    pub accepted: bool,
    /// Its covariance, m², when known.
    pub covariance_m2: Option<Matrix3<f64>>,
}

/// How to pick a correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Policy {
    /// Nearest accepted vector within the radius.
    Nearest {
        /// Reuse radius, metres.
        max_distance_m: f64,
    },
    /// Inverse-distance weighting of the k nearest within the radius.
    Idw {
        /// How many neighbours.
        k: usize,
        /// Reuse radius, metres.
        max_distance_m: f64,
        /// Weigh each vector by its inverse covariance over its distance,
        /// `Wᵢ = Σᵢ⁻¹/dᵢ`, instead of `1/dᵢ` alone.
        by_covariance: bool,
    },
    /// No correction.
    None,
}

impl Policy {
    /// The policy's name on the wire.
    pub fn name(&self) -> &'static str {
        match self {
            Policy::Nearest { .. } => "nearest",
            Policy::Idw { .. } => "idw",
            Policy::None => "none",
        }
    }

    /// Build a policy from its name and parameters.
    ///
    /// # Errors
    /// [`PolicyError`] for an unknown name, a non-finite or negative radius, or `k = 0`.
    pub fn parse(
        name: &str,
        max_distance_m: Option<f64>,
        k: Option<usize>,
    ) -> Result<Policy, PolicyError> {
        let radius = max_distance_m.unwrap_or(DEFAULT_MAX_DISTANCE_M);
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(PolicyError::InvalidRadius(radius));
        }
        match name {
            "nearest" => Ok(Policy::Nearest {
                max_distance_m: radius,
            }),
            "idw" => {
                let k = k.unwrap_or(DEFAULT_IDW_K);
                if k == 0 {
                    return Err(PolicyError::InvalidK);
                }
                Ok(Policy::Idw {
                    k,
                    max_distance_m: radius,
                    by_covariance: false,
                })
            }
            "none" => Ok(Policy::None),
            other => Err(PolicyError::UnknownPolicy(other.to_string())),
        }
    }

    /// The reuse radius, when the policy has one.
    pub fn max_distance_m(&self) -> Option<f64> {
        match self {
            Policy::Nearest { max_distance_m } | Policy::Idw { max_distance_m, .. } => {
                Some(*max_distance_m)
            }
            Policy::None => None,
        }
    }
}

/// An unusable policy.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolicyError {
    /// Not `nearest`, `idw` or `none`.
    #[error("unknown policy {0:?}; expected nearest, idw or none")]
    UnknownPolicy(String),
    /// Bad radius.
    #[error("max_distance_m must be finite and non-negative, got {0}")]
    InvalidRadius(f64),
    /// k = 0.
    #[error("k must be at least 1")]
    InvalidK,
}

/// One vector that contributed to a correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionSource {
    /// Its id.
    pub correction_id: i64,
    /// Distance from the target to its anchor, metres.
    pub distance_m: f64,
    /// Its sol.
    pub sol: i64,
    /// Its weight in the blend (1 for `nearest`).
    pub weight: f64,
}

/// The correction chosen for a target.
#[derive(Debug, Clone, PartialEq)]
pub struct AppliedCorrection {
    /// The vector to add to the target, metres (zero when nothing applies).
    pub vector_m: Vector3<f64>,
    /// What it was made from, nearest first (empty when nothing applies).
    pub sources: Vec<CorrectionSource>,
    /// Distance to the nearest accepted vector at all (within range or not), metres;
    /// `None` when there is none.
    pub nearest_accepted_distance_m: Option<f64>,
    /// How the sources were weighed: `distance`, `inverse_covariance`, or `equal` (the
    /// members of a cached correction).
    pub weighting: &'static str,
}

impl AppliedCorrection {
    /// The distance a reuse of this correction is judged at: the weighted mean of its
    /// sources' distances (the source's own distance for `nearest`), `None` without
    /// sources. The locality model stores a blend's verification at this distance and
    /// predicts the blend's error at it, so that a blend is one reuse to the model, like
    /// the ones it was fitted to.
    pub fn reuse_distance_m(&self) -> Option<f64> {
        weighted_distance_m(self.sources.iter().map(|s| (s.weight, s.distance_m)))
    }
}

/// The weighted mean of `(weight, distance_m)` pairs, or the first pair's distance when
/// the weights do not sum to a positive number (a `nearest` correction); `None` without
/// pairs or when the mean is not finite.
pub fn weighted_distance_m(pairs: impl Iterator<Item = (f64, f64)> + Clone) -> Option<f64> {
    let weight: f64 = pairs.clone().map(|(w, _)| w).sum();
    if weight.is_nan() || weight <= 0.0 {
        let mut pairs = pairs;
        return pairs.next().map(|(_, d)| d);
    }
    let d = pairs.map(|(w, d)| w * d).sum::<f64>() / weight;
    d.is_finite().then_some(d)
}

/// Pick the correction for `target_m` from `candidates` (any order; rejected ones are
/// skipped).
pub fn select_correction(
    target_m: &Vector3<f64>,
    candidates: &[StoredCorrection],
    policy: &Policy,
) -> AppliedCorrection {
    let mut ranked: Vec<(f64, &StoredCorrection)> = candidates
        .iter()
        .filter(|c| c.accepted)
        .map(|c| ((c.location_m - target_m).norm(), c))
        .collect();
    // Nearest first; among equal distances the latest sol, then the latest id.
    ranked.sort_by(|(da, a), (db, b)| {
        da.total_cmp(db)
            .then(b.sol.cmp(&a.sol))
            .then(b.id.cmp(&a.id))
    });
    let nearest_accepted_distance_m = ranked.first().map(|(d, _)| *d);
    let none = |nearest| AppliedCorrection {
        weighting: "distance",
        vector_m: Vector3::zeros(),
        sources: Vec::new(),
        nearest_accepted_distance_m: nearest,
    };
    let (k, radius) = match policy {
        Policy::None => return none(nearest_accepted_distance_m),
        Policy::Nearest { max_distance_m } => (1, *max_distance_m),
        Policy::Idw {
            k, max_distance_m, ..
        } => (*k, *max_distance_m),
    };
    let in_range: Vec<(f64, &StoredCorrection)> = ranked
        .into_iter()
        .take_while(|(d, _)| *d <= radius)
        .take(k)
        .collect();
    if in_range.is_empty() {
        return none(nearest_accepted_distance_m);
    }
    // A vector exactly at the target takes all the weight.
    let exact = in_range[0].0 <= f64::EPSILON;
    let raw: Vec<f64> = in_range
        .iter()
        .enumerate()
        .map(|(i, (d, _))| {
            if exact {
                f64::from(u8::from(i == 0))
            } else {
                1.0 / d
            }
        })
        .collect();
    if let Policy::Idw {
        by_covariance: true,
        ..
    } = policy
        && !exact
        && let Some(blend) = covariance_blend(&in_range)
    {
        return blend.with_nearest(nearest_accepted_distance_m);
    }
    let total: f64 = raw.iter().sum();
    let mut vector_m = Vector3::zeros();
    let mut sources = Vec::with_capacity(in_range.len());
    for ((d, c), w) in in_range.iter().zip(&raw) {
        let weight = w / total;
        vector_m += c.correction_m * weight;
        sources.push(CorrectionSource {
            correction_id: c.id,
            distance_m: *d,
            sol: c.sol,
            weight,
        });
    }
    AppliedCorrection {
        vector_m,
        sources,
        nearest_accepted_distance_m,
        weighting: "distance",
    }
}

impl AppliedCorrection {
    fn with_nearest(self, nearest_accepted_distance_m: Option<f64>) -> AppliedCorrection {
        AppliedCorrection {
            nearest_accepted_distance_m,
            ..self
        }
    }
}

/// The matrix-weighted blend `c = (Σ Wᵢ)⁻¹ Σ Wᵢ cᵢ` with `Wᵢ = Σᵢ⁻¹/dᵢ`; each source's
/// reported weight is its share `tr((Σ W)⁻¹ Wᵢ)/3` (the shares sum to 1). `None` when a
/// vector has no covariance or one is not invertible.
fn covariance_blend(in_range: &[(f64, &StoredCorrection)]) -> Option<AppliedCorrection> {
    let mut ws = Vec::with_capacity(in_range.len());
    for (d, c) in in_range {
        ws.push(c.covariance_m2?.try_inverse()? / *d);
    }
    let total = ws.iter().fold(Matrix3::zeros(), |a, w| a + w);
    let m = total.try_inverse()?;
    let vector_m = m * ws
        .iter()
        .zip(in_range)
        .fold(Vector3::zeros(), |a, (w, (_, c))| a + w * c.correction_m);
    let sources = ws
        .iter()
        .zip(in_range)
        .map(|(w, (d, c))| CorrectionSource {
            correction_id: c.id,
            distance_m: *d,
            sol: c.sol,
            weight: (m * w).trace() / 3.0,
        })
        .collect();
    vector_m
        .iter()
        .all(|x| x.is_finite())
        .then_some(AppliedCorrection {
            vector_m,
            sources,
            nearest_accepted_distance_m: None,
            weighting: "inverse_covariance",
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reuse_distance_is_the_weighted_mean_or_the_first_without_weights() {
        // (1·0.01 + 2·0.04)/3 = 0.03 by hand.
        let d = weighted_distance_m([(1.0, 0.01), (2.0, 0.04)].into_iter()).expect("mean");
        assert!((d - 0.03).abs() < 1e-15, "{d}");
        assert_eq!(
            weighted_distance_m([(0.0, 0.02), (0.0, 0.05)].into_iter()),
            Some(0.02)
        );
        assert_eq!(
            weighted_distance_m([(f64::NAN, 0.02)].into_iter()),
            Some(0.02)
        );
        assert_eq!(weighted_distance_m(std::iter::empty()), None);
    }

    fn c(id: i64, sol: i64, at: [f64; 3], v: [f64; 3], accepted: bool) -> StoredCorrection {
        StoredCorrection {
            id,
            sol,
            location_m: Vector3::from(at),
            correction_m: Vector3::from(v),
            accepted,
            covariance_m2: None,
        }
    }

    #[test]
    fn covariance_weights_take_each_axis_from_the_vector_that_knows_it() {
        // Equidistant vectors, one precise in x and vague in y, the other the reverse:
        // with diagonal covariances the blend is the per-axis inverse-variance mean.
        let (sx, sy) = (1e-4_f64, 5e-3_f64);
        let mut a = c(1, 700, [0.01, 0.0, 0.0], [0.004, 0.001, 0.0], true);
        let mut b = c(2, 700, [-0.01, 0.0, 0.0], [0.002, 0.003, 0.0], true);
        a.covariance_m2 = Some(Matrix3::from_diagonal(&Vector3::new(
            sx * sx,
            sy * sy,
            1e-6,
        )));
        b.covariance_m2 = Some(Matrix3::from_diagonal(&Vector3::new(
            sy * sy,
            sx * sx,
            1e-6,
        )));
        let policy = Policy::Idw {
            k: 4,
            max_distance_m: 0.1,
            by_covariance: true,
        };
        let got = select_correction(&Vector3::zeros(), &[a, b], &policy);
        assert_eq!(got.weighting, "inverse_covariance");
        let (wa, wb) = (1.0 / (sx * sx), 1.0 / (sy * sy));
        let x = (wa * 0.004 + wb * 0.002) / (wa + wb);
        let y = (wb * 0.001 + wa * 0.003) / (wa + wb);
        assert!(
            (got.vector_m - Vector3::new(x, y, 0.0)).norm() < 1e-15,
            "{}",
            got.vector_m
        );
        let shares: f64 = got.sources.iter().map(|s| s.weight).sum();
        assert!((shares - 1.0).abs() < 1e-12);
        // Without covariances the same request falls back to distance weights.
        let (mut a2, mut b2) = (a, b);
        a2.covariance_m2 = None;
        b2.covariance_m2 = None;
        let plain = select_correction(&Vector3::zeros(), &[a2, b2], &policy);
        assert_eq!(plain.weighting, "distance");
        assert!((plain.vector_m - Vector3::new(0.003, 0.002, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn nearest_takes_the_closest_accepted_vector_and_ties_go_to_the_latest_sol() {
        let store = [
            c(1, 698, [0.0, 0.0, 0.0], [0.001, 0.0, 0.0], true),
            c(2, 701, [0.02, 0.0, 0.0], [0.002, 0.0, 0.0], true),
            c(3, 699, [-0.02, 0.0, 0.0], [0.003, 0.0, 0.0], true),
            c(4, 702, [0.001, 0.0, 0.0], [0.009, 0.0, 0.0], false),
        ];
        let policy = Policy::Nearest {
            max_distance_m: 0.1,
        };
        let near_1 = select_correction(&Vector3::new(0.004, 0.0, 0.0), &store, &policy);
        assert_eq!(
            near_1.sources[0].correction_id, 1,
            "rejected vector 4 is skipped"
        );
        let tie = select_correction(&Vector3::new(0.0, 0.02, 0.0), &store[1..3], &policy);
        assert_eq!(
            tie.sources[0].correction_id, 2,
            "equal distance: sol 701 beats sol 699"
        );
        assert_eq!(tie.vector_m, Vector3::new(0.002, 0.0, 0.0));
    }

    #[test]
    fn nothing_is_applied_beyond_the_radius_and_the_nearest_distance_is_reported() {
        let store = [c(1, 698, [0.0, 0.0, 0.0], [0.001, 0.0, 0.0], true)];
        let a = select_correction(
            &Vector3::new(0.3, 0.0, 0.0),
            &store,
            &Policy::Nearest {
                max_distance_m: 0.1,
            },
        );
        assert!(a.sources.is_empty());
        assert_eq!(a.vector_m, Vector3::zeros());
        assert!((a.nearest_accepted_distance_m.expect("one exists") - 0.3).abs() < 1e-15);
    }

    #[test]
    fn idw_blends_by_inverse_distance() {
        // Distances 0.01 and 0.03: weights 3/4 and 1/4.
        let store = [
            c(1, 1, [0.01, 0.0, 0.0], [0.004, 0.0, 0.0], true),
            c(2, 1, [-0.03, 0.0, 0.0], [0.0, 0.004, 0.0], true),
        ];
        let a = select_correction(
            &Vector3::zeros(),
            &store,
            &Policy::Idw {
                k: 4,
                max_distance_m: 0.1,
                by_covariance: false,
            },
        );
        assert!((a.vector_m - Vector3::new(0.003, 0.001, 0.0)).norm() < 1e-15);
        assert!((a.sources[0].weight - 0.75).abs() < 1e-15);
    }

    #[test]
    fn none_applies_nothing_and_bad_policies_are_refused() {
        let store = [c(1, 1, [0.0, 0.0, 0.0], [0.004, 0.0, 0.0], true)];
        let a = select_correction(&Vector3::zeros(), &store, &Policy::None);
        assert!(a.sources.is_empty() && a.vector_m == Vector3::zeros());
        assert!(Policy::parse("closest", None, None).is_err());
        assert!(Policy::parse("nearest", Some(f64::NAN), None).is_err());
        assert!(Policy::parse("idw", Some(0.1), Some(0)).is_err());
        assert_eq!(
            Policy::parse("nearest", None, None),
            Ok(Policy::Nearest {
                max_distance_m: 0.1
            })
        );
    }
}
