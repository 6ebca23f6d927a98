//! Stereo triangulation on synthetic pairs.

use crate::common;

use epec::geometry::camera::{CameraKind, CameraModel, CameraVectors};
use epec::geometry::stereo::{
    StereoSettings, position_covariance, ray_gap_sigma_m, triangulate_pixels,
};
use epec::models::builtin::builtin_pair;
use nalgebra::{Matrix3, Vector2, Vector3};

/// Two identical CAHV cameras 0.10 m apart along y, looking along +x.
fn cahv_pair() -> (CameraModel, CameraModel) {
    let a = Vector3::new(1.0, 0.0, 0.0);
    let make = |y: f64| {
        CameraModel::new(
            CameraKind::Cahv,
            CameraVectors {
                c: Vector3::new(0.0, y, 0.0),
                a,
                h: Vector3::new(0.0, 500.0, 0.0) + a * 512.0,
                v: Vector3::new(0.0, 0.0, 500.0) + a * 512.0,
                o: a,
                r: Vector3::zeros(),
                e: Vector3::zeros(),
            },
            Some([1024, 1024]),
        )
        .expect("valid")
    };
    (make(-0.05), make(0.05))
}

#[test]
fn a_projected_point_triangulates_back_exactly_through_the_real_hazcams() {
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    for p in [
        Vector3::new(1.2, 0.0, 0.5),
        Vector3::new(1.0, -0.3, 0.6),
        Vector3::new(1.5, 0.4, 0.3),
    ] {
        let lp = l.project_point(&p).expect("left sees it");
        let rp = r.project_point(&p).expect("right sees it");
        let t =
            triangulate_pixels(&l, &r, &lp, &rp, &StereoSettings::default()).expect("triangulates");
        assert!((t.point_m - p).norm() < 1e-9, "{} vs {p}", t.point_m);
        assert!(t.ray_gap_m < 1e-9);
        // Ranges are distances along each ray to the point.
        assert!((t.range_left_m - (p - l.center_m()).norm()).abs() < 1e-3);
    }
}

fn largest_sigma(cov: &Matrix3<f64>) -> f64 {
    cov.symmetric_eigenvalues().max().sqrt()
}

#[test]
fn position_error_under_pixel_noise_grows_with_the_square_of_range() {
    let (l, r) = cahv_pair();
    let settings = StereoSettings::default();
    let sigma_at = |range: f64| {
        let p = Vector3::new(range, 0.0, 0.0);
        let lp = l.project_point(&p).expect("visible");
        let rp = r.project_point(&p).expect("visible");
        largest_sigma(&position_covariance(&l, &r, &lp, &rp, 0.5, &settings).expect("ok"))
    };
    // Closed form for a rectified pair: σ_range = Z²·σ_d / (f·b) with disparity noise
    // σ_d = √2·σ_px.
    for range in [0.5, 1.0, 2.0, 4.0] {
        let expected = range * range * (2f64.sqrt() * 0.5) / (500.0 * 0.10);
        let got = sigma_at(range);
        assert!(
            (got / expected - 1.0).abs() < 0.02,
            "range {range}: σ {got} vs {expected}"
        );
    }
    let ratio = sigma_at(2.0) / sigma_at(1.0);
    assert!(
        (ratio - 4.0).abs() < 0.05,
        "doubling range scaled σ by {ratio}"
    );
}

#[test]
fn monte_carlo_scatter_matches_the_predicted_covariance() {
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let settings = StereoSettings::default();
    let p = Vector3::new(1.25, 0.05, 0.45);
    let lp = l.project_point(&p).expect("visible");
    let rp = r.project_point(&p).expect("visible");
    let predicted = position_covariance(&l, &r, &lp, &rp, 0.3, &settings).expect("ok");
    // A deterministic Gaussian sampler (Box–Muller on a fixed LCG).
    let mut noise = common::Gaussian::new(0x2545F4914F6CDD1D);
    let n = 4000;
    let mut samples = Vec::with_capacity(n);
    for _ in 0..n {
        let dl = noise.pixel(0.3);
        let dr = noise.pixel(0.3);
        let t = triangulate_pixels(&l, &r, &(lp + dl), &(rp + dr), &settings).expect("ok");
        samples.push(t.point_m);
    }
    let mean = samples.iter().fold(Vector3::zeros(), |a, s| a + s) / n as f64;
    let cov = samples.iter().fold(Matrix3::zeros(), |a, s| {
        a + (s - mean) * (s - mean).transpose()
    }) / (n - 1) as f64;
    let (sp, sm) = (largest_sigma(&predicted), largest_sigma(&cov));
    assert!(
        (sm / sp - 1.0).abs() < 0.08,
        "sampled σ {sm} vs predicted {sp}"
    );
    assert!((cov.trace() / predicted.trace() - 1.0).abs() < 0.08);
}

#[test]
fn half_a_pixel_of_disparity_moves_a_hazcam_point_by_millimetres() {
    // docs/cameras.md: at 0.6–0.7 m, 0.5 px of disparity error moves the point 3–6 mm
    // (Z²·σ_d/(f·b) with f ≈ 455 px and b = 0.10 m gives 4.0–5.4 mm).
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let settings = StereoSettings::default();
    let c = (l.center_m() + r.center_m()) * 0.5;
    let axis = l.vectors().a;
    for range in [0.6, 0.7] {
        let p = c + axis * range;
        let lp = l.project_point(&p).expect("visible");
        let rp = r.project_point(&p).expect("visible");
        let moved = triangulate_pixels(&l, &r, &lp, &(rp + Vector2::new(0.5, 0.0)), &settings)
            .expect("ok")
            .point_m;
        let d = (moved - p).norm();
        assert!((0.003..=0.006).contains(&d), "range {range}: moved {d} m");
    }
}

#[test]
fn the_ray_gap_sigma_of_a_rectified_pair_is_root_two_sigma_range_over_focal_length() {
    // Noise across the epipolar lines (image rows here) turns the two rays apart in the
    // vertical plane by σ/f radians each, so the gap moves by R·(δv_L − δv_R)/f: σ·√2·R/f.
    // Noise along the rows moves the closest points along the rays and leaves the gap
    // unchanged to first order. The points sit at most 0.05/Z rad off either axis, where
    // the per-pixel angle differs from 1/f by cos²θ ≥ 0.9975: 0.5 % covers it.
    let (l, r) = cahv_pair();
    let settings = StereoSettings::default();
    let (sigma_px, f_px) = (0.3, 500.0);
    for z in [1.0, 2.0, 4.0] {
        let p = Vector3::new(z, 0.0, 0.0);
        let lp = l.project_point(&p).expect("visible");
        let rp = r.project_point(&p).expect("visible");
        let s = ray_gap_sigma_m(&l, &r, &lp, &rp, sigma_px, &settings).expect("ok");
        let range = (z * z + 0.05f64 * 0.05).sqrt();
        let expected = std::f64::consts::SQRT_2 * sigma_px * range / f_px;
        assert!(
            (s / expected - 1.0).abs() < 0.005,
            "Z {z}: {s} vs {expected}"
        );
    }
    assert!(
        ray_gap_sigma_m(
            &l,
            &r,
            &Vector2::zeros(),
            &Vector2::zeros(),
            -1.0,
            &settings
        )
        .is_err()
    );
}

#[test]
fn monte_carlo_ray_gaps_match_the_predicted_sigma() {
    // E[gap²] = σ_gap² for a Gaussian signed gap; over 4,000 draws the RMS has a relative
    // standard error of 1/√(2n) = 1.1 %, so 5 % is over four of them.
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let settings = StereoSettings::default();
    let p = Vector3::new(1.25, 0.05, 0.45);
    let lp = l.project_point(&p).expect("visible");
    let rp = r.project_point(&p).expect("visible");
    let sigma_px = 0.5;
    let predicted = ray_gap_sigma_m(&l, &r, &lp, &rp, sigma_px, &settings).expect("ok");
    let mut noise = common::Gaussian::new(0x5DEECE66D);
    let n = 4000;
    let mut sum_sq = 0.0;
    for _ in 0..n {
        let dl = noise.pixel(sigma_px);
        let dr = noise.pixel(sigma_px);
        let t = triangulate_pixels(&l, &r, &(lp + dl), &(rp + dr), &settings).expect("ok");
        sum_sq += t.ray_gap_m * t.ray_gap_m;
    }
    let rms = (sum_sq / n as f64).sqrt();
    assert!(
        (rms / predicted - 1.0).abs() < 0.05,
        "RMS {rms} vs predicted {predicted}"
    );
}
