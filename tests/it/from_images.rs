//! Observations made from image products through a running service and the command
//! line: a ring rendered through Opportunity's hazcam pair where the "real" arm put it,
//! found in both images, and the correction vector within what the detection error
//! predicts; a dry run that stores nothing; the crops; a miss answered 422 naming the eye
//! and the window; a glint rejecting the vector; the image body limit; a MER product
//! rebuilt around a real label, decoded and detected through the label's own camera; and
//! a pair of MER products whose labels alone give the sol, joints and pair, through the
//! API and the command line.

use epec::formats::raster::{self, Depth};
use epec::geometry::kinematics::Polarity;
use epec::models::arm_json::ArmModelDoc;
use epec::models::builtin::builtin_pair;
use epec::sim::render::{Exposure, Glint, RingScene, TagScene, render_ring, render_tag};
use nalgebra::{Rotation3, Unit, Vector2, Vector3};
use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::common::{self, Serve, get_json, post_json};

/// Joints that hold the turret in the front hazcams' view (the full-pose tests' pose).
const Q: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

/// EPEC Table 3's attempt-1 vector: the "real" fiducial is at `p_kin − c`.
const C: [f64; 3] = [-0.00499736, -0.00470137, -0.00100508];

const R1_M: f64 = 0.008;
const R2_M: f64 = 0.015;

/// The AprilTag `face_tag`: its black border's side and id.
const TAG_SIDE_M: f64 = 0.04;
const TAG_ID: usize = 3;

/// Opportunity's arm with two bright ring fiducials on the turret, 3 cm off its axis and
/// 5 cm out: `ring` faces along the turret's −x axis (34° from face-on to the left hazcam
/// at `Q`), `edge_on` along its z-axis (84°, nearly edge-on); and the AprilTag
/// `face_tag` (tag36h11 id 3, 4 cm) where `ring` is, its front toward the hazcams.
pub fn ring_arm_doc() -> Value {
    let mut doc = common::tag_arm_doc();
    let appearance = json!({"kind": "ring", "inner_radius_m": R1_M, "outer_radius_m": R2_M, "polarity": "bright"});
    let tools = doc["tools"].as_array_mut().expect("tools");
    // The full-pose tests' tag, given its AprilTag appearance.
    for t in tools.iter_mut() {
        if t["name"] == "tag" {
            t["appearance"] = json!({"kind": "apriltag", "family": "tag36h11", "id": 3});
        }
    }
    tools.push(json!({
        "name": "face_tag", "kind": "fiducial", "corners": {"square_side_m": TAG_SIDE_M},
        "appearance": {"kind": "apriltag", "family": "tag36h11", "id": TAG_ID},
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]}}));
    tools.push(json!({
        "name": "ring", "kind": "fiducial", "appearance": appearance,
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]}}));
    tools.push(json!({
        "name": "edge_on", "kind": "fiducial", "appearance": appearance,
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}}));
    doc
}

/// Register [`ring_arm_doc`] as the rover's arm model.
async fn with_ring_arm(server: &Serve) {
    let (st, v) = post_json(
        server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": ring_arm_doc()}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
}

/// The ring where the real arm puts it at `Q`: the kinematic pose moved by `−C`.
fn true_scene() -> RingScene {
    scene_of("ring")
}

fn scene_of(tool: &str) -> RingScene {
    let doc: ArmModelDoc = serde_json::from_value(ring_arm_doc()).expect("doc");
    let fk = doc.to_model().expect("arm").forward(tool, &Q).expect("fk");
    RingScene {
        centre_m: fk.position_m - Vector3::from(C),
        normal: Unit::new_normalize(fk.rotation.column(2).into_owned()),
        inner_radius_m: R1_M,
        outer_radius_m: R2_M,
    }
}

fn exposure(seed: u64) -> Exposure {
    Exposure {
        background_dn: 700.0,
        gradient_dn_per_px: [0.3, 0.2],
        contrast_dn: 1800.0,
        blur_px: 0.5,
        read_noise_dn: 0.0,
        gain_e_per_dn: Some(5.0),
        full_scale_dn: 4095.0,
        supersample: 8,
        glints: Vec::new(),
        seed,
    }
    .with_snr(50.0)
}

/// Both eyes' renders as 16-bit PNGs.
fn pngs(scene: &RingScene, left_exposure: &Exposure) -> (Vec<u8>, Vec<u8>) {
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let render = |cam: &epec::geometry::camera::CameraModel, e: &Exposure| {
        let [w, h] = cam.dimensions_px().expect("size");
        let img = render_ring(cam, w as usize, h as usize, scene, e).expect("render");
        raster::write_png(&img, Depth::Sixteen).expect("png")
    };
    let mut right = exposure(2);
    right.glints.clear();
    (render(&l, left_exposure), render(&r, &right))
}

/// A form part: name, file name, bytes.
type Part<'a> = (&'a str, Option<&'a str>, &'a [u8]);

/// A `multipart/form-data` body of `(name, file name, bytes)` parts.
fn multipart(parts: &[Part]) -> (String, Vec<u8>) {
    let boundary = "epec-test-boundary-7f3a9c";
    let mut body = Vec::new();
    for (name, file, bytes) in parts {
        body.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
        match file {
            Some(f) => body.extend_from_slice(
                format!("Content-Disposition: form-data; name=\"{name}\"; filename=\"{f}\"\r\nContent-Type: application/octet-stream\r\n\r\n").as_bytes(),
            ),
            None => body.extend_from_slice(format!("Content-Disposition: form-data; name=\"{name}\"\r\n\r\n").as_bytes()),
        }
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

async fn post_images(
    server: &Serve,
    left: &[u8],
    right: &[u8],
    dry_run: bool,
) -> (StatusCode, Value) {
    post_images_of(server, "ring", left, right, dry_run).await
}

async fn post_images_of(
    server: &Serve,
    fiducial: &str,
    left: &[u8],
    right: &[u8],
    dry_run: bool,
) -> (StatusCode, Value) {
    let joints = serde_json::to_string(&Q).expect("json");
    let dry = if dry_run { "true" } else { "false" };
    post_form(
        server,
        &[
            ("left", Some("left.png"), left),
            ("right", Some("right.png"), right),
            ("fiducial", None, fiducial.as_bytes()),
            ("sol", None, b"812"),
            ("joints_rad", None, joints.as_bytes()),
            ("stereo_pair", None, b"front_hazcam"),
            ("dry_run", None, dry.as_bytes()),
        ],
    )
    .await
}

/// POST a form of `parts` to the from-images route.
async fn post_form(server: &Serve, parts: &[Part<'_>]) -> (StatusCode, Value) {
    let (ct, body) = multipart(parts);
    let r = server
        .api()
        .post(server.url("/v1/rovers/mer-b/observations/from-images"))
        .header("content-type", ct)
        .body(body)
        .send()
        .await
        .expect("request");
    let st = r.status();
    (st, r.json().await.unwrap_or(Value::Null))
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().expect("x"),
        v[1].as_f64().expect("y"),
        v[2].as_f64().expect("z"),
    )
}

async fn history_count(server: &Serve) -> usize {
    let (st, v) = get_json(server, "/v1/rovers/mer-b/corrections").await;
    assert_eq!(st, StatusCode::OK, "{v}");
    v["items"].as_array().expect("items").len()
}

#[tokio::test]
async fn an_observation_from_two_rendered_images_gives_the_vector_the_arm_error_made() {
    let server = Serve::start();
    with_ring_arm(&server).await;
    let scene = true_scene();
    let (left, right) = pngs(&scene, &exposure(1));
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let truth = [
        l.project_point(&scene.centre_m).expect("left"),
        r.project_point(&scene.centre_m).expect("right"),
    ];

    // A dry run answers the detections and stores nothing.
    let before = history_count(&server).await;
    let (st, dry) = post_images(&server, &left, &right, true).await;
    assert_eq!(st, StatusCode::OK, "{dry}");
    assert_eq!(dry["dry_run"], true);
    assert_eq!(
        history_count(&server).await,
        before,
        "a dry run stored something"
    );

    let (st, obs) = post_images(&server, &left, &right, false).await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    for (k, eye) in ["left", "right"].iter().enumerate() {
        let d = &obs["detections"][eye];
        let found = Vector2::new(
            d["pixel"][0].as_f64().expect("s"),
            d["pixel"][1].as_f64().expect("l"),
        );
        // The detector's target (0.05 px median; 0.15 px at the 95th percentile).
        assert!(
            (found - truth[k]).norm() < 0.15,
            "{eye}: found {found:?}, truth {:?}",
            truth[k]
        );
        // The observation uses exactly the found pixels.
        assert_eq!(obs[format!("{eye}_pixel")], d["pixel"]);
        assert_eq!(
            dry["detections"][eye]["pixel"], d["pixel"],
            "dry run and stored run agree"
        );
        assert_eq!(d["quality"]["saturated"], false);
        let w = &d["window"];
        let p = &d["predicted_pixel"];
        for a in 0..2 {
            let (lo, hi) = (
                w["min_px"][a].as_f64().expect("min"),
                w["max_px"][a].as_f64().expect("max"),
            );
            assert!(
                lo <= found[a]
                    && found[a] <= hi
                    && lo <= p[a].as_f64().expect("p")
                    && p[a].as_f64().expect("p") <= hi
            );
        }
    }
    // The vector: p_kin − p_vis with p_vis the real ring, so C, within what the detection
    // error predicts. On the hazcams a pixel of disparity is about 7.5 mm of range at
    // this distance; two eyes each within 0.15 px make at most 0.3 px, 2.3 mm; the
    // across-range error is a tenth of that.
    let c = v3(&obs["correction_m"]);
    let miss = (c - Vector3::from(C)).norm();
    assert!(miss < 0.0023, "correction {c:?} vs {C:?}: {miss:.5} m");
    assert_eq!(obs["accepted"], true, "{}", obs["flags"]);
    assert_eq!(obs["source_products"], json!(["left.png", "right.png"]));
    let det = &obs["detector"];
    for key in [
        "saturation_fraction",
        "contrast",
        "score",
        "edge_sigma_px",
        "fit_residual_px",
    ] {
        assert!(det[key].is_number(), "detector.{key}: {det}");
    }
    // The stored observation reads back with its detector figures.
    let id = obs["id"].as_i64().expect("id");
    let (st, back) = get_json(&server, &format!("/v1/observations/{id}")).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(back["detector"], obs["detector"]);

    // The crops: colour PNGs of at most 128 × 128 pixels.
    for eye in ["left", "right"] {
        let r = server
            .api()
            .get(server.url(&format!("/v1/observations/{id}/crops/{eye}.png")))
            .send()
            .await
            .expect("crop");
        assert_eq!(r.status(), StatusCode::OK);
        assert_eq!(r.headers()["content-type"], "image/png");
        let bytes = r.bytes().await.expect("bytes");
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes.to_vec()));
        let reader = decoder.read_info().expect("png");
        let info = reader.info();
        assert!(
            info.width <= 128 && info.height <= 128 && info.width > 32,
            "{}×{}",
            info.width,
            info.height
        );
        assert_eq!(info.color_type, png::ColorType::Rgb);
    }
    for bad in ["middle.png", "left.jpg"] {
        let (st, _) = get_json(&server, &format!("/v1/observations/{id}/crops/{bad}")).await;
        assert_eq!(st, StatusCode::NOT_FOUND, "{bad}");
    }
    // The review page of a plan that applies the vector shows both crops, inline.
    let (st, plan) = post_json(
        &server,
        "/v1/rovers/mer-b/placements",
        &common::plan("from images"),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    assert_eq!(
        plan["correction"]["sources"].as_array().map(Vec::len),
        Some(1),
        "{plan}"
    );
    let page = server
        .api()
        .get(server.url(&format!("/v1/placements/{}/review", plan["id"])))
        .send()
        .await
        .expect("review")
        .text()
        .await
        .expect("html");
    for eye in ["left", "right"] {
        assert!(
            page.contains(&format!("alt=\"{eye} crop\" src=\"data:image/png;base64,")),
            "no {eye} crop on the page"
        );
    }
    // An observation typed by hand has no crops.
    let (st, typed) = post_json(&server, "/v1/rovers/mer-b/observations", &json!({"sol": 812, "fiducial": "ring", "joints_rad": Q, "stereo_pair": "front_hazcam", "left_pixel": truth[0].as_slice(), "right_pixel": truth[1].as_slice()})).await;
    assert_eq!(st, StatusCode::CREATED, "{typed}");
    let (st, _) = get_json(
        &server,
        &format!("/v1/observations/{}/crops/left.png", typed["id"]),
    )
    .await;
    assert_eq!(st, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn a_miss_names_the_eye_and_window_a_glint_rejects_and_bad_forms_change_nothing() {
    let server = Serve::start();
    with_ring_arm(&server).await;
    let scene = true_scene();
    let before = history_count(&server).await;

    // The ring 10 cm from where the arm says: outside every window. Nothing else in the
    // image is taken for it.
    let moved = RingScene {
        centre_m: scene.centre_m + Vector3::new(0.0, 0.1, 0.0),
        ..scene
    };
    let (left, right) = pngs(&moved, &exposure(3));
    let (st, p) = post_images(&server, &left, &right, false).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:fiducial-not-found");
    assert_eq!(p["eye"], "left");
    assert!(
        p["window_px"]["min"].is_array() && p["predicted_pixel"].is_array(),
        "{p}"
    );
    assert!(
        p["detail"].as_str().expect("detail").contains("window"),
        "{p}"
    );
    assert_eq!(history_count(&server).await, before);

    // A ring seen nearly edge-on (84°) is refused, not answered to tenths of a pixel.
    let (left, right) = pngs(&scene_of("edge_on"), &exposure(6));
    let (st, p) = post_images_of(&server, "edge_on", &left, &right, false).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:fiducial-not-found");
    assert!(
        p["detail"].as_str().expect("detail").contains("oblique"),
        "{p}"
    );
    assert_eq!(history_count(&server).await, before);

    // A glint on the ring in the left image: stored, flagged saturated, rejected.
    let (l, _) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let axis = scene.normal.into_inner().cross(&Vector3::x()).normalize();
    let on = l
        .project_point(&(scene.centre_m + axis * (R1_M + R2_M) / 2.0))
        .expect("on ring");
    let mut glinted = exposure(4);
    glinted.glints = vec![Glint {
        pixel: on,
        radius_px: 1.5,
    }];
    let (left, right) = pngs(&scene, &glinted);
    let (st, obs) = post_images(&server, &left, &right, false).await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    assert_eq!(obs["accepted"], false, "{}", obs["detections"]);
    assert!(
        obs["flags"]
            .as_array()
            .expect("flags")
            .iter()
            .any(|f| f["code"] == "saturated"),
        "{}",
        obs["flags"]
    );
    assert_eq!(obs["detections"]["left"]["quality"]["saturated"], true);
    let after_glint = history_count(&server).await;

    // Malformed forms and products: 422, nothing stored.
    let (good_l, good_r) = pngs(&scene, &exposure(5));
    let joints = serde_json::to_string(&Q).expect("json");
    let cases: Vec<(Vec<Part>, &str)> = vec![
        (vec![("left", Some("l.png"), &good_l)], "right"),
        (
            vec![
                ("left", Some("l.png"), &good_l),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("sol", None, b"812"),
                ("stereo_pair", None, b"front_hazcam"),
            ],
            "joints_rad",
        ),
        (
            vec![
                ("left", Some("l.png"), b"not an image"),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("sol", None, b"812"),
                ("joints_rad", None, joints.as_bytes()),
                ("stereo_pair", None, b"front_hazcam"),
            ],
            "l.png",
        ),
        (
            vec![
                ("left", Some("l.png"), &good_l[..good_l.len() / 2]),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("sol", None, b"812"),
                ("joints_rad", None, joints.as_bytes()),
                ("stereo_pair", None, b"front_hazcam"),
            ],
            "l.png",
        ),
        (
            vec![
                ("left", Some("l.png"), &good_l),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"mi"),
                ("sol", None, b"812"),
                ("joints_rad", None, joints.as_bytes()),
                ("stereo_pair", None, b"front_hazcam"),
            ],
            "appearance",
        ),
        (
            vec![
                ("left", Some("l.png"), &good_l),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("sol", None, b"812"),
                ("joints_rad", None, b"[0.05, NaN]"),
                ("stereo_pair", None, b"front_hazcam"),
            ],
            "joints_rad",
        ),
        (
            vec![
                ("left", Some("l.png"), &good_l),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("sol", None, b"812"),
                ("joints_rad", None, joints.as_bytes()),
                ("stereo_pair", None, b"front_hazcam"),
                ("arm_error_m", None, b"5"),
            ],
            "arm_error_m",
        ),
        (
            vec![
                ("left", Some("l.png"), &good_l),
                ("right", Some("r.png"), &good_r),
                ("fiducial", None, b"ring"),
                ("colour", None, b"blue"),
            ],
            "colour",
        ),
    ];
    for (parts, named) in cases {
        let (ct, body) = multipart(&parts);
        let r = server
            .api()
            .post(server.url("/v1/rovers/mer-b/observations/from-images"))
            .header("content-type", ct)
            .body(body)
            .send()
            .await
            .expect("request");
        let st = r.status();
        let p: Value = r.json().await.unwrap_or(Value::Null);
        assert!(
            st == StatusCode::UNPROCESSABLE_ENTITY || st == StatusCode::BAD_REQUEST,
            "{named}: {st} {p}"
        );
        assert!(
            p["detail"].as_str().unwrap_or("").contains(named),
            "{named}: {p}"
        );
    }
    assert_eq!(
        history_count(&server).await,
        after_glint,
        "a refused form stored something"
    );
}

#[tokio::test]
async fn the_image_route_has_its_own_body_limit_and_the_others_keep_theirs() {
    let dir = tempfile::tempdir().expect("dir");
    let db = dir.path().join("limit.db");
    let server = Serve::start_on(&db, &["--image-body-limit-bytes", "200000"]).expect("serve");
    let (ct, body) = multipart(&[
        ("left", Some("l.png"), &vec![0u8; 300_000]),
        ("right", Some("r.png"), b"x"),
    ]);
    let r = server
        .api()
        .post(server.url("/v1/rovers/mer-b/observations/from-images"))
        .header("content-type", ct)
        .body(body)
        .send()
        .await
        .expect("request");
    assert_eq!(r.status(), StatusCode::PAYLOAD_TOO_LARGE);
    // 150 KB passes the image limit (and is refused only as the form it is); another
    // route keeps its own 1 MiB limit: 1.5 MB there is too large.
    let (ct, body) = multipart(&[
        ("left", Some("l.png"), &vec![0u8; 150_000]),
        ("right", Some("r.png"), b"x"),
    ]);
    let r = server
        .api()
        .post(server.url("/v1/rovers/mer-b/observations/from-images"))
        .header("content-type", ct)
        .body(body)
        .send()
        .await
        .expect("request");
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let big = json!({"sol": 1, "fiducial": "x".repeat(1_500_000), "joints_rad": Q, "stereo_pair": "front_hazcam", "left_pixel": [1.0, 1.0], "right_pixel": [1.0, 1.0]});
    let (st, _) = post_json(&server, "/v1/rovers/mer-b/observations", &big).await;
    assert_eq!(st, StatusCode::PAYLOAD_TOO_LARGE);
}

#[test]
fn a_mer_product_rebuilt_around_a_real_label_is_decoded_and_its_ring_found_through_the_labels_camera()
 {
    use epec::formats::mer_label::MerLabel;
    use epec::service::images::{ImageProduct, decode, detect_eye};
    use epec::vision::ring::{Ring, RingPrior};
    let text = crate::labels::text(crate::labels::SOL_4000);
    let cam = MerLabel::parse(&text).expect("label").camera.model;
    // A ring 0.7 m along the ray of pixel (400, 600), facing the camera.
    let centre = cam
        .unproject(&Vector2::new(400.0, 600.0))
        .expect("ray")
        .at(0.7);
    let scene = RingScene {
        centre_m: centre,
        normal: Unit::new_normalize(cam.center_m() - centre),
        inner_radius_m: R1_M,
        outer_radius_m: R2_M,
    };
    let img = render_ring(&cam, 1024, 1024, &scene, &exposure(9)).expect("render");
    let values: Vec<u16> = img.pixels().iter().map(|&v| v as u16).collect();
    let bytes = crate::images::mer_product(&text, &values);
    let decoded = decode(
        &ImageProduct {
            name: "1F483288473EFFCMUFP1214L0M1.IMG".into(),
            bytes,
            detached_label: None,
        },
        "left",
    )
    .expect("decodes");
    assert_eq!(decoded.product_id, "1F483288473EFFCMUFP1214L0M1");
    assert_eq!(decoded.label.as_ref().map(|l| l.sol), Some(4000));
    assert_eq!(decoded.image, img, "the product's pixels are the render's");
    let prior = RingPrior {
        centre_m: centre + Vector3::new(0.006, 0.004, -0.005),
        normal: scene.normal,
    };
    let ring = Ring {
        inner_radius_m: R1_M,
        outer_radius_m: R2_M,
        polarity: Polarity::Bright,
    };
    let label_cam = &decoded.label.as_ref().expect("label").camera.model;
    let sought = epec::service::images::Sought::Ring(ring, prior);
    let d = detect_eye("left", &decoded, label_cam, &sought, (0.025, None)).expect("found");
    let truth = cam.project_point(&centre).expect("projects");
    assert!(
        (d.detection.pixel - truth).norm() < 0.05,
        "{:?} vs {truth:?}",
        d.detection.pixel
    );
    assert!(d.crop.image.width() <= 128 && d.crop.image.height() <= 128);
}

#[tokio::test]
async fn unknown_and_inconsistent_appearances_are_refused() {
    let server = Serve::start();
    let ring = |a: Value| {
        let mut doc = common::tag_arm_doc();
        doc["tools"].as_array_mut().expect("tools").push(json!({
            "name": "r", "kind": "fiducial", "appearance": a,
            "turret_from_tool": {"translation_m": [0.0, 0.0, 0.05],
                                 "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}}));
        doc
    };
    let mut on_instrument = common::tag_arm_doc();
    on_instrument["tools"][1]["appearance"] = json!({"kind": "ring", "inner_radius_m": 0.01, "outer_radius_m": 0.02, "polarity": "bright"});
    let mut tag_without_square = common::tag_arm_doc();
    tag_without_square["tools"]
        .as_array_mut()
        .expect("tools")
        .push(json!({"name": "t2", "kind": "fiducial", "appearance": {"kind": "apriltag", "family": "tag36h11", "id": 1},
            "turret_from_tool": {"translation_m": [0.0, 0.0, 0.05], "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}}));
    let bad = [
        ring(json!({"kind": "star", "points": 5})),
        ring(
            json!({"kind": "ring", "inner_radius_m": 0.02, "outer_radius_m": 0.01, "polarity": "bright"}),
        ),
        ring(
            json!({"kind": "ring", "inner_radius_m": -0.01, "outer_radius_m": 0.01, "polarity": "bright"}),
        ),
        ring(
            json!({"kind": "ring", "inner_radius_m": 0.0, "outer_radius_m": 2.0, "polarity": "bright"}),
        ),
        ring(
            json!({"kind": "ring", "inner_radius_m": 0.01, "outer_radius_m": 0.02, "polarity": "grey"}),
        ),
        ring(json!({"kind": "ring", "inner_radius_m": 0.01, "outer_radius_m": 0.02})),
        ring(json!({"kind": "apriltag", "family": "tag16h5", "id": 1})),
        tag_without_square,
        on_instrument,
    ];
    for doc in bad {
        let (st, p) = post_json(
            &server,
            "/v1/rovers/mer-b/arm-models",
            &json!({"arm_model": doc}),
        )
        .await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    }
    // A tag id beyond the family's 587, and one within it, on a square layout.
    let mut tag = common::tag_arm_doc();
    tag["tools"][5]["appearance"] = json!({"kind": "apriltag", "family": "tag36h11", "id": 587});
    assert_eq!(tag["tools"][5]["name"], "tag");
    let (st, p) = post_json(
        &server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": tag}),
    )
    .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    tag["tools"][5]["appearance"]["id"] = json!(586);
    let (st, p) = post_json(
        &server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": tag}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
}

#[tokio::test]
async fn epec_detect_prints_the_detections_and_epec_observe_records_them() {
    const BIN: &str = env!("CARGO_BIN_EXE_epec");
    let dir = tempfile::tempdir().expect("dir");
    let db = dir.path().join("cli.db");
    {
        let server = Serve::start_on(&db, &[]).expect("serve");
        with_ring_arm(&server).await;
        server.kill();
    }
    let scene = true_scene();
    let (left, right) = pngs(&scene, &exposure(21));
    let (lp, rp) = (dir.path().join("l.png"), dir.path().join("r.png"));
    std::fs::write(&lp, &left).expect("write");
    std::fs::write(&rp, &right).expect("write");
    let joints = Q.map(|q| q.to_string()).join(",");
    let args = |cmd: &str| -> Vec<String> {
        [
            cmd,
            "--db",
            db.to_str().expect("db"),
            "--rover",
            "mer-b",
            "--fiducial",
            "ring",
            "--left",
            lp.to_str().expect("l"),
            "--right",
            rp.to_str().expect("r"),
            "--sol",
            "812",
            "--joints",
            &joints,
            "--stereo-pair",
            "front_hazcam",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let truth = [
        l.project_point(&scene.centre_m).expect("l"),
        r.project_point(&scene.centre_m).expect("r"),
    ];
    // --json: the dry-run answer.
    let mut a = args("detect");
    a.push("--json".into());
    let out = std::process::Command::new(BIN)
        .args(&a)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["dry_run"], true);
    for (k, eye) in ["left", "right"].iter().enumerate() {
        let p = &v["detections"][eye]["pixel"];
        let found = Vector2::new(p[0].as_f64().expect("s"), p[1].as_f64().expect("l"));
        assert!(
            (found - truth[k]).norm() < 0.15,
            "{eye}: {found:?} vs {:?}",
            truth[k]
        );
    }
    // Text: one block per eye with the found pixel.
    let out = std::process::Command::new(BIN)
        .args(args("detect"))
        .output()
        .expect("run");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("left") && text.contains("right") && text.contains("found ("),
        "{text}"
    );
    // A tag: its id read and its four corners printed.
    let (tl, tr) = tag_pngs(&tag_scene(TAG_ID, 0.0), 41);
    let (tlp, trp) = (dir.path().join("tl.png"), dir.path().join("tr.png"));
    std::fs::write(&tlp, &tl).expect("write");
    std::fs::write(&trp, &tr).expect("write");
    let mut a = args("detect");
    for (flag, value) in [
        ("--fiducial", "face_tag"),
        ("--left", tlp.to_str().expect("l")),
        ("--right", trp.to_str().expect("r")),
    ] {
        let k = a.iter().position(|s| s == flag).expect("flag");
        a[k + 1] = value.into();
    }
    let out = std::process::Command::new(BIN)
        .args(&a)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        text.matches(&format!("tag {TAG_ID} (0 cells off), corners ("))
            .count(),
        2,
        "{text}"
    );
    // observe: stored, with the same pixels.
    let out = std::process::Command::new(BIN)
        .args(args("observe"))
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let obs: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(obs["id"].is_i64(), "{obs}");
    assert_eq!(obs["left_pixel"], v["detections"]["left"]["pixel"]);
    // A miss: exit 3 with the problem's JSON, naming the eye.
    let mut a = args("detect");
    let k = a.iter().position(|s| s == "--fiducial").expect("flag");
    a[k + 1] = "edge_on".into();
    let out = std::process::Command::new(BIN)
        .args(&a)
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let p: Value = serde_json::from_slice(if out.stdout.is_empty() {
        &out.stderr
    } else {
        &out.stdout
    })
    .expect("problem json");
    assert_eq!(p["type"], "urn:epec:problem:fiducial-not-found", "{p}");
    // One image without the other: exit 2.
    let out = std::process::Command::new(BIN)
        .args([
            "detect",
            "--db",
            db.to_str().expect("db"),
            "--rover",
            "mer-b",
            "--fiducial",
            "ring",
            "--left",
            lp.to_str().expect("l"),
        ])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
}

/// The tag where the real arm puts it at `Q` (the kinematic pose moved by `−C`), as `id`
/// and turned by `turn_deg` in its plane.
fn tag_scene(id: usize, turn_deg: f64) -> TagScene {
    let doc: ArmModelDoc = serde_json::from_value(ring_arm_doc()).expect("doc");
    let fk = doc
        .to_model()
        .expect("arm")
        .forward("face_tag", &Q)
        .expect("fk");
    let r = Rotation3::from_matrix(&fk.rotation);
    let z = Unit::new_normalize(r * Vector3::z());
    TagScene {
        centre_m: fk.position_m - Vector3::from(C),
        rotation: Rotation3::from_axis_angle(&z, turn_deg.to_radians()) * r,
        side_m: TAG_SIDE_M,
        id,
        surround_share: 0.3,
    }
}

fn tag_pngs(scene: &TagScene, seed: u64) -> (Vec<u8>, Vec<u8>) {
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let render = |cam: &epec::geometry::camera::CameraModel, e: &Exposure| {
        let [w, h] = cam.dimensions_px().expect("size");
        let img = render_tag(cam, w as usize, h as usize, scene, e).expect("render");
        raster::write_png(&img, Depth::Sixteen).expect("png")
    };
    (render(&l, &exposure(seed)), render(&r, &exposure(seed + 1)))
}

#[tokio::test]
async fn an_apriltag_is_found_and_read_and_its_corners_make_a_full_pose_observation() {
    let server = Serve::start();
    with_ring_arm(&server).await;
    let scene = tag_scene(TAG_ID, 0.0);
    let (left, right) = tag_pngs(&scene, 11);
    let cams = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let h = TAG_SIDE_M / 2.0;
    // The layout's order: (−s/2, −s/2), (s/2, −s/2), (s/2, s/2), (−s/2, s/2).
    let layout = [(-h, -h), (h, -h), (h, h), (-h, h)];
    let (st, obs) = post_images_of(&server, "face_tag", &left, &right, false).await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    for (eye, cam) in [("left", &cams.0), ("right", &cams.1)] {
        let d = &obs["detections"][eye];
        assert_eq!(d["tag"], json!({"id": TAG_ID, "hamming_bits": 0}), "{d}");
        let corners = d["corners"].as_array().expect("corners");
        assert_eq!(corners.len(), 4);
        for (k, (x, y)) in layout.iter().enumerate() {
            let truth = cam
                .project_point(&(scene.centre_m + scene.rotation * Vector3::new(*x, *y, 0.0)))
                .expect("corner");
            let found = Vector2::new(
                corners[k][0].as_f64().expect("s"),
                corners[k][1].as_f64().expect("l"),
            );
            // The detector's target: 0.15 px at the 95th percentile.
            assert!(
                (found - truth).norm() < 0.15,
                "{eye} corner {k}: found {found:?}, truth {truth:?}"
            );
            // The observation triangulates exactly the corners found.
            assert_eq!(obs["corners"][k][format!("{eye}_pixel")], corners[k]);
        }
    }
    // The origin's vector is C within what the corners' error predicts: each corner
    // within 0.15 px in each eye, so at most 0.3 px of disparity, 2.3 mm of range on the
    // hazcams (7.5 mm per pixel), and the origin is the fitted mean of four corners.
    let c = v3(&obs["correction_m"]);
    let miss = (c - Vector3::from(C)).norm();
    assert!(miss < 0.0023, "correction {c:?} vs {C:?}: {miss:.5} m");
    assert!(obs["pose_correction"].is_object(), "{obs}");
    assert_eq!(obs["accepted"], true, "{}", obs["flags"]);
    // Each crop outlines the corners found: its first corner (the layout's first) in
    // yellow, the middle of every edge in green (within a pixel: the outline is dotted
    // every half pixel, so a dot lies within 0.25 px of the exact middle). The crop is the 128 px square whose first
    // pixel is the found centre rounded, less 64 (the tag is in the middle of the image,
    // so the square is not clipped).
    let id = obs["id"].as_i64().expect("id");
    for eye in ["left", "right"] {
        let d = &obs["detections"][eye];
        let at = |v: &Value| [v[0].as_f64().expect("s"), v[1].as_f64().expect("l")];
        let centre = at(&d["pixel"]);
        let origin = centre.map(|c| c.round() - 64.0);
        let corners: Vec<[f64; 2]> = d["corners"]
            .as_array()
            .expect("corners")
            .iter()
            .map(|c| {
                let p = at(c);
                [p[0] - origin[0], p[1] - origin[1]]
            })
            .collect();
        let png = server
            .api()
            .get(server.url(&format!("/v1/observations/{id}/crops/{eye}.png")))
            .send()
            .await
            .expect("crop")
            .bytes()
            .await
            .expect("bytes");
        let mut reader = png::Decoder::new(std::io::Cursor::new(png.to_vec()))
            .read_info()
            .expect("png");
        let mut rgb = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut rgb).expect("frame");
        assert_eq!((info.width, info.height), (128, 128));
        let colour = |p: [f64; 2]| {
            let k = 3 * (p[1].round() as usize * 128 + p[0].round() as usize);
            [rgb[k], rgb[k + 1], rgb[k + 2]]
        };
        assert_eq!(colour(corners[0]), [255, 255, 0], "{eye}: first corner");
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            let green = (-1..=1).any(|ds| {
                (-1..=1).any(|dl| {
                    colour([mid[0] + f64::from(ds), mid[1] + f64::from(dl)]) == [0, 255, 0]
                })
            });
            assert!(green, "{eye}: edge {k}");
        }
    }
    let before = history_count(&server).await;

    // Another tag where this one should be: not found, and the answer says what it read.
    let (left, right) = tag_pngs(&tag_scene(TAG_ID + 1, 0.0), 13);
    let (st, p) = post_images_of(&server, "face_tag", &left, &right, false).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:fiducial-not-found");
    let detail = p["detail"].as_str().expect("detail");
    assert!(
        detail.contains(&format!("read as tag {}", TAG_ID + 1)),
        "{detail}"
    );
    // This tag mounted a quarter turn from its layout: refused, its corners would be
    // named in the wrong order.
    let (left, right) = tag_pngs(&tag_scene(TAG_ID, -90.0), 15);
    let (st, p) = post_images_of(&server, "face_tag", &left, &right, true).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:fiducial-not-found");
    // Turned by −90° about its z-axis (toward the viewer) is a quarter turn clockwise
    // seen from the front.
    let detail = p["detail"].as_str().expect("detail");
    assert!(
        detail.contains("mounted 1 quarter turn(s) clockwise"),
        "{detail}"
    );
    assert_eq!(history_count(&server).await, before);
}

#[tokio::test]
async fn the_rovers_arm_model_sets_the_a_priori_arm_error_and_a_request_overrides_it() {
    let server = Serve::start();
    let scene = true_scene();
    let (left, right) = pngs(&scene, &exposure(31));
    // The window's bound is the arm error plus 3σ of the joints' reading (the same in
    // every case here), so the bounds' differences are the arm errors' differences.
    let bound = |v: &Value| {
        v["detections"]["left"]["window"]["bound_m"]
            .as_f64()
            .expect("bound")
    };
    let mut doc = ring_arm_doc();
    let (st, v) = post_json(
        &server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": doc}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    let (st, default) = post_images(&server, &left, &right, true).await;
    assert_eq!(st, StatusCode::OK, "{default}");
    // The rover's arm model says 12 mm.
    doc["a_priori_error_m"] = json!(0.012);
    let (st, v) = post_json(
        &server,
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": doc}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    let (st, rover) = post_images(&server, &left, &right, true).await;
    assert_eq!(st, StatusCode::OK, "{rover}");
    assert!(
        (bound(&default) - bound(&rover) - (0.025 - 0.012)).abs() < 1e-9,
        "default {} vs rover {}",
        bound(&default),
        bound(&rover)
    );
    // A request's own value wins.
    let joints = serde_json::to_string(&Q).expect("json");
    let (ct, body) = multipart(&[
        ("left", Some("left.png"), &left),
        ("right", Some("right.png"), &right),
        ("fiducial", None, b"ring"),
        ("sol", None, b"812"),
        ("joints_rad", None, joints.as_bytes()),
        ("stereo_pair", None, b"front_hazcam"),
        ("arm_error_m", None, b"0.04"),
        ("dry_run", None, b"true"),
    ]);
    let r = server
        .api()
        .post(server.url("/v1/rovers/mer-b/observations/from-images"))
        .header("content-type", ct)
        .body(body)
        .send()
        .await
        .expect("request");
    assert_eq!(r.status(), StatusCode::OK);
    let asked: Value = r.json().await.expect("json");
    assert!((bound(&asked) - bound(&rover) - (0.04 - 0.012)).abs() < 1e-9);
    // Out of range, or not a number, in the arm model: refused, nothing registered.
    for bad in [json!(0.5), json!(-0.01), json!("wide")] {
        doc["a_priori_error_m"] = bad.clone();
        let (st, p) = post_json(
            &server,
            "/v1/rovers/mer-b/arm-models",
            &json!({"arm_model": doc}),
        )
        .await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {p}");
    }
    let (st, again) = post_images(&server, &left, &right, true).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(bound(&again), bound(&rover));
}

#[test]
fn a_mer_product_rebuilt_around_a_real_label_is_decoded_and_its_tags_corners_found_through_the_labels_camera()
 {
    use epec::formats::mer_label::MerLabel;
    use epec::service::images::{ImageProduct, Sought, decode, detect_eye};
    use epec::vision::tag::{Tag, TagPrior};
    let text = crate::labels::text(crate::labels::SOL_4000);
    let cam = MerLabel::parse(&text).expect("label").camera.model;
    // A tag 0.6 m along the ray of pixel (650, 380), its front to the camera, upright
    // (its y toward smaller lines), turned 20° in its plane.
    let (centre, rotation) =
        TagScene::facing(&cam, &Vector2::new(650.0, 380.0), 0.6, 0.0, 20.0).expect("in view");
    let scene = TagScene {
        centre_m: centre,
        rotation,
        side_m: TAG_SIDE_M,
        id: TAG_ID,
        surround_share: 0.3,
    };
    let img = render_tag(&cam, 1024, 1024, &scene, &exposure(19)).expect("render");
    let values: Vec<u16> = img.pixels().iter().map(|&v| v as u16).collect();
    let decoded = decode(
        &ImageProduct {
            name: "1F483288473EFFCMUFP1214L0M1.IMG".into(),
            bytes: crate::images::mer_product(&text, &values),
            detached_label: None,
        },
        "left",
    )
    .expect("decodes");
    assert_eq!(decoded.image, img, "the product's pixels are the render's");
    let prior = TagPrior {
        centre_m: centre + Vector3::new(0.006, 0.004, -0.005),
        rotation: Rotation3::new(Vector3::new(0.0, 0.01, 0.01)) * scene.rotation,
    };
    let sought = Sought::Tag(
        Tag {
            side_m: TAG_SIDE_M,
            id: TAG_ID,
        },
        prior,
    );
    let label_cam = &decoded.label.as_ref().expect("label").camera.model;
    let d = detect_eye("left", &decoded, label_cam, &sought, (0.025, None)).expect("found");
    let h = TAG_SIDE_M / 2.0;
    for (k, (x, yy)) in [(-h, -h), (h, -h), (h, h), (-h, h)].iter().enumerate() {
        let truth = cam
            .project_point(&(centre + scene.rotation * Vector3::new(*x, *yy, 0.0)))
            .expect("corner");
        // The study's 95th percentile at SNR 50 and 0.5 px blur is 0.03 px; 0.1 px leaves
        // room for one render and is a fifth of a half-pixel slip.
        assert!(
            (d.detection.corners[k] - truth).norm() < 0.1,
            "corner {k}: {:?} vs {truth:?}",
            d.detection.corners[k]
        );
    }
    assert_eq!(d.detection.reading.map(|r| r.id), Some(TAG_ID));
}

/// The sol-4004 label pair (the real left label, and its right-eye version) with the
/// arm's five joint encoders set to `Q`, which holds the turret in the hazcams' view (at
/// the label's own joints the arm is raised above it).
fn label_pair_at_q() -> (String, String) {
    let at_q = |text: String| {
        let edited = text
            .replace(
                "(-0.11828 <rad>,-0.899988 <rad>,",
                "(0.05 <rad>,0.45 <rad>,",
            )
            .replace("0.499998 <rad>,1.57077 <rad>,", "1.05 <rad>,0.05 <rad>,")
            .replace(
                "-1.57096 <rad>,-0.121392 <rad>,",
                "0.0 <rad>,-0.121392 <rad>,",
            );
        assert_ne!(edited, text);
        edited
    };
    (
        at_q(crate::labels::text(crate::labels::SOL_4004)),
        at_q(crate::labels::right_label_of_sol_4004()),
    )
}

#[tokio::test]
async fn two_mer_products_alone_make_the_observation_through_the_api() {
    use epec::formats::mer_label::MerLabel;
    const BIN: &str = env!("CARGO_BIN_EXE_epec");
    let dir = tempfile::tempdir().expect("dir");
    let db = dir.path().join("pds.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    with_ring_arm(&server).await;
    let (left_label, right_label) = label_pair_at_q();
    let scene = true_scene();
    // Each eye rendered through its own label's camera model, and wrapped as a MER
    // product: the label, its VICAR records, the 16-bit image.
    let product = |label: &str, seed: u64| {
        let parsed = MerLabel::parse(label).expect("label");
        assert_eq!(parsed.idd.as_ref().expect("arm").encoders_rad, Q);
        let img =
            render_ring(&parsed.camera.model, 1024, 1024, &scene, &exposure(seed)).expect("render");
        let values: Vec<u16> = img.pixels().iter().map(|&v| v as u16).collect();
        (
            crate::images::mer_product(label, &values),
            parsed.camera.model,
        )
    };
    let (left, lcam) = product(&left_label, 41);
    let (right, rcam) = product(&right_label, 42);
    let (l_name, r_name) = (
        "1F483644096EFFCMX8P1214L0M1.IMG",
        "1F483644096EFFCMX8P1214R0M1.IMG",
    );
    // The labels give the sol, the joints and the pair: giving one as well is refused,
    // and nothing is stored.
    let before = history_count(&server).await;
    let (st, p) = post_form(
        &server,
        &[
            ("left", Some(l_name), &left),
            ("right", Some(r_name), &right),
            ("fiducial", None, b"ring"),
            ("sol", None, b"4004"),
        ],
    )
    .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert!(
        p["detail"]
            .as_str()
            .is_some_and(|d| d.contains("sol is given by the images' labels")),
        "{p}"
    );
    assert_eq!(history_count(&server).await, before);

    let (st, obs) = post_form(
        &server,
        &[
            ("left", Some(l_name), &left),
            ("right", Some(r_name), &right),
            ("fiducial", None, b"ring"),
        ],
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    assert_eq!(obs["sol"], 4004);
    assert_eq!(obs["stereo_pair"]["name"], "front_hazcam");
    assert_eq!(obs["joints_rad"], json!(Q));
    assert_eq!(
        obs["source_products"],
        json!(["1F483644096EFFCMX8P1214L0M1", "1F483644096EFFCMX8P1214R0M1"])
    );
    // The attitude as printed in the label.
    assert_eq!(obs["gravity_rover"], json!([0.140262, 0.0243029, 0.989816]));
    for (eye, cam) in [("left", &lcam), ("right", &rcam)] {
        let d = &obs["detections"][eye];
        let truth = cam.project_point(&scene.centre_m).expect("in view");
        let found = Vector2::new(
            d["pixel"][0].as_f64().expect("s"),
            d["pixel"][1].as_f64().expect("l"),
        );
        // The detector's target: 0.15 px at the 95th percentile.
        assert!(
            (found - truth).norm() < 0.15,
            "{eye}: found {found:?}, truth {truth:?}"
        );
        assert_eq!(
            d["product_id"],
            obs["source_products"][usize::from(eye == "right")]
        );
    }
    // The vector is C within what the detection error predicts: as for the PNG pair, at
    // most 0.3 px of disparity, 2.3 mm on the hazcams. (Each eye is rendered through its
    // label's model as printed, to six digits; the service triangulates through the
    // registered pair those models matched.)
    let c = v3(&obs["correction_m"]);
    let miss = (c - Vector3::from(C)).norm();
    assert!(miss < 0.0023, "correction {c:?} vs {C:?}: {miss:.5} m");
    assert_eq!(history_count(&server).await, before + 1);
    server.kill();

    // The command line, from the two files alone: the same observation stored again.
    let (lp, rp) = (dir.path().join(l_name), dir.path().join(r_name));
    std::fs::write(&lp, &left).expect("write");
    std::fs::write(&rp, &right).expect("write");
    let out = std::process::Command::new(BIN)
        .args([
            "observe",
            "--db",
            db.to_str().expect("db"),
            "--rover",
            "mer-b",
            "--fiducial",
            "ring",
            "--left",
            lp.to_str().expect("l"),
            "--right",
            rp.to_str().expect("r"),
        ])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(cli["id"].is_i64() && cli["id"] != obs["id"], "{cli}");
    for field in [
        "sol",
        "joints_rad",
        "source_products",
        "left_pixel",
        "right_pixel",
        "correction_m",
    ] {
        assert_eq!(cli[field], obs[field], "{field}");
    }
}
