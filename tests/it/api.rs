//! The service end to end: a real server on 127.0.0.1:0, a real SQLite file, real HTTP.

use std::path::{Path, PathBuf};

use epec::geometry::camera::CameraModel;
use epec::geometry::kinematics::ArmModel;
use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::Vector3;
use reqwest::StatusCode;
use serde_json::{Value, json};
use tokio::sync::oneshot;

use crate::common;

use common::{Api, PRINCIPALS};

struct Server {
    base: String,
    client: Api,
    stop: Option<oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<()>>,
}

impl Server {
    async fn start(db: &Path) -> Server {
        let state = epec::api::open_state(db).await.expect("open store");
        // The test tokens, made on the first start and kept beside the file for the
        // next server on it.
        let side = common::tokens_file(db);
        let tokens: std::collections::HashMap<String, String> = match std::fs::read(&side) {
            Ok(text) => serde_json::from_slice(&text).expect("tokens file"),
            Err(_) => {
                let mut tokens = std::collections::HashMap::new();
                for (name, role) in PRINCIPALS {
                    let roles = epec::service::auth::Roles::parse(&[role]).expect("role");
                    let t = state.create_token(name, &roles, None).await.expect("token");
                    tokens.insert(name.to_string(), t.token);
                }
                std::fs::write(&side, serde_json::to_vec(&tokens).expect("json")).expect("write");
                tokens
            }
        };
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind");
        let addr = listener.local_addr().expect("addr");
        let (stop, stopped) = oneshot::channel::<()>();
        let store = state.store.clone();
        let task = tokio::spawn(async move {
            axum::serve(listener, epec::api::app(state))
                .with_graceful_shutdown(async {
                    let _ = stopped.await;
                })
                .await
                .expect("serve");
            store.close().await;
        });
        Server {
            base: format!("http://{addr}"),
            client: Api::new(std::sync::Arc::new(tokens)),
            stop: Some(stop),
            task: Some(task),
        }
    }

    async fn shutdown(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.task.take() {
            t.await.expect("server task");
        }
    }

    /// Plan a placement and take it through approval and uplink, checking each step.
    async fn uplinked(&self, body: &Value, sol: i64) -> (Value, i64) {
        let (st, plan) = self.post("/v1/rovers/mer-b/placements", body).await;
        assert_eq!(st, StatusCode::CREATED, "{plan}");
        let id = plan["id"].as_i64().expect("id");
        for step in ["approve", "uplink"] {
            let (st, p) = self
                .post(
                    &format!("/v1/placements/{id}/{step}"),
                    &transition(sol, "ok"),
                )
                .await;
            assert_eq!(st, StatusCode::OK, "{step}: {p}");
        }
        (plan, id)
    }

    /// Store Table 3's sol-698 vector (fiducial at `Q0`, true error `TABLE3_C`).
    async fn table3_observation(&self) -> Value {
        let body = observation_body(698, &Q0, Vector3::from(TABLE3_C));
        let (st, obs) = self.post("/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, StatusCode::CREATED, "{obs}");
        obs
    }

    /// A proposed plan for the README's APXS target (no stored vector near it needed).
    async fn table3_plan(&self) -> Value {
        let body = placement_body(699, Vector3::new(1.023, -0.017, 0.345));
        let (st, plan) = self.post("/v1/rovers/mer-b/placements", &body).await;
        assert_eq!(st, StatusCode::CREATED, "{plan}");
        plan
    }

    async fn get(&self, path: &str) -> (StatusCode, Value) {
        let r = self
            .client
            .get(format!("{}{path}", self.base))
            .send()
            .await
            .expect("request");
        let status = r.status();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    async fn post(&self, path: &str, body: &Value) -> (StatusCode, Value) {
        let r = self
            .client
            .post(format!("{}{path}", self.base))
            .json(body)
            .send()
            .await
            .expect("request");
        let status = r.status();
        let problem = r.headers().get("content-type").is_some_and(|v| {
            v.to_str()
                .unwrap_or("")
                .starts_with("application/problem+json")
        });
        let v: Value = r.json().await.unwrap_or(Value::Null);
        if !status.is_success() {
            assert!(problem, "{path}: error responses are problem+json, got {v}");
            assert_eq!(v["status"], status.as_u16(), "{v}");
            assert!(
                v["type"]
                    .as_str()
                    .is_some_and(|t| t.starts_with("urn:epec:problem:")),
                "{v}"
            );
        }
        (status, v)
    }
}

fn temp_db() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    (dir, db)
}

fn arm() -> ArmModel {
    builtin_rover("mer-b").expect("built in").arm
}

fn hazcams() -> (CameraModel, CameraModel) {
    builtin_pair("mer-b", "front_hazcam").expect("built in")
}

fn v3(v: &Value) -> Vector3<f64> {
    let a = v.as_array().expect("array");
    Vector3::new(
        a[0].as_f64().expect("x"),
        a[1].as_f64().expect("y"),
        a[2].as_f64().expect("z"),
    )
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// Opportunity sol 698, attempt 1 (EPEC paper, Table 3): the correction vector, metres.
const TABLE3_C: [f64; 3] = [-0.00499736, -0.00470137, -0.00100508];
const Q0: [f64; 5] = [0.05, 0.45, 1.05, 0.05, 0.0];

/// An observation body for a fiducial (`turret`) at joints `q` that the cameras really see
/// at `p_kin − c_true`.
fn observation_body(sol: i64, q: &[f64], c_true: Vector3<f64>) -> Value {
    let p_kin = arm().forward("turret", q).expect("fk").position_m;
    let truth = p_kin - c_true;
    let (l, r) = hazcams();
    let lp = l.project_point(&truth).expect("left sees it");
    let rp = r.project_point(&truth).expect("right sees it");
    json!({"sol": sol, "fiducial": "turret", "joints_rad": q, "stereo_pair": "front_hazcam",
           "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]})
}

fn placement_body(sol: i64, target: Vector3<f64>) -> Value {
    json!({"sol": sol, "tool": "apxs",
           "target": {"position_m": [target.x, target.y, target.z], "azimuth_rad": 0.0, "elevation_rad": std::f64::consts::FRAC_PI_2},
           "policy": "nearest", "max_distance_m": 0.1})
}

fn transition(sol: i64, comment: &str) -> Value {
    json!({"sol": sol, "comment": comment})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_three_sol_workflow_corrects_approves_uplinks_and_verifies() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let c = Vector3::from(TABLE3_C);

    // Sol 1: image the fiducial.
    let (st, obs) = s
        .post(
            "/v1/rovers/mer-b/observations",
            &observation_body(698, &Q0, c),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    assert!(
        (v3(&obs["correction_m"]) - c).norm() < 1e-9,
        "{}",
        obs["correction_m"]
    );
    assert!((obs["correction_norm_m"].as_f64().expect("norm") - c.norm()).abs() < 1e-9);
    assert!(obs["ray_gap_m"].as_f64().expect("gap") < 1e-9);
    assert_eq!(obs["accepted"], true);
    assert_eq!(obs["flags"], json!([]));
    let p_kin = arm().forward("turret", &Q0).expect("fk").position_m;
    assert!((v3(&obs["kinematic_position_m"]) - p_kin).norm() < 1e-12);
    assert!((v3(&obs["stereo_position_m"]) - (p_kin - c)).norm() < 1e-9);
    let (st, again) = s.get(&format!("/v1/observations/{}", obs["id"])).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(again, obs);

    // Sol 2: plan a placement 2.5 cm from the vector's anchor, review and uplink it.
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(-0.02, 0.015, 0.0);
    let (st, plan) = s
        .post("/v1/rovers/mer-b/placements", &placement_body(699, target))
        .await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    assert_eq!(plan["status"], "proposed");
    let src = &plan["correction"]["sources"][0];
    assert_eq!(src["correction_id"], obs["correction_id"]);
    assert!((src["distance_m"].as_f64().expect("d") - 0.025).abs() < 1e-9);
    assert!((v3(&plan["correction"]["vector_m"]) - c).norm() < 1e-9);
    assert!((v3(&plan["corrected_target"]["position_m"]) - (target + c)).norm() < 1e-9);
    // The joints reach the corrected target and the uncorrected ones the target (checked
    // here by FK, independently of the service).
    let q = floats(&plan["joints_rad"]);
    let q_unc = floats(&plan["uncorrected_joints_rad"]);
    assert!((arm().forward("apxs", &q).expect("fk").position_m - (target + c)).norm() < 1e-9);
    assert!((arm().forward("apxs", &q_unc).expect("fk").position_m - target).norm() < 1e-9);
    assert_eq!(
        arm().branch("apxs", &q).expect("b"),
        arm().branch("apxs", &q_unc).expect("b"),
        "a 7 mm correction keeps the branch"
    );
    assert!(
        plan["warnings"]
            .as_array()
            .expect("warnings")
            .iter()
            .any(|w| w["code"] == "no_locality_model")
    );
    let id = plan["id"].as_i64().expect("id");
    // The answer copies the stored plan's text; a read serializes the plan again.
    assert_eq!(s.get(&format!("/v1/placements/{id}")).await.1, plan);

    let (st, _) = s
        .post(
            &format!("/v1/placements/{id}/uplink"),
            &transition(699, "too early"),
        )
        .await;
    assert_eq!(
        st,
        StatusCode::CONFLICT,
        "uplink needs an approved placement"
    );
    let (st, approved) = s
        .post(
            &format!("/v1/placements/{id}/approve"),
            &transition(699, "reviewed: clear of the rock edge"),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{approved}");
    assert_eq!(approved["status"], "approved");
    let (st, _) = s
        .post(
            &format!("/v1/placements/{id}/approve"),
            &transition(699, "twice"),
        )
        .await;
    assert_eq!(st, StatusCode::CONFLICT);
    let (st, uplinked) = s
        .post(
            &format!("/v1/placements/{id}/uplink"),
            &transition(699, "in the sol 699 sequence"),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(uplinked["status"], "uplinked");
    let history = uplinked["history"].as_array().expect("history");
    let steps: Vec<&str> = history
        .iter()
        .map(|e| e["to_status"].as_str().expect("status"))
        .collect();
    assert_eq!(steps, ["proposed", "approved", "uplinked"]);
    assert!(
        history
            .iter()
            .zip(["planner", "reviewer", "operator"])
            .all(|(e, who)| e["actor"] == who && e["at"].is_string())
    );
    assert_eq!(history[1]["comment"], "reviewed: clear of the rock edge");

    // Sol 3: the arm sits at the uplinked joints; its error is locally the same c.
    let (st, ver) = s
        .post(
            &format!("/v1/placements/{id}/verification"),
            &observation_body(701, &q, c),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{ver}");
    assert_eq!(ver["status"], "verified");
    assert!(
        ver["final_error_m"].as_f64().expect("err") < 1e-6,
        "{}",
        ver["final_error_m"]
    );
    assert!((v3(&ver["vision_tool_position_m"]) - target).norm() < 1e-6);
    assert_eq!(ver["observation"]["purpose"], "verification");
    let (st, placed) = s.get(&format!("/v1/placements/{id}")).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(placed["status"], "verified");
    assert_eq!(placed["verifications"][0]["status"], "verified");
    // The verification's own vector is stored.
    let (_, page) = s
        .get("/v1/rovers/mer-b/corrections?sol_min=701&sol_max=701")
        .await;
    assert_eq!(page["items"].as_array().expect("items").len(), 1);
    assert_eq!(page["items"][0]["id"], ver["observation"]["correction_id"]);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_missed_placement_needs_iteration_and_proposes_the_next_one() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(0.01, -0.02, 0.0);
    let (plan, id) = s.uplinked(&placement_body(699, target), 699).await;
    // The real error near the target differs by 3 mm along x from the vector applied.
    let q = floats(&plan["joints_rad"]);
    let delta = Vector3::new(0.003, 0.0, 0.0);
    let (st, ver) = s
        .post(
            &format!("/v1/placements/{id}/verification"),
            &observation_body(701, &q, c + delta),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{ver}");
    assert_eq!(ver["status"], "needs_iteration");
    assert!((ver["final_error_m"].as_f64().expect("err") - 0.003).abs() < 1e-6);
    let next = &ver["next_placement"];
    assert_eq!(next["status"], "proposed");
    assert_eq!(next["iteration"], 2);
    assert_eq!(next["previous_placement_id"], id);
    // Look and move: the next command moves by the miss the cameras saw (target − seen = δ).
    let moved =
        v3(&next["corrected_target"]["position_m"]) - v3(&plan["corrected_target"]["position_m"]);
    assert!((moved - delta).norm() < 1e-6, "moved {moved}");
    let q2 = floats(&next["joints_rad"]);
    assert!(
        (arm().forward("apxs", &q2).expect("fk").position_m
            - v3(&next["corrected_target"]["position_m"]))
        .norm()
            < 1e-9
    );
    let (_, old) = s.get(&format!("/v1/placements/{id}")).await;
    assert_eq!(old["status"], "needs_iteration");
    assert_eq!(old["verifications"][0]["next_placement_id"], next["id"]);
    // A verification of a placement that is not uplinked is a conflict.
    let (st, _) = s
        .post(
            &format!("/v1/placements/{}/verification", next["id"]),
            &observation_body(702, &q2, c),
        )
        .await;
    assert_eq!(st, StatusCode::CONFLICT);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn everything_persists_across_a_restart() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(-0.01, 0.0, 0.0);
    let (st, plan) = s
        .post("/v1/rovers/mer-b/placements", &placement_body(699, target))
        .await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    let id = plan["id"].as_i64().expect("id");
    let (st, approved) = s
        .post(
            &format!("/v1/placements/{id}/approve"),
            &transition(699, "ok"),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{approved}");
    assert_eq!(approved["status"], "approved");
    let (st, rovers) = s.get("/v1/rovers").await;
    assert_eq!(st, StatusCode::OK, "{rovers}");
    let (st, page) = s.get("/v1/rovers/mer-b/corrections").await;
    assert_eq!(st, StatusCode::OK, "{page}");
    assert_eq!(page["items"].as_array().map(Vec::len), Some(1), "{page}");
    s.shutdown().await;

    // Each answer after the restart is a 200 and equals the one before it.
    let s = Server::start(&db).await;
    let ok = |(st, body): (StatusCode, Value)| {
        assert_eq!(st, StatusCode::OK, "{body}");
        body
    };
    assert_eq!(ok(s.get(&format!("/v1/placements/{id}")).await), approved);
    assert_eq!(
        ok(s.get(&format!("/v1/observations/{}", obs["id"])).await),
        obs
    );
    assert_eq!(ok(s.get("/v1/rovers").await), rovers, "no second seeding");
    assert_eq!(ok(s.get("/v1/rovers/mer-b/corrections").await), page);
    let (st, _) = s
        .post(
            &format!("/v1/placements/{id}/uplink"),
            &transition(700, "after restart"),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn correction_history_filters_by_place_and_sol_and_pages() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let c = Vector3::from(TABLE3_C);
    let poses: [[f64; 5]; 4] = [
        Q0,
        [0.15, 0.45, 1.05, 0.05, 0.0],
        [-0.1, 0.5, 1.0, 0.1, 0.0],
        [0.05, 0.3, 1.3, 0.05, 0.0],
    ];
    let mut anchors = Vec::new();
    for (i, q) in poses.iter().enumerate() {
        let (st, o) = s
            .post(
                "/v1/rovers/mer-b/observations",
                &observation_body(700 + i as i64, q, c),
            )
            .await;
        assert_eq!(st, StatusCode::CREATED, "{o}");
        anchors.push(v3(&o["stereo_position_m"]));
    }
    let a = anchors[0];
    let within: Vec<usize> = (0..4)
        .filter(|i| (anchors[*i] - a).norm() <= 0.05)
        .collect();
    let (st, near) = s
        .get(&format!(
            "/v1/rovers/mer-b/corrections?near={},{},{}&radius_m=0.05",
            a.x, a.y, a.z
        ))
        .await;
    assert_eq!(st, StatusCode::OK);
    let items = near["items"].as_array().expect("items");
    assert_eq!(items.len(), within.len(), "{near}");
    assert!(
        items
            .iter()
            .all(|i| i["distance_m"].as_f64().expect("d") <= 0.05)
    );
    let (_, sols) = s
        .get("/v1/rovers/mer-b/corrections?sol_min=701&sol_max=702")
        .await;
    let got: Vec<i64> = sols["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|i| i["sol"].as_i64().expect("sol"))
        .collect();
    assert_eq!(got, [701, 702]);
    // Pages of 3 then 1, by id, with an opaque cursor.
    let (_, p1) = s.get("/v1/rovers/mer-b/corrections?limit=3").await;
    assert_eq!(p1["items"].as_array().expect("items").len(), 3);
    let cursor = p1["next_cursor"].as_str().expect("cursor");
    let (_, p2) = s
        .get(&format!(
            "/v1/rovers/mer-b/corrections?limit=3&cursor={cursor}"
        ))
        .await;
    assert_eq!(p2["items"].as_array().expect("items").len(), 1);
    assert!(p2["next_cursor"].is_null());
    assert_eq!(p2["items"][0]["sol"], 703);
    for bad in [
        "near=1,2&radius_m=0.1",
        "near=1,2,3",
        "radius_m=0.1",
        "limit=0",
        "cursor=zz",
        "sol_min=-4",
        "near=1,2,3&radius_m=-1",
        "frobnicate=1",
    ] {
        let (st, p) = s.get(&format!("/v1/rovers/mer-b/corrections?{bad}")).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {p}");
    }
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_error_class_is_a_problem_and_stores_nothing() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let c = Vector3::from(TABLE3_C);
    let good = observation_body(698, &Q0, c);
    let post_obs = |body: Value| {
        let s = &s;
        async move { s.post("/v1/rovers/mer-b/observations", &body).await }
    };
    // 404s.
    assert_eq!(s.get("/v1/rovers/nope").await.0, StatusCode::NOT_FOUND);
    assert_eq!(
        s.post("/v1/rovers/nope/observations", &good).await.0,
        StatusCode::NOT_FOUND
    );
    assert_eq!(s.get("/v1/placements/999").await.0, StatusCode::NOT_FOUND);
    assert_eq!(s.get("/v1/observations/999").await.0, StatusCode::NOT_FOUND);
    assert_eq!(s.get("/v1/nothing-here").await.0, StatusCode::NOT_FOUND);
    // 422s: non-finite, wrong lengths, unknown names, pixels off the image.
    let raw = s
        .client
        .post(format!("{}/v1/rovers/mer-b/observations", s.base))
        .header("content-type", "application/json")
        .body(good.to_string().replacen("0.45", "1e999", 1))
        .send()
        .await
        .expect("request");
    assert_eq!(raw.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let mut short = good.clone();
    short["joints_rad"] = json!([0.1, 0.2, 0.3, 0.4]);
    let (st, p) = post_obs(short).await;
    assert_eq!(
        (
            st,
            p["detail"]
                .as_str()
                .is_some_and(|d| d.contains("5 joint angles"))
        ),
        (StatusCode::UNPROCESSABLE_ENTITY, true),
        "{p}"
    );
    let mut long_px = good.clone();
    long_px["left_pixel"] = json!([1.0, 2.0, 3.0]);
    assert_eq!(post_obs(long_px).await.0, StatusCode::UNPROCESSABLE_ENTITY);
    let mut fid = good.clone();
    fid["fiducial"] = json!("no-such-frame");
    assert_eq!(post_obs(fid).await.0, StatusCode::UNPROCESSABLE_ENTITY);
    let mut pair = good.clone();
    pair["stereo_pair"] = json!("rear_hazcam");
    assert_eq!(post_obs(pair).await.0, StatusCode::UNPROCESSABLE_ENTITY);
    let mut off = good.clone();
    off["left_pixel"] = json!([1030.0, 10.0]);
    let (st, p) = post_obs(off.clone()).await;
    assert_eq!(
        (st, p["field"].clone()),
        (StatusCode::UNPROCESSABLE_ENTITY, json!("left_pixel"))
    );
    // A batch with one bad item stores none of them.
    let (st, p) = s
        .post(
            "/v1/rovers/mer-b/observations/batch",
            &json!({"observations": [good.clone(), off]}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(p["location"], "observations[1]");
    let (_, page) = s.get("/v1/rovers/mer-b/corrections").await;
    assert_eq!(
        page["items"],
        json!([]),
        "nothing stored by failed requests"
    );
    // Placements: unknown tool, unreachable target (with its residual), missing actor.
    let far = Vector3::new(3.0, 0.0, 0.0);
    let mut tool = placement_body(699, Vector3::new(1.0, 0.0, 0.3));
    tool["tool"] = json!("drill");
    assert_eq!(
        s.post("/v1/rovers/mer-b/placements", &tool).await.0,
        StatusCode::UNPROCESSABLE_ENTITY
    );
    let (st, p) = s
        .post("/v1/rovers/mer-b/placements", &placement_body(699, far))
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(p["type"], "urn:epec:problem:ik-unreachable");
    assert!(p["position_residual_m"].as_f64().expect("residual") > 1.0);
    let anonymous = reqwest::Client::new()
        .post(format!("{}/v1/rovers/mer-b/placements", s.base))
        .json(&placement_body(699, Vector3::new(1.0, 0.0, 0.3)))
        .send()
        .await
        .expect("request");
    assert_eq!(
        anonymous.status(),
        StatusCode::UNAUTHORIZED,
        "every step is attributed to a token"
    );
    let mut someone_else = placement_body(699, Vector3::new(1.0, 0.0, 0.3));
    someone_else["actor"] = json!("j.smith");
    let (st, p) = s.post("/v1/rovers/mer-b/placements", &someone_else).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:actor-mismatch");
    assert_eq!(
        s.get("/v1/placements/1").await.0,
        StatusCode::NOT_FOUND,
        "no placement was stored"
    );
    // 400, 413, 415.
    let bad_json = s
        .client
        .post(format!("{}/v1/rovers/mer-b/observations", s.base))
        .header("content-type", "application/json")
        .body("{\"sol\":")
        .send()
        .await
        .expect("request");
    assert_eq!(bad_json.status(), StatusCode::BAD_REQUEST);
    let big = json!({"sol": 1, "fiducial": "x".repeat(2 << 20)});
    // On its own client: the server closes a connection whose body it refused unread, and
    // a pooled client could hand that closed connection to the next request.
    let too_large = Api::new(s.client.tokens.clone())
        .post(format!("{}/v1/rovers/mer-b/observations", s.base))
        .json(&big)
        .send()
        .await
        .expect("request");
    assert_eq!(too_large.status(), StatusCode::PAYLOAD_TOO_LARGE);
    let no_type = s
        .client
        .post(format!("{}/v1/rovers/mer-b/observations", s.base))
        .body(good.to_string())
        .send()
        .await
        .expect("request");
    assert_eq!(no_type.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
    // 409s: duplicate rover, version conflict.
    let arm_doc: Value = serde_json::from_str(epec::models::builtin::MER_A_ARM).expect("json");
    let (st, _) = s
        .post(
            "/v1/rovers",
            &json!({"name": "mer-b", "arm_model": arm_doc}),
        )
        .await;
    assert_eq!(st, StatusCode::CONFLICT);
    let (st, _) = s
        .post(
            "/v1/rovers/mer-b/arm-models",
            &json!({"arm_model": arm_doc, "expected_current_version": 7}),
        )
        .await;
    assert_eq!(st, StatusCode::CONFLICT);
    // A rejected verification observation stores nothing and leaves the placement uplinked.
    let (_, obs) = post_obs(good.clone()).await;
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(0.0, 0.01, 0.0);
    let (plan, id) = s.uplinked(&placement_body(699, target), 699).await;
    let mut saturated = observation_body(701, &floats(&plan["joints_rad"]), c);
    saturated["right_pixel"][1] = json!(saturated["right_pixel"][1].as_f64().expect("y") + 9.0);
    let (st, p) = s
        .post(&format!("/v1/placements/{id}/verification"), &saturated)
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(
        p["type"],
        "urn:epec:problem:verification-observation-rejected"
    );
    assert_eq!(
        s.get(&format!("/v1/placements/{id}")).await.1["status"],
        "uplinked"
    );
    assert_eq!(
        s.get(&format!(
            "/v1/observations/{}",
            obs["id"].as_i64().expect("id") + 1
        ))
        .await
        .0,
        StatusCode::NOT_FOUND
    );
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn new_model_versions_keep_history_and_old_vectors_are_not_reused() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let first = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    assert_eq!(first["arm_model_version"], 1);
    let doc: Value = serde_json::from_str(epec::models::builtin::MER_B_ARM).expect("json");
    let (st, v2) = s
        .post(
            "/v1/rovers/mer-b/arm-models",
            &json!({"arm_model": doc, "expected_current_version": 1}),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{v2}");
    assert_eq!(v2["version"], 2);
    let (_, detail) = s.get("/v1/rovers/mer-b").await;
    assert_eq!(detail["arm_model"]["version"], 2);
    // The old observation still says version 1.
    assert_eq!(
        s.get(&format!("/v1/observations/{}", first["id"])).await.1["arm_model_version"],
        1
    );
    // A vector computed with version 1 is not applied under version 2.
    let target = v3(&first["stereo_position_m"]) + Vector3::new(0.0, 0.01, 0.0);
    let (_, plan) = s
        .post("/v1/rovers/mer-b/placements", &placement_body(699, target))
        .await;
    assert_eq!(plan["correction"]["sources"], json!([]));
    assert!(
        plan["warnings"]
            .as_array()
            .expect("w")
            .iter()
            .any(|w| w["code"] == "no_correction_in_range")
    );
    assert_eq!(plan["arm_model_version"], 2);
    // A new stereo-pair version from JSON vectors and one from JPL text.
    let (l, _) = hazcams();
    let vv = l.vectors();
    let cam_json = json!({"kind": "cahvore", "cahvore_type": 3, "linearity": 0.37, "c": vv.c.as_slice(), "a": vv.a.as_slice(),
        "h": vv.h.as_slice(), "v": vv.v.as_slice(), "o": vv.o.as_slice(), "r": vv.r.as_slice(), "e": vv.e.as_slice(), "dimensions_px": [1024, 1024]});
    let right_text = epec::models::builtin::MER_B_HAZCAM_RIGHT;
    let (st, pair) = s.post("/v1/rovers/mer-b/stereo-pairs", &json!({"name": "front_hazcam", "left": cam_json, "right": right_text, "notes": "recalibrated", "expected_current_version": 1})).await;
    assert_eq!(st, StatusCode::CREATED, "{pair}");
    assert_eq!(pair["version"], 2);
    assert!(
        pair["right_model"]
            .as_str()
            .expect("text")
            .contains("STAND-IN"),
        "comments are kept"
    );
    let (_, obs) = s
        .post(
            "/v1/rovers/mer-b/observations",
            &observation_body(700, &Q0, c),
        )
        .await;
    assert_eq!(
        obs["stereo_pair"],
        json!({"name": "front_hazcam", "version": 2})
    );
    assert!(
        (v3(&obs["correction_m"]) - c).norm() < 1e-6,
        "same cameras, same vector"
    );
    // A new rover with its own models.
    let (st, rover) = s.post("/v1/rovers", &json!({"name": "testbed-1", "display_name": "Lab arm", "arm_model": doc,
        "stereo_pairs": [{"name": "lab_pair", "left": epec::models::builtin::MER_B_NAVCAM_LEFT, "right": epec::models::builtin::MER_B_NAVCAM_RIGHT}]})).await;
    assert_eq!(st, StatusCode::CREATED, "{rover}");
    assert_eq!(rover["stereo_pairs"][0]["name"], "lab_pair");
    let (st, _) = s
        .post("/v1/rovers", &json!({"name": "Bad Name", "arm_model": doc}))
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn geometry_endpoints_agree_with_the_library() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let text = epec::models::builtin::MER_B_HAZCAM_LEFT;
    let (l, r) = hazcams();
    let p = Vector3::new(1.1, 0.05, 0.4);
    let (st, proj) = s
        .post(
            "/v1/geometry/project",
            &json!({"camera": text, "point_m": [p.x, p.y, p.z]}),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{proj}");
    let px = l.project_point(&p).expect("visible");
    assert!((floats(&proj["pixel"])[0] - px.x).abs() < 1e-9);
    let (_, ray) = s
        .post(
            "/v1/geometry/unproject",
            &json!({"camera": text, "pixel": [px.x, px.y]}),
        )
        .await;
    let (o, d) = (v3(&ray["origin_m"]), v3(&ray["direction"]));
    assert!(((p - o) - d * (p - o).dot(&d)).norm() < 1e-9);
    let rp = r.project_point(&p).expect("visible");
    let (_, tri) = s
        .post(
            "/v1/geometry/triangulate",
            &json!({"left": text, "right": epec::models::builtin::MER_B_HAZCAM_RIGHT,
        "left_pixel": [px.x, px.y], "right_pixel": [rp.x, rp.y]}),
        )
        .await;
    assert!((v3(&tri["point_m"]) - p).norm() < 1e-9);
    let (_, fk) = s
        .post(
            "/v1/geometry/fk",
            &json!({"rover": "mer-b", "tool": "mi", "joints_rad": Q0}),
        )
        .await;
    let expected = arm().forward("mi", &Q0).expect("fk");
    assert!((v3(&fk["position_m"]) - expected.position_m).norm() < 1e-12);
    let (st, ik) = s.post("/v1/geometry/ik", &json!({"rover": "mer-b", "tool": "mi",
        "target": {"position_m": fk["position_m"], "azimuth_rad": fk["azimuth_rad"], "elevation_rad": fk["elevation_rad"]}, "seed_joints_rad": Q0})).await;
    assert_eq!(st, StatusCode::OK, "{ik}");
    for (a, b) in floats(&ik["joints_rad"]).iter().zip(Q0) {
        assert!((a - b).abs() < 1e-8);
    }
    let (_, all) = s.post("/v1/geometry/ik", &json!({"rover": "mer-b", "tool": "mi",
        "target": {"position_m": fk["position_m"], "azimuth_rad": fk["azimuth_rad"], "elevation_rad": fk["elevation_rad"]}, "all": true})).await;
    assert!(all["solutions"].as_array().expect("solutions").len() >= 2);
    let (st, p) = s
        .post(
            "/v1/geometry/project",
            &json!({"camera": text, "point_m": [-1.0, 0.0, 0.0]}),
        )
        .await;
    assert_eq!(
        (st, p["type"].clone()),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("urn:epec:problem:angle-out-of-bounds")
        )
    );
    let (st, _) = s
        .post(
            "/v1/geometry/project",
            &json!({"camera": "Model = CAHV\nC = 1 2\n", "point_m": [1.0, 0.0, 0.0]}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    let (st, _) = s
        .post("/v1/geometry/fk", &json!({"tool": "mi", "joints_rad": Q0}))
        .await;
    assert_eq!(
        st,
        StatusCode::UNPROCESSABLE_ENTITY,
        "a rover or a model is needed"
    );
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_committed_openapi_document_is_current_and_served() {
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml"))
        .expect("openapi.yaml is committed");
    assert!(
        committed == epec::api::openapi_yaml(),
        "openapi.yaml is stale: regenerate it with `cargo run -- openapi > openapi.yaml`"
    );
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let served = s
        .client
        .get(format!("{}/openapi.yaml", s.base))
        .send()
        .await
        .expect("request")
        .text()
        .await
        .expect("text");
    assert_eq!(served, committed);
    let docs = s
        .client
        .get(format!("{}/docs/", s.base))
        .send()
        .await
        .expect("request");
    assert_eq!(docs.status(), StatusCode::OK);
    assert!(
        docs.text().await.expect("text").contains("swagger"),
        "Swagger UI is served offline"
    );
    let (st, h) = s.get("/healthz").await;
    assert_eq!((st, h["status"].clone()), (StatusCode::OK, json!("ok")));
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_resource_is_a_404_whatever_the_body_holds() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let bad_bodies = [json!({}), json!({"sol": "x"}), json!([1, 2])];
    let paths = [
        "/v1/placements/999/approve",
        "/v1/placements/999/reject",
        "/v1/placements/999/uplink",
        "/v1/placements/999/verification",
        "/v1/rovers/nope/observations",
        "/v1/rovers/nope/observations/batch",
        "/v1/rovers/nope/placements",
        "/v1/rovers/nope/arm-models",
        "/v1/rovers/nope/stereo-pairs",
    ];
    for path in paths {
        for body in &bad_bodies {
            let (st, p) = s.post(path, body).await;
            assert_eq!(st, StatusCode::NOT_FOUND, "{path} {body}: {p}");
            assert_eq!(p["type"], "urn:epec:problem:not-found", "{p}");
        }
        // Not even JSON: still the missing resource first.
        let r = s
            .client
            .post(format!("{}{path}", s.base))
            .header("content-type", "text/plain")
            .body("not json")
            .send()
            .await
            .expect("request");
        assert_eq!(r.status(), StatusCode::NOT_FOUND, "{path}");
    }
    // An existing resource with the same bodies is judged on the body.
    let plan = s.table3_plan().await;
    let id = plan["id"].as_i64().expect("id");
    for body in &bad_bodies {
        let (st, _) = s.post(&format!("/v1/placements/{id}/approve"), body).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    }
    let (st, _) = s.post("/v1/rovers/mer-b/observations", &json!({})).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_transition_without_a_comment_is_refused_and_changes_nothing() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let plan = s.table3_plan().await;
    let id = plan["id"].as_i64().expect("id");
    let (st, p) = s
        .post(
            &format!("/v1/placements/{id}/approve"),
            &json!({"sol": 699}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        p["detail"].as_str().expect("detail").contains("comment"),
        "{p}"
    );
    let (_, now) = s.get(&format!("/v1/placements/{id}")).await;
    assert_eq!(now["status"], "proposed");
    // An empty comment is a comment.
    let (st, _) = s
        .post(
            &format!("/v1/placements/{id}/approve"),
            &json!({"sol": 699, "comment": ""}),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cli_history_answers_what_the_api_answers_from_the_same_use_case() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let anchor = v3(&obs["stereo_position_m"]);
    let mut moved = Q0;
    moved[0] += 0.02;
    let body = observation_body(699, &moved, Vector3::from(TABLE3_C));
    let (st, _) = s.post("/v1/rovers/mer-b/observations", &body).await;
    assert_eq!(st, StatusCode::CREATED);
    let near = format!("{},{},{}", anchor.x, anchor.y, anchor.z);
    let queries = [
        (
            format!("near={near}&radius_m=0.1&sol_min=600"),
            vec![
                "--near",
                near.as_str(),
                "--radius-m",
                "0.1",
                "--sol-min",
                "600",
            ],
        ),
        ("limit=1".to_string(), vec!["--limit", "1"]),
    ];
    let mut answers = Vec::new();
    for (q, _) in &queries {
        let (st, page) = s.get(&format!("/v1/rovers/mer-b/corrections?{q}")).await;
        assert_eq!(st, StatusCode::OK, "{page}");
        answers.push(page);
    }
    s.shutdown().await;
    for ((_, args), api) in queries.iter().zip(&answers) {
        let db_arg = db.display().to_string();
        let mut argv = vec!["history", "--db", db_arg.as_str(), "--rover", "mer-b"];
        argv.extend(args.iter().copied());
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_epec"))
            .args(&argv)
            .output()
            .expect("run epec history");
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).expect("JSON");
        assert_eq!(&cli, api, "epec {argv:?}");
        assert!(!cli["items"].as_array().expect("items").is_empty());
    }
    // Bad arguments are refused like bad query parameters, and a missing file is not created.
    let missing = db.with_file_name("nothing-here.db");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_epec"))
        .args([
            "history",
            "--db",
            &missing.display().to_string(),
            "--rover",
            "mer-b",
        ])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(!missing.exists());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_epec"))
        .args([
            "history",
            "--db",
            &db.display().to_string(),
            "--rover",
            "mer-b",
            "--limit",
            "0",
        ])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_verification_at_other_joints_than_the_plan_is_refused_and_stores_nothing() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(0.01, -0.02, 0.0);
    let (plan, id) = s.uplinked(&placement_body(699, target), 699).await;
    let q = floats(&plan["joints_rad"]);
    let (_, before) = s.get("/v1/rovers/mer-b/corrections").await;
    let stored = before["items"].as_array().expect("items").len();
    // Joint 2 off by 0.05 rad: beyond the default 0.01 rad tracking tolerance.
    let mut off = q.clone();
    off[2] += 0.05;
    let (st, p) = s
        .post(
            &format!("/v1/placements/{id}/verification"),
            &observation_body(701, &off, c),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:joints-off-plan");
    assert_eq!(p["joint"], 2);
    assert!((p["difference_rad"].as_f64().expect("diff") - 0.05).abs() < 1e-12);
    let (_, after) = s.get("/v1/rovers/mer-b/corrections").await;
    assert_eq!(after["items"].as_array().expect("items").len(), stored);
    let (_, still) = s.get(&format!("/v1/placements/{id}")).await;
    assert_eq!(still["status"], "uplinked");
    // A full turn is the same joint: the difference is taken the short way round.
    let mut turned = q.clone();
    turned[0] += std::f64::consts::TAU + 0.004;
    let (st, ver) = s
        .post(
            &format!("/v1/placements/{id}/verification"),
            &observation_body(701, &turned, c),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{ver}");
    let tracking = floats(&ver["joint_tracking_rad"]);
    assert!((tracking[0] - 0.004).abs() < 1e-9, "{tracking:?}");
    assert!(tracking[1..].iter().all(|d| d.abs() < 1e-12));
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zero_tolerance_is_refused_by_plans_and_verifications_alike() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(0.01, 0.0, 0.0);
    let mut body = placement_body(699, target);
    body["tolerance_m"] = json!(0.0);
    let (st, _) = s.post("/v1/rovers/mer-b/placements", &body).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    let (plan, id) = s.uplinked(&placement_body(699, target), 699).await;
    let mut ver = observation_body(701, &floats(&plan["joints_rad"]), Vector3::from(TABLE3_C));
    ver["tolerance_m"] = json!(0.0);
    let (st, p) = s
        .post(&format!("/v1/placements/{id}/verification"), &ver)
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert!(p["detail"].as_str().expect("detail").contains("positive"));
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overflow_and_wild_seeds_are_422s_not_nulls_in_a_200() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let text = epec::models::builtin::MER_B_HAZCAM_LEFT;
    let (st, p) = s
        .post(
            "/v1/geometry/project",
            &json!({"camera": text, "point_m": [1e308, 0.0, 0.0]}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    let (l, r) = hazcams();
    let pt = Vector3::new(1.1, 0.05, 0.4);
    let (lp, rp) = (
        l.project_point(&pt).expect("l"),
        r.project_point(&pt).expect("r"),
    );
    let (st, p) = s
        .post(
            "/v1/geometry/triangulate",
            &json!({"left": text, "right": epec::models::builtin::MER_B_HAZCAM_RIGHT,
                    "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y], "sigma_px": 1e200}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    // An arm model whose links overflow every FK result is refused.
    let mut arm: Value = serde_json::from_str(epec::models::builtin::MER_B_ARM).expect("arm");
    arm["joints"][0]["a_m"] = json!(1e308);
    let (st, p) = s
        .post("/v1/rovers/mer-b/arm-models", &json!({"arm_model": arm}))
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    let (st, p) = s
        .post(
            "/v1/geometry/fk",
            &json!({"arm_model": arm, "tool": "mi", "joints_rad": Q0}),
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    // Seeds: finite and bounded, checked with and without `all`.
    let (st, fk) = s
        .post(
            "/v1/geometry/fk",
            &json!({"rover": "mer-b", "tool": "mi", "joints_rad": Q0}),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    let target = json!({"position_m": fk["position_m"], "azimuth_rad": fk["azimuth_rad"],
                        "elevation_rad": fk["elevation_rad"]});
    for seed in [1e16, 1e10, 101.0] {
        for all in [false, true] {
            let (st, p) = s
                .post(
                    "/v1/geometry/ik",
                    &json!({"rover": "mer-b", "tool": "mi", "target": target, "all": all,
                            "seed_joints_rad": [seed, 0.0, 0.0, 0.0, 0.0]}),
                )
                .await;
            assert_eq!(
                st,
                StatusCode::UNPROCESSABLE_ENTITY,
                "seed {seed} all {all}: {p}"
            );
        }
    }
    // A large but sane seed (16 turns minus a bit) still gives a solution within tolerance.
    let (st, ik) = s
        .post(
            "/v1/geometry/ik",
            &json!({"rover": "mer-b", "tool": "mi", "target": target,
                    "seed_joints_rad": [Q0[0] + 15.0 * std::f64::consts::TAU, Q0[1], Q0[2], Q0[3], Q0[4]]}),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{ik}");
    assert!(ik["position_residual_m"].as_f64().expect("res") <= 1e-9);
    assert!(ik["pointing_residual_rad"].as_f64().expect("res") <= 1e-9);
    s.shutdown().await;
}

/// Every `http://` or `https://` address in a text.
fn absolute_urls(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for scheme in ["http://", "https://"] {
        let mut rest = text;
        while let Some(i) = rest.find(scheme) {
            let tail = &rest[i..];
            let end = tail
                .find(|c: char| c.is_whitespace() || "\"'<>)".contains(c))
                .unwrap_or(tail.len());
            out.push(tail[..end].to_string());
            rest = &tail[scheme.len()..];
        }
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn swagger_ui_page_and_config_name_no_outside_host() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let fetch = |path: &'static str| {
        let url = format!("{}{path}", s.base);
        let client = s.client.clone();
        async move {
            let r = client.get(url).send().await.expect("request");
            assert_eq!(r.status(), StatusCode::OK, "{path}");
            r.text().await.expect("text")
        }
    };
    let page = fetch("/docs/").await;
    let config = fetch("/docs/swagger-initializer.js").await;
    for (name, text) in [("index.html", &page), ("swagger-initializer.js", &config)] {
        assert!(
            absolute_urls(text).is_empty(),
            "{name} names outside hosts: {:?}",
            absolute_urls(text)
        );
    }
    // The validator badge would send the document to an outside host: it must be off.
    assert!(
        config.contains("\"validatorUrl\": \"none\""),
        "validator not switched off: {config}"
    );
    assert!(config.contains("/openapi.json"), "{config}");
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn verification_history_feeds_the_predicted_error_of_later_plans() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    let anchor = v3(&obs["stereo_position_m"]);
    // Three placements at 1, 2 and 3 cm from the vector, each missing by a known amount.
    let mut pairs = Vec::new();
    for (i, (offset, miss)) in [(0.01, 0.0004), (0.02, 0.0009), (0.03, 0.0016)]
        .iter()
        .enumerate()
    {
        let sol = 699 + 2 * i as i64;
        let (plan, id) = s
            .uplinked(
                &placement_body(sol, anchor + Vector3::new(0.0, *offset, 0.0)),
                sol,
            )
            .await;
        let q = floats(&plan["joints_rad"]);
        let (st, ver) = s
            .post(
                &format!("/v1/placements/{id}/verification"),
                &observation_body(sol + 1, &q, c + Vector3::new(*miss, 0.0, 0.0)),
            )
            .await;
        assert_eq!(st, StatusCode::CREATED, "{ver}");
        let distance = plan["correction"]["sources"][0]["distance_m"]
            .as_f64()
            .expect("d");
        pairs.push((distance, ver["final_error_m"].as_f64().expect("e")));
    }
    // The next plan's prediction is the locality model of those three verifications.
    let model = epec::epec::locality::fit_locality(&pairs).expect("fits");
    let (_, plan) = s
        .post(
            "/v1/rovers/mer-b/placements",
            &placement_body(710, anchor + Vector3::new(0.025, 0.0, 0.0)),
        )
        .await;
    let d = plan["correction"]["sources"][0]["distance_m"]
        .as_f64()
        .expect("d");
    let predicted = plan["predicted_error_m"]
        .as_f64()
        .expect("a prediction once three verifications exist");
    assert!(
        (predicted - model.predicted_error_m(d)).abs() < 1e-12,
        "{predicted} vs {}",
        model.predicted_error_m(d)
    );
    assert!(predicted > 0.0005 && predicted < 0.0015, "{predicted}");
    assert!(
        !plan["warnings"]
            .as_array()
            .expect("w")
            .iter()
            .any(|w| w["code"] == "no_locality_model")
    );
    // A reuse predicted beyond the tolerance is said so.
    let mut strict = placement_body(710, anchor + Vector3::new(0.025, 0.0, 0.0));
    strict["tolerance_m"] = json!(0.0002);
    let (_, plan) = s.post("/v1/rovers/mer-b/placements", &strict).await;
    assert!(
        plan["warnings"]
            .as_array()
            .expect("w")
            .iter()
            .any(|w| w["code"] == "predicted_error_above_tolerance"),
        "{}",
        plan["warnings"]
    );
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plans_carry_the_95_percent_bound_once_19_verifications_exist() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    let anchor = v3(&obs["stereo_position_m"]);
    let next_plan = async |sol: i64| {
        let (st, plan) = s
            .post(
                "/v1/rovers/mer-b/placements",
                &placement_body(sol, anchor + Vector3::new(0.02, 0.0, 0.0)),
            )
            .await;
        assert_eq!(st, StatusCode::CREATED, "{plan}");
        plan
    };
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for i in 0..19 {
        if i == 18 {
            // 18 verifications: a prediction, but too few for a 95 % conformal bound (the
            // bound is the ⌈0.95·(n + 1)⌉-th smallest standardized misfit, which needs
            // n ≥ 19).
            let plan = next_plan(900).await;
            assert_eq!(plan["locality_samples"], 18, "{plan}");
            assert!(plan["predicted_error_m"].is_number());
            assert!(plan["predicted_error_upper_m"].is_null(), "{plan}");
        }
        let sol = 699 + 2 * i as i64;
        let offset = 0.004 * (i + 1) as f64;
        // A miss that grows with distance, with a deterministic scatter of ±0.2 mm.
        let miss = 0.0003 + 0.02 * offset + 0.0002 * (1.7 * i as f64).sin();
        let (plan, id) = s
            .uplinked(
                &placement_body(sol, anchor + Vector3::new(0.0, offset, 0.0)),
                sol,
            )
            .await;
        let q = floats(&plan["joints_rad"]);
        let (st, ver) = s
            .post(
                &format!("/v1/placements/{id}/verification"),
                &observation_body(sol + 1, &q, c + Vector3::new(miss, 0.0, 0.0)),
            )
            .await;
        assert_eq!(st, StatusCode::CREATED, "{ver}");
        let distance = plan["correction"]["sources"][0]["distance_m"]
            .as_f64()
            .expect("d");
        pairs.push((distance, ver["final_error_m"].as_f64().expect("e")));
    }
    let plan = next_plan(901).await;
    assert_eq!(plan["locality_samples"], 19, "{plan}");
    let d = plan["correction"]["sources"][0]["distance_m"]
        .as_f64()
        .expect("d");
    let predicted = plan["predicted_error_m"].as_f64().expect("a prediction");
    let upper = plan["predicted_error_upper_m"]
        .as_f64()
        .expect("a bound from 19 verifications");
    let model = epec::epec::locality::fit_locality(&pairs).expect("fits");
    assert!((predicted - model.predicted_error_m(d)).abs() < 1e-12);
    let expected = model.predicted_error_upper_m(d).expect("bounded");
    assert!((upper - expected).abs() < 1e-12, "{upper} vs {expected}");
    assert!(upper > predicted, "{upper} {predicted}");
    // With n = 19 the quantile is the largest standardized misfit, so the bound covers
    // every verification it was fitted on, at that verification's own distance.
    for &(dist, err) in &pairs {
        let b = model.predicted_error_upper_m(dist).expect("bounded");
        assert!(err <= b + 1e-15, "{err} above its bound {b} at {dist}");
    }
    s.shutdown().await;
}

/// The issue's service case: 23 verified reuses at 0.5–5 cm whose errors are
/// √(2.5 mm² + (0.04·d)²), the floor being the looks' own noise. A model through zero
/// promised 0.43 mm five millimetres from a vector; the model with a floor predicts the
/// floor there and warns against a 1 mm tolerance. A new stereo-pair version then starts
/// the history afresh, and the old one stays on request.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_looks_noise_floor_is_predicted_near_a_vector_and_a_new_pair_version_starts_afresh() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let anchor = v3(&obs["stereo_position_m"]);
    let (floor_m, k1) = (0.0025, 0.04);
    let truth = |d: f64| (floor_m * floor_m + (k1 * d).powi(2)).sqrt();
    let mut pairs = Vec::new();
    for i in 0..23 {
        let sol = 699 + 2 * i as i64;
        // Targets spiral out from the anchor, 0.5 to 5 cm, each in its own direction.
        let offset = 0.005 + 0.045 * f64::from(i) / 22.0;
        let angle = 2.399_963 * f64::from(i);
        let target = anchor + offset * Vector3::new(angle.cos(), angle.sin(), 0.3).normalize();
        let (plan, id) = s.uplinked(&placement_body(sol, target), sol).await;
        let d = plan["reuse_distance_m"].as_f64().expect("a reuse distance");
        // The vision sees the tool off by `truth(d)` along x from where the applied
        // correction put it: the verification's true error is the applied one minus that.
        let applied = v3(&plan["correction"]["vector_m"]);
        let q = floats(&plan["joints_rad"]);
        let c_true = applied - Vector3::new(truth(d), 0.0, 0.0);
        let (st, ver) = s
            .post(
                &format!("/v1/placements/{id}/verification"),
                &observation_body(sol + 1, &q, c_true),
            )
            .await;
        assert_eq!(st, StatusCode::CREATED, "{ver}");
        let e = ver["final_error_m"].as_f64().expect("e");
        assert!(
            (e - truth(d)).abs() < 2e-6,
            "final error {e} against {}",
            truth(d)
        );
        pairs.push((d, e));
    }
    let spread = pairs.iter().map(|p| p.0).fold(0.0, f64::max);
    assert!(spread > 0.03, "the reuses span distances up to {spread} m");
    let mut near = placement_body(800, anchor + Vector3::new(0.005, 0.0, 0.0));
    near["tolerance_m"] = json!(0.001);
    let (st, plan) = s.post("/v1/rovers/mer-b/placements", &near).await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    let d = plan["reuse_distance_m"].as_f64().expect("d");
    let predicted = plan["predicted_error_m"].as_f64().expect("a prediction");
    // The errors lie on the model's own curve to within the 2 µm of the final errors'
    // round trip, so the fit recovers it to a fraction of a percent; 1 % leaves room.
    assert!(
        (predicted / truth(d) - 1.0).abs() < 0.01,
        "predicted {predicted} m at {d} m, true {}",
        truth(d)
    );
    let floor = plan["locality_floor_m"].as_f64().expect("the floor");
    assert!((floor / floor_m - 1.0).abs() < 0.01, "floor {floor}");
    assert!(
        plan["warnings"]
            .as_array()
            .expect("w")
            .iter()
            .any(|w| w["code"] == "predicted_error_above_tolerance"),
        "{}",
        plan["warnings"]
    );
    let svg = async |query: &str| {
        let r = s
            .client
            .get(format!(
                "{}/v1/placements/{}/locality.svg{query}",
                s.base, plan["id"]
            ))
            .send()
            .await
            .expect("request");
        assert_eq!(r.status(), StatusCode::OK);
        r.text().await.expect("svg")
    };
    assert!(svg("").await.contains("verified placements (23)"));
    // A recalibrated pair: the verifications through version 1 no longer describe it.
    let (st, pair) = s
        .post(
            "/v1/rovers/mer-b/stereo-pairs",
            &json!({"name": "front_hazcam", "left": epec::models::builtin::MER_B_HAZCAM_LEFT,
                    "right": epec::models::builtin::MER_B_HAZCAM_RIGHT, "expected_current_version": 1}),
        )
        .await;
    assert_eq!(st, StatusCode::CREATED, "{pair}");
    let (_, plan) = s.post("/v1/rovers/mer-b/placements", &near).await;
    assert!(plan["predicted_error_m"].is_null(), "{plan}");
    assert!(plan["locality_samples"].is_null(), "{plan}");
    assert!(
        plan["warnings"]
            .as_array()
            .expect("w")
            .iter()
            .any(|w| w["code"] == "no_locality_model")
    );
    let current = svg("").await;
    assert!(
        current.contains("verified placements (0)"),
        "current versions only"
    );
    assert!(
        svg("?versions=all")
            .await
            .contains("verified placements (23)")
    );
    let (st, problem) = s
        .get(&format!(
            "/v1/placements/{}/locality.svg?versions=some",
            plan["id"]
        ))
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    s.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_plans_are_committed_together_and_each_caller_gets_its_own() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let anchor = v3(&obs["stereo_position_m"]);
    // 48 plans in flight at once, each 1 mm further along x; one of them for a tool the
    // arm does not have (refused before it reaches the writer).
    let mut calls = tokio::task::JoinSet::new();
    for i in 0..48 {
        let mut body = placement_body(699, anchor + Vector3::new(-0.001 * i as f64, 0.0, 0.0));
        if i == 17 {
            body["tool"] = json!("drill");
        }
        body["comment"] = json!(format!("op{i}"));
        let (client, base) = (s.client.clone(), s.base.clone());
        calls.spawn(async move {
            let r = client
                .post(format!("{base}/v1/rovers/mer-b/placements"))
                .json(&body)
                .send()
                .await
                .expect("request");
            (i, r.status(), r.json::<Value>().await.expect("json"))
        });
    }
    let mut ids = std::collections::HashSet::new();
    while let Some(done) = calls.join_next().await {
        let (i, status, plan) = done.expect("task");
        if i == 17 {
            assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{plan}");
            continue;
        }
        assert_eq!(status, StatusCode::CREATED, "{plan}");
        let want = anchor + Vector3::new(-0.001 * i as f64, 0.0, 0.0);
        assert!(
            (v3(&plan["target"]["position_m"]) - want).norm() < 1e-12,
            "plan {i}"
        );
        assert_eq!(plan["history"][0]["actor"], "planner");
        assert_eq!(plan["history"][0]["comment"], format!("op{i}"));
        let id = plan["id"].as_i64().expect("id");
        assert!(ids.insert(id));
        // What was stored under the id is what this caller was told.
        assert_eq!(
            s.get(&format!("/v1/placements/{id}")).await.1,
            plan,
            "plan {i}"
        );
    }
    assert_eq!(ids.len(), 47);
    s.shutdown().await;
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]
    /// Plans are stored as JSON text and served from it, so every number must come back
    /// bit for bit (serde_json's default float parser can be one ulp off; the
    /// `float_roundtrip` feature makes it exact).
    #[test]
    fn json_numbers_round_trip_bit_for_bit(bits in proptest::prelude::any::<u64>()) {
        let x = f64::from_bits(bits);
        proptest::prop_assume!(x.is_finite());
        let back: f64 = serde_json::from_str(&serde_json::to_string(&x).expect("write")).expect("read");
        proptest::prop_assert_eq!(back.to_bits(), x.to_bits(), "{:e}", x);
    }
}

#[test]
fn a_residual_that_came_back_one_ulp_off_is_exact() {
    // Found by the concurrent-plans test: GET returned 3.634479232117051e-16 for a plan
    // whose POST said 3.6344792321170513e-16.
    let x = 3.634_479_232_117_051_3e-16_f64;
    let back: f64 = serde_json::from_str(&serde_json::to_string(&x).expect("write")).expect("read");
    assert_eq!(back.to_bits(), x.to_bits());
}

/// Replace the value at a random place of `v` (or drop or add a member) with something a
/// careless or hostile client might send.
fn mutate(v: &mut Value, rng: &mut rand_chacha::ChaCha8Rng) {
    use rand::Rng;
    let wild = |rng: &mut rand_chacha::ChaCha8Rng| -> Value {
        match rng.random_range(0..14) {
            0 => json!(1e308),
            1 => json!(-1e308),
            2 => json!(0),
            3 => json!(-1),
            4 => json!(5e-324),
            5 => json!(u64::MAX),
            6 => json!(i64::MIN),
            7 => json!("x"),
            8 => Value::Null,
            9 => json!(true),
            10 => json!([]),
            11 => json!([1, 2, 3, 4, 5, 6, 7]),
            12 => json!({}),
            _ => json!(rng.random_range(-1e6..1e6)),
        }
    };
    match v {
        Value::Object(m) if !m.is_empty() => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = &keys[rng.random_range(0..keys.len())];
            match rng.random_range(0..6) {
                0 => {
                    m.remove(k);
                }
                1 => {
                    m.insert("unexpected_field".into(), json!(1));
                }
                2 | 3 => *m.get_mut(k).expect("key") = wild(rng),
                _ => mutate(m.get_mut(k).expect("key"), rng),
            }
        }
        Value::Array(a) if !a.is_empty() => {
            let i = rng.random_range(0..a.len());
            if rng.random_bool(0.5) {
                a[i] = wild(rng);
            } else {
                mutate(&mut a[i], rng);
            }
        }
        other => *other = wild(rng),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mutated_requests_never_get_a_5xx_and_every_refusal_is_a_problem() {
    use rand::SeedableRng;
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let obs = s.table3_observation().await;
    let c = Vector3::from(TABLE3_C);
    let target = v3(&obs["stereo_position_m"]) + Vector3::new(0.01, -0.02, 0.0);
    let (plan, id) = s.uplinked(&placement_body(699, target), 699).await;
    let q = floats(&plan["joints_rad"]);
    let proposed = s.table3_plan().await["id"].as_i64().expect("id");
    let text = epec::models::builtin::MER_B_HAZCAM_LEFT;
    let (l, r) = hazcams();
    let p = Vector3::new(1.1, 0.05, 0.4);
    let (lp, rp) = (
        l.project_point(&p).expect("l"),
        r.project_point(&p).expect("r"),
    );
    let arm: Value = serde_json::from_str(epec::models::builtin::MER_B_ARM).expect("arm");
    let cases: Vec<(String, Value)> = vec![
        (
            "/v1/rovers/mer-b/observations".into(),
            observation_body(698, &Q0, c),
        ),
        (
            "/v1/rovers/mer-b/observations/batch".into(),
            json!({"observations": [observation_body(698, &Q0, c)]}),
        ),
        (
            "/v1/rovers/mer-b/placements".into(),
            placement_body(699, target),
        ),
        (
            format!("/v1/placements/{proposed}/approve"),
            transition(699, "ok"),
        ),
        (
            format!("/v1/placements/{id}/verification"),
            observation_body(701, &q, c),
        ),
        (
            "/v1/rovers/mer-b/arm-models".into(),
            json!({"arm_model": arm}),
        ),
        (
            "/v1/geometry/project".into(),
            json!({"camera": text, "point_m": [p.x, p.y, p.z]}),
        ),
        (
            "/v1/geometry/triangulate".into(),
            json!({"left": text, "right": epec::models::builtin::MER_B_HAZCAM_RIGHT,
                   "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]}),
        ),
        (
            "/v1/geometry/fk".into(),
            json!({"rover": "mer-b", "tool": "mi", "joints_rad": Q0}),
        ),
        (
            "/v1/geometry/ik".into(),
            json!({"rover": "mer-b", "tool": "mi", "all": true, "seed_joints_rad": Q0,
                   "target": {"position_m": [1.0, -0.1, 0.2], "azimuth_rad": 0.0, "elevation_rad": std::f64::consts::FRAC_PI_2}}),
        ),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261213);
    let mut refused = vec![0; cases.len()];
    for round in 0..60 {
        for (i, (path, body)) in cases.iter().enumerate() {
            let mut b = body.clone();
            for _ in 0..=(round % 3) {
                mutate(&mut b, &mut rng);
            }
            // `post` asserts that every non-2xx is a problem+json with its status.
            let (st, v) = s.post(path, &b).await;
            assert!(!st.is_server_error(), "{path} {b}: {st} {v}");
            if !st.is_success() {
                refused[i] += 1;
            }
        }
    }
    // Every request has required members, and a sixth of the top-level mutations drop
    // one: a request never refused in 60 tries was not exercised.
    assert!(
        refused.iter().all(|n| *n > 0),
        "refusals per request: {refused:?}"
    );
    s.shutdown().await;
}

/// Plan at `target` with the attitude filter fields given.
fn attitude_plan(target: Vector3<f64>, policy: &str, extra: Value) -> Value {
    let mut body = placement_body(700, target);
    body["policy"] = json!(policy);
    if policy == "idw" {
        body["k"] = json!(4);
    }
    for (k, v) in extra.as_object().expect("object") {
        body[k] = v.clone();
    }
    body
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn placements_can_ask_for_vectors_measured_at_a_similar_attitude() {
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let level = [0.0, 0.0, 1.0];
    // Tilted by exactly 0.2 rad about the rover's y axis.
    let tilted = [0.2f64.sin(), 0.0, 0.2f64.cos()];
    let c = Vector3::from(TABLE3_C);
    // A: at Q0 (the target itself), tilted; B: the azimuth 0.02 rad over (about 2 cm
    // away at this reach), level, with joint temperatures; C: 0.02 rad the other way,
    // attitude unknown. Their corrections differ so that the plans show which was used.
    let q_b = [Q0[0] + 0.02, Q0[1], Q0[2], Q0[3], Q0[4]];
    let q_c = [Q0[0] - 0.02, Q0[1], Q0[2], Q0[3], Q0[4]];
    let mut a = observation_body(698, &Q0, c);
    a["gravity_rover"] = json!(tilted);
    let mut b = observation_body(698, &q_b, c * 1.1);
    b["gravity_rover"] = json!(level);
    b["temperatures_c"] = json!({"AZIMUTH JOINT 1": -31.5, "TURRET JOINT 5": -12.25});
    let cc = observation_body(698, &q_c, c * 0.9);
    let mut stored = Vec::new();
    for body in [&a, &b, &cc] {
        let (st, obs) = s.post("/v1/rovers/mer-b/observations", body).await;
        assert_eq!(st, StatusCode::CREATED, "{obs}");
        assert_eq!(obs["accepted"], true, "{obs}");
        stored.push(obs);
    }
    assert_eq!(stored[0]["gravity_rover"], json!(tilted));
    assert_eq!(stored[0]["temperatures_c"], json!({}));
    assert_eq!(stored[1]["temperatures_c"], b["temperatures_c"]);
    assert_eq!(stored[2]["gravity_rover"], Value::Null);
    let (st, again) = s
        .get(&format!("/v1/observations/{}", stored[1]["id"]))
        .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(again, stored[1], "read back as answered");
    let (_, page) = s.get("/v1/rovers/mer-b/corrections").await;
    let gravity: Vec<&Value> = page["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|i| &i["gravity_rover"])
        .collect();
    assert_eq!(gravity, [&json!(tilted), &json!(level), &Value::Null]);

    let id = |i: usize| stored[i]["correction_id"].as_i64().expect("id");
    let target = v3(&stored[0]["stereo_position_m"]);
    let d_b = (v3(&stored[1]["stereo_position_m"]) - target).norm();
    assert!(
        d_b > 0.01 && d_b < 0.1,
        "B is near but not at the target: {d_b}"
    );
    let plan = |policy: &'static str, extra: Value| {
        let body = attitude_plan(target, policy, extra);
        let s = &s;
        async move {
            let (st, p) = s.post("/v1/rovers/mer-b/placements", &body).await;
            (st, p)
        }
    };

    // Without a filter the nearest is A, and its angle from level is reported: 0.2 rad
    // (atan2 of the cross and dot products of unit vectors, exact to a few ulps).
    let (st, p) = plan("nearest", json!({"gravity_rover": level})).await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
    let src = &p["correction"]["sources"];
    assert_eq!(src[0]["correction_id"], id(0), "{p}");
    let angle = src[0]["gravity_angle_rad"].as_f64().expect("angle");
    assert!((angle - 0.2).abs() < 1e-15, "{angle}");
    assert_eq!(p["correction"]["gravity_rover"], json!(level));
    assert_eq!(p["correction"]["max_gravity_angle_rad"], Value::Null);

    // With 0.1 rad, A (0.2 rad) and C (unknown) are passed over: B is used, at 0 rad, and
    // a warning names the nearer vector that was skipped.
    let (st, p) = plan(
        "nearest",
        json!({"gravity_rover": level, "max_gravity_angle_rad": 0.1}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
    let src = &p["correction"]["sources"];
    assert_eq!(src.as_array().map(Vec::len), Some(1), "{p}");
    assert_eq!(src[0]["correction_id"], id(1));
    assert_eq!(src[0]["gravity_angle_rad"], 0.0);
    assert!((src[0]["distance_m"].as_f64().expect("d") - d_b).abs() < 1e-12);
    assert!((v3(&p["correction"]["vector_m"]) - c * 1.1).norm() < 1e-9);
    let warned = p["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .find(|w| w["code"] == "attitude_filter_passed_over")
        .unwrap_or_else(|| panic!("no attitude warning: {p}"));
    assert!(
        warned["message"]
            .as_str()
            .is_some_and(|m| m.contains(&format!("correction {}", id(0)))),
        "{warned}"
    );
    let (_, back) = s.get(&format!("/v1/placements/{}", p["id"])).await;
    assert_eq!(back["correction"], p["correction"], "the plan keeps it");

    // IDW blends only what passes: from the tilted attitude with 0.25 rad, A (0) and B
    // (0.2) pass, C does not.
    let (st, p) = plan(
        "idw",
        json!({"gravity_rover": tilted, "max_gravity_angle_rad": 0.25}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
    let mut used: Vec<i64> = p["correction"]["sources"]
        .as_array()
        .expect("sources")
        .iter()
        .map(|x| x["correction_id"].as_i64().expect("id"))
        .collect();
    used.sort_unstable();
    assert_eq!(used, [id(0), id(1)], "{p}");

    // Refusals are 422s naming the field, and store nothing (the next plan takes the
    // next id).
    let last_id = p["id"].as_i64().expect("id");
    for (extra, field) in [
        (json!({"max_gravity_angle_rad": 0.1}), "gravity_rover"),
        (
            json!({"gravity_rover": level, "max_gravity_angle_rad": 4.0}),
            "max_gravity_angle_rad",
        ),
        (
            json!({"gravity_rover": level, "max_gravity_angle_rad": -0.1}),
            "max_gravity_angle_rad",
        ),
        (json!({"gravity_rover": [0.0, 0.0, 3.71]}), "gravity_rover"),
        (json!({"gravity_rover": [0.0, 0.0, 0.0]}), "gravity_rover"),
    ] {
        let (st, p) = plan("nearest", extra.clone()).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{extra}: {p}");
        assert_eq!(p["field"], field, "{extra}: {p}");
    }
    let (st, p) = plan("nearest", json!({})).await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
    assert_eq!(p["id"], last_id + 1, "the refused plans stored nothing");
    assert_eq!(
        p["correction"]["sources"][0]["gravity_angle_rad"],
        Value::Null
    );
    for (key, value) in [
        ("gravity_rover", json!([0.0, 0.0, -3.71])),
        ("gravity_rover", json!([0.0, 1.0])),
        ("temperatures_c", json!({"TURRET JOINT 5": 261.0})),
        ("temperatures_c", json!({"": -20.0})),
        ("temperatures_c", json!({"TURRET JOINT 5": "cold"})),
    ] {
        let mut body = observation_body(698, &Q0, c);
        body[key] = value.clone();
        let (st, p) = s.post("/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{key} = {value}: {p}");
    }
    let (_, page) = s.get("/v1/rovers/mer-b/corrections").await;
    assert_eq!(page["items"].as_array().map(Vec::len), Some(3));
    s.shutdown().await;
}

/// The issue's service case: a new rover (no locality model yet), 300 honest vectors at
/// 0.3 px of pixel noise in a 6.9 mm field (Table 3's vector) that changes by up to 8 mm
/// per 10 cm per axis (at most 0.121 m per m in any direction). With no field variation
/// assumed before a locality model exists, as before, the service rejected 52 of these 300
/// as outliers (the issue measured 46 % in a field like it); the prior (a Gaussian field
/// growing 0.14 m per m) covers it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn honest_vectors_in_a_smooth_field_are_not_rejected_on_a_new_rover() {
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};
    let (_dir, db) = temp_db();
    let s = Server::start(&db).await;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2727);
    let pixel_noise = Normal::new(0.0, 0.3).expect("normal");
    let c0 = Vector3::from(TABLE3_C);
    let p0 = arm().forward("turret", &Q0).expect("fk").position_m;
    // A linear field, 2–8 mm per 10 cm in each component, in mixed directions.
    let gradient = nalgebra::Matrix3::new(0.08, -0.05, 0.03, 0.02, 0.08, -0.06, -0.04, 0.05, 0.08);
    let (l, r) = hazcams();
    let (mut posted, mut outliers) = (0usize, 0usize);
    while posted < 300 {
        let q: Vec<f64> = Q0
            .iter()
            .enumerate()
            .map(|(i, q)| {
                if i < 4 {
                    q + rng.random_range(-0.12..0.12)
                } else {
                    *q
                }
            })
            .collect();
        let p_kin = arm().forward("turret", &q).expect("fk").position_m;
        let c = c0 + gradient * (p_kin - p0);
        let truth = p_kin - c;
        let (Ok(lp), Ok(rp)) = (l.project_point(&truth), r.project_point(&truth)) else {
            continue;
        };
        let mut n = || pixel_noise.sample(&mut rng);
        let body = json!({"sol": 698 + (posted / 20) as i64, "fiducial": "turret", "joints_rad": q,
            "stereo_pair": "front_hazcam",
            "left_pixel": [lp.x + n(), lp.y + n()], "right_pixel": [rp.x + n(), rp.y + n()]});
        let (st, obs) = s.post("/v1/rovers/mer-b/observations", &body).await;
        if st != StatusCode::CREATED {
            // A pose whose fiducial lies off the images' usable area is refused, not
            // stored: it is not one of the 300.
            assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{obs}");
            continue;
        }
        posted += 1;
        let flags = obs["flags"].as_array().expect("flags");
        outliers += usize::from(flags.iter().any(|f| f["code"] == "outlier"));
    }
    // At the 0.1 % setting 0.3 rejections are expected of 300 (fewer still where the field
    // is smoother than the prior); P(Poisson(0.3) ≥ 3) = 0.36 %.
    eprintln!("{outliers} of {posted} honest vectors rejected as outliers");
    assert!(
        outliers < 3,
        "{outliers} of {posted} honest vectors rejected as outliers"
    );
    s.shutdown().await;
}
