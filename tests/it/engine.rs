//! The EPEC engine: corrections from observations, quality flags, vision-estimated tools.

use crate::common;

use epec::epec::observation::vision_estimated_position;
use epec::epec::{Flag, ObservationInput, QualitySettings, observe};
use epec::geometry::camera::CameraModel;
use epec::geometry::kinematics::ArmModel;
use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::{Vector2, Vector3};

fn setup() -> (ArmModel, CameraModel, CameraModel) {
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    (arm, l, r)
}

const Q: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

/// Pixels of a fiducial that really sits at `p_kin + offset`.
fn input_seen_at(
    arm: &ArmModel,
    l: &CameraModel,
    r: &CameraModel,
    offset: Vector3<f64>,
) -> (ObservationInput, Vector3<f64>) {
    let p_kin = arm.forward("turret", &Q).expect("fk").position_m;
    let truth = p_kin + offset;
    let input = ObservationInput {
        joints_rad: Q.to_vec(),
        fiducial: "turret".into(),
        left_pixel: l.project_point(&truth).expect("left sees it"),
        right_pixel: r.project_point(&truth).expect("right sees it"),
    };
    (input, p_kin)
}

#[test]
fn the_correction_is_kinematics_minus_vision() {
    let (arm, l, r) = setup();
    // Opportunity sol 698 attempt 1 (EPEC paper, Table 3): c = (−4.99736, −4.70137, −1.00508) mm,
    // so vision saw the fiducial at p_kin − c.
    let c = Vector3::new(-0.00499736, -0.00470137, -0.00100508);
    let (input, p_kin) = input_seen_at(&arm, &l, &r, -c);
    let obs = observe(&arm, &l, &r, &input, &QualitySettings::default()).expect("observes");
    assert!((obs.kinematic_position_m - p_kin).norm() < 1e-15);
    assert!((obs.correction_m - c).norm() < 1e-9, "{}", obs.correction_m);
    assert!((obs.correction_norm_m() - c.norm()).abs() < 1e-9);
    assert!(obs.ray_gap_m < 1e-9);
    assert!(obs.reprojection_residual_px.iter().all(|r| *r < 1e-6));
    assert!(obs.accepted(), "{:?}", obs.flags);
    assert!(obs.predicted_sigma_m > 1e-4 && obs.predicted_sigma_m < 0.02);
    // The vision-estimated position of any tool is FK(tool) − c.
    let mi = arm.forward("mi", &Q).expect("fk").position_m;
    let est = vision_estimated_position(&arm, "mi", &Q, &obs.correction_m).expect("fk");
    assert!((est - (mi - c)).norm() < 1e-9);
}

#[test]
fn inconsistent_pixels_are_flagged_by_the_ray_gap() {
    let (arm, l, r) = setup();
    let (mut input, _) = input_seen_at(&arm, &l, &r, Vector3::zeros());
    // 8 px vertical disagreement: the rays pass each other by millimetres.
    input.right_pixel.y += 8.0;
    let obs = observe(&arm, &l, &r, &input, &QualitySettings::default()).expect("observes");
    assert!(obs.ray_gap_m > 0.002, "gap {}", obs.ray_gap_m);
    assert!(
        obs.flags
            .iter()
            .any(|f| matches!(f, Flag::RayGapLarge { .. }))
    );
    assert!(!obs.accepted());
    assert!(obs.reprojection_residual_px.iter().any(|r| *r > 1.0));
}

#[test]
fn an_implausibly_large_correction_is_rejected() {
    let (arm, l, r) = setup();
    let (input, _) = input_seen_at(&arm, &l, &r, Vector3::new(0.05, 0.0, 0.0));
    let obs = observe(&arm, &l, &r, &input, &QualitySettings::default()).expect("observes");
    assert!(
        matches!(obs.flags.as_slice(), [Flag::CorrectionImplausible { .. }]),
        "{:?}",
        obs.flags
    );
    assert!(!obs.accepted());
}

#[test]
fn pixels_near_or_beyond_the_border_are_flagged() {
    let (arm, l, r) = setup();
    let (mut input, _) = input_seen_at(&arm, &l, &r, Vector3::zeros());
    let settings = QualitySettings {
        edge_margin_px: 2000.0,
        ..QualitySettings::default()
    };
    let obs = observe(&arm, &l, &r, &input, &settings).expect("observes");
    assert!(
        obs.flags
            .iter()
            .any(|f| matches!(f, Flag::NearImageEdge { eye: "left", .. }))
    );
    assert!(obs.accepted(), "near the edge warns, it does not reject");
    // A point 0.8 m along the left ray of pixel (−3, 500): just off the left image.
    let p = l
        .unproject(&Vector2::new(-3.0, 500.0))
        .expect("ray")
        .at(0.8);
    input.left_pixel = l.project_point(&p).expect("projects");
    input.right_pixel = r.project_point(&p).expect("projects");
    let obs = observe(&arm, &l, &r, &input, &QualitySettings::default()).expect("triangulates");
    assert!(
        obs.flags
            .iter()
            .any(|f| matches!(f, Flag::OutsideImage { eye: "left" })),
        "{:?}",
        obs.flags
    );
    assert!(!obs.accepted());
}

#[test]
fn unknown_fiducials_and_bad_joints_are_errors() {
    let (arm, l, r) = setup();
    let (mut input, _) = input_seen_at(&arm, &l, &r, Vector3::zeros());
    input.fiducial = "nope".into();
    assert!(observe(&arm, &l, &r, &input, &QualitySettings::default()).is_err());
    input.fiducial = "turret".into();
    input.joints_rad.pop();
    assert!(observe(&arm, &l, &r, &input, &QualitySettings::default()).is_err());
}

/// The ray-gap gate scales with the gap's predicted σ: honest sightings at 0.5 px are
/// rejected about once in a thousand (`RAY_GAP_SIGMAS` = 3.29), where a fixed 2 mm would
/// reject the share of gaps over 2 mm that the same σ predicts.
#[test]
fn honest_noisy_sightings_pass_the_ray_gap_gate_at_the_stated_rate() {
    use epec::epec::observation::RAY_GAP_SIGMAS;
    use epec::geometry::stereo::{StereoSettings, ray_gap_sigma_m};
    use statrs::distribution::{ContinuousCDF, Normal};
    let (arm, l, r) = setup();
    let (clean, _) = input_seen_at(&arm, &l, &r, Vector3::zeros());
    let sigma_px = 0.5;
    let settings = QualitySettings {
        sigma_px,
        ..QualitySettings::default()
    };
    let gap_sigma_m = ray_gap_sigma_m(
        &l,
        &r,
        &clean.left_pixel,
        &clean.right_pixel,
        sigma_px,
        &StereoSettings::default(),
    )
    .expect("ok");
    // The case the gate is for: here noise alone, not the 2 mm floor, sets the limit.
    assert!(
        RAY_GAP_SIGMAS * gap_sigma_m > settings.max_ray_gap_m,
        "{gap_sigma_m}"
    );
    let mut noise = common::Gaussian::new(0x9E37_79B9_7F4A_7C15);
    let n = 4000;
    let (mut rejected, mut over_2_mm) = (0u32, 0u32);
    for _ in 0..n {
        let mut input = clean.clone();
        input.left_pixel += noise.pixel(sigma_px);
        input.right_pixel += noise.pixel(sigma_px);
        let obs = observe(&arm, &l, &r, &input, &settings).expect("observes");
        if obs
            .flags
            .iter()
            .any(|f| matches!(f, Flag::RayGapLarge { .. }))
        {
            rejected += 1;
        }
        if obs.ray_gap_m > 0.002 {
            over_2_mm += 1;
        }
    }
    // 0.1 % of 4,000 is 4: Poisson(4) exceeds 12 with probability 1e-3 (and the limit at
    // each noisy sighting is within a percent of the clean one's).
    assert!(rejected <= 12, "rejected {rejected} of {n}");
    // What a fixed 2 mm would have rejected: P(|N(0, σ)| > 2 mm), within four binomial σ.
    let g = Normal::new(0.0, 1.0).expect("standard normal");
    let p = 2.0 * (1.0 - g.cdf(0.002 / gap_sigma_m));
    let (expected, sd) = (p * n as f64, (p * (1.0 - p) * n as f64).sqrt());
    assert!(
        (f64::from(over_2_mm) - expected).abs() < 4.0 * sd,
        "{over_2_mm} over 2 mm, expected {expected:.0} ± {sd:.0}"
    );
}
