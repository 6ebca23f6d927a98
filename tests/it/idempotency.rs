//! `Idempotency-Key`: a retried POST is answered once, against a real `epec serve`.

use crate::common;

use common::{Api, Serve, observation, plan};
use serde_json::{Value, json};

async fn post(
    client: &Api,
    url: &str,
    key: Option<&str>,
    body: &Value,
) -> (u16, Option<String>, Value) {
    post_as(client, common::who("POST", url), url, key, body).await
}

async fn post_as(
    client: &Api,
    name: &str,
    url: &str,
    key: Option<&str>,
    body: &Value,
) -> (u16, Option<String>, Value) {
    let mut r = client.post_as(name, url);
    if let Some(k) = key {
        r = r.header("idempotency-key", k);
    }
    let r = r.json(body).send().await.expect("request");
    let status = r.status().as_u16();
    let replayed = r
        .headers()
        .get("idempotent-replayed")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    (status, replayed, r.json().await.unwrap_or(Value::Null))
}

async fn plan_count(client: &Api, server: &Serve) -> usize {
    // Plans are numbered from 1; count the ones that exist.
    let mut n = 0;
    while client
        .get(server.url(&format!("/v1/placements/{}", n + 1)))
        .send()
        .await
        .expect("get")
        .status()
        == 200
    {
        n += 1;
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_retried_plan_is_one_plan_and_a_reused_key_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    let client = server.api();
    let url = server.url("/v1/rovers/mer-b/placements");
    let (st, replayed, first) = post(&client, &url, Some("plan-sol699-a"), &plan("a")).await;
    assert_eq!((st, replayed), (201, None), "{first}");
    let (st, replayed, again) = post(&client, &url, Some("plan-sol699-a"), &plan("a")).await;
    assert_eq!((st, replayed.as_deref()), (201, Some("true")));
    assert_eq!(again, first, "the same answer, byte for byte");
    assert_eq!(plan_count(&client, &server).await, 1);
    // The same key with another body is another request: refused, nothing stored.
    let (st, _, p) = post(&client, &url, Some("plan-sol699-a"), &plan("b")).await;
    assert_eq!(st, 409);
    assert_eq!(p["type"], "urn:epec:problem:idempotency-key-reused");
    // The same key on another resource is refused too.
    let observations = server.url("/v1/rovers/mer-b/observations");
    let (st, _, _) = post(
        &client,
        &observations,
        Some("plan-sol699-a"),
        &observation(699),
    )
    .await;
    assert_eq!(st, 409);
    // Keys are each token's own: another planner's "plan-sol699-a" is a new request.
    let (st, replayed, other) =
        post_as(&client, "planner2", &url, Some("plan-sol699-a"), &plan("a")).await;
    assert_eq!((st, replayed), (201, None), "{other}");
    assert_ne!(other["id"], first["id"]);
    assert_eq!(plan_count(&client, &server).await, 2);
    // A refused request is answered the same way again (its 422 is the record).
    let mut bad = plan("c");
    bad["tolerance_m"] = json!(0.0);
    let (st, _, p1) = post(&client, &url, Some("bad-one"), &bad).await;
    let (st2, replayed, p2) = post(&client, &url, Some("bad-one"), &bad).await;
    assert_eq!((st, st2, replayed.as_deref()), (422, 422, Some("true")));
    assert_eq!(p1, p2);
    // Without a key, a repeat is a new plan, as before.
    post(&client, &url, None, &plan("d")).await;
    post(&client, &url, None, &plan("d")).await;
    assert_eq!(plan_count(&client, &server).await, 4);
    // The record survives a restart.
    server.kill();
    let server = Serve::start_on(&db, &[]).expect("serve again");
    let url = server.url("/v1/rovers/mer-b/placements");
    let (st, replayed, after) = post(&client, &url, Some("plan-sol699-a"), &plan("a")).await;
    assert_eq!((st, replayed.as_deref()), (201, Some("true")));
    assert_eq!(after, first);
    assert_eq!(plan_count(&client, &server).await, 4);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_retries_of_one_key_store_one_plan() {
    let server = Serve::start();
    let client = server.api();
    let url = server.url("/v1/rovers/mer-b/placements");
    let tasks: Vec<_> = (0..12)
        .map(|_| {
            let (client, url) = (client.clone(), url.clone());
            tokio::spawn(async move { post(&client, &url, Some("burst"), &plan("burst")).await })
        })
        .collect();
    let mut ids = Vec::new();
    for t in tasks {
        let (st, _, v) = t.await.expect("task");
        match st {
            201 => ids.push(v["id"].as_i64().expect("id")),
            409 => assert_eq!(v["type"], "urn:epec:problem:idempotency-key-in-progress"),
            other => panic!("unexpected {other}: {v}"),
        }
    }
    assert!(!ids.is_empty());
    assert!(
        ids.iter().all(|i| *i == ids[0]),
        "one plan for every 201: {ids:?}"
    );
    assert_eq!(plan_count(&client, &server).await, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_malformed_key_is_refused_before_anything_is_done() {
    let server = Serve::start();
    let client = server.api();
    let url = server.url("/v1/rovers/mer-b/placements");
    let (st, _, _) = post(&client, &url, Some("has space"), &plan("x")).await;
    assert_eq!(st, 422);
    assert_eq!(plan_count(&client, &server).await, 0);
}
