//! Full-pose fiducials and cached corrections through the service and the command line:
//! a real `epec serve` on a real SQLite file, a 4 cm tag on Opportunity's turret (a new
//! arm-model version), corner pixels made with the library's projection.

use crate::common;

use std::process::{Command, Stdio};

use common::{BIN, Serve, get_json as get, post_json as post};
use epec::epec::pose::project_corners;
use epec::models::arm_json::ArmModelDoc;
use epec::models::builtin::builtin_pair;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use reqwest::StatusCode;
use serde_json::{Value, json};

pub(crate) const Q: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

/// EPEC Table 3's attempt-1 vector: vision sees the fiducial at `p_kin − c`.
const C: [f64; 3] = [-0.00499736, -0.00470137, -0.00100508];

/// The rotation between the kinematic and the true tag: 0.02 rad about an oblique axis.
fn turn() -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.5, 0.8).normalize() * 0.02)
}

/// The tag's kinematic pose at `q` and the corner pixels of the true tag.
pub(crate) fn corner_pixels(
    q: &[f64],
    noise: Option<(&Normal<f64>, &mut rand_chacha::ChaCha8Rng)>,
) -> Value {
    let doc: ArmModelDoc = serde_json::from_value(common::tag_arm_doc()).expect("doc");
    let arm = doc.to_model().expect("arm");
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let fk = arm.forward("tag", q).expect("fk");
    let truth = Isometry3::from_parts(
        Translation3::from(fk.position_m - Vector3::from(C)),
        turn() * UnitQuaternion::from_matrix(&fk.rotation),
    );
    let mut px =
        project_corners(&l, &r, &truth, &arm.tool("tag").expect("tag").corners_m).expect("in view");
    if let Some((n, rng)) = noise {
        for c in &mut px {
            for v in [&mut c.left_px, &mut c.right_px] {
                v.x += n.sample(rng);
                v.y += n.sample(rng);
            }
        }
    }
    Value::Array(
        px.iter()
            .map(|c| json!({"left_pixel": [c.left_px.x, c.left_px.y], "right_pixel": [c.right_px.x, c.right_px.y]}))
            .collect(),
    )
}

fn tag_observation(sol: i64, q: &[f64], corners: Value) -> Value {
    json!({"sol": sol, "fiducial": "tag", "joints_rad": q, "stereo_pair": "front_hazcam",
           "corners": corners})
}

pub(crate) async fn with_tag_arm(server: &Serve) {
    let (st, v) = post(
        server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": common::tag_arm_doc()}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().expect("x"),
        v[1].as_f64().expect("y"),
        v[2].as_f64().expect("z"),
    )
}

fn m3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().expect("entry"))
}

async fn history_len(server: &Serve) -> usize {
    let (_, page) = get(server, "/v1/rovers/mer-b/corrections?limit=1000").await;
    page["items"].as_array().expect("items").len()
}

/// The README's APXS target, pointing straight down (MER's z is down).
fn apxs_plan(extra: Value) -> Value {
    let mut p = common::plan("pose");
    p["max_distance_m"] = json!(0.2);
    for (k, v) in extra.as_object().expect("object") {
        p[k] = v.clone();
    }
    p
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_pose_observation_corrects_position_and_pointing() {
    let server = Serve::start();
    with_tag_arm(&server).await;

    let body = tag_observation(700, &Q, corner_pixels(&Q, None));
    let (st, obs) = post(&server, "/v1/rovers/mer-b/observations", &body).await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    assert_eq!(obs["accepted"], json!(true), "{}", obs["flags"]);
    let pc = &obs["pose_correction"];
    // The noise-free corners give the closed forms: translation c, a 0.02 rad turn undone.
    assert!(
        (v3(&pc["translation_m"]) - Vector3::from(C)).norm() < 1e-9,
        "{pc}"
    );
    assert!((v3(&obs["correction_m"]) - Vector3::from(C)).norm() < 1e-9);
    assert!((pc["angle_rad"].as_f64().unwrap() - 0.02).abs() < 1e-9);
    let r_c = m3(&pc["rotation"]);
    let undo = UnitQuaternion::from_matrix(&r_c) * turn();
    assert!(undo.angle() < 1e-9);
    let corners = obs["corners"].as_array().expect("corners");
    assert_eq!(corners.len(), 4);
    for c in corners {
        assert!(c["fit_residual_m"].as_f64().unwrap() < 1e-9, "{c}");
        assert!(c["ray_gap_m"].as_f64().unwrap() < 1e-9, "{c}");
    }
    assert!(obs["fit_rms_residual_m"].as_f64().unwrap() < 1e-9);
    // Read back, in history and in the exports, unchanged.
    let id = obs["id"].as_i64().unwrap();
    let (_, again) = get(&server, &format!("/v1/observations/{id}")).await;
    assert_eq!(again["pose_correction"], obs["pose_correction"]);
    assert_eq!(again["corners"], obs["corners"]);
    let (_, page) = get(&server, "/v1/rovers/mer-b/corrections").await;
    let item = &page["items"][0];
    assert_eq!(item["pose_correction"], obs["pose_correction"], "{item}");
    let csv = server
        .api()
        .get(server.url("/v1/rovers/mer-b/corrections?format=csv"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).expect(name)];
    assert_eq!(
        col("rotation_angle_rad").parse::<f64>().unwrap(),
        pc["angle_rad"].as_f64().unwrap()
    );

    // A plan that applies the pointing correction: the designated pointing turned by R.
    let (st, plan) = post(
        &server,
        "/v1/rovers/mer-b/placements",
        &apxs_plan(json!({"apply_pointing_correction": true})),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    let p = &plan;
    let pointing = &p["pointing"];
    assert_eq!(pointing["applied"], json!(true), "{pointing}");
    assert_eq!(pointing["correction_id"], obs["correction_id"]);
    assert_eq!(pointing["rotation"], pc["rotation"]);
    let (az, el) = (
        p["target"]["azimuth_rad"].as_f64().unwrap(),
        p["target"]["elevation_rad"].as_f64().unwrap(),
    );
    let d = r_c * Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let (az2, el2) = (d.y.atan2(d.x), d.z.atan2(d.x.hypot(d.y)));
    let ct = &p["corrected_target"];
    assert!(
        (ct["azimuth_rad"].as_f64().unwrap() - az2).abs() < 1e-12,
        "{ct}"
    );
    assert!(
        (ct["elevation_rad"].as_f64().unwrap() - el2).abs() < 1e-12,
        "{ct}"
    );
    // Straight down turned by 0.02 rad: the elevation drops by at most that.
    assert!((el - el2) > 0.0 && (el - el2) <= 0.02 + 1e-12);
    assert!(p["pointing_residual_rad"].as_f64().unwrap() < 1e-6);
    let codes: Vec<&str> = p["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect();
    assert!(
        codes.contains(&"pointing_from_single_sighting"),
        "{codes:?}"
    );
    // The position correction is EPEC's, whatever the pointing.
    let (_, plain) = post(
        &server,
        "/v1/rovers/mer-b/placements",
        &apxs_plan(json!({})),
    )
    .await;
    let q = &plain;
    assert_eq!(q["correction"]["vector_m"], p["correction"]["vector_m"]);
    assert_eq!(q["pointing"]["requested"], json!(false));
    assert_eq!(q["pointing"]["applied"], json!(false));
    assert_eq!(
        q["corrected_target"]["azimuth_rad"],
        q["target"]["azimuth_rad"]
    );
    // The review page shows the full-pose source and the pointing.
    let page = server
        .api()
        .get(server.url(&format!("/v1/placements/{}/review", plan["id"])))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(page.contains("id=\"pointing\"") && page.contains("Pointing corrected from"));
    assert!(
        page.contains("20.00, "),
        "the source's rotation, 20 mrad, in its row"
    );

    // Refusals store nothing.
    let before = history_len(&server).await;
    let mut both = body.clone();
    both["left_pixel"] = json!([500.0, 500.0]);
    both["right_pixel"] = json!([440.0, 500.0]);
    let mut point_fiducial = body.clone();
    point_fiducial["fiducial"] = json!("turret");
    let mut three = body.clone();
    three["corners"].as_array_mut().unwrap().pop();
    let mut off = body.clone();
    off["corners"][1]["left_pixel"] = json!([5000.0, 10.0]);
    for (bad, needle) in [
        (both, "not both"),
        (point_fiducial, "no corner layout"),
        (three, "has 4 corners, got 3"),
        (off, "corners[1].left_pixel"),
    ] {
        let (st, p) = post(&server, "/v1/rovers/mer-b/observations", &bad).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
        assert!(p["detail"].as_str().unwrap().contains(needle), "{p}");
    }
    let (st, p) = post(
        &server,
        "/v1/rovers/mer-b/placements",
        &apxs_plan(json!({"apply_pointing_correction": true, "policy": "none"})),
    )
    .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(history_len(&server).await, before);

    // Corners out of order are stored, but rejected and never applied.
    let mut swapped = corner_pixels(&Q, None);
    swapped.as_array_mut().unwrap().swap(0, 1);
    let (st, bad) = post(
        &server,
        "/v1/rovers/mer-b/observations",
        &tag_observation(701, &Q, swapped),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{bad}");
    assert_eq!(bad["accepted"], json!(false));
    let codes: Vec<&str> = bad["flags"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"fit_residual_large"), "{codes:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cached_corrections_average_repeated_sightings_and_placements_reuse_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    with_tag_arm(&server).await;
    // Corner noise at the σ the service assumes for a pair that states none (the
    // built-in hazcams' `pixel_sigma_px`), so its gates see the noise they are scaled for.
    let sigma_px = epec::service::input::DEFAULT_PIXEL_SIGMA_PX;
    let noise = Normal::new(0.0, sigma_px).expect("normal");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut members = Vec::new();
    let mut seen = Vec::new();
    let mut rejected = 0;
    for i in 0..16 {
        // Joints read back within a fraction of a milliradian of the command.
        let mut q = Q;
        q[1] += if i % 2 == 0 { 2e-4 } else { -2e-4 };
        let body = tag_observation(710 + i, &q, corner_pixels(&q, Some((&noise, &mut rng))));
        let (st, obs) = post(&server, "/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, StatusCode::CREATED, "{obs}");
        // An honest sighting is rejected only by chance: each of its four corners by the
        // ray-gap gate (3.29 σ of the gap its pixel noise predicts, 0.1 % each) and the
        // vector by the outlier test (false-alarm probability 0.001); the fit-residual gate
        // (3 px) sits far above honest corners at this σ (within 1.8 px at 0.5 px). At
        // most 0.5 % a sighting, so 0.08 expected in 16; only accepted ones are averaged.
        if obs["accepted"] == json!(true) {
            members.push(obs["id"].as_i64().unwrap());
            seen.push(v3(&obs["stereo_position_m"]));
        } else {
            rejected += 1;
            let code = obs["flags"][0]["code"].as_str().unwrap_or("");
            assert!(
                matches!(code, "ray_gap_large" | "outlier"),
                "{}",
                obs["flags"]
            );
        }
    }
    // Binomial(16, 0.005) exceeds one rejection with probability 0.003.
    let n = members.len() as i64;
    assert!(rejected <= 1, "{rejected} of 16 rejected");
    // Not members: another arm pose, and a point sighting of another fiducial.
    let mut far = Q;
    far[0] += 0.02;
    let (st, _) = post(
        &server,
        "/v1/rovers/mer-b/observations",
        &tag_observation(720, &far, corner_pixels(&far, None)),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED);
    let (st, _) = post(
        &server,
        "/v1/rovers/mer-b/observations",
        &common::observation(721),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED);

    let req = json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": Q,
                     "comment": "repeated sightings at the sol-710 pose"});
    let (st, k) = post(&server, "/v1/rovers/mer-b/cached-corrections", &req).await;
    assert_eq!(st, StatusCode::CREATED, "{k}");
    assert_eq!(k["kind"], json!("pose"));
    assert_eq!(k["count"], json!(n));
    let ids: Vec<i64> = k["detail"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["observation_id"].as_i64().unwrap())
        .collect();
    assert_eq!(ids, members);
    // The SE(3) mean's translation is the mean of the positions to second order: its log
    // couples translation with rotation by about ½·σ_rotation·σ_position, under
    // ½·0.02·0.004 m at 0.5 px, so within 2e-4 m.
    let anchor = v3(&k["anchor_m"]);
    let mean = seen.iter().fold(Vector3::zeros(), |a, p| a + p) / n as f64;
    assert!((anchor - mean).norm() < 2e-4, "{anchor} vs {mean}");
    // Its spread is the sample standard deviation about it.
    let ss: f64 = seen.iter().map(|p| (p - anchor).norm_squared()).sum();
    let spread = k["detail"]["spread_m"].as_f64().unwrap();
    assert!((spread - (ss / (n as f64 - 1.0)).sqrt()).abs() < 1e-12);
    let running = k["detail"]["running_spread_m"].as_array().unwrap();
    assert_eq!(running.len(), n as usize - 1);
    let ss_mean: f64 = seen.iter().map(|p| (p - mean).norm_squared()).sum();
    let last = running.last().unwrap().as_f64().unwrap();
    assert!((last - (ss_mean / (n as f64 - 1.0)).sqrt()).abs() < 1e-12);
    // A plateau at 10 members needs 20 to confirm it: 15 show none yet.
    assert!(n < 20);
    assert!(k["detail"]["plateau_count"].is_null(), "{k}");
    assert!(k["detail"]["recommended_count"].is_null(), "{k}");
    assert!(k["detail"]["spread_rad"].as_f64().unwrap() > 0.0);
    // The mean's correction is kinematic minus seen: c, to the averaged noise (each
    // sighting scatters by about 4 mm here; fifteen by about 1 mm; 6 mm is over five
    // times that).
    assert!((v3(&k["correction_m"]) - Vector3::from(C)).norm() < 6e-3);
    // The observations stay in history; the cache reads back.
    assert_eq!(history_len(&server).await, 16 + 2);
    let kid = k["id"].as_i64().unwrap();
    let (st, again) = get(
        &server,
        &format!("/v1/rovers/mer-b/cached-corrections/{kid}"),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(again, k);
    let (_, list) = get(&server, "/v1/rovers/mer-b/cached-corrections").await;
    assert_eq!(list["items"][0], k);
    // A page exactly as long as what is left has no next page; sizes are 1–100.
    let (_, one) = get(&server, "/v1/rovers/mer-b/cached-corrections?limit=1").await;
    assert_eq!(one["items"].as_array().expect("items").len(), 1);
    assert!(one["next_cursor"].is_null(), "{one}");
    let (st, _) = get(&server, "/v1/rovers/mer-b/cached-corrections?limit=101").await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    let (st, _) = get(
        &server,
        &format!("/v1/rovers/mer-a/cached-corrections/{kid}"),
    )
    .await;
    assert_eq!(st, StatusCode::NOT_FOUND);

    // Refusals: one sighting is not a cache; a tolerance that spans other poses; joints.
    for (bad, status, needle) in [
        (
            json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": far}),
            422,
            "at least 2",
        ),
        (
            json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": Q, "joint_tolerance_rad": 0.2}),
            422,
            "joint_tolerance_rad",
        ),
        (
            json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": [0.1]}),
            422,
            "joint angles",
        ),
        (
            json!({"fiducial": "nope", "stereo_pair": "front_hazcam", "joints_rad": Q}),
            422,
            "nope",
        ),
    ] {
        let (st, p) = post(&server, "/v1/rovers/mer-b/cached-corrections", &bad).await;
        assert_eq!(st.as_u16(), status, "{p}");
        assert!(p["detail"].as_str().unwrap().contains(needle), "{p}");
    }

    // A placement that applies the cache: its mean vector, made of its members, and its
    // rotation for the pointing.
    let (st, plan) = post(
        &server,
        "/v1/rovers/mer-b/placements",
        &apxs_plan(json!({"policy": "cached", "cached_correction_id": kid,
                          "apply_pointing_correction": true})),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    let p = &plan;
    assert_eq!(p["correction"]["policy"], json!("cached"));
    assert_eq!(p["correction"]["cached_correction_id"], json!(kid));
    assert_eq!(p["correction"]["vector_m"], k["correction_m"]);
    let sources = p["correction"]["sources"].as_array().unwrap();
    assert_eq!(sources.len(), n as usize);
    assert!(
        sources
            .iter()
            .all(|s| (s["weight"].as_f64().unwrap() - 1.0 / n as f64).abs() < 1e-15)
    );
    assert_eq!(p["pointing"]["cached_correction_id"], json!(kid));
    assert_eq!(p["pointing"]["rotation"], k["pose_correction"]["rotation"]);
    let codes: Vec<&str> = p["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect();
    assert!(
        !codes.contains(&"pointing_from_single_sighting"),
        "{codes:?}"
    );
    for bad in [
        json!({"policy": "cached"}),
        json!({"cached_correction_id": kid}),
        json!({"policy": "cached", "cached_correction_id": kid + 100}),
    ] {
        let (st, p) = post(&server, "/v1/rovers/mer-b/placements", &apxs_plan(bad)).await;
        assert!(
            st == StatusCode::UNPROCESSABLE_ENTITY || st == StatusCode::NOT_FOUND,
            "{p}"
        );
    }
    // A new arm-model version makes the cache stale for planning.
    with_tag_arm(&server).await;
    let (st, p) = post(
        &server,
        "/v1/rovers/mer-b/placements",
        &apxs_plan(json!({"policy": "cached", "cached_correction_id": kid})),
    )
    .await;
    assert_eq!(st, StatusCode::CONFLICT, "{p}");
    server.kill();

    // The command line: the same observation and cache on the file.
    let run = |args: &[&str], stdin: &Value| {
        let mut child = Command::new(BIN)
            .args(args)
            .arg("--db")
            .arg(&db)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        use std::io::Write;
        // A command that reads no input may exit before the write: ignore a closed pipe.
        let _ = child
            .stdin
            .take()
            .unwrap()
            .write_all(stdin.to_string().as_bytes());
        let out = child.wait_with_output().expect("run");
        let v: Value = if out.status.success() {
            serde_json::from_slice(&out.stdout).expect("json")
        } else {
            serde_json::from_slice(&out.stderr).expect("problem")
        };
        (out.status.code(), v)
    };
    for i in 0..2 {
        let (code, obs) = run(
            &["observe", "--rover", "mer-b"],
            &tag_observation(730 + i, &far, corner_pixels(&far, None)),
        );
        assert_eq!(code, Some(0), "{obs}");
        assert!(obs["pose_correction"]["angle_rad"].as_f64().unwrap() > 0.019);
    }
    let (code, k2) = run(
        &["cache", "create", "--rover", "mer-b", "--actor", "ops"],
        &json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": far}),
    );
    assert_eq!(code, Some(0), "{k2}");
    // Two noise-free sightings under the current model: exactly the closed form.
    assert_eq!(k2["count"], json!(2));
    assert_eq!(k2["arm_model_version"], json!(3));
    assert!((v3(&k2["correction_m"]) - Vector3::from(C)).norm() < 1e-9);
    assert!((k2["pose_correction"]["angle_rad"].as_f64().unwrap() - 0.02).abs() < 1e-9);
    assert!(k2["detail"]["spread_m"].as_f64().unwrap() < 1e-9);
    assert_eq!(k2["actor"], json!("ops"));
    let (code, list) = run(&["cache", "list", "--rover", "mer-b"], &json!({}));
    assert_eq!(code, Some(0));
    assert_eq!(list["items"].as_array().unwrap().len(), 2);
    let (code, p) = run(
        &["cache", "create", "--rover", "mer-b", "--actor", "ops"],
        &json!({"fiducial": "tag", "stereo_pair": "front_hazcam", "joints_rad": Q}),
    );
    // The first cache's members were made with version 2: none under version 3.
    assert_eq!(code, Some(2), "{p}");
    assert_eq!(p["title"], json!("Too few observations to cache"));
}
