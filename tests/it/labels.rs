//! MER PDS3 labels: five real Opportunity label headers (front hazcam left on sols 4000,
//! 4004 and 4173, navcam left on sols 4087 and 4709) read to the values printed in them,
//! their camera models round-tripped, malformed labels refused naming the line, and
//! `epec label check`'s kinematics held to an independent computation.

use std::path::{Path, PathBuf};
use std::process::Command;

use epec::formats::mer_label::{LabelError, MerLabel};
use epec::geometry::camera::CameraKind;
use nalgebra::{Matrix4, Vector2, Vector3, Vector4};
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_epec");

fn path(product: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/pds")
        .join(format!("{product}.lbl"))
}

pub fn text(product: &str) -> String {
    std::fs::read_to_string(path(product)).expect("label")
}

fn label(product: &str) -> MerLabel {
    MerLabel::parse(&text(product)).unwrap_or_else(|e| panic!("{product}: {e}"))
}

pub const SOL_4000: &str = "1F483288473EFFCMUFP1214L0M1";
pub const SOL_4004: &str = "1F483644096EFFCMX8P1214L0M1";
const SOL_4173: &str = "1F498644828EFFCONGP1214L0M1";
const SOL_4087: &str = "1N491020376ILFCNY9P0706L0M1";
const SOL_4709: &str = "1N546228391RADCYELP0684L0M1";
const ALL: [&str; 5] = [SOL_4000, SOL_4004, SOL_4173, SOL_4087, SOL_4709];

#[test]
fn the_five_labels_read_to_the_values_printed_in_them() {
    // (product, sol, instrument, counter, first C component, joint 2 encoder, tool frame,
    // tool x, gravity z), typed from the files.
    let expected = [
        (
            SOL_4000,
            4000,
            "FRONT_HAZCAM_LEFT",
            [194, 835, 1, 0, 0],
            0.609331,
            -0.900024,
            "APXS_FRAME",
            1.24616,
            0.986663,
        ),
        (
            SOL_4004,
            4004,
            "FRONT_HAZCAM_LEFT",
            [194, 936, 1, 0, 0],
            0.609331,
            -0.899988,
            "APXS_FRAME",
            1.24589,
            0.989816,
        ),
        (
            SOL_4173,
            4173,
            "FRONT_HAZCAM_LEFT",
            [196, 584, 1, 56, 203],
            0.609331,
            -0.899885,
            "MI_FRAME",
            1.18188,
            0.953111,
        ),
        (
            SOL_4087,
            4087,
            "NAVCAM_LEFT",
            [195, 973, 5, 25, 59],
            0.442604,
            -0.900102,
            "APXS_FRAME",
            0.870514,
            0.964529,
        ),
        (
            SOL_4709,
            4709,
            "NAVCAM_LEFT",
            [206, 265, 0, 13, 35],
            0.46726,
            -0.899795,
            "APXS_FRAME",
            0.869448,
            0.998149,
        ),
    ];
    for (product, sol, instrument, counter, c0, q2, frame, tool_x, gz) in expected {
        let l = label(product);
        assert_eq!(l.product_id, product);
        assert_eq!(l.sol, sol, "{product}");
        assert_eq!(l.host_id, "MER1");
        assert_eq!(l.instrument_id, instrument);
        assert_eq!(l.frame.as_deref(), Some("LEFT"));
        assert_eq!(l.rover_motion_counter, counter, "{product}");
        assert_eq!(
            l.rover_motion_counter_names,
            ["SITE", "DRIVE", "IDD", "PMA", "HGA"]
        );
        assert_eq!(l.camera.model.center_m().x, c0, "{product}");
        assert_eq!(l.camera.model.dimensions_px(), Some([1024, 1024]));
        assert_eq!(l.camera.reference_frame.as_deref(), Some("ROVER_FRAME"));
        let idd = l.idd.as_ref().expect("arm state");
        assert_eq!(idd.encoders_rad[1], q2, "{product}");
        assert_eq!(
            idd.encoders_rad[0], -0.11828,
            "{product}: joint 1 as printed"
        );
        assert!(idd.potentiometers_rad.is_some());
        let pose = l.tool_pose.as_ref().expect("tool pose");
        assert_eq!(pose.frame, frame);
        assert_eq!(pose.position_m[0], tool_x);
        assert_eq!(idd.gravity_rover.expect("gravity")[2], gz);
    }
    // The hazcams are CAHVORE type 3 with linearity 0.37, calibration 33; the navcams
    // CAHVOR, calibration 196.
    for p in [SOL_4000, SOL_4004, SOL_4173] {
        let l = label(p);
        assert_eq!(
            l.camera.model.kind(),
            CameraKind::Cahvore {
                model_type: epec::geometry::camera::CahvoreType::General,
                linearity: 0.37
            }
        );
        assert_eq!(l.camera.calibration_source_id.as_deref(), Some("33"));
    }
    for p in [SOL_4087, SOL_4709] {
        let l = label(p);
        assert_eq!(l.camera.model.kind(), CameraKind::Cahvor);
        assert_eq!(l.camera.calibration_source_id.as_deref(), Some("196"));
        if p == SOL_4087 {
            assert_eq!(
                l.camera.model.vectors().h,
                Vector3::new(884.72, 981.763, 24.1472)
            );
            assert_eq!(
                l.camera.model.vectors().r,
                Vector3::new(0.00096, -0.002183, 0.018547)
            );
        }
    }
    // Sol 4004 in full for the arm: all ten angles, the temperatures (1e+30 is "no
    // reading"), the mode and the pose's quaternion.
    let l = label(SOL_4004);
    let idd = l.idd.expect("arm state");
    assert_eq!(
        idd.encoders_rad,
        [-0.11828, -0.899988, 0.499998, 1.57077, -1.57096]
    );
    assert_eq!(
        idd.potentiometers_rad,
        Some([-0.121392, -0.908141, 0.470485, 1.60836, -1.58281])
    );
    assert_eq!(
        idd.temperatures_c,
        [
            ("AZIMUTH JOINT 1".to_string(), None),
            ("TURRET JOINT 5".to_string(), Some(11.9669))
        ]
    );
    assert_eq!(idd.mode.as_deref(), Some("FREE SPACE"));
    assert_eq!(idd.instrument.as_deref(), Some("APXS"));
    assert_eq!(idd.gravity_rover, Some([0.140262, 0.0243029, 0.989816]));
    assert_eq!(
        l.tool_pose.expect("pose").quaternion,
        [0.430245, -0.360155, 0.607526, 0.562219]
    );
    let v = l.camera.model.vectors();
    assert_eq!(v.e, Vector3::new(0.001442, 0.001522, 0.000483));
    assert_eq!(v.r, Vector3::new(3e-06, -0.012015, -0.007525));
}

#[test]
fn every_label_model_round_trips_through_project_and_unproject() {
    for p in ALL {
        let cam = label(p).camera.model;
        for px in [[512.0, 512.0], [100.0, 200.0], [900.0, 800.0]] {
            let pixel = Vector2::from(px);
            let ray = cam.unproject(&pixel).expect("unproject");
            let back = cam.project_point(&ray.at(1.5)).expect("project");
            assert!((back - pixel).norm() < 1e-6, "{p} {px:?}: {back}");
        }
    }
}

fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The tool position from the arm-model file itself, with a DH chain written out here
/// (not the crate's kinematics): base · Π links · tool offset.
fn independent_fk(tool: &str, q: &[f64; 5]) -> Vector3<f64> {
    let doc: Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("models/mer-b/arm.json"),
        )
        .expect("arm"),
    )
    .expect("json");
    let f = |v: &Value| v.as_f64().expect("number");
    let t = &doc["rover_from_base"]["translation_m"];
    let mut m = Matrix4::identity();
    m[(0, 3)] = f(&t[0]);
    m[(1, 3)] = f(&t[1]);
    m[(2, 3)] = f(&t[2]);
    for (j, qi) in doc["joints"].as_array().expect("joints").iter().zip(q) {
        m *= dh(
            qi + f(&j["theta_offset_rad"]),
            f(&j["d_m"]),
            f(&j["a_m"]),
            f(&j["alpha_rad"]),
        );
    }
    let t = doc["tools"]
        .as_array()
        .expect("tools")
        .iter()
        .find(|t| t["name"] == tool)
        .expect("tool");
    let (l, th) = (
        f(&t["on_turret"]["length_m"]),
        f(&t["on_turret"]["angle_rad"]),
    );
    let p = m * Vector4::new(l * th.sin(), 0.0, l * th.cos(), 1.0);
    Vector3::new(p.x, p.y, p.z)
}

#[test]
fn label_check_matches_an_independent_forward_kinematics_and_the_onboard_pose() {
    for p in ALL {
        let out = Command::new(BIN)
            .args(["label", "check"])
            .arg(path(p))
            .output()
            .expect("run");
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
        let l = label(p);
        let tool = v["tool"].as_str().expect("tool");
        let want = independent_fk(tool, &l.idd.expect("arm").encoders_rad);
        let got = Vector3::new(
            v["kinematic_position_m"][0].as_f64().expect("x"),
            v["kinematic_position_m"][1].as_f64().expect("y"),
            v["kinematic_position_m"][2].as_f64().expect("z"),
        );
        assert!((got - want).norm() < 1e-6, "{p}: {got} against {want}");
        // The onboard estimate includes what the nominal model lacks (droop above all):
        // the issue reports about 1 cm or less on these five labels.
        let d = v["distance_m"].as_f64().expect("distance");
        eprintln!(
            "{p}: onboard − kinematic = {} (|d| = {d:.4} m)",
            v["onboard_minus_kinematic_m"]
        );
        assert!(d < 0.015, "{p}: {d} m");
    }
    // Sol 4004 as the issue reports it: about (+3.6, +0.2, +7.3) mm.
    let out = Command::new(BIN)
        .args(["label", "check"])
        .arg(path(SOL_4004))
        .output()
        .expect("run");
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let d = &v["onboard_minus_kinematic_m"];
    for (i, mm) in [3.6, 0.2, 7.3].into_iter().enumerate() {
        let got = d[i].as_f64().expect("mm") * 1e3;
        // The issue gives it to 0.1 mm: within half of that, plus the rounding.
        assert!((got - mm).abs() < 0.1, "component {i}: {got} mm");
    }
}

#[test]
fn malformed_labels_name_the_line() {
    let good = text(SOL_4004);
    let line_of = |needle: &str| {
        good.lines()
            .position(|l| l.contains(needle))
            .expect("needle")
            + 1
    };
    let cases: Vec<(String, usize, &str)> = vec![
        // The camera group removed: the error names line 1 and the group.
        (
            good.replace(
                "GROUP                             = GEOMETRIC_CAMERA_MODEL",
                "GROUP                             = SOMETHING_ELSE",
            )
            .replace(
                "END_GROUP                         = GEOMETRIC_CAMERA_MODEL",
                "END_GROUP                         = SOMETHING_ELSE",
            ),
            1,
            "GEOMETRIC_CAMERA_MODEL",
        ),
        // A sequence cut short: the closing parenthesis is gone.
        (
            good.replace(
                "(0.609331,-0.041064,-0.233849)",
                "(0.609331,-0.041064,-0.233849",
            ),
            line_of("MODEL_COMPONENT_1 "),
            "MODEL_COMPONENT_1",
        ),
        // Two components where three belong.
        (
            good.replace("(0.703447,-0.005161,0.710729)", "(0.703447,-0.005161)"),
            line_of("MODEL_COMPONENT_2 "),
            "expected 3 components",
        ),
        // Not a number.
        (
            good.replace("(351.362,452.204,353.494)", "(351.362,abc,353.494)"),
            line_of("MODEL_COMPONENT_3 "),
            "\"abc\" is not a number",
        ),
        // An unknown model type.
        (
            good.replace(
                "MODEL_TYPE                      = CAHVORE",
                "MODEL_TYPE                      = PSPH",
            ),
            line_of("MODEL_TYPE "),
            "unknown camera model type",
        ),
        // A group that is never closed.
        (
            good.replace(
                "END_GROUP                         = IDD_ARTICULATION_STATE",
                "",
            ),
            line_of("GROUP                             = IDD_ARTICULATION_STATE"),
            "IDD_ARTICULATION_STATE",
        ),
    ];
    for (text, line, says) in cases {
        let e: LabelError = MerLabel::parse(&text).expect_err(says);
        assert_eq!(e.line(), line, "{says}: {e}");
        assert!(e.to_string().contains(says), "{e}");
    }
}

#[test]
fn label_info_and_camera_commands_read_a_label() {
    let out = Command::new(BIN)
        .args(["label", "info"])
        .arg(path(SOL_4173))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(0));
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["rover"], "mer-b");
    assert_eq!(v["rover_name"], "Opportunity");
    assert_eq!(v["sol"], 4173);
    assert_eq!(v["tool_pose"]["tool"], "mi");
    assert_eq!(v["idd"]["temperatures_c"][0]["value_c"], Value::Null);
    assert_eq!(v["camera"]["linearity"], 0.37);
    // The camera tools take a label as the model file and agree with the label's model.
    let cam = label(SOL_4173).camera.model;
    let point = Vector3::new(1.0, 0.1, 0.4);
    let want = cam.project_point(&point).expect("project");
    let out = Command::new(BIN)
        .args(["camera", "project", "--point", "1.0,0.1,0.4", "--model"])
        .arg(path(SOL_4173))
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["pixel"][0].as_f64(), Some(want.x));
    assert_eq!(v["pixel"][1].as_f64(), Some(want.y));
    let out = Command::new(BIN)
        .args(["camera", "info", "--model"])
        .arg(path(SOL_4087))
        .output()
        .expect("run");
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["kind"], "cahvor");
    // A broken label is a JSON problem with exit 2, naming the line.
    let dir = tempfile::tempdir().expect("dir");
    let bad = dir.path().join("bad.lbl");
    std::fs::write(
        &bad,
        text(SOL_4004).replace(
            "MODEL_COMPONENT_4               = (",
            "MODEL_COMPONENT_4               = [",
        ),
    )
    .expect("write");
    let out = Command::new(BIN)
        .args(["label", "info"])
        .arg(&bad)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let p: Value = serde_json::from_slice(&out.stderr).expect("problem");
    assert_eq!(p["type"], "urn:epec:problem:malformed-label");
    assert!(p["line"].as_u64().is_some(), "{p}");
}

use crate::common;

/// A right-eye label made from the sol-4004 left label for the test: the same header,
/// joints and sol, the eye and instrument renamed, a product id of its own, and the
/// camera model of the service's right hazcam printed to six significant digits as
/// labels print them. (No right-eye label of that sol is in the repository; the built-in
/// right hazcam is itself a stand-in, `models/mer-b/front_hazcam_right.cahvore`.)
pub fn right_label_of_sol_4004() -> String {
    text(SOL_4004)
        .replace(
            "FRAME_ID                         = LEFT",
            "FRAME_ID                         = RIGHT",
        )
        .replace(
            "INSTRUMENT_ID                    = FRONT_HAZCAM_LEFT",
            "INSTRUMENT_ID                    = FRONT_HAZCAM_RIGHT",
        )
        .replace(
            "PRODUCT_ID                       = 1F483644096EFFCMX8P1214L0M1",
            "PRODUCT_ID                       = 1F483644096EFFCMX8P1214R0M1",
        )
        .replace(
            "MODEL_COMPONENT_1               = (0.609331,-0.041064,-0.233849)",
            "MODEL_COMPONENT_1               = (0.609860,0.0589344,-0.233646)",
        )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observation_from_two_labels_is_the_observation_typed_by_hand() {
    let server = common::Serve::start();
    let api = server.api();
    let left = label(SOL_4004);
    let q = left.idd.as_ref().expect("arm").encoders_rad;
    // At these joints the arm is raised above the hazcams' view, so the fiducial's pixels
    // are made for a point 0.9 m in front of the left camera: the stored vector is then
    // p_kin − that point (implausibly long, so stored as not accepted, which does not
    // matter here: the two ways in must agree).
    let (lcam, rcam) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("pair");
    let arm = epec::models::builtin_rover("mer-b").expect("rover").arm;
    let v = lcam.vectors();
    let truth = v.c + v.a * 0.9 + lcam.internal().h_prime * 0.05;
    let p_kin = arm.forward("apxs", &q).expect("fk").position_m;
    let lp = lcam.project_point(&truth).expect("left sees it");
    let rp = rcam.project_point(&truth).expect("right sees it");
    let body = serde_json::json!({
        "left_label": text(SOL_4004), "right_label": right_label_of_sol_4004(),
        "fiducial": "apxs", "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]});
    let url = server.url("/v1/rovers/mer-b/observations/from-labels");
    let r = api.post(&url).json(&body).send().await.expect("post");
    let status = r.status();
    let from_labels: Value = r.json().await.expect("json");
    assert_eq!(status, 201, "{from_labels}");
    assert_eq!(
        from_labels["source_products"],
        serde_json::json!([SOL_4004, "1F483644096EFFCMX8P1214R0M1"])
    );
    assert_eq!(from_labels["sol"], 4004);
    assert_eq!(from_labels["stereo_pair"]["name"], "front_hazcam");
    // The attitude and joint temperatures as printed in the label (typed by hand); the
    // azimuth joint's 1e+30 is the label's "no reading" and is left out.
    assert_eq!(
        from_labels["gravity_rover"],
        serde_json::json!([0.140262, 0.0243029, 0.989816])
    );
    assert_eq!(
        from_labels["temperatures_c"],
        serde_json::json!({"TURRET JOINT 5": 11.9669})
    );
    // The same observation typed in: the same vector, to the bit.
    let typed = serde_json::json!({"sol": 4004, "fiducial": "apxs", "joints_rad": q,
        "stereo_pair": "front_hazcam", "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]});
    let r = api
        .post(server.url("/v1/rovers/mer-b/observations"))
        .json(&typed)
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let by_hand: Value = r.json().await.expect("json");
    for field in [
        "correction_m",
        "kinematic_position_m",
        "stereo_position_m",
        "joints_rad",
    ] {
        assert_eq!(from_labels[field], by_hand[field], "{field}");
    }
    assert_eq!(by_hand["source_products"], serde_json::json!([]));
    assert_eq!(by_hand["gravity_rover"], Value::Null);
    assert_eq!(by_hand["temperatures_c"], serde_json::json!({}));
    // And it is p_kin − the point the pixels show, to the triangulation's precision
    // (noise-free pixels of exact models: well below a micrometre).
    let c = &from_labels["correction_m"];
    let c = Vector3::new(
        c[0].as_f64().expect("x"),
        c[1].as_f64().expect("y"),
        c[2].as_f64().expect("z"),
    );
    assert!(
        (c - (p_kin - truth)).norm() < 1e-6,
        "{c} against {}",
        p_kin - truth
    );
    // Labels that do not fit are 422s saying what, and store nothing.
    let refuse = |left: String, right: String, slug: &'static str| {
        let body = serde_json::json!({"left_label": left, "right_label": right,
            "fiducial": "apxs", "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]});
        let (api, url) = (api.clone(), url.clone());
        async move {
            let r = api.post(&url).json(&body).send().await.expect("post");
            assert_eq!(r.status(), 422, "{slug}");
            let p: Value = r.json().await.expect("problem");
            assert_eq!(p["type"], format!("urn:epec:problem:{slug}"), "{p}");
            p
        }
    };
    let right = right_label_of_sol_4004();
    let p = refuse(
        text(SOL_4004),
        right.replace(
            "(0.703447,-0.005161,0.710729)",
            "(0.703447,-0.005161,0.711729)",
        ),
        "label-camera-mismatch",
    )
    .await;
    assert!(
        p["detail"].as_str().is_some_and(|d| d.contains("right A")),
        "{p}"
    );
    refuse(
        text(SOL_4004),
        right.replace("= MER1", "= MER2"),
        "label-rover-mismatch",
    )
    .await;
    refuse(
        text(SOL_4004),
        right.replace("= 4004", "= 4005"),
        "label-sol-mismatch",
    )
    .await;
    refuse(
        text(SOL_4004),
        right.replace("0.499998 <rad>", "0.51 <rad>"),
        "label-joints-mismatch",
    )
    .await;
    refuse(text(SOL_4004), text(SOL_4004), "label-eye-mismatch").await;
    refuse(
        text(SOL_4004),
        right.replace(
            "(0.140262,0.0243029,0.989816)",
            "(0.150262,0.0243029,0.989816)",
        ),
        "label-gravity-mismatch",
    )
    .await;
    let p = refuse(
        text(SOL_4004).replace("(0.609331,", "(0.609331"),
        right.clone(),
        "malformed-label",
    )
    .await;
    assert_eq!(p["location"], "left_label", "{p}");
    let r = api
        .get(server.url("/v1/rovers/mer-b/corrections"))
        .send()
        .await
        .expect("get");
    let page: Value = r.json().await.expect("json");
    assert_eq!(
        page["items"].as_array().map(Vec::len),
        Some(2),
        "only the two good ones"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stereo_pair_version_can_come_from_two_labels() {
    let server = common::Serve::start();
    let api = server.api();
    let body = serde_json::json!({"name": "front_hazcam", "left": text(SOL_4004),
        "right": right_label_of_sol_4004(), "notes": "from the sol 4004 labels",
        "expected_current_version": 1});
    let r = api
        .post(server.url("/v1/rovers/mer-b/stereo-pairs"))
        .json(&body)
        .send()
        .await
        .expect("post");
    let status = r.status();
    let v: Value = r.json().await.expect("json");
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["version"], 2);
    // The stored model text is a JPL model file with the label named in a comment, and it
    // parses back to the label's model.
    let left = v["left_model"].as_str().expect("text");
    assert!(left.contains(SOL_4004), "{left}");
    let back = epec::geometry::camera_file::parse_model_file(left)
        .expect("parses")
        .model;
    assert_eq!(back.vectors(), label(SOL_4004).camera.model.vectors());
}

/// Pixels of a point 0.9 m in front of the left hazcam (plus 5 cm along H'), through the
/// built-in front hazcam pair.
fn pixels_in_view() -> (Vector2<f64>, Vector2<f64>) {
    let (lcam, rcam) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("pair");
    let v = lcam.vectors();
    let truth = v.c + v.a * 0.9 + lcam.internal().h_prime * 0.05;
    (
        lcam.project_point(&truth).expect("left"),
        rcam.project_point(&truth).expect("right"),
    )
}

#[test]
fn epec_label_observe_stores_the_same_observation_and_respects_a_running_server() {
    let dir = tempfile::tempdir().expect("dir");
    let db = dir.path().join("epec.db");
    let right = dir.path().join("right.lbl");
    std::fs::write(&right, right_label_of_sol_4004()).expect("write");
    let (lp, rp) = pixels_in_view();
    let observe = |db: &Path| {
        Command::new(BIN)
            .args([
                "label",
                "observe",
                "--rover",
                "mer-b",
                "--fiducial",
                "apxs",
                "--db",
            ])
            .arg(db)
            .arg("--left-label")
            .arg(path(SOL_4004))
            .arg("--right-label")
            .arg(&right)
            .args(["--left-pixel", &format!("{},{}", lp.x, lp.y)])
            .args(["--right-pixel", &format!("{},{}", rp.x, rp.y)])
            .env("RUST_LOG", "warn")
            .output()
            .expect("run")
    };
    let out = observe(&db);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["id"], 1);
    assert_eq!(v["sol"], 4004);
    assert_eq!(v["source_products"][0], SOL_4004);
    // While a service owns the file the CLI refuses, naming the API to use.
    let server = common::Serve::start_bare(&db, &[], "warn").expect("serve");
    let out = observe(&db);
    assert_eq!(out.status.code(), Some(2));
    let p: Value = serde_json::from_slice(&out.stderr).expect("problem");
    assert_eq!(p["type"], "urn:epec:problem:database-in-use");
    assert!(
        p["detail"]
            .as_str()
            .is_some_and(|d| d.contains("from-labels")),
        "{p}"
    );
    drop(server);
}
