//! Full-pose fiducials and cached corrections in the engine: the fitted pose of a square
//! tag against closed forms, the gates on a doubtful fit, the 1/√n shrink of an averaged
//! pose under corner noise, and the running spread behind a cache's plateau count.

use crate::common;

use epec::epec::QualitySettings;
use epec::epec::cache::{average_points, average_poses, plateau_count, running_spread};
use epec::epec::pose::{
    CornerPixels, PoseObservationError, PoseObservationInput, observe_pose, project_corners,
};
use epec::geometry::camera::CameraModel;
use epec::geometry::kinematics::ArmModel;
use epec::geometry::se3::so3_log;
use epec::models::arm_json::ArmModelDoc;
use epec::models::builtin::builtin_pair;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const Q: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

fn setup() -> (ArmModel, CameraModel, CameraModel) {
    let doc: ArmModelDoc = serde_json::from_value(common::tag_arm_doc()).expect("doc");
    let arm = doc.to_model().expect("valid arm");
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    (arm, l, r)
}

fn kinematic_pose(arm: &ArmModel) -> Isometry3<f64> {
    let fk = arm.forward("tag", &Q).expect("fk");
    Isometry3::from_parts(
        Translation3::from(fk.position_m),
        UnitQuaternion::from_matrix(&fk.rotation),
    )
}

/// Where the tag really is: the kinematic pose turned by 0.02 rad about an oblique axis
/// through its origin and moved by EPEC Table 3's attempt-1 vector, negated (vision sees
/// the fiducial at `p_kin − c`).
fn true_pose(kin: &Isometry3<f64>) -> (Isometry3<f64>, UnitQuaternion<f64>, Vector3<f64>) {
    let turn = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.5, 0.8).normalize() * 0.02);
    let c = Vector3::new(-0.00499736, -0.00470137, -0.00100508);
    let truth = Isometry3::from_parts(
        Translation3::from(kin.translation.vector - c),
        turn * kin.rotation,
    );
    (truth, turn, c)
}

fn az_el(r: &nalgebra::Matrix3<f64>) -> (f64, f64) {
    let z = r.column(2);
    (z.y.atan2(z.x), z.z.atan2(z.x.hypot(z.y)))
}

fn layout(arm: &ArmModel) -> Vec<Vector3<f64>> {
    arm.tool("tag").expect("tag").corners_m.clone()
}

fn input(corners: Vec<CornerPixels>) -> PoseObservationInput {
    PoseObservationInput {
        joints_rad: Q.to_vec(),
        fiducial: "tag".into(),
        corners,
    }
}

#[test]
fn noise_free_corners_recover_the_pose_exactly() {
    let (arm, l, r) = setup();
    let kin = kinematic_pose(&arm);
    let (truth, turn, c) = true_pose(&kin);
    let pixels = project_corners(&l, &r, &truth, &layout(&arm)).expect("in view");
    let obs =
        observe_pose(&arm, &l, &r, &input(pixels), &QualitySettings::default()).expect("observes");
    // The camera models round-trip a point to about 1e-10 m, so the fit is exact to 1e-9.
    assert!(
        (obs.stereo_pose.translation.vector - truth.translation.vector).norm() < 1e-9,
        "{}",
        obs.stereo_pose.translation.vector - truth.translation.vector
    );
    let rot_err = so3_log(&(obs.stereo_pose.rotation.inverse() * truth.rotation)).norm();
    assert!(rot_err < 1e-9, "rotation off by {rot_err} rad");
    assert!(
        obs.corners
            .iter()
            .all(|k| k.fit_residual_m < 1e-9 && k.ray_gap_m < 1e-9)
    );
    assert!(obs.observation.accepted(), "{:?}", obs.observation.flags);
    // Closed forms: translation is c; rotation R_kin·R_trueᵀ is the turn undone.
    assert!((obs.correction.translation_m - c).norm() < 1e-9);
    assert!((obs.observation.correction_m - c).norm() < 1e-9);
    assert!((obs.correction.angle_rad() - 0.02).abs() < 1e-9);
    let undo = UnitQuaternion::from_rotation_matrix(&obs.correction.rotation) * turn;
    assert!(so3_log(&undo).norm() < 1e-9);
    // Pointing: azimuth and elevation of the z-axis, kinematic minus true.
    let (az_k, el_k) = az_el(&kin.rotation.to_rotation_matrix().into_inner());
    let (az_t, el_t) = az_el(&truth.rotation.to_rotation_matrix().into_inner());
    let [daz, del] = obs.correction.pointing_correction_rad;
    assert!((daz - (az_k - az_t)).abs() < 1e-9 && (del - (el_k - el_t)).abs() < 1e-9);
    assert!(
        daz.abs() > 1e-3 || del.abs() > 1e-3,
        "the turn changes the pointing"
    );
    // The corrected pointing of the seen one is the kinematic one.
    let (az, el) = obs.correction.corrected_pointing(az_t, el_t);
    assert!((az - az_k).abs() < 1e-9 && (el - el_k).abs() < 1e-9);
    // The rigid map x ↦ t_vis + c + R·(x − t_vis) carries every seen corner onto the
    // kinematic one.
    let t_vis = obs.stereo_pose.translation.vector;
    for m in layout(&arm) {
        let seen = (truth * Point3::from(m)).coords;
        let mapped = t_vis + c + obs.correction.rotation * (seen - t_vis);
        assert!((mapped - (kin * Point3::from(m)).coords).norm() < 1e-9);
    }
}

#[test]
fn doubtful_fits_are_flagged_and_impossible_ones_refused() {
    let (arm, l, r) = setup();
    let kin = kinematic_pose(&arm);
    let (truth, _, _) = true_pose(&kin);
    let pixels = project_corners(&l, &r, &truth, &layout(&arm)).expect("in view");
    let settings = QualitySettings::default();

    // Two corners swapped: no rigid motion of the square meets them; the worst corner is
    // about half a diagonal (2.8 cm · ½ ≈ 1.4 cm) off, far over the 5 mm gate.
    let mut swapped = pixels.clone();
    swapped.swap(0, 1);
    let obs = observe_pose(&arm, &l, &r, &input(swapped), &settings).expect("fits");
    let codes: Vec<&str> = obs.observation.flags.iter().map(|f| f.code()).collect();
    assert!(codes.contains(&"fit_residual_large"), "{codes:?}");
    assert!(!obs.observation.accepted());

    // Corners given one place round: a perfect fit, but the square turned by π/2.
    let mut rotated = pixels.clone();
    rotated.rotate_left(1);
    let obs = observe_pose(&arm, &l, &r, &input(rotated), &settings).expect("fits");
    assert!(obs.fit_rms_residual_m < 1e-9);
    let codes: Vec<&str> = obs.observation.flags.iter().map(|f| f.code()).collect();
    assert!(codes.contains(&"pointing_implausible"), "{codes:?}");
    assert!((obs.correction.angle_rad() - std::f64::consts::FRAC_PI_2).abs() < 0.05);

    // One corner's right pixel 8 px off vertically: its rays miss by millimetres.
    let mut gap = pixels.clone();
    gap[2].right_px.y += 8.0;
    let obs = observe_pose(&arm, &l, &r, &input(gap), &settings).expect("fits");
    assert!(obs.corners[2].ray_gap_m > 0.002 && obs.corners[0].ray_gap_m < 1e-9);
    assert!((obs.observation.ray_gap_m - obs.corners[2].ray_gap_m).abs() < 1e-15);
    let codes: Vec<&str> = obs.observation.flags.iter().map(|f| f.code()).collect();
    assert_eq!(
        codes.iter().filter(|c| **c == "ray_gap_large").count(),
        1,
        "{codes:?}"
    );

    // Wrong count, and a fiducial without a layout.
    let three = input(pixels[..3].to_vec());
    assert!(matches!(
        observe_pose(&arm, &l, &r, &three, &settings),
        Err(PoseObservationError::CornerCount {
            expected: 4,
            got: 3,
            ..
        })
    ));
    let mut point = input(pixels);
    point.fiducial = "turret".into();
    assert!(matches!(
        observe_pose(&arm, &l, &r, &point, &settings),
        Err(PoseObservationError::NoLayout(_))
    ));
}

#[test]
fn corner_layouts_are_validated_in_the_arm_model() {
    let with = |corners: serde_json::Value, kind: &str| {
        let mut doc = common::tag_arm_doc();
        let tag = doc["tools"].as_array_mut().unwrap().last_mut().unwrap();
        tag["corners"] = corners;
        tag["kind"] = serde_json::json!(kind);
        serde_json::from_value::<ArmModelDoc>(doc)
            .map_err(|e| e.to_string())
            .and_then(|d| d.to_model().map_err(|e| e.to_string()))
    };
    let points =
        serde_json::json!({"points_m": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.001]]});
    let arm = with(points.clone(), "fiducial").expect("three points are a layout");
    assert_eq!(arm.tool("tag").unwrap().corners_m.len(), 3);
    for (corners, kind, needle) in [
        (points, "instrument", "only a fiducial"),
        (
            serde_json::json!({"square_side_m": 0.0}),
            "fiducial",
            "square_side_m",
        ),
        (
            serde_json::json!({"square_side_m": 40.0}),
            "fiducial",
            "square_side_m",
        ),
        (
            serde_json::json!({"square_side_m": 0.04, "points_m": [[0, 0, 0]]}),
            "fiducial",
            "exactly one",
        ),
        (
            serde_json::json!({"points_m": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]}),
            "fiducial",
            "3 to 64",
        ),
        (
            serde_json::json!({"points_m": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0]]}),
            "fiducial",
            "collinear",
        ),
        (
            serde_json::json!({"points_m": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.01, 0.0, 0.0]]}),
            "fiducial",
            "same point",
        ),
    ] {
        let err = with(corners.clone(), kind).expect_err(&corners.to_string());
        assert!(err.contains(needle), "{corners}: {err}");
    }
}

/// One noisy observation of the tag at its true pose: each corner pixel coordinate off by
/// N(0, σ).
fn noisy_seen_pose(
    arm: &ArmModel,
    cams: &(CameraModel, CameraModel),
    clean: &[CornerPixels],
    noise: &Normal<f64>,
    rng: &mut ChaCha8Rng,
) -> Isometry3<f64> {
    let mut px = clean.to_vec();
    for c in &mut px {
        for v in [&mut c.left_px, &mut c.right_px] {
            v.x += noise.sample(rng);
            v.y += noise.sample(rng);
        }
    }
    let obs = observe_pose(
        arm,
        &cams.0,
        &cams.1,
        &input(px),
        &QualitySettings::default(),
    )
    .expect("observes");
    // Honest noise passes the fit gates: refined corners land within about 1.5 px of their
    // pixels at 0.5 px of noise (six pixel σ would be needed for 3 px), and the tilt
    // scatter (about 0.02 rad) is ten times below the 0.2 rad bound.
    for f in &obs.observation.flags {
        assert!(
            !matches!(f.code(), "fit_residual_large" | "pointing_implausible"),
            "{}",
            f.message()
        );
    }
    obs.stereo_pose
}

#[test]
fn the_averaged_pose_error_shrinks_like_one_over_root_n() {
    let (arm, l, r) = setup();
    let kin = kinematic_pose(&arm);
    let (truth, _, _) = true_pose(&kin);
    let clean = project_corners(&l, &r, &truth, &layout(&arm)).expect("in view");
    let cams = (l, r);
    // 0.5 px: the pixel noise the service assumes for every sighting (its predicted σ).
    let noise = Normal::new(0.0, 0.5).expect("normal");
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let trials = 300;
    let mut rms = Vec::new();
    for n in [2usize, 8, 32] {
        let (mut ss_t, mut ss_r) = (0.0, 0.0);
        for _ in 0..trials {
            let seen: Vec<Isometry3<f64>> = (0..n)
                .map(|_| noisy_seen_pose(&arm, &cams, &clean, &noise, &mut rng))
                .collect();
            let cached = average_poses(&vec![kin; n], &seen, 1e-12, 100).expect("converges");
            let pc = cached.pose_correction.expect("pose");
            // The averaged seen pose, rebuilt from the correction: t_vis = t_kin − c.
            let t_err = (kin.translation.vector - cached.correction_m) - truth.translation.vector;
            let r_vis = pc.rotation.inverse() * kin.rotation.to_rotation_matrix();
            let r_err =
                so3_log(&(UnitQuaternion::from_rotation_matrix(&r_vis).inverse() * truth.rotation))
                    .norm();
            ss_t += t_err.norm_squared();
            ss_r += r_err * r_err;
        }
        rms.push(((ss_t / trials as f64).sqrt(), (ss_r / trials as f64).sqrt()));
    }
    // From n = 2 to 32 the error should fall by √16 = 4. Each RMS is over 300 trials, so
    // it scatters by about 1/√(2·300) ≈ 4 % (one dominant axis: range, or the out-of-plane
    // tilt); a ratio of two by about 6 %, and triangulation's second-order range bias
    // (about (σ_disparity/disparity)² of the range, under 0.1 of the n = 32 error) pulls it
    // down by under 1 %. Accepting 4 ± 25 % is four standard deviations wide, and still
    // far from 1/n (16) or n^(−1/4) (2).
    for (what, a, b, c) in [
        ("translation", rms[0].0, rms[1].0, rms[2].0),
        ("rotation", rms[0].1, rms[1].1, rms[2].1),
    ] {
        let ratio = a / c;
        assert!(
            (3.0..=5.0).contains(&ratio),
            "{what}: {a} → {b} → {c}, ratio {ratio}"
        );
        // Each factor of 4 in n halves it: 2 ± 25 %.
        for (x, y) in [(a, b), (b, c)] {
            assert!((1.5..=2.5).contains(&(x / y)), "{what}: {x} → {y}");
        }
    }
}

#[test]
fn the_running_spread_is_the_prefix_standard_deviation() {
    let pts: Vec<Vector3<f64>> = (0..12)
        .map(|i| {
            let x = f64::from(i);
            Vector3::new((x * 1.7).sin(), (x * 0.3).cos() * 2.0, x * x * 0.01)
        })
        .collect();
    let running = running_spread(&pts);
    assert_eq!(running.len(), 11);
    for (k, s) in running.iter().enumerate() {
        let n = k + 2;
        let mean = pts[..n].iter().fold(Vector3::zeros(), |a, p| a + p) / n as f64;
        let two_pass = (pts[..n]
            .iter()
            .map(|p| (p - mean).norm_squared())
            .sum::<f64>()
            / (n - 1) as f64)
            .sqrt();
        assert!((s - two_pass).abs() < 1e-12, "n = {n}: {s} vs {two_pass}");
    }
    // A spread of 2 up to n = 11 and 1 from n = 12 on: n = 10 and 11 see the step within
    // their horizon, n = 12 sees none through 24 readings.
    let step: Vec<f64> = (2..=41).map(|n| if n < 12 { 2.0 } else { 1.0 }).collect();
    assert_eq!(plateau_count(&step), Some(12));
    // Until 24 readings confirm it, no plateau.
    assert_eq!(plateau_count(&step[..22]), None);
    assert_eq!(plateau_count(&step[..23]), Some(12));
    // A spread still falling like 1/(n − 1) halves from n to 2n: it never plateaus.
    let falling: Vec<f64> = (0..200).map(|k| 1.0 / f64::from(k + 1)).collect();
    assert_eq!(plateau_count(&falling), None);
}

#[test]
fn the_plateau_of_pure_noise_does_not_move_as_more_is_collected() {
    // 300 seeds of 2,000 sightings of three-dimensional unit noise. The plateau depends on
    // the first 2n readings only, so once 20, 90 or 400 readings show one, 2,000 show the
    // same (judging against the final spread, the plateau's median was 14, 33 and 55 at
    // 20, 90 and 2,000 readings). And a spread that grows with the count (a settling arm
    // whose scatter rises as 1 + i with the reading i) shows none.
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let (mut seen_at, mut drifting_plateaus) = ([0usize; 3], 0usize);
    for seed in 0..300u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let noise: Vec<Vector3<f64>> = (0..2000).map(|_| Vector3::new(n(), n(), n())).collect();
        let running = running_spread(&noise);
        let full = plateau_count(&running);
        assert!(
            full.is_some(),
            "seed {seed}: 2,000 readings of noise plateau"
        );
        for (k, count) in [20usize, 90, 400].into_iter().enumerate() {
            if let Some(p) = plateau_count(&running[..count - 1]) {
                seen_at[k] += 1;
                assert_eq!(Some(p), full, "seed {seed}: {count} readings");
            }
        }
        let drifting: Vec<Vector3<f64>> = noise
            .iter()
            .enumerate()
            .map(|(i, p)| p * (1.0 + i as f64))
            .collect();
        let dp = plateau_count(&running_spread(&drifting));
        drifting_plateaus += usize::from(dp.is_some());
    }
    // Every seed's 90 readings confirm a plateau at 45 or before (pure noise's spread
    // changes by about 1/√(12n) = 9 % from n = 10 to 20, within the 10 % band more often
    // than not, and by 4 % from 45 to 90); the count is reported for the record.
    assert_eq!(seen_at[1], 300, "{seen_at:?}");
    assert_eq!(seen_at[2], 300, "{seen_at:?}");
    assert!(seen_at[0] > 0, "{seen_at:?}");
    eprintln!("plateaus seen at 20/90/400 readings: {seen_at:?}");
    // A scatter growing as the reading's index makes the spread of n readings grow as n
    // (its rms over the first n readings is n/√3 to within 10 % from n = 10): it doubles
    // from n to 2n, nine times the band. Only at n = 10 can chance hide that: the spread of
    // the first ten is dominated by their last few (about 8 degrees of freedom), and must
    // come out 1.8 times its expectation, P(χ²₈/8 > 3.2) ≈ 0.12 %. So at most 3 of 300
    // seeds (1 %, eight times that).
    eprintln!("drifting spreads with a plateau: {drifting_plateaus} of 300");
    assert!(drifting_plateaus <= 3, "{drifting_plateaus}");
}

#[test]
fn point_caches_average_positions_and_report_their_spread() {
    let kin = vec![Vector3::new(1.0, 0.0, 0.3); 3];
    let seen = vec![
        Vector3::new(1.004, 0.002, 0.300),
        Vector3::new(1.006, 0.000, 0.302),
        Vector3::new(1.005, 0.001, 0.301),
    ];
    let cached = average_points(&kin, &seen).expect("averages");
    assert_eq!(cached.count, 3);
    assert!((cached.anchor_m - Vector3::new(1.005, 0.001, 0.301)).norm() < 1e-15);
    assert!((cached.correction_m - Vector3::new(-0.005, -0.001, -0.001)).norm() < 1e-15);
    // Squared distances from the mean: 3e-6, 3e-6, 0 → √(6e-6 / 2).
    assert!((cached.spread.position_m - 3e-6_f64.sqrt()).abs() < 1e-15);
    assert!(cached.pose_correction.is_none() && cached.spread.rotation_rad.is_none());
    assert!(average_points(&kin[..1], &seen[..1]).is_err());
    assert!(average_points(&kin, &seen[..2]).is_err());
}
