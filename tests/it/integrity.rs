//! The integrity of the uplink, each case against a real `epec serve` process: what was
//! approved is what flies (a frozen, hashed product), a verification is judged against
//! the approved tolerance, supersede and the access table leave no back door, model
//! approvals are atomic, every change has its audit row, and no request crashes the
//! process or makes it do unbounded work.

use crate::common;

use std::io::Write;
use std::process::Command;

use common::{BIN, Serve, get_as, get_json as get, post_as, post_json as post};
use reqwest::StatusCode;
use serde_json::{Value, json};
use sha2::Digest;

/// Every number in a JSON value, members in key order, as f64.
fn numbers(v: &Value) -> Vec<(String, f64)> {
    fn walk(v: &Value, at: String, out: &mut Vec<(String, f64)>) {
        match v {
            Value::Number(n) => out.push((at, n.as_f64().expect("f64"))),
            Value::Array(xs) => {
                for (i, x) in xs.iter().enumerate() {
                    walk(x, format!("{at}[{i}]"), out);
                }
            }
            Value::Object(m) => {
                let mut keys: Vec<&String> = m.keys().collect();
                keys.sort();
                for k in keys {
                    walk(&m[k], format!("{at}.{k}"), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, String::new(), &mut out);
    assert!(!out.is_empty(), "no numbers in {v}");
    out
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn step(sol: i64, comment: &str) -> Value {
    json!({"sol": sol, "comment": comment})
}

/// A review step (`approve`, `uplink`) of placement `id` on sol 699, by whoever
/// [`common::who`] names for it.
async fn review(server: &Serve, id: i64, verb: &str) -> (StatusCode, Value) {
    post(
        server,
        &format!("/v1/placements/{id}/{verb}"),
        &step(699, verb),
    )
    .await
}

/// A token made with `epec token create --raw` on the file (any roles).
fn raw_token(db: &std::path::Path, name: &str, roles: &[&str]) -> String {
    let mut cmd = Command::new(BIN);
    cmd.args(["token", "create", "--name", name, "--raw", "--db"])
        .arg(db);
    for r in roles {
        cmd.args(["--role", r]);
    }
    let out = cmd.output().expect("epec token create");
    assert!(out.status.success(), "{out:?}");
    String::from_utf8(out.stdout)
        .expect("utf8")
        .trim()
        .to_string()
}

/// The README's sighting, then its APXS plan, proposed by `planner`; returns the plan.
async fn planned(server: &Serve) -> Value {
    let (st, obs) = post(
        server,
        "/v1/rovers/mer-b/observations",
        &common::observation(698),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{obs}");
    let (st, plan) = post(server, "/v1/rovers/mer-b/placements", &common::plan("apxs")).await;
    assert_eq!(st, StatusCode::CREATED, "{plan}");
    plan
}

async fn approved(server: &Serve) -> (Value, i64) {
    let plan = planned(server).await;
    let id = plan["id"].as_i64().expect("id");
    let (st, a) = review(server, id, "approve").await;
    assert_eq!(st, StatusCode::OK, "{a}");
    (a, id)
}

/// The audit rows of a resource, oldest first.
async fn audit_of(server: &Serve, resource: &str) -> Vec<Value> {
    let (st, page) = get_as(
        server,
        "admin",
        &format!("/v1/audit?resource={resource}&limit=1000"),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{page}");
    page["items"].as_array().expect("items").clone()
}

/// Change the database file under the server, as a careless tool (or an attacker) could.
async fn tamper(db: &std::path::Path, sql: &str) {
    use sqlx::Connection;
    let url = format!("sqlite://{}", db.display());
    let mut c = sqlx::SqliteConnection::connect(&url).await.expect("open");
    sqlx::query(sql).execute(&mut c).await.expect("tamper");
    c.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_30000_deep_label_is_refused_naming_the_line_and_the_process_lives_on() {
    let server = Serve::start();
    let mut label = String::from("PDS_VERSION_ID = PDS3\nRECORD_TYPE = FIXED_LENGTH\nDEEP = ");
    label.push_str(&"(".repeat(30_000));
    label.push('1');
    label.push_str(&")".repeat(30_000));
    label.push_str("\nEND\n");
    let body = json!({"left_label": label, "right_label": label, "fiducial": "turret",
                      "left_pixel": [500.0, 500.0], "right_pixel": [440.0, 500.0]});
    let (st, p) = post(&server, "/v1/rovers/mer-b/observations/from-labels", &body).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    let detail = p["detail"].as_str().expect("detail");
    assert!(
        detail.contains("line 3") && detail.contains("64 levels"),
        "{p}"
    );
    let (st, h) = get(&server, "/healthz").await;
    assert_eq!(st, StatusCode::OK, "the process survived: {h}");

    // The command line refuses the same file with a JSON problem and exit 2.
    let dir = tempfile::tempdir().expect("dir");
    let file = dir.path().join("deep.lbl");
    std::fs::write(&file, &label).expect("write");
    let out = Command::new(BIN)
        .args(["label", "info"])
        .arg(&file)
        .output()
        .expect("epec label info");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let problem: Value = serde_json::from_slice(&out.stderr).expect("a JSON problem");
    assert!(
        problem["detail"].as_str().expect("d").contains("64 levels"),
        "{problem}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_verification_cannot_loosen_the_approved_tolerance() {
    let server = Serve::start();
    let (a, id) = approved(&server).await;
    assert_eq!(a["tolerance_m"], 0.001);
    let (st, u) = review(&server, id, "uplink").await;
    assert_eq!(st, StatusCode::OK, "{u}");
    // The README's sol-701 verification of this plan, at its uplinked joints.
    let mut body = json!({"sol": 701, "fiducial": "turret", "joints_rad": a["joints_rad"],
        "stereo_pair": "front_hazcam", "left_pixel": [516.286, 526.998],
        "right_pixel": [442.047, 526.966], "tolerance_m": 0.05});
    let (_, before) = get(&server, "/v1/rovers/mer-b/corrections").await;
    let (st, p) = post(&server, &format!("/v1/placements/{id}/verification"), &body).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:tolerance-mismatch");
    assert_eq!(p["approved_tolerance_m"], 0.001);
    let (_, after) = get(&server, "/v1/rovers/mer-b/corrections").await;
    assert_eq!(before["items"], after["items"], "nothing was stored");
    let (_, placed) = get(&server, &format!("/v1/placements/{id}")).await;
    assert_eq!(placed["status"], "uplinked");
    // Without a tolerance (or with exactly the approved one) it is judged at 1 mm.
    body["tolerance_m"] = json!(0.001);
    let (st, v) = post(&server, &format!("/v1/placements/{id}/verification"), &body).await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    assert_eq!(v["tolerance_m"], 0.001);
    let miss = v["final_error_m"].as_f64().expect("e");
    let expected = if miss <= 0.001 {
        "verified"
    } else {
        "needs_iteration"
    };
    assert_eq!(v["status"], expected, "{miss}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn supersede_needs_the_proposer_or_a_reviewer_and_an_approved_plan_needs_a_reviewer() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    // A lead who both plans and reviews.
    let lead = raw_token(&db, "lead", &["planner", "reviewer"]);
    let as_lead = |path: &str, body: &Value| {
        server
            .api()
            .client
            .post(server.url(path))
            .bearer_auth(&lead)
            .json(body)
            .send()
    };

    let (_, id) = approved(&server).await;
    let mut other = common::plan("replaces it");
    other["supersedes"] = json!(id);
    // Another planner may not withdraw an approval.
    let (st, p) = post_as(&server, "planner2", "/v1/rovers/mer-b/placements", &other).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:supersede-forbidden");
    // Nor may its own proposer: superseding an approved plan needs a reviewer.
    let (st, p) = post(&server, "/v1/rovers/mer-b/placements", &other).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "{p}");
    let (_, placed) = get(&server, &format!("/v1/placements/{id}")).await;
    assert_eq!(placed["status"], "approved", "the approval stands");
    // A reviewer may.
    let r = as_lead("/v1/rovers/mer-b/placements", &other)
        .await
        .expect("post");
    assert_eq!(r.status(), StatusCode::CREATED);
    let new: Value = r.json().await.expect("json");
    let (_, placed) = get(&server, &format!("/v1/placements/{id}")).await;
    assert_eq!(placed["status"], "superseded");
    // Both plans have their audit rows.
    let old_rows = audit_of(&server, &format!("/v1/placements/{id}")).await;
    assert!(
        old_rows.iter().any(|r| r["action"] == "placement.supersede"
            && r["principal"] == "lead"
            && r["outcome"] == "ok"),
        "{old_rows:?}"
    );
    let new_rows = audit_of(&server, &format!("/v1/placements/{}", new["id"])).await;
    assert!(
        new_rows
            .iter()
            .any(|r| r["action"] == "placement.create" && r["principal"] == "lead")
    );

    // A proposed plan: another planner may not supersede it, its proposer may.
    let plan = planned(&server).await;
    let mut again = common::plan("my own");
    again["supersedes"] = plan["id"].clone();
    let (st, _) = post_as(&server, "planner2", "/v1/rovers/mer-b/placements", &again).await;
    assert_eq!(st, StatusCode::FORBIDDEN);
    let (st, p) = post(&server, "/v1/rovers/mer-b/placements", &again).await;
    assert_eq!(st, StatusCode::CREATED, "{p}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tokens_are_admin_only_and_a_named_actor_must_be_the_tokens_holder_everywhere() {
    let server = Serve::start();
    for who in ["viewer", "planner", "reviewer", "operator"] {
        let (st, _) = get_as(&server, who, "/v1/tokens/planner").await;
        assert_eq!(st, StatusCode::FORBIDDEN, "{who} read a token");
        let (st, _) = get_as(&server, who, "/v1/tokens").await;
        assert_eq!(st, StatusCode::FORBIDDEN, "{who} listed tokens");
    }
    let (st, t) = get_as(&server, "admin", "/v1/tokens/planner").await;
    assert_eq!(st, StatusCode::OK, "{t}");

    let (_, before) = get(&server, "/v1/rovers/mer-b/corrections").await;
    for path in [
        "/v1/rovers/mer-b/observations",
        "/v1/rovers/mer-b/observations/batch",
    ] {
        let body = if path.ends_with("batch") {
            json!({"observations": [common::observation(698)]})
        } else {
            common::observation(698)
        };
        let r = server
            .api()
            .post(server.url(path))
            .header("X-Epec-Actor", "someone-else")
            .json(&body)
            .send()
            .await
            .expect("post");
        assert_eq!(r.status(), StatusCode::FORBIDDEN, "{path}");
        let p: Value = r.json().await.expect("json");
        assert_eq!(p["type"], "urn:epec:problem:actor-mismatch");
    }
    let (_, after) = get(&server, "/v1/rovers/mer-b/corrections").await;
    assert_eq!(before["items"], after["items"], "nothing was stored");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_approved_product_is_frozen_hashed_served_exported_and_checked_at_uplink() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    let plan = planned(&server).await;
    let id = plan["id"].as_i64().expect("id");
    assert_eq!(
        plan["content_sha256"],
        Value::Null,
        "nothing is frozen before approval"
    );
    let r = server
        .api()
        .get(server.url(&format!("/v1/placements/{id}/uplink-product")))
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), StatusCode::CONFLICT);

    let (st, a) = review(&server, id, "approve").await;
    assert_eq!(st, StatusCode::OK, "{a}");
    let hash = a["content_sha256"].as_str().expect("hash").to_string();
    assert_eq!(a["history"][1]["content_sha256"], json!(hash));

    // The same bytes every time, hashing to the ETag and to the recorded hash.
    let mut bodies = Vec::new();
    for _ in 0..2 {
        let r = server
            .api()
            .get(server.url(&format!("/v1/placements/{id}/uplink-product")))
            .send()
            .await
            .expect("get");
        assert_eq!(r.status(), StatusCode::OK);
        let etag = r.headers()["etag"].to_str().expect("etag").to_string();
        assert_eq!(etag, format!("\"sha256:{hash}\""));
        bodies.push(r.bytes().await.expect("bytes").to_vec());
    }
    assert_eq!(bodies[0], bodies[1]);
    assert_eq!(hex(&sha2::Sha256::digest(&bodies[0])), hash);
    // What it holds: the approved plan's content, in canonical form (RFC 8785: no white
    // space, members sorted).
    let product: Value = serde_json::from_slice(&bodies[0]).expect("json");
    assert_eq!(product["placement_id"], id);
    assert_eq!(product["rover"], "mer-b");
    assert_eq!(product["tool"], "apxs");
    assert_eq!(product["sol"], 699);
    assert_eq!(product["branch"], plan["branch"]);
    assert_eq!(product["tolerance_m"], plan["tolerance_m"]);
    // Numbers compare as numbers: canonical JSON writes 0.0 as 0.
    assert_eq!(
        numbers(&product["joints_rad"]),
        numbers(&plan["joints_rad"])
    );
    assert_eq!(
        numbers(&product["corrected_target"]),
        numbers(&plan["corrected_target"])
    );
    assert_eq!(
        numbers(&product["correction"]["vector_m"]),
        numbers(&plan["correction"]["vector_m"])
    );
    assert_eq!(
        product["correction"]["sources"][0]["correction_id"],
        plan["correction"]["sources"][0]["correction_id"]
    );
    assert_eq!(product["arm_model_version"], 1);
    assert_eq!(
        product["stereo_pairs"],
        json!([{"name": "front_hazcam", "version": 1}])
    );
    let text = std::str::from_utf8(&bodies[0]).expect("utf8");
    assert!(!text.contains(' ') && !text.contains('\n'), "{text}");
    let keys: Vec<&String> = product.as_object().expect("object").keys().collect();
    let mut sorted = keys.clone();
    sorted.sort();
    assert_eq!(keys, sorted, "members in code-unit order");

    // `epec placement export` prints exactly those bytes.
    let out = Command::new(BIN)
        .args(["placement", "export", "--id", &id.to_string(), "--db"])
        .arg(&db)
        .output()
        .expect("export");
    assert!(out.status.success(), "{out:?}");
    assert_eq!(out.stdout, bodies[0]);
    let out = Command::new(BIN)
        .args(["check", "--db"])
        .arg(&db)
        .output()
        .expect("check");
    assert!(out.status.success(), "{out:?}");
    let (st, ready) = get(&server, "/readyz").await;
    assert_eq!(
        (st, &ready["frozen_plans_checked"]),
        (StatusCode::OK, &json!(1))
    );

    // A plan row changed after approval: what would fly is not what was approved.
    tamper(
        &db,
        &format!("UPDATE placements SET plan_json = replace(plan_json, '\"tolerance_m\":0.001', '\"tolerance_m\":0.05') WHERE id = {id}"),
    )
    .await;
    let (st, p) = review(&server, id, "uplink").await;
    assert_eq!(st, StatusCode::CONFLICT, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:content-mismatch", "{p}");
    let (_, placed) = get(&server, &format!("/v1/placements/{id}")).await;
    assert_eq!(placed["status"], "approved", "nothing was uplinked");
    let out = Command::new(BIN)
        .args(["check", "--db"])
        .arg(&db)
        .output()
        .expect("check");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let problem: Value = serde_json::from_slice(&out.stderr).expect("problem");
    assert_eq!(problem["type"], "urn:epec:problem:integrity-check-failed");
    assert_eq!(problem["mismatches"][0]["placement_id"], id);
    // A server started on the file is not ready.
    server.kill();
    let server = Serve::start_on(&db, &[]).expect("serve");
    let (st, p) = get(&server, "/readyz").await;
    assert_eq!(st, StatusCode::SERVICE_UNAVAILABLE, "{p}");
    assert!(
        p["detail"]
            .as_str()
            .expect("d")
            .contains("do not match what was approved"),
        "{p}"
    );

    // Put back, it flies; the uplink's event records the hash it sent.
    tamper(
        &db,
        &format!("UPDATE placements SET plan_json = replace(plan_json, '\"tolerance_m\":0.05', '\"tolerance_m\":0.001') WHERE id = {id}"),
    )
    .await;
    let (st, u) = review(&server, id, "uplink").await;
    assert_eq!(st, StatusCode::OK, "{u}");
    assert_eq!(u["history"][2]["content_sha256"], json!(hash));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn approve_and_uplink_refuse_a_plan_whose_models_or_sources_changed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    // A source vector rejected after the plan was made: not approved.
    let plan = planned(&server).await;
    let id = plan["id"].as_i64().expect("id");
    let source = plan["correction"]["sources"][0]["correction_id"]
        .as_i64()
        .expect("src");
    tamper(
        &db,
        &format!("UPDATE corrections SET accepted = 0 WHERE id = {source}"),
    )
    .await;
    let (st, p) = review(&server, id, "approve").await;
    assert_eq!(st, StatusCode::CONFLICT, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:stale-model");
    assert!(
        p["detail"]
            .as_str()
            .expect("d")
            .contains(&format!("source vector {source}")),
        "{p}"
    );
    tamper(
        &db,
        &format!("UPDATE corrections SET accepted = 1 WHERE id = {source}"),
    )
    .await;

    // Approved with arm model version 1; version 2 registered before uplink.
    let (st, a) = review(&server, id, "approve").await;
    assert_eq!(st, StatusCode::OK, "{a}");
    let (_, rover) = get(&server, "/v1/rovers/mer-b").await;
    let (st, v2) = post_as(
        &server,
        "admin",
        "/v1/rovers/mer-b/arm-models",
        &json!({"arm_model": rover["arm_model"]["arm_model"]}),
    )
    .await;
    assert_eq!(st, StatusCode::CREATED, "{v2}");
    assert_eq!(v2["version"], 2);
    let (st, p) = review(&server, id, "uplink").await;
    assert_eq!(st, StatusCode::CONFLICT, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:stale-model");
    let detail = p["detail"].as_str().expect("d");
    assert!(
        detail.contains("arm model version 1") && detail.contains("version 2 is current"),
        "{p}"
    );
    // The old version stays readable with the plan.
    let (st, placed) = get(&server, &format!("/v1/placements/{id}")).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(
        (
            placed["status"].clone(),
            placed["arm_model_version"].clone()
        ),
        (json!("approved"), json!(1))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_reviewers_queue_lists_placements_newest_first_with_filters_and_a_cursor() {
    let server = Serve::start();
    let first = planned(&server).await;
    let (_, second) = post(&server, "/v1/rovers/mer-b/placements", &common::plan("two")).await;
    let (_, third) = post_as(
        &server,
        "planner2",
        "/v1/rovers/mer-b/placements",
        &common::plan("three"),
    )
    .await;
    let (st, a) = post(
        &server,
        &format!("/v1/placements/{}/approve", second["id"]),
        &step(699, "ok"),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{a}");

    let (st, page) = get(&server, "/v1/rovers/mer-b/placements?limit=2").await;
    assert_eq!(st, StatusCode::OK, "{page}");
    let ids: Vec<&Value> = page["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|p| &p["id"])
        .collect();
    assert_eq!(ids, [&third["id"], &second["id"]]);
    let cursor = page["next_cursor"].as_str().expect("cursor");
    let (_, rest) = get(
        &server,
        &format!("/v1/rovers/mer-b/placements?limit=2&cursor={cursor}"),
    )
    .await;
    let ids: Vec<&Value> = rest["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|p| &p["id"])
        .collect();
    assert_eq!(ids, [&first["id"]]);
    assert_eq!(rest["next_cursor"], Value::Null);

    for (query, expected) in [
        ("status=proposed", vec![&third["id"], &first["id"]]),
        ("status=approved", vec![&second["id"]]),
        ("proposed_by=planner2", vec![&third["id"]]),
        (
            "tool=apxs&sol_min=699&sol_max=699",
            vec![&third["id"], &second["id"], &first["id"]],
        ),
        ("sol_min=700", vec![]),
    ] {
        let (st, page) = get(&server, &format!("/v1/rovers/mer-b/placements?{query}")).await;
        assert_eq!(st, StatusCode::OK, "{query}: {page}");
        let ids: Vec<&Value> = page["items"]
            .as_array()
            .expect("items")
            .iter()
            .map(|p| &p["id"])
            .collect();
        assert_eq!(ids, expected, "{query}");
    }
    for bad in [
        "status=flown",
        "limit=0",
        "limit=101",
        "cursor=x",
        "sol_min=-1",
        "sol_max=-5",
        "sol_min=5&sol_max=4",
    ] {
        let (st, p) = get(&server, &format!("/v1/rovers/mer-b/placements?{bad}")).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {p}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_change_has_its_audit_row_and_cli_token_commands_write_theirs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    let (a, id) = approved(&server).await;
    let obs_id = a["correction"]["sources"][0]["correction_id"].clone();
    let placement = format!("/v1/placements/{id}");
    let rows = audit_of(&server, &placement).await;
    let actions: Vec<(&str, &str, i64)> = rows
        .iter()
        .map(|r| {
            (
                r["action"].as_str().expect("a"),
                r["outcome"].as_str().expect("o"),
                r["status"].as_i64().expect("s"),
            )
        })
        .collect();
    assert_eq!(
        actions,
        [
            ("placement.create", "ok", 201),
            ("placement.approve", "ok", 200)
        ],
        "one row each, written with the change, with the status answered"
    );
    assert!(obs_id.is_i64());

    // The command line's token commands leave rows as cli:<user>, naming the token.
    for args in [
        vec![
            "token",
            "create",
            "--name",
            "night-shift",
            "--role",
            "viewer",
        ],
        vec!["token", "list"],
        vec!["token", "revoke", "--name", "night-shift"],
    ] {
        let out = Command::new(BIN)
            .args(&args)
            .arg("--db")
            .arg(&db)
            .env("USER", "maria")
            .output()
            .expect("epec token");
        assert!(out.status.success(), "{args:?}: {out:?}");
    }
    let (_, page) = get_as(&server, "admin", "/v1/audit?principal=cli:maria").await;
    let rows: Vec<(&str, &str)> = page["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|r| {
            (
                r["action"].as_str().expect("a"),
                r["resource"].as_str().expect("r"),
            )
        })
        .collect();
    assert_eq!(
        rows,
        [
            ("token.create", "/v1/tokens/night-shift"),
            ("token.list", "/v1/tokens"),
            ("token.revoke", "/v1/tokens/night-shift"),
        ]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn requests_without_a_token_are_limited_per_peer_and_audited_coalesced() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    // A burst of 10 at 5 a second, coalesced per 1 s window.
    let server = Serve::start_on(
        &db,
        &[
            "--anonymous-rate-limit-per-s",
            "5",
            "--anonymous-rate-limit-burst",
            "10",
            "--audit-coalesce-s",
            "1",
        ],
    )
    .expect("serve");
    let client = reqwest::Client::new();
    let long = format!("/v1/rovers/{}", "x".repeat(2000));
    let mut statuses = Vec::new();
    for _ in 0..40 {
        let r = client.get(server.url(&long)).send().await.expect("get");
        if r.status() == StatusCode::TOO_MANY_REQUESTS {
            assert!(r.headers().contains_key("retry-after"));
        }
        statuses.push(r.status().as_u16());
    }
    let limited = statuses.iter().filter(|s| **s == 429).count();
    // 40 requests in well under a second against a burst of 10 refilling at 5/s: at most
    // 10 + 5·(elapsed s) pass; the loop on loopback takes < 2 s, so at least 20 are 429.
    assert!(limited >= 20, "{statuses:?}");
    assert!(
        statuses.iter().all(|s| *s == 401 || *s == 429),
        "{statuses:?}"
    );
    // The rows of the closed windows: far fewer than the requests, counting all of them.
    tokio::time::sleep(std::time::Duration::from_secs(4)).await;
    let (_, page) = get_as(
        &server,
        "admin",
        "/v1/audit?resource=peer:127.0.0.1&limit=1000",
    )
    .await;
    let rows = page["items"].as_array().expect("items");
    let counted: i64 = rows
        .iter()
        .map(|r| r["count"].as_i64().expect("count"))
        .sum();
    assert_eq!(counted, 40, "{rows:?}");
    // One row per route, window and outcome status at most: the loop spans at most a few
    // 1 s windows, with 401s and 429s each.
    assert!(rows.len() <= 8, "{} rows for 40 requests", rows.len());
    assert!(
        rows.iter()
            .all(|r| r["path"].as_str().expect("p").chars().count() <= 256)
    );
    let (st, _) = get(&server, "/healthz").await;
    assert_eq!(st, StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_change_whose_client_disconnects_is_indexed_as_it_is_stored() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    let token = server.api().token("planner").to_string();
    let addr = server.addr.clone();
    // Post observations over raw connections closed right after the request is sent,
    // before the answer can be read: the request's future is dropped by the server at
    // some point of the work, before or after the commit.
    let body_for = |i: i64| {
        let mut b = common::observation(800 + i);
        b["left_pixel"] = json!([503.759 + 0.01 * i as f64, 572.667]);
        b["right_pixel"] = json!([440.874 + 0.01 * i as f64, 572.425]);
        b.to_string()
    };
    let sent = 40;
    for i in 0..sent {
        let body = body_for(i);
        let mut s = std::net::TcpStream::connect(&addr).expect("connect");
        write!(
            s,
            "POST /v1/rovers/mer-b/observations HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .expect("send");
        s.shutdown(std::net::Shutdown::Both).expect("close");
        std::thread::sleep(std::time::Duration::from_millis(5 * (i as u64 % 7)));
    }
    tokio::time::sleep(std::time::Duration::from_secs(3)).await;
    // Every stored vector is in the index: a `near` query (served from the index) finds
    // as many as the database's history (read from the table).
    let (_, stored) = get(
        &server,
        "/v1/rovers/mer-b/corrections?limit=1000&sol_min=800",
    )
    .await;
    let stored = stored["items"].as_array().expect("items").len();
    let r = server
        .api()
        .get(server.url("/metrics"))
        .send()
        .await
        .expect("metrics");
    let text = r.text().await.expect("text");
    let indexed: f64 = text
        .lines()
        .find(|l| l.starts_with("epec_stored_vectors"))
        .and_then(|l| l.split_whitespace().last())
        .and_then(|v| v.parse().ok())
        .expect("epec_stored_vectors");
    assert_eq!(
        indexed as usize, stored,
        "every committed vector is indexed"
    );
    assert!(stored <= sent as usize);
    // And every stored one has its audit row.
    let (_, page) = get_as(
        &server,
        "admin",
        "/v1/audit?action=observation.create&limit=1000",
    )
    .await;
    let ok = page["items"]
        .as_array()
        .expect("items")
        .iter()
        .filter(|r| r["outcome"] == "ok")
        .count();
    assert_eq!(
        ok, stored,
        "no change without its row, no row without its change"
    );
}

/// The routes `app_with` registers, as (method, route), read from the router's source:
/// every `.route("…", get(…).post(…))`, those inside the `/v1` router prefixed.
fn registered_routes() -> Vec<(String, String)> {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/src/api/mod.rs"))
        .expect("router source");
    let start = src.find("pub fn app_with(").expect("app_with");
    let body = &src[start..];
    let v1_start = body.find("let v1 = Router::new()").expect("the v1 router");
    let v1_end = v1_start + body[v1_start..].find(';').expect("its end");
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(i) = body[at..].find(".route(") {
        let pos = at + i;
        let rest = &body[pos + 7..];
        let q1 = rest.find('"').expect("quote");
        let q2 = rest[q1 + 1..].find('"').expect("quote") + q1 + 1;
        let path = &rest[q1 + 1..q2];
        // The handler expression runs to the parenthesis that closes `.route(`.
        let mut depth = 1;
        let mut end = 0;
        for (k, ch) in rest.char_indices() {
            match ch {
                '(' => depth += 1,
                ')' => {
                    depth -= 1;
                    if depth == 0 {
                        end = k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let handlers = &rest[q2..end];
        let full = if (v1_start..v1_end).contains(&pos) {
            format!("/v1{path}")
        } else {
            path.to_string()
        };
        for (token, method) in [("get(", "GET"), ("post(", "POST")] {
            let mut from = 0;
            while let Some(j) = handlers[from..].find(token) {
                let k = from + j;
                let before = handlers[..k].chars().last();
                if before.is_none_or(|c| !c.is_alphanumeric() && c != '_') {
                    out.push((method.to_string(), full.clone()));
                }
                from = k + token.len();
            }
        }
        at = pos + 7 + end;
    }
    out
}

#[test]
fn every_registered_route_is_in_the_access_table_with_the_role_it_should_need() {
    use epec::api::auth::{Need, access};
    use epec::service::auth::Role::{Admin, Operator, Planner, Reviewer};
    use reqwest::Method;
    // The policy, written out independently of the table: who may change what.
    let changes = [
        ("/v1/rovers", Admin),
        ("/v1/rovers/{rover}/arm-models", Admin),
        ("/v1/rovers/{rover}/stereo-pairs", Admin),
        ("/v1/rovers/{rover}/observations", Planner),
        ("/v1/rovers/{rover}/observations/batch", Planner),
        ("/v1/rovers/{rover}/observations/from-labels", Planner),
        ("/v1/rovers/{rover}/observations/from-images", Planner),
        ("/v1/rovers/{rover}/cached-corrections", Planner),
        ("/v1/rovers/{rover}/identifications", Planner),
        ("/v1/rovers/{rover}/identifications/{id}/propose", Planner),
        ("/v1/rovers/{rover}/model-proposals/{id}/approve", Reviewer),
        ("/v1/rovers/{rover}/placements", Planner),
        ("/v1/placements/{id}/approve", Reviewer),
        ("/v1/placements/{id}/reject", Reviewer),
        ("/v1/placements/{id}/uplink", Operator),
        ("/v1/placements/{id}/verification", Operator),
        ("/v1/tokens", Admin),
        ("/v1/tokens/{name}/revoke", Admin),
    ];
    let admin_reads = ["/v1/tokens", "/v1/tokens/{name}", "/v1/audit"];
    let public = ["/healthz", "/readyz", "/openapi.yaml"];
    let stateless_posts = [
        "/v1/geometry/project",
        "/v1/geometry/unproject",
        "/v1/geometry/triangulate",
        "/v1/geometry/fk",
        "/v1/geometry/ik",
        "/v1/waypoints/check",
    ];
    let routes = registered_routes();
    assert!(
        routes.len() >= 45,
        "found only {} routes: {routes:?}",
        routes.len()
    );
    let mut walked = 0;
    for (method, route) in &routes {
        let m = Method::from_bytes(method.as_bytes()).expect("method");
        let a = access(&m, route, route);
        assert_ne!(
            a.action, "unknown",
            "{method} {route} is missing from the access table"
        );
        if public.contains(&route.as_str()) {
            assert_eq!(a.need, Need::Public, "{method} {route}");
        } else if method == "GET" {
            let want = if admin_reads.contains(&route.as_str()) {
                Need::Role(Admin)
            } else {
                Need::AnyRole
            };
            assert_eq!((a.need, a.mutation), (want, false), "{method} {route}");
        } else if stateless_posts.contains(&route.as_str()) {
            assert_eq!(
                (a.need, a.mutation),
                (Need::AnyRole, false),
                "{method} {route}"
            );
        } else {
            let role = changes
                .iter()
                .find(|(r, _)| r == route)
                .map(|(_, role)| *role)
                .unwrap_or_else(|| panic!("{method} {route}: a change with no stated policy"));
            assert_eq!(
                (a.need, a.mutation),
                (Need::Role(role), true),
                "{method} {route}"
            );
        }
        walked += 1;
    }
    assert_eq!(walked, routes.len());
    // Every change in the policy is a registered route.
    for (r, _) in changes {
        assert!(
            routes.iter().any(|(m, route)| m == "POST" && route == r),
            "{r} is in the policy but not registered"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_approvals_of_a_proposal_at_once_make_one_version_and_a_changed_base_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    for body in common::sighting_bodies() {
        let (st, obs) = post(&server, "/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, StatusCode::CREATED, "{obs}");
    }
    let identify = json!({"model": "arm", "sol_min": 300, "sol_max": 400});
    let mut proposals = Vec::new();
    for _ in 0..2 {
        let (st, id) = post(&server, "/v1/rovers/mer-b/identifications", &identify).await;
        assert_eq!(st, StatusCode::CREATED, "{id}");
        let (st, list) = post(
            &server,
            &format!("/v1/rovers/mer-b/identifications/{}/propose", id["id"]),
            &json!({}),
        )
        .await;
        assert_eq!(st, StatusCode::CREATED, "{list}");
        proposals.push(list["items"][0]["id"].as_i64().expect("proposal"));
    }
    // Two reviewers approve the first proposal at the same moment.
    let second = raw_token(&db, "reviewer2", &["reviewer"]);
    let url = format!("/v1/rovers/mer-b/model-proposals/{}/approve", proposals[0]);
    let approve = |token: String| {
        let (client, url) = (server.api().client.clone(), server.url(&url));
        async move {
            client
                .post(url)
                .bearer_auth(token)
                .json(&json!({}))
                .send()
                .await
                .expect("post")
                .status()
        }
    };
    let (a, b) = tokio::join!(
        approve(server.api().token("reviewer").to_string()),
        approve(second)
    );
    let mut got = [a.as_u16(), b.as_u16()];
    got.sort_unstable();
    assert_eq!(got, [200, 409], "one approval, one conflict");
    let (_, rover) = get(&server, "/v1/rovers/mer-b").await;
    assert_eq!(rover["arm_model"]["version"], 2, "exactly one new version");

    // The second proposal was fitted to version 1; version 2 is current: refused, and no
    // version 3 appears.
    let (st, p) = post_as(
        &server,
        "reviewer",
        &format!("/v1/rovers/mer-b/model-proposals/{}/approve", proposals[1]),
        &json!({}),
    )
    .await;
    assert_eq!(st, StatusCode::CONFLICT, "{p}");
    assert_eq!(p["type"], "urn:epec:problem:model-changed", "{p}");
    let (_, rover) = get(&server, "/v1/rovers/mer-b").await;
    assert_eq!(rover["arm_model"]["version"], 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cached_correction_averages_at_most_1000_members() {
    let server = Serve::start();
    // 1,001 sightings of one arm pose (the README's), in two batches.
    for n in [1000, 1] {
        let batch: Vec<Value> = (0..n).map(|_| common::observation(698)).collect();
        let (st, b) = post(
            &server,
            "/v1/rovers/mer-b/observations/batch",
            &json!({ "observations": batch }),
        )
        .await;
        assert_eq!(st, StatusCode::CREATED, "{b}");
    }
    let req = json!({"fiducial": "turret", "stereo_pair": "front_hazcam",
                     "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0]});
    let (st, p) = post(&server, "/v1/rovers/mer-b/cached-corrections", &req).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["max_members"], 1000);
    let (_, list) = get(&server, "/v1/rovers/mer-b/cached-corrections").await;
    assert_eq!(list["items"], json!([]), "nothing was stored");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_metrics_method_label_takes_only_the_methods_the_router_knows() {
    let server = Serve::start();
    let client = reqwest::Client::new();
    for m in ["BREW", "PROPFIND", "X-ANYTHING-1"] {
        let method = reqwest::Method::from_bytes(m.as_bytes()).expect("method");
        let r = client
            .request(method, server.url("/healthz"))
            .send()
            .await
            .expect("request");
        assert!(r.status().is_client_error(), "{m}: {}", r.status());
    }
    let text = server
        .api()
        .get(server.url("/metrics"))
        .send()
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    for m in ["BREW", "PROPFIND", "X-ANYTHING-1"] {
        assert!(!text.contains(m), "{m} became a label");
    }
    assert!(text.contains("method=\"other\""), "{text}");
}
