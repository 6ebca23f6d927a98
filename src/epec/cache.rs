//! Cached corrections (the Ranger/EASE truss-assembly paper, §IV): many observations of one
//! arm pose, which should not change between them, averaged into one estimate that later
//! steps reuse. A full pose is averaged on SE(3) (their Alg. 1, [`se3_mean`]); a point
//! fiducial's positions by their arithmetic mean.
//!
//! Ranger chose how many observations to collect by plotting the standard deviation of the
//! set against the number of readings, finding where it plateaued and collecting twice as
//! many. [`plateau_count`] finds that count in the running spread of the seen positions,
//! judged over a fixed horizon so that it does not move as more are collected.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::pose::PoseCorrection;
use crate::geometry::se3::{Se3Error, se3_mean, so3_log};

/// Fewest observations a cached correction averages: one is a vector, not a cache.
pub const MIN_CACHE_COUNT: usize = 2;

/// Fewest observations in which a plateau of the spread is looked for: below this the
/// running spread is too rough to tell a plateau from chance.
pub const MIN_PLATEAU_SAMPLES: usize = 10;

/// The running spread has plateaued at n once it stays within this fraction of its value
/// at n through 2n readings. For three-dimensional normal noise the spread of n readings
/// scatters by about `1/√(6(n − 1))` of its value, and its change from n to 2n readings by
/// about `1/√(12n)`: 9 % at n = 10. So pure noise plateaus at or near
/// [`MIN_PLATEAU_SAMPLES`], while a spread that keeps growing (an arm still settling, a
/// drifting camera) never does.
pub const PLATEAU_BAND: f64 = 0.1;

/// Why a cache could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CacheError {
    /// Fewer than [`MIN_CACHE_COUNT`] observations.
    #[error("a cached correction averages at least {MIN_CACHE_COUNT} observations, got {0}")]
    TooFew(usize),
    /// The kinematic and seen lists differ in length.
    #[error("{kinematic} kinematic poses but {seen} seen ones")]
    LengthMismatch {
        /// Kinematic entries.
        kinematic: usize,
        /// Seen entries.
        seen: usize,
    },
    /// The SE(3) mean failed.
    #[error(transparent)]
    Mean(#[from] Se3Error),
}

/// How spread the averaged observations are.
#[derive(Debug, Clone, PartialEq)]
pub struct Spread {
    /// Sample standard deviation of the seen positions about their mean:
    /// `√(Σ|pᵢ − p̄|² / (n − 1))`, metres.
    pub position_m: f64,
    /// The same for the seen rotations about their mean, `√(Σθᵢ² / (n − 1))` with `θᵢ`
    /// the angle of `R̄ᵀ·Rᵢ`, radians (full poses only).
    pub rotation_rad: Option<f64>,
    /// The position spread of the first n observations, for n = 2, 3, …, metres.
    pub running_position_m: Vec<f64>,
    /// The plateau ([`plateau_count`]); `None` until one is confirmed.
    pub plateau_count: Option<usize>,
}

/// A cached correction.
#[derive(Debug, Clone, PartialEq)]
pub struct CachedCorrection {
    /// How many observations it averages.
    pub count: usize,
    /// The mean seen position of the fiducial (the anchor), metres.
    pub anchor_m: Vector3<f64>,
    /// The mean kinematic position, metres.
    pub kinematic_position_m: Vector3<f64>,
    /// Mean kinematic minus mean seen position, metres.
    pub correction_m: Vector3<f64>,
    /// For full poses: the correction between the mean kinematic and mean seen poses.
    pub pose_correction: Option<PoseCorrection>,
    /// The spread of what was averaged.
    pub spread: Spread,
}

/// The running sample standard deviation of points (n = 2, 3, …), by Welford's update.
pub fn running_spread(points: &[Vector3<f64>]) -> Vec<f64> {
    let mut mean = Vector3::zeros();
    let mut m2 = 0.0;
    let mut out = Vec::with_capacity(points.len().saturating_sub(1));
    for (i, p) in points.iter().enumerate() {
        let n = (i + 1) as f64;
        let d = p - mean;
        mean += d / n;
        m2 += d.dot(&(p - mean));
        if i >= 1 {
            out.push((m2.max(0.0) / (n - 1.0)).sqrt());
        }
    }
    out
}

/// The plateau of a running spread (`running[k]` for n = k + 2): the first n ≥
/// [`MIN_PLATEAU_SAMPLES`] whose spread the next n readings keep within [`PLATEAU_BAND`]
/// of itself (every spread from n through 2n readings). It depends on the first 2n
/// readings only, so collecting more never moves it (judging against the final value, as
/// before, made it grow with the count: a median of 14 at 20 readings of pure noise, 33 at
/// 90, 55 at 2,000). `None` until 2n readings confirm one, or while the spread keeps
/// changing. Ranger's rule, twice the plateau, is then at most what was collected.
pub fn plateau_count(running: &[f64]) -> Option<usize> {
    let total = running.len() + 1;
    (MIN_PLATEAU_SAMPLES..=total / 2).find(|&n| {
        let at = running[n - 2];
        let band = PLATEAU_BAND * at;
        running[n - 1..2 * n - 1]
            .iter()
            .all(|s| (s - at).abs() <= band)
    })
}

fn spread_of(seen_m: &[Vector3<f64>], mean: &Vector3<f64>, rotation_rad: Option<f64>) -> Spread {
    let n = seen_m.len() as f64;
    let ss: f64 = seen_m.iter().map(|p| (p - mean).norm_squared()).sum();
    let running_position_m = running_spread(seen_m);
    let plateau_count = plateau_count(&running_position_m);
    Spread {
        position_m: (ss / (n - 1.0)).sqrt(),
        rotation_rad,
        running_position_m,
        plateau_count,
    }
}

fn check_lengths(kinematic: usize, seen: usize) -> Result<(), CacheError> {
    if kinematic != seen {
        return Err(CacheError::LengthMismatch { kinematic, seen });
    }
    if seen < MIN_CACHE_COUNT {
        return Err(CacheError::TooFew(seen));
    }
    Ok(())
}

/// Average point observations of one arm pose.
///
/// # Errors
/// [`CacheError`] for fewer than two observations or lists of different lengths.
pub fn average_points(
    kinematic_m: &[Vector3<f64>],
    seen_m: &[Vector3<f64>],
) -> Result<CachedCorrection, CacheError> {
    check_lengths(kinematic_m.len(), seen_m.len())?;
    let n = seen_m.len() as f64;
    let mean = |v: &[Vector3<f64>]| v.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let (kin, anchor) = (mean(kinematic_m), mean(seen_m));
    Ok(CachedCorrection {
        count: seen_m.len(),
        anchor_m: anchor,
        kinematic_position_m: kin,
        correction_m: kin - anchor,
        pose_correction: None,
        spread: spread_of(seen_m, &anchor, None),
    })
}

/// Average full-pose observations of one arm pose on SE(3).
///
/// # Errors
/// [`CacheError`] for fewer than two observations, lists of different lengths, or an SE(3)
/// mean that does not converge within `max_iterations` to `tolerance`.
pub fn average_poses(
    kinematic: &[Isometry3<f64>],
    seen: &[Isometry3<f64>],
    tolerance: f64,
    max_iterations: usize,
) -> Result<CachedCorrection, CacheError> {
    check_lengths(kinematic.len(), seen.len())?;
    let kin = se3_mean(kinematic, tolerance, max_iterations)?.pose;
    let vis = se3_mean(seen, tolerance, max_iterations)?.pose;
    let n = seen.len() as f64;
    let inv: UnitQuaternion<f64> = vis.rotation.inverse();
    let rotation_ss: f64 = seen
        .iter()
        .map(|t| so3_log(&(inv * t.rotation)).norm_squared())
        .sum();
    let positions: Vec<Vector3<f64>> = seen.iter().map(|t| t.translation.vector).collect();
    let correction = PoseCorrection::between(&kin, &vis);
    Ok(CachedCorrection {
        count: seen.len(),
        anchor_m: vis.translation.vector,
        kinematic_position_m: kin.translation.vector,
        correction_m: correction.translation_m,
        pose_correction: Some(correction),
        spread: spread_of(
            &positions,
            &vis.translation.vector,
            Some((rotation_ss / (n - 1.0)).sqrt()),
        ),
    })
}
