//! What an operations team watches and tunes, against real `epec serve` processes:
//! request ids, the Prometheus metrics, JSON logs, and the request limits.

use crate::common;

use std::time::Duration;

use common::{Serve, observation};
use serde_json::{Value, json};

fn fresh_db() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    (dir, db)
}

fn request_id(r: &reqwest::Response) -> String {
    r.headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .expect("x-request-id on every answer")
        .to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_answer_carries_a_request_id_and_a_usable_caller_id_is_kept() {
    let server = Serve::start();
    let client = server.api();
    let a = client.get(server.url("/healthz")).send().await.expect("a");
    let b = client
        .get(server.url("/v1/nothing"))
        .send()
        .await
        .expect("b");
    assert_eq!(b.status(), 404);
    let (ia, ib) = (request_id(&a), request_id(&b));
    assert_ne!(ia, ib, "ids are unique");
    let kept = client
        .get(server.url("/healthz"))
        .header("x-request-id", "ops-script-42")
        .send()
        .await
        .expect("kept");
    assert_eq!(request_id(&kept), "ops-script-42");
    let replaced = client
        .get(server.url("/healthz"))
        .header("x-request-id", "has space")
        .send()
        .await
        .expect("replaced");
    assert_ne!(request_id(&replaced), "has space");
}

/// The value of one metric line with exactly these labels.
fn metric(text: &str, name_and_labels: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(name_and_labels)?.strip_prefix(' '))
        .and_then(|v| v.trim().parse().ok())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_requests_by_route_and_status_and_show_the_stored_vectors() {
    let server = Serve::start();
    let client = server.api();
    for _ in 0..3 {
        client
            .get(server.url("/healthz"))
            .send()
            .await
            .expect("healthz");
    }
    let r = client
        .post(server.url("/v1/rovers/mer-b/observations"))
        .json(&observation(698))
        .send()
        .await
        .expect("observation");
    assert_eq!(r.status(), 201);
    let r = client
        .get(server.url("/v1/rovers/nope"))
        .send()
        .await
        .expect("404");
    assert_eq!(r.status(), 404);
    let r = client
        .get(server.url("/metrics"))
        .send()
        .await
        .expect("metrics");
    assert_eq!(r.status(), 200);
    assert!(
        r.headers()["content-type"]
            .to_str()
            .expect("type")
            .starts_with("text/plain")
    );
    let text = r.text().await.expect("text");
    let healthz = r#"epec_http_requests_total{route="/healthz",method="GET",status="200"}"#;
    assert_eq!(metric(&text, healthz), Some(3.0), "{text}");
    let posted = r#"epec_http_requests_total{route="/v1/rovers/{rover}/observations",method="POST",status="201"}"#;
    assert_eq!(metric(&text, posted), Some(1.0), "{text}");
    let missing =
        r#"epec_http_requests_total{route="/v1/rovers/{rover}",method="GET",status="404"}"#;
    assert_eq!(metric(&text, missing), Some(1.0), "{text}");
    assert_eq!(metric(&text, "epec_stored_vectors"), Some(1.0));
    assert!(metric(&text, "epec_db_write_duration_seconds_count").expect("db writes") >= 1.0);
    // Histogram buckets are cumulative and end at the count.
    let prefix = r#"epec_http_request_duration_seconds_bucket{route="/healthz",method="GET",status="200",le="#;
    let buckets: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with(prefix))
        .map(|l| {
            l.rsplit(' ')
                .next()
                .expect("value")
                .parse()
                .expect("number")
        })
        .collect();
    assert!(buckets.len() >= 10, "{text}");
    assert!(buckets.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(buckets.last().copied(), Some(3.0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn json_logs_carry_the_request_id() {
    let (_dir, db) = fresh_db();
    let server = Serve::start_with(&db, &["--log-format", "json"], "info").expect("serve");
    let client = server.api();
    let r = client
        .get(server.url("/healthz"))
        .header("x-request-id", "trace-me-1")
        .send()
        .await
        .expect("healthz");
    assert_eq!(r.status(), 200);
    let mut found = None;
    for _ in 0..50 {
        found = server
            .stderr
            .lock()
            .expect("lock")
            .iter()
            .filter_map(|l| serde_json::from_str::<Value>(l).ok())
            .find(|v| v.to_string().contains("\"request_id\":\"trace-me-1\""));
        if found.is_some() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let line = found.expect("a JSON log line with the request id");
    assert_eq!(line["status"], 200, "{line}");
    assert_eq!(line["path"], "/healthz", "{line}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn body_size_timeout_and_concurrency_are_configurable() {
    let client = reqwest::Client::new();
    let (_d1, db1) = fresh_db();
    let small = Serve::start_on(&db1, &["--body-limit-bytes", "2048"]).expect("serve");
    let mut big = observation(698);
    big["fiducial"] = json!("x".repeat(4096));
    let r = small
        .api()
        .post(small.url("/v1/rovers/mer-b/observations"))
        .json(&big)
        .send()
        .await
        .expect("413");
    assert_eq!(r.status(), 413);
    drop(small);
    // The timeout covers reading the body: a request whose body is held back 1 s, twenty
    // times the 50 ms limit, is answered 503 before the body is sent.
    let (_d2, db2) = fresh_db();
    let hasty = Serve::start_on(&db2, &["--request-timeout-s", "0.05"]).expect("serve");
    let token = hasty.api().token("planner").to_string();
    let body = observation(698).to_string();
    let addr = hasty.url("").trim_start_matches("http://").to_string();
    let answer = tokio::task::spawn_blocking(move || {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(&addr).expect("connect");
        write!(
            s,
            "POST /v1/rovers/mer-b/observations HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            body.len()
        )
        .expect("send the head");
        std::thread::sleep(Duration::from_secs(1));
        // The server may already have closed its side; the body is then refused.
        let _ = s.write_all(body.as_bytes());
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        out
    })
    .await
    .expect("client");
    let text = answer;
    assert!(text.starts_with("HTTP/1.1 503"), "{text}");
    assert!(text.contains("urn:epec:problem:request-timeout"), "{text}");
    // Nothing was stored.
    let (st, page) = {
        let r = hasty
            .api()
            .get(hasty.url("/v1/rovers/mer-b/corrections"))
            .send()
            .await
            .expect("get");
        (r.status(), r.json::<Value>().await.expect("json"))
    };
    assert_eq!(st, 200);
    assert_eq!(page["items"], json!([]));
    drop(hasty);
    // One slot: concurrent requests wait for it and all succeed.
    let (_d3, db3) = fresh_db();
    let single = Serve::start_on(&db3, &["--concurrency", "1"]).expect("serve");
    let url = single.url("/healthz");
    let calls: Vec<_> = (0..20)
        .map(|_| {
            let (client, url) = (client.clone(), url.clone());
            tokio::spawn(async move { client.get(url).send().await.expect("get").status() })
        })
        .collect();
    for c in calls {
        assert_eq!(c.await.expect("task"), 200);
    }
    // Bad settings are refused at start.
    let (_d4, db4) = fresh_db();
    assert!(Serve::start_on(&db4, &["--concurrency", "0"]).is_err());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_log_is_written_behind_the_requests_whole_and_flushed_at_shutdown() {
    // The log goes through a background writer (no request waits on stderr). Every
    // request's line still arrives without further traffic, none is dropped, and the last
    // lines are written when the service stops on SIGTERM.
    let (_dir, db) = fresh_db();
    let mut server = Serve::start_with(&db, &[], "info").expect("serve");
    let client = server.api();
    const N: usize = 200;
    for i in 0..N {
        let r = client
            .get(server.url("/healthz"))
            .header("x-request-id", format!("log-order-{i}"))
            .send()
            .await
            .expect("healthz");
        assert_eq!(r.status(), 200);
    }
    let logged = |lines: &[String]| {
        (0..N)
            .filter(|i| {
                let id = format!("request_id=log-order-{i} ");
                lines.iter().any(|l| l.contains(&id))
            })
            .count()
    };
    // The writer runs as soon as a line is queued; 10 s is hundreds of times what 200
    // lines take even on a loaded 2-core machine, and only a line that never comes waits
    // that long.
    let mut seen = 0;
    for _ in 0..200 {
        seen = logged(&server.stderr.lock().expect("lock"));
        if seen == N {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(seen, N, "request lines logged");
    let text = client
        .get(server.url("/metrics"))
        .send()
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    assert_eq!(
        metric(&text, "epec_log_lines_dropped_total"),
        Some(0.0),
        "{text}"
    );
    let pid = server.child.id().to_string();
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .expect("kill");
    assert!(killed.success());
    let status = server.child.wait().expect("wait");
    assert!(status.success(), "{status:?}");
    // The reader thread drains the pipe until the process closes it.
    let mut stopped = false;
    for _ in 0..200 {
        stopped = server
            .stderr
            .lock()
            .expect("lock")
            .iter()
            .any(|l| l.contains("epec stopped"));
        if stopped {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(stopped, "{:?}", server.stderr.lock().expect("lock"));
}
