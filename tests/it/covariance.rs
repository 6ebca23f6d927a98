//! The covariance of every correction vector: stereo (pixel σ through the cameras) plus
//! kinematics (joint-reading σ through the arm), checked against finite differences and
//! Monte Carlo, and carried through the service.

use crate::common;

use epec::epec::pose::{PoseObservationInput, observe_pose, project_corners};
use epec::epec::{Flag, ObservationInput, QualitySettings, observe};
use epec::geometry::stereo::{StereoSettings, triangulate_pixels};
use epec::models::arm_json::ArmModelDoc;
use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use reqwest::StatusCode;
use serde_json::{Value, json};

const Q: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

/// `Σ J_i·J_iᵀ·σ_i²` with `J_i` by central differences (step h).
fn by_differences<const N: usize>(
    f: impl Fn(&[f64; N]) -> Vector3<f64>,
    x: [f64; N],
    sigma: [f64; N],
    h: f64,
) -> Matrix3<f64> {
    let mut cov = Matrix3::zeros();
    for i in 0..N {
        let (mut a, mut b) = (x, x);
        a[i] += h;
        b[i] -= h;
        let d = (f(&a) - f(&b)) / (2.0 * h);
        cov += d * d.transpose() * sigma[i].powi(2);
    }
    cov
}

fn rel_err(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn a_point_vector_covariance_is_stereo_plus_kinematics() {
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let p = arm.forward("turret", &Q).expect("fk").position_m;
    let (lp, rp) = (l.project_point(&p).unwrap(), r.project_point(&p).unwrap());
    let sigma_px = 0.3;
    let settings = QualitySettings {
        sigma_px,
        ..QualitySettings::default()
    };
    let input = ObservationInput {
        joints_rad: Q.to_vec(),
        fiducial: "turret".into(),
        left_pixel: lp,
        right_pixel: rp,
    };
    let obs = observe(&arm, &l, &r, &input, &settings).expect("observes");
    // Stereo: the triangulated point's derivatives by the four pixel coordinates.
    let tri = |x: &[f64; 4]| {
        triangulate_pixels(
            &l,
            &r,
            &Vector2::new(x[0], x[1]),
            &Vector2::new(x[2], x[3]),
            &StereoSettings::default(),
        )
        .expect("triangulates")
        .point_m
    };
    let stereo = by_differences(tri, [lp.x, lp.y, rp.x, rp.y], [sigma_px; 4], 1e-3);
    // Kinematics: the fiducial's derivatives by the joints, 1 mrad each (the default).
    let fk = |q: &[f64; 5]| arm.forward("turret", q).expect("fk").position_m;
    let kin = by_differences(fk, Q, [0.001; 5], 1e-6);
    // Central differences are exact to O(h²): 1e-3 px on pixels that move the point by
    // millimetres, 1e-6 rad on a metre-long arm; 1e-4 relative leaves room for the camera
    // models' iterative inverses (converged to about 1e-12).
    assert!(
        rel_err(&obs.covariance_m2, &(stereo + kin)) < 1e-4,
        "{} vs {}",
        obs.covariance_m2,
        stereo + kin
    );
    // Both parts matter here: the stereo range error dominates, the kinematic part is
    // about a millimetre.
    assert!(stereo.trace().sqrt() > 0.002 && kin.trace().sqrt() > 3e-4);
    // A zero vector, exactly what the cameras see, is no better than nothing.
    assert!(
        obs.flags
            .iter()
            .any(|f| matches!(f, Flag::NotSignificant { .. }))
    );
    assert!(obs.accepted(), "not_significant warns, it does not reject");
}

/// The tag arm, the front hazcams, and the tag's corners as the cameras see it at `Q`.
fn tag_in_view() -> (
    epec::geometry::kinematics::ArmModel,
    epec::geometry::camera::CameraModel,
    epec::geometry::camera::CameraModel,
    Vec<epec::epec::pose::CornerPixels>,
) {
    let doc: ArmModelDoc = serde_json::from_value(common::tag_arm_doc()).expect("doc");
    let arm = doc.to_model().expect("arm");
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let fk = arm.forward("tag", &Q).expect("fk");
    let truth = Isometry3::from_parts(
        Translation3::from(fk.position_m),
        UnitQuaternion::from_matrix(&fk.rotation),
    );
    let layout = arm.tool("tag").expect("tag").corners_m.clone();
    let clean = project_corners(&l, &r, &truth, &layout).expect("in view");
    (arm, l, r, clean)
}

#[test]
fn a_full_pose_vector_covariance_matches_its_scatter() {
    let (arm, l, r, clean) = tag_in_view();
    let sigma_px = 0.5;
    let settings = QualitySettings {
        sigma_px,
        ..QualitySettings::default()
    };
    let input = |corners| PoseObservationInput {
        joints_rad: Q.to_vec(),
        fiducial: "tag".into(),
        corners,
    };
    let predicted = observe_pose(&arm, &l, &r, &input(clean.clone()), &settings)
        .expect("observes")
        .observation
        .covariance_m2;
    let kin = arm.position_covariance("tag", &Q).expect("kinematics");
    let stereo = predicted - kin;
    // Monte Carlo: the fitted origin's scatter under N(0, σ) on every pixel coordinate.
    let noise = Normal::new(0.0, sigma_px).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let n = 400;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let mut px = clean.clone();
        for c in &mut px {
            for v in [&mut c.left_px, &mut c.right_px] {
                v.x += noise.sample(&mut rng);
                v.y += noise.sample(&mut rng);
            }
        }
        let o = observe_pose(&arm, &l, &r, &input(px), &settings).expect("observes");
        points.push(o.stereo_pose.translation.vector);
    }
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n as f64;
    let scatter = points.iter().fold(Matrix3::zeros(), |a, p| {
        a + (p - mean) * (p - mean).transpose()
    }) / (n as f64 - 1.0);
    // The trace of a sample covariance of 400 draws scatters by about √(2/400) ≈ 7 % when
    // one axis dominates (the range); ±25 % is over three of those, and the linearization
    // of the fit at 0.5 px adds well under that.
    let ratio = scatter.trace() / stereo.trace();
    assert!(
        (0.75..=1.25).contains(&ratio),
        "scatter/predicted = {ratio}"
    );
    // The major axes agree in direction too (cosine of the leading eigenvectors).
    let major = |m: &Matrix3<f64>| {
        let e = m.symmetric_eigen();
        e.eigenvectors.column(e.eigenvalues.imax()).into_owned()
    };
    assert!(major(&scatter).dot(&major(&stereo)).abs() > 0.95);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn vectors_carry_their_covariance_and_the_pair_sets_the_pixel_sigma() {
    let server = common::Serve::start();
    let api = server.api();
    let post = |path: &str, body: Value| {
        let req = api.post(server.url(path)).json(&body);
        async move {
            let r = req.send().await.expect("request");
            let st = r.status();
            (st, r.json::<Value>().await.unwrap_or(Value::Null))
        }
    };
    let (st, a) = post("/v1/rovers/mer-b/observations", common::observation(698)).await;
    assert_eq!(st, StatusCode::CREATED, "{a}");
    let cov = |v: &Value| Matrix3::from_fn(|i, j| v["covariance_m2"][i][j].as_f64().unwrap());
    let ca = cov(&a);
    assert_eq!(ca, ca.transpose());
    let sigma: Vec<f64> = a["sigma_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(sigma[0] >= sigma[1] && sigma[1] >= sigma[2] && sigma[2] > 0.0);
    assert!((sigma.iter().map(|s| s * s).sum::<f64>() - ca.trace()).abs() < 1e-15);
    // The same pixels through a pair that states 0.6 px: Σ(σ) = σ²·A + K.
    let pair: Value = {
        let r = api
            .get(server.url("/v1/rovers/mer-b"))
            .send()
            .await
            .unwrap()
            .json::<Value>()
            .await
            .unwrap();
        r["stereo_pairs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "front_hazcam")
            .unwrap()
            .clone()
    };
    assert_eq!(pair["pixel_sigma_px"], json!(0.3));
    let (st, p2) = post(
        "/v1/rovers/mer-b/stereo-pairs",
        json!({"name": "front_hazcam", "pixel_sigma_px": 0.6,
               "left": pair["left_model"], "right": pair["right_model"]}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{p2}");
    let (st, b) = post("/v1/rovers/mer-b/observations", common::observation(698)).await;
    assert_eq!(st, StatusCode::CREATED, "{b}");
    let cb = cov(&b);
    let stereo_unit = (cb - ca) / (0.36 - 0.09);
    let kin = ca - stereo_unit * 0.09;
    let arm = builtin_rover("mer-b").unwrap().arm;
    let fk = |q: &[f64; 5]| arm.forward("turret", q).expect("fk").position_m;
    let expected_kin = by_differences(fk, Q, [0.001; 5], 1e-6);
    // The split recovers the kinematic part to the rounding of the differences of two
    // millimetre-squared matrices (about 1e-12 relative of the stereo part).
    assert!(
        rel_err(&kin, &expected_kin) < 1e-3,
        "{kin} vs {expected_kin}"
    );
    // History answers carry the same.
    let page: Value = api
        .get(server.url("/v1/rovers/mer-b/corrections"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(page["items"][0]["covariance_m2"], a["covariance_m2"]);
    assert_eq!(page["items"][1]["sigma_m"], b["sigma_m"]);
    // The detector's report: any saturated pixel rejects the vector, with its reason.
    let mut glint = common::observation(701);
    glint["detector"] = json!({"saturation_fraction": 0.02, "contrast": 0.8, "score": 0.93});
    let (st, g) = post("/v1/rovers/mer-b/observations", glint.clone()).await;
    assert_eq!(st, StatusCode::CREATED, "{g}");
    assert_eq!(g["accepted"], json!(false));
    assert_eq!(g["flags"][0]["code"], json!("saturated"), "{}", g["flags"]);
    assert_eq!(g["detector"], glint["detector"]);
    let back: Value = api
        .get(server.url(&format!("/v1/observations/{}", g["id"])))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(back["detector"], glint["detector"]);
    let mut clean = common::observation(701);
    clean["detector"] = json!({"saturation_fraction": 0.0, "contrast": 0.8});
    let (st, c) = post("/v1/rovers/mer-b/observations", clean).await;
    assert_eq!(st, StatusCode::CREATED, "{c}");
    assert!(
        c["flags"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["code"] != "saturated")
    );
    for bad in [
        json!({"saturation_fraction": 1.5}),
        json!({"contrast": -0.1}),
        json!({"glare": 1}),
    ] {
        let mut o = common::observation(701);
        o["detector"] = bad;
        let (st, p) = post("/v1/rovers/mer-b/observations", o).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    }
    // Placements may weigh idw sources by inverse covariance; the plan says which it did.
    let mut plan = common::plan("idw by covariance");
    plan["policy"] = json!("idw");
    plan["idw_weighting"] = json!("inverse_covariance");
    let (st, p) = post("/v1/rovers/mer-b/placements", plan.clone()).await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
    assert_eq!(
        p["correction"]["weighting"],
        json!("inverse_covariance"),
        "{}",
        p["correction"]
    );
    let shares: f64 = p["correction"]["sources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["weight"].as_f64().unwrap())
        .sum();
    assert!((shares - 1.0).abs() < 1e-12);
    plan["policy"] = json!("nearest");
    let (st, p) = post("/v1/rovers/mer-b/placements", plan).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    // A pair's σ out of range is refused.
    for bad in [0.0, -1.0, 11.0] {
        let (st, p) = post(
            "/v1/rovers/mer-b/stereo-pairs",
            json!({"name": "front_hazcam", "pixel_sigma_px": bad,
                   "left": pair["left_model"], "right": pair["right_model"]}),
        )
        .await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    }
}

#[test]
fn the_ray_gap_rejects_honest_tags_at_its_rate_per_observation_not_per_corner() {
    // 20,000 honest four-corner sightings of the tag at 0.5 px (the σ the settings state),
    // with the fixed floor out of the way so that the σ-scaled limit decides. The gate is
    // meant to reject 0.1 % of honest observations: 20 expected, binomial SD 4.5, so
    // 20 ± 3 SD (7 to 33) holds unless the per-corner level is wrong; testing each corner
    // at 0.1 % (3.29 σ) would reject 1 − 0.999⁴ ≈ 0.4 %, about 80.
    use epec::epec::observation::ray_gap_sigmas;
    assert!((ray_gap_sigmas(1) - 3.2905).abs() < 1e-3);
    assert!((ray_gap_sigmas(4) - 3.6623).abs() < 1e-3);
    let (arm, l, r, clean) = tag_in_view();
    let sigma_px = 0.5;
    let settings = QualitySettings {
        sigma_px,
        max_ray_gap_m: 1e-6,
        ..QualitySettings::default()
    };
    let noise = Normal::new(0.0, sigma_px).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
    const TRIALS: usize = 20_000;
    let (mut observed, mut rejected) = (0usize, 0usize);
    for _ in 0..TRIALS {
        let mut px = clean.clone();
        for c in &mut px {
            for v in [&mut c.left_px, &mut c.right_px] {
                v.x += noise.sample(&mut rng);
                v.y += noise.sample(&mut rng);
            }
        }
        let input = PoseObservationInput {
            joints_rad: Q.to_vec(),
            fiducial: "tag".into(),
            corners: px,
        };
        let o = observe_pose(&arm, &l, &r, &input, &settings).expect("observes");
        observed += 1;
        rejected += usize::from(
            o.observation
                .flags
                .iter()
                .any(|f| matches!(f, Flag::RayGapLarge { .. })),
        );
    }
    assert_eq!(observed, TRIALS);
    eprintln!("ray gap: {rejected} of {TRIALS} honest tags rejected");
    assert!((7..=33).contains(&rejected), "{rejected} of {TRIALS}");
}
