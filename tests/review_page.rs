//! The plan review page in a real browser: headless Chromium (Debian's `chromium`; `.ci/run`
//! installs it) loads the page from a running service over the DevTools protocol, which
//! reports every request the page makes and the text it renders.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

mod common;

/// The browser, from `EPEC_CHROMIUM` or Debian's path.
fn chromium() -> String {
    std::env::var("EPEC_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into())
}

/// A headless Chromium with its DevTools websocket address; killed on drop.
struct Browser {
    child: Child,
    ws: String,
    _profile: tempfile::TempDir,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn launch() -> Browser {
    let profile = tempfile::tempdir().expect("profile");
    let path = chromium();
    assert!(
        std::path::Path::new(&path).exists(),
        "{path} is missing: the review page's browser test needs Debian's chromium package (apt-get install chromium; .ci/run installs it)"
    );
    // The flags keep a root, sandbox-less, offline machine's Chromium from reaching for
    // Google's hosts at start (which would count against "no request leaves the page").
    let mut child = Command::new(&path)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--remote-debugging-port=0",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("about:blank")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start chromium");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(at) = line.find("ws://") {
                let _ = tx.send(line[at..].trim().to_string());
            }
        }
    });
    let ws = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("chromium printed its DevTools address");
    Browser {
        child,
        ws,
        _profile: profile,
    }
}

/// A DevTools session on one page: commands and the events seen so far.
struct Session {
    socket: tokio_tungstenite::WebSocketStream<
        tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
    >,
    next_id: u64,
    session: Option<String>,
    events: Vec<Value>,
}

impl Session {
    async fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.socket
            .send(Message::text(msg.to_string()))
            .await
            .expect("send");
        loop {
            let v = self.read().await;
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
            self.events.push(v);
        }
    }

    async fn read(&mut self) -> Value {
        let msg = tokio::time::timeout(Duration::from_secs(30), self.socket.next())
            .await
            .expect("DevTools answers within 30 s")
            .expect("open")
            .expect("message");
        serde_json::from_str(msg.to_text().expect("text")).expect("json")
    }

    /// Wait for an event of `method`, keeping the others.
    async fn wait_for(&mut self, method: &str) {
        let deadline = Instant::now() + Duration::from_secs(30);
        while !self.events.iter().any(|e| e["method"] == method) {
            assert!(Instant::now() < deadline, "no {method}");
            let v = self.read().await;
            self.events.push(v);
        }
    }

    async fn eval(&mut self, expression: &str) -> Value {
        let r = self
            .call(
                "Runtime.evaluate",
                json!({"expression": expression, "returnByValue": true}),
            )
            .await;
        r["result"]["value"].clone()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_review_page_renders_in_chromium_with_its_warnings_and_no_outside_request() {
    let server = common::Serve::start();
    let api = server.api();
    let r = api
        .post(server.url("/v1/rovers/mer-b/observations"))
        .json(&common::observation(698))
        .send()
        .await
        .expect("observation");
    assert_eq!(r.status(), 201);
    // A comment that would run a script and fetch an image if the page did not escape it.
    let hostile = "<script>document.title='owned'</script><img src=\"http://192.0.2.1/x.png\">";
    let r = api
        .post(server.url("/v1/rovers/mer-b/placements"))
        .json(&common::plan(hostile))
        .send()
        .await
        .expect("plan");
    assert_eq!(r.status(), 201);
    let plan: Value = r.json().await.expect("json");
    let id = plan["id"].as_i64().expect("id");
    let warning = plan["warnings"][0]["code"]
        .as_str()
        .expect("the first plan of a rover without verifications warns")
        .to_string();
    let url = server.url(&format!("/v1/placements/{id}/review"));
    let r = api.get(&url).send().await.expect("page");
    assert_eq!(r.status(), 200);
    assert!(
        r.headers()["content-type"]
            .to_str()
            .expect("ct")
            .starts_with("text/html")
    );
    assert!(
        r.headers()["content-security-policy"]
            .to_str()
            .expect("csp")
            .starts_with("default-src 'none'")
    );

    let browser = launch();
    let (socket, _) = tokio_tungstenite::connect_async(&browser.ws)
        .await
        .expect("DevTools websocket");
    let mut s = Session {
        socket,
        next_id: 0,
        session: None,
        events: Vec::new(),
    };
    let target = s
        .call("Target.createTarget", json!({"url": "about:blank"}))
        .await;
    let attached = s
        .call(
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
        )
        .await;
    s.session = Some(attached["sessionId"].as_str().expect("session").to_string());
    s.call("Network.enable", json!({})).await;
    s.call("Page.enable", json!({})).await;
    // The page's policy (`default-src 'none'`, checked above) would stop an injected
    // script or image on its own, so the browser is told to ignore it: what the page
    // shows below is then down to its escaping alone, and an unescaped comment would
    // retitle the page and ask for the image.
    s.call("Page.setBypassCSP", json!({"enabled": true})).await;
    // The page is the reviewer's: the browser sends the reviewer's token.
    let token = api.token("reviewer").to_string();
    s.call(
        "Network.setExtraHTTPHeaders",
        json!({"headers": {"Authorization": format!("Bearer {token}")}}),
    )
    .await;
    s.call("Page.navigate", json!({"url": url})).await;
    s.wait_for("Page.loadEventFired").await;
    // Everything rendered: what does the page show, and what did it ask for?
    let text = s.eval("document.body.innerText").await;
    let text = text.as_str().expect("text").to_string();
    let title = s.eval("document.title").await;
    let svgs = s.eval("document.querySelectorAll('svg').length").await;
    let images = s.eval("document.images.length").await;
    let scripts = s.eval("document.scripts.length").await;
    let warning_box = s
        .eval("document.getElementById('warnings').innerText")
        .await;
    let requests: Vec<String> = s
        .events
        .iter()
        .filter(|e| e["method"] == "Network.requestWillBeSent")
        .map(|e| {
            e["params"]["request"]["url"]
                .as_str()
                .unwrap_or("")
                .to_string()
        })
        .collect();
    assert_eq!(requests, [url], "the page itself and nothing else");
    assert_eq!(title, format!("Placement {id} review"), "no script ran");
    assert_eq!(images, 0, "the comment's image is text, not an element");
    assert_eq!(scripts, 0, "the comment's script is text, not an element");
    assert!(
        svgs.as_u64().is_some_and(|n| n >= 2),
        "locality and field plots: {svgs}"
    );
    for shown in [
        format!("Placement {id}: apxs on mer-b, sol 699"),
        "proposed".to_string(),
        "Targets".into(),
        "requested".into(),
        "corrected (commanded)".into(),
        "(1.02300, -0.01700, 0.34500)".into(),
        "Correction".into(),
        "policy nearest".into(),
        "Joints".into(),
        "Predicted error".into(),
        "History".into(),
        "Verifications".into(),
        hostile.to_string(),
    ] {
        assert!(text.contains(&shown), "the page shows {shown:?}:\n{text}");
    }
    let warning_box = warning_box.as_str().expect("warnings");
    assert!(warning_box.contains(&warning), "{warning_box}");
    assert!(warning_box.contains("1 warning"), "{warning_box}");
    // The source vector's row: its correction id and sol.
    let sources = s.eval("document.getElementById('sources').innerText").await;
    assert!(
        sources.as_str().is_some_and(|t| t.contains("698")),
        "{sources}"
    );
    drop(browser);
}
