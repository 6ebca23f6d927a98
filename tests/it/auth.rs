//! Who may change what, against real `epec serve` processes: tokens and roles on every
//! endpoint class, the two-person rule (admin included), the audit trail, the per-token
//! rate limit, the bootstrap token, and `epec token` beside a running server.

use crate::common;

use std::process::Command;
use std::time::Duration;

use common::{Api, BIN, Serve, observation, plan};
use serde_json::{Value, json};
use sqlx::ConnectOptions;

fn fresh_db() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    (dir, db)
}

/// Status, headers and body of a response; error answers must be problem+json.
async fn answer(r: reqwest::RequestBuilder) -> (u16, reqwest::header::HeaderMap, Value) {
    let r = r.send().await.expect("request");
    let status = r.status().as_u16();
    let headers = r.headers().clone();
    let v: Value = r.json().await.unwrap_or(Value::Null);
    if status >= 400 {
        let ct = headers
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        assert!(
            ct.starts_with("application/problem+json"),
            "{status} is not problem+json: {ct} {v}"
        );
        assert_eq!(v["status"], status, "{v}");
    }
    (status, headers, v)
}

fn epec(args: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run epec")
}

/// `epec token create` on `db`, returning the token.
fn make_token(db: &std::path::Path, name: &str, roles: &[&str]) -> String {
    let mut args = vec![
        "token",
        "create",
        "--db",
        db.to_str().expect("utf-8"),
        "--name",
        name,
    ];
    for r in roles {
        args.extend(["--role", r]);
    }
    let out = epec(&args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["name"], name);
    v["token"].as_str().expect("token").to_string()
}

/// Endpoint classes: method, path, body, and the role needed (`None`: any role). Bodies are
/// empty objects and placements do not exist, so an allowed request is a 404 or 422 and
/// nothing is stored; what matters is that it is not a 401 or 403.
fn endpoint_classes() -> Vec<(
    &'static str,
    &'static str,
    Option<Value>,
    Option<&'static str>,
)> {
    vec![
        ("GET", "/v1/rovers", None, None),
        ("GET", "/v1/rovers/mer-b", None, None),
        ("GET", "/v1/rovers/mer-b/corrections", None, None),
        ("GET", "/v1/placements/999", None, None),
        ("GET", "/v1/observations/999", None, None),
        ("GET", "/metrics", None, None),
        ("POST", "/v1/geometry/fk", Some(json!({})), None),
        (
            "POST",
            "/v1/rovers/mer-b/observations",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/observations/batch",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/placements",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/placements/999/approve",
            Some(json!({})),
            Some("reviewer"),
        ),
        (
            "POST",
            "/v1/placements/999/reject",
            Some(json!({})),
            Some("reviewer"),
        ),
        (
            "POST",
            "/v1/placements/999/uplink",
            Some(json!({})),
            Some("operator"),
        ),
        (
            "POST",
            "/v1/placements/999/verification",
            Some(json!({})),
            Some("operator"),
        ),
        ("POST", "/v1/rovers", Some(json!({})), Some("admin")),
        (
            "POST",
            "/v1/rovers/mer-b/arm-models",
            Some(json!({})),
            Some("admin"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/stereo-pairs",
            Some(json!({})),
            Some("admin"),
        ),
        ("GET", "/v1/tokens", None, Some("admin")),
        ("POST", "/v1/tokens", Some(json!({})), Some("admin")),
        ("POST", "/v1/tokens/nobody/revoke", None, Some("admin")),
        ("GET", "/v1/audit", None, Some("admin")),
        ("GET", "/v1/tokens/nobody", None, Some("admin")),
        ("GET", "/v1/rovers/mer-b/placements", None, None),
        ("GET", "/v1/placements/999/uplink-product", None, None),
        ("GET", "/v1/placements/999/review", None, None),
        ("GET", "/v1/placements/999/locality.svg", None, None),
        ("GET", "/v1/rovers/mer-b/corrections/field.svg", None, None),
        ("GET", "/v1/rovers/mer-b/reports/degradation", None, None),
        (
            "GET",
            "/v1/rovers/mer-b/reports/degradation.svg",
            None,
            None,
        ),
        ("GET", "/v1/rovers/mer-b/cached-corrections", None, None),
        ("GET", "/v1/rovers/mer-b/cached-corrections/999", None, None),
        (
            "POST",
            "/v1/rovers/mer-b/cached-corrections",
            Some(json!({})),
            Some("planner"),
        ),
        ("GET", "/v1/rovers/mer-b/identifications", None, None),
        ("GET", "/v1/rovers/mer-b/identifications/999", None, None),
        (
            "POST",
            "/v1/rovers/mer-b/identifications",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/identifications/999/propose",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/model-proposals/999/approve",
            Some(json!({})),
            Some("reviewer"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/observations/from-labels",
            Some(json!({})),
            Some("planner"),
        ),
        (
            "POST",
            "/v1/rovers/mer-b/observations/from-images",
            Some(json!({})),
            Some("planner"),
        ),
        ("GET", "/v1/observations/999/crops/left.png", None, None),
        ("POST", "/v1/geometry/project", Some(json!({})), None),
        ("POST", "/v1/geometry/unproject", Some(json!({})), None),
        ("POST", "/v1/geometry/triangulate", Some(json!({})), None),
        ("POST", "/v1/geometry/ik", Some(json!({})), None),
        ("POST", "/v1/waypoints/check", Some(json!({})), None),
    ]
}

/// A concrete path of the matrix back to its template: rover `mer-b`, id `999`, token
/// name `nobody`.
fn template(path: &str) -> String {
    path.split('/')
        .enumerate()
        .map(|(i, seg)| match seg {
            "mer-b" => "{rover}".to_string(),
            "999" => "{id}".to_string(),
            "nobody" if i == 3 => "{name}".to_string(),
            "left.png" => "{eye}".to_string(),
            s => s.to_string(),
        })
        .collect::<Vec<_>>()
        .join("/")
}

#[test]
fn the_role_matrix_covers_every_operation_of_the_committed_document() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml"))
        .expect("openapi.yaml");
    let doc: Value = serde_norway::from_str(&text).expect("YAML");
    let public = ["/healthz", "/readyz"];
    let mut documented = std::collections::BTreeSet::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for method in item.as_object().expect("item").keys() {
            if !public.contains(&path.as_str()) {
                documented.insert((method.to_uppercase(), path.clone()));
            }
        }
    }
    let tested: std::collections::BTreeSet<(String, String)> = endpoint_classes()
        .into_iter()
        .map(|(m, p, _, _)| (m.to_string(), template(p)))
        .collect();
    let missing: Vec<_> = documented.difference(&tested).collect();
    let extra: Vec<_> = tested.difference(&documented).collect();
    assert!(
        missing.is_empty(),
        "operations the matrix omits: {missing:?}"
    );
    assert!(
        extra.is_empty(),
        "matrix rows the document lacks: {extra:?}"
    );
    // 45 operations less the two public ones at the time of writing; the count keeps a
    // document that lost its paths from passing trivially.
    assert!(documented.len() >= 43, "{}", documented.len());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_role_against_every_endpoint_class() {
    // Requests without a token are limited per peer (tested in tests/it/integrity.rs); this
    // test sends more of them than the default burst.
    let server = Serve::start_args(&["--anonymous-rate-limit-per-s", "0"]);
    let api = server.api();
    let bare = reqwest::Client::new();
    for (method, path, body, needed) in endpoint_classes() {
        let url = server.url(path);
        let build = |r: reqwest::RequestBuilder| match &body {
            Some(b) => r.json(b),
            None => r,
        };
        // No token: 401 with a challenge.
        let req = if method == "GET" {
            bare.get(&url)
        } else {
            bare.post(&url)
        };
        let (st, h, p) = answer(build(req)).await;
        assert_eq!(st, 401, "{method} {path}: {p}");
        assert!(
            h.get("www-authenticate")
                .and_then(|v| v.to_str().ok())
                .is_some_and(|v| v.starts_with("Bearer")),
            "{method} {path}"
        );
        // A token that is not one: 401 too.
        let req = if method == "GET" {
            bare.get(&url)
        } else {
            bare.post(&url)
        };
        let (st, _, _) = answer(build(req.bearer_auth("epec_0000"))).await;
        assert_eq!(st, 401, "{method} {path} with a made-up token");
        for role in ["viewer", "planner", "reviewer", "operator", "admin"] {
            let req = if method == "GET" {
                api.get_as(role, &url)
            } else {
                api.post_as(role, &url)
            };
            let (st, _, p) = answer(build(req)).await;
            let allowed = needed.is_none_or(|n| n == role);
            if allowed {
                assert!(
                    st != 401 && st != 403,
                    "{role} may {method} {path}, got {st}: {p}"
                );
            } else {
                assert_eq!(st, 403, "{role} may not {method} {path}: {p}");
                assert_eq!(p["type"], "urn:epec:problem:forbidden");
                assert_eq!(p["needed_role"], json!(needed));
            }
        }
    }
    // The public pages need nothing.
    for path in ["/healthz", "/readyz", "/openapi.yaml", "/docs/"] {
        let r = bare.get(server.url(path)).send().await.expect("get");
        assert_eq!(r.status(), 200, "{path}");
    }
    // An unknown path says nothing without a token.
    let r = bare
        .get(server.url("/v1/secret"))
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 401);
    // A malformed header is a 401 as well.
    let r = bare
        .get(server.url("/v1/rovers"))
        .header("authorization", "Basic dXNlcjpwdw==")
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 401);
    // Nothing was stored by any of it.
    let (_, _, page) = answer(api.get(server.url("/v1/rovers/mer-b/corrections"))).await;
    assert_eq!(page["items"], json!([]));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_two_person_rule_binds_everyone_including_an_admin() {
    let server = Serve::start();
    let api = server.api();
    // Chief holds every role.
    let chief = make_token(
        &server.db,
        "chief",
        &["planner", "reviewer", "operator", "admin"],
    );
    let as_chief = |url: &str| api.client.post(url).bearer_auth(&chief);
    let step = |id: i64, verb: &str| server.url(&format!("/v1/placements/{id}/{verb}"));
    let review = json!({"sol": 699, "comment": "reviewed"});
    let (st, _, own) =
        answer(as_chief(&server.url("/v1/rovers/mer-b/placements")).json(&plan("chief's"))).await;
    assert_eq!(st, 201, "{own}");
    let id = own["id"].as_i64().expect("id");
    assert_eq!(own["history"][0]["actor"], "chief");
    let (st, _, p) = answer(as_chief(&step(id, "approve")).json(&review)).await;
    assert_eq!(
        (st, p["type"].as_str()),
        (403, Some("urn:epec:problem:two-person-rule")),
        "{p}"
    );
    assert_eq!(p["created_by"], "chief");
    // Another reviewer may approve it; chief still may not uplink it.
    let (st, _, p) = answer(api.post(step(id, "approve")).json(&review)).await;
    assert_eq!(st, 200, "{p}");
    let (st, _, p) = answer(as_chief(&step(id, "uplink")).json(&review)).await;
    assert_eq!(
        (st, p["type"].as_str()),
        (403, Some("urn:epec:problem:two-person-rule")),
        "{p}"
    );
    let (st, _, p) = answer(api.post(step(id, "uplink")).json(&review)).await;
    assert_eq!((st, p["status"].as_str()), (200, Some("uplinked")), "{p}");
    let actors: Vec<&str> = p["history"]
        .as_array()
        .expect("history")
        .iter()
        .map(|e| e["actor"].as_str().expect("actor"))
        .collect();
    assert_eq!(actors, ["chief", "reviewer", "operator"]);
    // A superseding plan is a new plan with a new proposer: the planner's plan, replaced
    // by chief, cannot be approved by chief.
    let (st, _, first) = answer(
        api.post(server.url("/v1/rovers/mer-b/placements"))
            .json(&plan("first")),
    )
    .await;
    assert_eq!(st, 201);
    let mut replacement = plan("replacement");
    replacement["supersedes"] = first["id"].clone();
    let (st, _, second) =
        answer(as_chief(&server.url("/v1/rovers/mer-b/placements")).json(&replacement)).await;
    assert_eq!(st, 201, "{second}");
    let id2 = second["id"].as_i64().expect("id");
    let (st, _, _) = answer(as_chief(&step(id2, "approve")).json(&review)).await;
    assert_eq!(st, 403);
    // Rejecting one's own plan is allowed: it only withdraws it.
    let (st, _, p) = answer(as_chief(&step(id2, "reject")).json(&review)).await;
    assert_eq!((st, p["status"].as_str()), (200, Some("rejected")), "{p}");
    // The actor is the token: naming another is refused, naming oneself is fine.
    let (st, _, p) = answer(
        api.post(server.url("/v1/rovers/mer-b/placements"))
            .header("x-epec-actor", "someone-else")
            .json(&plan("x")),
    )
    .await;
    assert_eq!(
        (st, p["type"].as_str()),
        (403, Some("urn:epec:problem:actor-mismatch"))
    );
    let mut named = plan("named");
    named["actor"] = json!("planner");
    let (st, _, p) = answer(
        api.post(server.url("/v1/rovers/mer-b/placements"))
            .header("x-epec-actor", "planner")
            .json(&named),
    )
    .await;
    assert_eq!(
        (st, p["history"][0]["actor"].as_str()),
        (201, Some("planner"))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_audit_trail_records_changes_and_refusals_and_cannot_be_altered() {
    // Refusals without a token are written per 1 s window here (60 s by default).
    let server = Serve::start_args(&["--audit-coalesce-s", "1"]);
    let api = server.api();
    let r = api
        .post(server.url("/v1/rovers/mer-b/observations"))
        .json(&observation(698))
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let request_id = r.headers()["x-request-id"]
        .to_str()
        .expect("id")
        .to_string();
    assert_eq!(r.headers()["location"], "/v1/observations/1");
    // A refused attempt by a viewer, and one without a token.
    let (st, _, _) = answer(
        api.post_as("viewer", server.url("/v1/placements/1/approve"))
            .json(&json!({})),
    )
    .await;
    assert_eq!(st, 403);
    let (st, _, _) = answer(
        reqwest::Client::new()
            .post(server.url("/v1/rovers"))
            .json(&json!({})),
    )
    .await;
    assert_eq!(st, 401);
    // A refused change by the right role (a bad body) is a mutation attempt: audited.
    let (st, _, _) = answer(
        api.post(server.url("/v1/rovers/mer-b/placements"))
            .json(&json!({"sol": -1})),
    )
    .await;
    assert_eq!(st, 422);
    let audit = |query: &str| api.get_as("admin", server.url(&format!("/v1/audit{query}")));
    let (st, _, page) = answer(audit("?principal=planner")).await;
    assert_eq!(st, 200, "{page}");
    let items = page["items"].as_array().expect("items");
    assert_eq!(items.len(), 2, "{page}");
    let created = &items[0];
    assert_eq!(created["action"], "observation.create");
    assert_eq!(created["resource"], "/v1/observations/1");
    assert_eq!(created["outcome"], "ok");
    assert_eq!(created["status"], 201);
    assert_eq!(created["roles"], json!(["planner"]));
    assert_eq!(created["request_id"], request_id);
    assert_eq!(items[1]["outcome"], "refused");
    assert_eq!(items[1]["status"], 422);
    let (_, _, page) = answer(audit("?action=placement.approve")).await;
    let refused = &page["items"][0];
    assert_eq!(
        (
            refused["principal"].as_str(),
            refused["status"].as_u64(),
            refused["detail"].as_str()
        ),
        (Some("viewer"), Some(403), Some("forbidden"))
    );
    assert_eq!(refused["resource"], "/v1/placements/1");
    // Written once its window has closed: within 1 s, plus the flush tick of 1 s.
    tokio::time::sleep(std::time::Duration::from_millis(2500)).await;
    let (_, _, page) = answer(audit("?action=rover.create")).await;
    assert_eq!(page["items"][0]["principal"], Value::Null);
    assert_eq!(page["items"][0]["status"], 401);
    assert_eq!(page["items"][0]["count"], 1);
    assert_eq!(page["items"][0]["resource"], "peer:127.0.0.1");
    let (_, _, page) = answer(audit("?resource=/v1/observations/1")).await;
    assert_eq!(page["items"].as_array().map(Vec::len), Some(1));
    // Paging: one row at a time walks every row once, in order.
    let (_, _, all) = answer(audit("?limit=1000")).await;
    let total = all["items"].as_array().expect("items").len();
    assert!(total >= 4, "{all}");
    let mut cursor: Option<String> = None;
    let mut seen = Vec::new();
    loop {
        let q = match &cursor {
            None => "?limit=1".to_string(),
            Some(c) => format!("?limit=1&cursor={c}"),
        };
        let (_, _, page) = answer(audit(&q)).await;
        seen.extend(
            page["items"]
                .as_array()
                .expect("items")
                .iter()
                .map(|i| i["id"].clone()),
        );
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    // Reads are not audited, so the walk sees exactly the rows of the full page.
    let ids: Vec<Value> = all["items"]
        .as_array()
        .expect("items")
        .iter()
        .map(|i| i["id"].clone())
        .collect();
    assert_eq!(seen, ids);
    // Time filters: nothing before 2000, everything before 2100.
    let (_, _, page) = answer(audit("?until=2000-01-01T00:00:00Z")).await;
    assert_eq!(page["items"], json!([]));
    let (_, _, page) = answer(audit(
        "?since=2000-01-01T00:00:00Z&until=2100-01-01T00:00:00Z&limit=1000",
    ))
    .await;
    assert_eq!(page["items"].as_array().map(Vec::len), Some(total));
    let (st, _, _) = answer(audit("?since=yesterday")).await;
    assert_eq!(st, 422);
    // Only an admin reads it.
    let (st, _, _) = answer(api.get_as("operator", server.url("/v1/audit"))).await;
    assert_eq!(st, 403);
    // The table refuses change, from any connection.
    let mut conn = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(&server.db)
        .connect()
        .await
        .expect("open");
    for sql in [
        "UPDATE audit_log SET outcome = 'ok' WHERE status = 403",
        "DELETE FROM audit_log",
    ] {
        let e = sqlx::query(sql)
            .execute(&mut conn)
            .await
            .expect_err("the audit log refuses it");
        assert!(e.to_string().contains("append-only"), "{e}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_rate_limit_refuses_one_token_with_retry_after_and_spares_the_others() {
    let (_dir, db) = fresh_db();
    let server = Serve::start_on(
        &db,
        &["--rate-limit-per-s", "0.5", "--rate-limit-burst", "5"],
    )
    .expect("serve");
    let api = server.api();
    let url = server.url("/v1/rovers");
    // The burst goes through; the next one does not, unless the six loopback reads
    // (milliseconds each) took longer than the 2 s one request takes to refill.
    let started = std::time::Instant::now();
    for i in 0..5 {
        let (st, _, _) = answer(api.get_as("viewer", &url)).await;
        assert_eq!(st, 200, "request {i}");
    }
    let (st, h, p) = answer(api.get_as("viewer", &url)).await;
    assert!(
        started.elapsed() < Duration::from_secs(2),
        "six requests took {:?}: the test cannot tell a refill from a leak",
        started.elapsed()
    );
    assert_eq!(
        (st, p["type"].as_str()),
        (429, Some("urn:epec:problem:rate-limited")),
        "{p}"
    );
    let retry: u64 = h["retry-after"]
        .to_str()
        .expect("text")
        .parse()
        .expect("seconds");
    assert!(retry >= 1, "{retry}");
    // Another token has its own bucket.
    let (st, _, _) = answer(api.get_as("planner", &url)).await;
    assert_eq!(st, 200);
    // After Retry-After the token works again.
    tokio::time::sleep(Duration::from_secs(retry)).await;
    let (st, _, _) = answer(api.get_as("viewer", &url)).await;
    assert_eq!(st, 200);
    // The refusal is audited.
    let (_, _, page) = answer(api.get_as("admin", server.url("/v1/audit?principal=viewer"))).await;
    assert_eq!(page["items"][0]["status"], 429, "{page}");
    drop(server);
    // The default limit does not throttle an ops script: 400 requests as fast as one
    // client sends them (on this machine, hundreds a second) all succeed.
    let server = Serve::start();
    let api = server.api();
    let url = server.url("/v1/rovers/mer-b");
    let started = std::time::Instant::now();
    for i in 0..400 {
        let r = api.get(&url).send().await.expect("get");
        assert_eq!(r.status(), 200, "request {i}");
    }
    eprintln!("400 sequential reads in {:?}", started.elapsed());
}

#[test]
fn the_first_start_prints_one_bootstrap_admin_token() {
    let (_dir, db) = fresh_db();
    let server = Serve::start_bare(&db, &[], "warn").expect("serve");
    let lines = server.stderr.lock().expect("lock").clone();
    let said = lines
        .iter()
        .any(|l| l.contains("no tokens") && l.contains("bootstrap-admin"));
    assert!(said, "{lines:?}");
    let token = lines
        .iter()
        .find_map(|l| l.trim().strip_prefix("epec_").map(|_| l.trim().to_string()))
        .expect("the token on a line of its own");
    assert_eq!(token.len(), 5 + 64);
    let rt = tokio::runtime::Runtime::new().expect("runtime");
    rt.block_on(async {
        let c = reqwest::Client::new();
        let r = c
            .get(server.url("/v1/tokens"))
            .bearer_auth(&token)
            .send()
            .await
            .expect("get");
        assert_eq!(r.status(), 200);
        let v: Value = r.json().await.expect("json");
        assert_eq!(v["items"][0]["name"], "bootstrap-admin");
        assert_eq!(v["items"][0]["roles"], json!(["admin"]));
        // The admin makes a named token over HTTP, then revokes the bootstrap one.
        let r = c
            .post(server.url("/v1/tokens"))
            .bearer_auth(&token)
            .json(&json!({"name": "lead", "roles": ["admin", "reviewer"]}))
            .send()
            .await
            .expect("post");
        assert_eq!(r.status(), 201);
        let lead: Value = r.json().await.expect("json");
        let lead_token = lead["token"].as_str().expect("token").to_string();
        let r = c
            .post(server.url("/v1/tokens/bootstrap-admin/revoke"))
            .bearer_auth(&lead_token)
            .send()
            .await
            .expect("post");
        assert_eq!(r.status(), 200);
        let r = c
            .get(server.url("/v1/tokens"))
            .bearer_auth(&token)
            .send()
            .await
            .expect("get");
        assert_eq!(r.status(), 401, "revoked at once by this server");
    });
    drop(server);
    // The next start finds tokens and makes none.
    let again = Serve::start_bare(&db, &[], "warn").expect("serve again");
    let lines = again.stderr.lock().expect("lock").clone();
    assert!(!lines.iter().any(|l| l.contains("bootstrap")), "{lines:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn epec_token_works_beside_a_running_server_and_keeps_only_hashes() {
    let server = Serve::start();
    let db = server.db.to_str().expect("utf-8").to_string();
    let token = make_token(&server.db, "night-shift", &["viewer"]);
    // Works at once against the running server.
    let c = reqwest::Client::new();
    let r = c
        .get(server.url("/v1/rovers"))
        .bearer_auth(&token)
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 200);
    // The list shows names and roles, never a secret.
    let out = epec(&["token", "list", "--db", &db]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(!text.contains("epec_"), "{text}");
    let list: Value = serde_json::from_str(&text).expect("JSON");
    let entry = list["items"]
        .as_array()
        .expect("items")
        .iter()
        .find(|t| t["name"] == "night-shift")
        .expect("listed")
        .clone();
    assert_eq!(entry["roles"], json!(["viewer"]));
    assert_eq!(entry["revoked_at"], Value::Null);
    // Only the SHA-256 is stored.
    let mut conn = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(&server.db)
        .read_only(true)
        .connect()
        .await
        .expect("open");
    let (hash, dump): (Vec<u8>, String) = sqlx::query_as(
        "SELECT sha256, name || roles || created_at || coalesce(revoked_at, '') FROM tokens WHERE name = 'night-shift'",
    )
    .fetch_one(&mut conn)
    .await
    .expect("row");
    use sha2::Digest;
    assert_eq!(hash, sha2::Sha256::digest(token.as_bytes()).to_vec());
    assert!(!dump.contains(&token));
    drop(conn);
    // Revoked beside the server: refused within the service's refresh time (1 s).
    let out = epec(&["token", "revoke", "--db", &db, "--name", "night-shift"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut refused = false;
    for _ in 0..30 {
        let r = c
            .get(server.url("/v1/rovers"))
            .bearer_auth(&token)
            .send()
            .await
            .expect("get");
        if r.status() == 401 {
            refused = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(refused, "a revoked token still works after 3 s");
    // Refusals of the CLI: twice revoked, an unknown name, a taken name, a bad role.
    for args in [
        vec!["token", "revoke", "--db", &db, "--name", "night-shift"],
        vec!["token", "revoke", "--db", &db, "--name", "nobody"],
        vec![
            "token",
            "create",
            "--db",
            &db,
            "--name",
            "night-shift",
            "--role",
            "viewer",
        ],
        vec![
            "token", "create", "--db", &db, "--name", "x", "--role", "root",
        ],
        vec![
            "token",
            "create",
            "--db",
            &db,
            "--name",
            "has space",
            "--role",
            "viewer",
        ],
    ] {
        let out = epec(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let p: Value = serde_json::from_slice(&out.stderr).expect("a JSON problem");
        assert!(
            p["type"]
                .as_str()
                .is_some_and(|t| t.starts_with("urn:epec:problem:"))
        );
    }
    // The server went on serving throughout.
    let api: Api = server.api();
    let (st, _, _) = answer(api.get(server.url("/readyz"))).await;
    assert_eq!(st, 200);
    // --raw prints the token alone.
    let out = epec(&[
        "token", "create", "--db", &db, "--name", "raw", "--role", "viewer", "--raw",
    ]);
    let raw = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        raw.trim().starts_with("epec_") && raw.trim().len() == 69,
        "{raw}"
    );
}
