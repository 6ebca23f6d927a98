//! Identifications through the service and the command line: a rover's stored sightings
//! fitted, the result stored and read back, a proposal approved by a second person.

use crate::common;

use common::{
    BIN, Serve, THETA1_OFFSET_RAD, get_json as get, post_as, post_json as post, sighting_bodies,
};
use reqwest::StatusCode;
use serde_json::{Value, json};

fn param<'a>(doc: &'a Value, name: &str) -> &'a Value {
    doc["parameters"]
        .as_array()
        .expect("parameters")
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no {name}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_identification_finds_a_joint_1_offset_and_its_proposal_needs_a_second_person() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    let mut accepted = 0;
    for body in sighting_bodies() {
        let (st, obs) = post(&server, "/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, StatusCode::CREATED, "{obs}");
        if obs["accepted"] == json!(true) {
            accepted += 1;
        }
    }
    assert!(accepted >= 20, "only {accepted} sightings accepted");

    let (st, id) = post(
        &server,
        "/v1/rovers/mer-b/identifications",
        &json!({"model": "arm", "sol_min": 300, "sol_max": 400}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{id}");
    assert_eq!(
        id["observation_ids"].as_array().expect("ids").len(),
        accepted
    );
    assert_eq!(id["arm_model_version"], 1);
    assert_eq!(
        id["stereo_pair"],
        json!({"name": "front_hazcam", "version": 1})
    );
    assert_eq!(id["parameters"].as_array().expect("p").len(), 26);
    // A joint-1 offset and a base rotation about the base's z are the same motion, so the
    // prior splits whatever the fit gives that motion in proportion to the prior
    // variances: σ_θ² / (σ_θ² + σ_rz²) = 1² / (1² + 0.5²) = 0.8 to the joint. The data fix
    // the arm's motion, not this pair alone: near-degenerate mixtures of the other links
    // may take a little of it (the fit still explains every sighting, below), and the
    // prior's pull only shrinks a fitted motion, so the pair carries at most the offset.
    let t1 = param(&id, "joint1.theta_offset_rad")["delta"]
        .as_f64()
        .expect("d");
    let rz = param(&id, "base.rotation_rad.z")["delta"]
        .as_f64()
        .expect("d");
    let carried = (t1 + rz) / THETA1_OFFSET_RAD;
    assert!(
        (0.9..=1.001).contains(&carried),
        "{t1} + {rz} against {THETA1_OFFSET_RAD}"
    );
    assert!((t1 / (t1 + rz) - 0.8).abs() < 0.02, "{t1} {rz}");
    let confounded = id["unidentifiable"].as_array().expect("u").iter().any(|c| {
        let names: Vec<&str> = c["parameters"]
            .as_array()
            .expect("p")
            .iter()
            .filter_map(|p| p["name"].as_str())
            .collect();
        names.contains(&"joint1.theta_offset_rad") && names.contains(&"base.rotation_rad.z")
    });
    assert!(confounded, "{}", id["unidentifiable"]);
    let shares = id["diagnosis"]["shares"].as_array().expect("shares");
    assert_eq!(shares[0]["group"], "joint1_offset", "{}", id["diagnosis"]);
    assert!(
        shares[0]["confounded_with"]
            .as_array()
            .expect("c")
            .contains(&json!("base"))
    );
    assert!(
        id["diagnosis"]["summary"]
            .as_str()
            .expect("s")
            .contains("joint-1")
    );
    // Exact pixels: the fitted arm explains the field, also on the sols left out. The
    // prior's pull leaves a residual of order P/I of the field (the prior's information
    // against the data's: about 1e-4 for the offset itself, 2.6e3 against 2.9e7 per rad²,
    // more along near-degenerate mixtures); 1 % of the field bounds it with room, and is
    // far below the noise of any real sighting.
    let before = id["residual_rms_before_m"].as_f64().expect("r");
    let after = id["residual_rms_after_m"].as_f64().expect("r");
    assert!(before > 1e-3, "{before}");
    assert!(after < 0.01 * before, "{after} of {before}");
    assert!(id["cross_validated_rms_m"].as_f64().expect("cv") < 0.01 * before);
    let n = id["id"].as_i64().expect("id");
    let (st, again) = get(&server, &format!("/v1/rovers/mer-b/identifications/{n}")).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(again, id);

    // Refusals change nothing stored.
    for (body, status) in [
        (json!({"model": "wheel"}), StatusCode::UNPROCESSABLE_ENTITY),
        (
            json!({"model": "arm", "prior_scale": 0.0}),
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        (
            json!({"model": "arm", "sol_min": 400, "sol_max": 300}),
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        (
            json!({"model": "arm", "sol_min": 5000}),
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        (
            json!({"model": "arm", "stereo_pair": "navcam9"}),
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        (
            json!({"model": "arm", "extra": 1}),
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
    ] {
        let (st, p) = post(&server, "/v1/rovers/mer-b/identifications", &body).await;
        assert_eq!(st, status, "{body}: {p}");
        assert!(p["detail"].is_string(), "{p}");
    }
    let (st, _) = post(
        &server,
        "/v1/rovers/mer-x/identifications",
        &json!({"model": "arm"}),
    )
    .await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let (_, list) = get(&server, "/v1/rovers/mer-b/identifications").await;
    assert_eq!(list["items"].as_array().expect("items").len(), 1);
    assert_eq!(list["next_cursor"], Value::Null);

    // Paging: a second fit, then pages of one, by id; page sizes outside 1–50 refused.
    let (st, second) = post(
        &server,
        "/v1/rovers/mer-b/identifications",
        &json!({"model": "arm"}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{second}");
    let (_, first_page) = get(&server, "/v1/rovers/mer-b/identifications?limit=1").await;
    assert_eq!(first_page["items"][0]["id"], id["id"]);
    let cursor = first_page["next_cursor"].as_str().expect("a next page");
    let (_, second_page) = get(
        &server,
        &format!("/v1/rovers/mer-b/identifications?limit=1&cursor={cursor}"),
    )
    .await;
    assert_eq!(second_page["items"].as_array().expect("items").len(), 1);
    assert_eq!(second_page["items"][0]["id"], second["id"]);
    assert_eq!(second_page["next_cursor"], Value::Null);
    for bad in ["limit=0", "limit=51", "cursor=x"] {
        let (st, p) = get(&server, &format!("/v1/rovers/mer-b/identifications?{bad}")).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {p}");
    }

    // Propose the adjusted arm; the proposer may not approve it; a reviewer may, once.
    // One person with both roles proposes, so that the two-person rule, not the role, is
    // what stops the same person approving.
    let made = std::process::Command::new(BIN)
        .args(["token", "create", "--db"])
        .arg(&db)
        .args([
            "--name", "dual", "--role", "planner", "--role", "reviewer", "--raw",
        ])
        .output()
        .expect("token create");
    assert_eq!(made.status.code(), Some(0), "{made:?}");
    let dual = String::from_utf8(made.stdout)
        .expect("utf-8")
        .trim()
        .to_string();
    let as_dual = async |path: &str| {
        let r = reqwest::Client::new()
            .post(server.url(path))
            .bearer_auth(&dual)
            .json(&json!({}))
            .send()
            .await
            .expect("request");
        let st = r.status();
        (st, r.json::<Value>().await.unwrap_or(Value::Null))
    };
    let (st, props) = as_dual(&format!("/v1/rovers/mer-b/identifications/{n}/propose")).await;
    assert_eq!(st, StatusCode::CREATED, "{props}");
    let items = props["items"].as_array().expect("items");
    assert_eq!(items.len(), 1);
    assert_eq!(items[0]["kind"], "arm_model");
    assert_eq!(items[0]["status"], "proposed");
    let pid = items[0]["id"].as_i64().expect("id");
    let approve = format!("/v1/rovers/mer-b/model-proposals/{pid}/approve");
    let (_, rover) = get(&server, "/v1/rovers/mer-b").await;
    assert_eq!(
        rover["arm_model"]["version"], 1,
        "nothing current before approval"
    );
    let (st, p) = as_dual(&approve).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:two-person-rule");
    let (st, p) = post_as(&server, "planner", &approve, &json!({})).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "a planner may not approve: {p}");
    let (st, ok) = post(&server, &approve, &json!({})).await;
    assert_eq!(st, StatusCode::OK, "{ok}");
    assert_eq!(ok["status"], "approved");
    assert_eq!(ok["approved_by"], "reviewer");
    assert_eq!(ok["version"], 2);
    let (_, rover) = get(&server, "/v1/rovers/mer-b").await;
    assert_eq!(rover["arm_model"]["version"], 2);
    let (st, _) = post(&server, &approve, &json!({})).await;
    assert_eq!(st, StatusCode::CONFLICT);

    // Against the approved model the same sightings disagree by what the fit left.
    let (st, next) = post(
        &server,
        "/v1/rovers/mer-b/identifications",
        &json!({"model": "arm", "sol_min": 300, "sol_max": 400}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{next}");
    assert_eq!(next["arm_model_version"], 2);
    let again_before = next["residual_rms_before_m"].as_f64().expect("r");
    assert!(
        (again_before - after).abs() < 1e-9,
        "{again_before} against {after}"
    );
    server.kill();

    // The command line fits the same file.
    let out = std::process::Command::new(BIN)
        .args(["identify", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b", "--model", "camera", "--json"])
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(doc["model"], "camera");
    assert_eq!(doc["parameters"].as_array().expect("p").len(), 20);
    assert!(
        doc["proposed_cameras"]["left"]
            .as_str()
            .expect("text")
            .contains("C =")
    );
    let text = std::process::Command::new(BIN)
        .args(["identify", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b", "--model", "both"])
        .output()
        .expect("run");
    assert_eq!(text.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&text.stdout).contains("| joint1.theta_offset_rad |"));
    let bad = std::process::Command::new(BIN)
        .args(["identify", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b", "--model", "wheel"])
        .output()
        .expect("run");
    assert_eq!(bad.status.code(), Some(2));
    let p: Value = serde_json::from_slice(&bad.stderr).expect("a JSON problem");
    assert!(
        p["detail"]
            .as_str()
            .expect("d")
            .contains("arm, camera or both")
    );
}
