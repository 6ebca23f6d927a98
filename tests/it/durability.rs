//! Ownership and durability of the database file, against real `epec serve` processes:
//! one server per file, writes that survive SIGKILL exactly once, online backups, and
//! readiness.

use crate::common;

use std::collections::HashMap;
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::{Api, BIN, Serve, ensure_tokens, observation, plan};
use serde_json::{Value, json};
use sqlx::ConnectOptions;

async fn post(client: &Api, url: &str, body: &Value) -> Result<(u16, Value), String> {
    let r = client
        .post(url)
        .json(body)
        .send()
        .await
        .map_err(|e| e.to_string())?;
    let status = r.status().as_u16();
    let v = r.json().await.map_err(|e| e.to_string())?;
    Ok((status, v))
}

async fn get(client: &Api, url: &str) -> (u16, Value) {
    let r = client.get(url).send().await.expect("request");
    let status = r.status().as_u16();
    (status, r.json().await.unwrap_or(Value::Null))
}

const UNLIMITED: &[&str] = &["--rate-limit-per-s", "0"];

async fn integrity(db: &std::path::Path) -> String {
    let mut conn = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(db)
        .read_only(true)
        .connect()
        .await
        .expect("open");
    sqlx::query_scalar("PRAGMA integrity_check")
        .fetch_one(&mut conn)
        .await
        .expect("integrity_check")
}

#[test]
fn a_second_server_on_one_file_exits_at_once_naming_the_holder() {
    let first = Serve::start();
    let pid = first.child.id();
    let started = std::time::Instant::now();
    let err = match Serve::start_on(&first.db, &[]) {
        Ok(_) => panic!("a second server started on the same file"),
        Err(stderr) => stderr,
    };
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "it must not wait"
    );
    let problem: Value = serde_json::from_str(err.trim().lines().last().expect("a line"))
        .unwrap_or_else(|e| panic!("not a JSON problem ({e}): {err}"));
    assert_eq!(problem["type"], "urn:epec:problem:database-in-use");
    assert_eq!(problem["holder_pid"], json!(pid));
    assert!(
        problem["detail"]
            .as_str()
            .expect("detail")
            .contains(&pid.to_string())
    );
    // The operating system frees the lock with the process, however it ends.
    let db = first.db.clone();
    let dir = db.parent().expect("dir").to_path_buf();
    let keep = tempfile::tempdir_in(dir).expect("keep the folder");
    let db_copy = keep.path().join("same.db");
    std::fs::copy(&db, &db_copy).expect("copy");
    let a = Serve::start_bare(&db_copy, &[], "warn").expect("first on the copy");
    a.kill();
    let b = Serve::start_bare(&db_copy, &[], "warn").expect("after SIGKILL the file is free again");
    drop(b);
    drop(first);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_acknowledged_write_survives_sigkill_exactly_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let client = Api::new(ensure_tokens(&db));
    // What the server acknowledged: observations by id (with their sol), plans by id (with
    // their unique comment), approvals by plan id.
    let observations: Arc<Mutex<HashMap<i64, i64>>> = Arc::default();
    let plans: Arc<Mutex<HashMap<i64, String>>> = Arc::default();
    let approved: Arc<Mutex<Vec<i64>>> = Arc::default();
    const ROUNDS: u64 = 20;
    const WRITERS: usize = 6;
    for round in 0..ROUNDS {
        // Six writers and then a read of every acknowledged write go far beyond an ops
        // script's rate; the per-token limit (tests/it/auth.rs) is off for this test.
        let server = Serve::start_on(&db, UNLIMITED).expect("serve");
        let base = server.url("");
        let mut tasks = Vec::new();
        for w in 0..WRITERS {
            let (client, base) = (client.clone(), base.clone());
            let (observations, plans, approved) =
                (observations.clone(), plans.clone(), approved.clone());
            tasks.push(tokio::spawn(async move {
                for i in 0.. {
                    let sol = 700 + round as i64;
                    let url = format!("{base}/v1/rovers/mer-b/observations");
                    match post(&client, &url, &observation(sol)).await {
                        Ok((201, v)) => {
                            let id = v["id"].as_i64().expect("id");
                            observations.lock().expect("lock").insert(id, sol);
                        }
                        Ok((st, v)) => panic!("observation answered {st}: {v}"),
                        Err(_) => return,
                    }
                    let comment = format!("round {round} writer {w} plan {i}");
                    let url = format!("{base}/v1/rovers/mer-b/placements");
                    let id = match post(&client, &url, &plan(&comment)).await {
                        Ok((201, v)) => {
                            let id = v["id"].as_i64().expect("id");
                            plans.lock().expect("lock").insert(id, comment);
                            id
                        }
                        Ok((st, v)) => panic!("plan answered {st}: {v}"),
                        Err(_) => return,
                    };
                    let url = format!("{base}/v1/placements/{id}/approve");
                    match post(&client, &url, &json!({"sol": 699, "comment": "ok"})).await {
                        Ok((200, _)) => approved.lock().expect("lock").push(id),
                        Ok((st, v)) => panic!("approve answered {st}: {v}"),
                        Err(_) => return,
                    }
                }
            }));
        }
        // Kill at a different point of the write stream each round.
        tokio::time::sleep(Duration::from_millis(120 + 37 * (round % 7))).await;
        server.kill();
        for t in tasks {
            t.await.expect("writer");
        }
    }
    let server = Serve::start_on(&db, UNLIMITED).expect("serve after the last kill");
    let (observations, plans, approved) = (
        observations.lock().expect("lock").clone(),
        plans.lock().expect("lock").clone(),
        approved.lock().expect("lock").clone(),
    );
    assert!(
        observations.len() >= 20 && plans.len() >= 20,
        "too few writes got through to test anything: {} observations, {} plans",
        observations.len(),
        plans.len()
    );
    for (id, sol) in &observations {
        let (st, v) = get(&client, &server.url(&format!("/v1/observations/{id}"))).await;
        assert_eq!(st, 200, "acknowledged observation {id} is lost");
        assert_eq!(v["sol"], json!(sol));
    }
    for (id, comment) in &plans {
        let (st, v) = get(&client, &server.url(&format!("/v1/placements/{id}"))).await;
        assert_eq!(st, 200, "acknowledged plan {id} is lost");
        assert_eq!(v["history"][0]["comment"], json!(comment));
    }
    for id in &approved {
        let (_, v) = get(&client, &server.url(&format!("/v1/placements/{id}"))).await;
        assert_eq!(
            v["status"], "approved",
            "acknowledged approval of {id} is lost"
        );
    }
    drop(server);
    // Nothing twice: every plan's comment is unique, so a plan stored twice shows here.
    let mut conn = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(&db)
        .read_only(true)
        .connect()
        .await
        .expect("open");
    let doubled: Vec<(String, i64)> = sqlx::query_as(
        "SELECT created_comment, count(*) FROM placements GROUP BY created_comment HAVING count(*) > 1",
    )
    .fetch_all(&mut conn)
    .await
    .expect("query");
    assert!(doubled.is_empty(), "plans stored twice: {doubled:?}");
    drop(conn);
    assert_eq!(integrity(&db).await, "ok");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_backup_taken_while_serving_restores_and_serves() {
    let server = Serve::start();
    let client = server.api();
    let (st, ready) = get(&client, &server.url("/readyz")).await;
    assert_eq!((st, ready["status"].as_str()), (200, Some("ready")));
    assert_eq!(ready["rovers"], 2, "the two built-in rovers");
    let url = server.url("/v1/rovers/mer-b/observations");
    let (st, obs) = post(&client, &url, &observation(698)).await.expect("post");
    assert_eq!(st, 201);
    let out = server.db.with_file_name("copy.db");
    let run = |out: &std::path::Path| {
        Command::new(BIN)
            .args(["backup", "--db"])
            .arg(&server.db)
            .arg("--out")
            .arg(out)
            .output()
            .expect("run backup")
    };
    let done = run(&out);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let report: Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert_eq!(report["integrity_check"], "ok");
    assert_eq!(report["observations"], 1);
    // The server went on working, and a second backup to the same file is refused.
    let (st, _) = post(&client, &url, &observation(699)).await.expect("post");
    assert_eq!(st, 201);
    assert_eq!(run(&out).status.code(), Some(2));
    // Restore: serve the copy; it holds what was there when it was taken (its tokens
    // too, so the test's tokens work on it).
    std::fs::copy(common::tokens_file(&server.db), common::tokens_file(&out)).expect("copy");
    let restored = Serve::start_on(&out, &[]).expect("serve the copy");
    let (st, back) = get(&client, &restored.url("/v1/observations/1")).await;
    assert_eq!(st, 200);
    assert_eq!(back, obs);
    let (st, _) = get(&client, &restored.url("/v1/observations/2")).await;
    assert_eq!(st, 404, "the copy is a snapshot");
    assert_eq!(integrity(&out).await, "ok");
}
