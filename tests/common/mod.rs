//! A real `epec serve` process for integration tests: its own database file, a free
//! loopback port, and its stderr drained so it never blocks.

#![allow(dead_code, reason = "each test crate uses the helpers it needs")]

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};

pub const BIN: &str = env!("CARGO_BIN_EXE_epec");

/// The README's sol-698 observation (the pixels of a fiducial at Table 3's offset), on
/// any sol.
pub fn observation(sol: i64) -> serde_json::Value {
    serde_json::json!({"sol": sol, "fiducial": "turret", "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0],
           "stereo_pair": "front_hazcam", "left_pixel": [503.759, 572.667],
           "right_pixel": [440.874, 572.425]})
}

/// The README's APXS plan, with a comment that tells plans apart.
pub fn plan(comment: &str) -> serde_json::Value {
    serde_json::json!({"sol": 699, "tool": "apxs",
           "target": {"position_m": [1.023, -0.017, 0.345], "azimuth_rad": 0.0,
                      "elevation_rad": std::f64::consts::FRAC_PI_2},
           "policy": "nearest", "max_distance_m": 0.1, "comment": comment})
}

/// The test principals: token name and role. Each workflow step has its own person, so
/// the two-person rule holds: `planner` proposes, `reviewer` approves, `operator`
/// uplinks, and `verifier` (another operator) verifies, which makes it the proposer of
/// any next iteration that `operator` may then uplink.
pub const PRINCIPALS: [(&str, &str); 7] = [
    ("viewer", "viewer"),
    ("planner", "planner"),
    ("planner2", "planner"),
    ("reviewer", "reviewer"),
    ("operator", "operator"),
    ("verifier", "operator"),
    ("admin", "admin"),
];

/// The principal that makes a request in the tests.
pub fn who(method: &str, url: &str) -> &'static str {
    let path = url.split('?').next().unwrap_or(url);
    if method == "GET" || path.contains("/geometry/") {
        "viewer"
    } else if path.ends_with("/approve") || path.ends_with("/reject") {
        "reviewer"
    } else if path.ends_with("/uplink") {
        "operator"
    } else if path.ends_with("/verification") {
        "verifier"
    } else if path.ends_with("/observations")
        || path.ends_with("/observations/batch")
        || path.ends_with("/observations/from-labels")
        || path.ends_with("/observations/from-images")
        || path.ends_with("/placements")
        || path.ends_with("/cached-corrections")
        || path.ends_with("/identifications")
        || path.ends_with("/propose")
    {
        "planner"
    } else {
        "admin"
    }
}

/// Tokens by name.
pub type Tokens = Arc<HashMap<String, String>>;

/// The test tokens of `db`: made with `epec token create` the first time (the database
/// is created then), and kept in a file beside it for later servers on the same file.
pub fn ensure_tokens(db: &Path) -> Tokens {
    let side = tokens_file(db);
    if let Ok(text) = std::fs::read_to_string(&side) {
        return Arc::new(serde_json::from_str(&text).expect("tokens file"));
    }
    let mut tokens = HashMap::new();
    for (name, role) in PRINCIPALS {
        let out = Command::new(BIN)
            .args(["token", "create", "--name", name, "--role", role, "--db"])
            .arg(db)
            .env("RUST_LOG", "warn")
            .output()
            .expect("epec token create");
        assert!(
            out.status.success(),
            "token create: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("token JSON");
        tokens.insert(
            name.to_string(),
            v["token"].as_str().expect("token").to_string(),
        );
    }
    std::fs::write(&side, serde_json::to_string(&tokens).expect("json")).expect("tokens file");
    Arc::new(tokens)
}

/// Where [`ensure_tokens`] keeps a database's test tokens.
pub fn tokens_file(db: &Path) -> PathBuf {
    let mut p = db.as_os_str().to_owned();
    p.push(".test-tokens.json");
    PathBuf::from(p)
}

/// A client that sends each request with the token of [`who`] makes it.
#[derive(Debug, Clone)]
pub struct Api {
    pub client: reqwest::Client,
    pub tokens: Tokens,
}

impl Api {
    pub fn new(tokens: Tokens) -> Api {
        Api {
            client: reqwest::Client::new(),
            tokens,
        }
    }

    /// The token named `name`.
    pub fn token(&self, name: &str) -> &str {
        self.tokens
            .get(name)
            .map(String::as_str)
            .expect("a test token")
    }

    pub fn post(&self, url: impl AsRef<str>) -> reqwest::RequestBuilder {
        let url = url.as_ref();
        self.post_as(who("POST", url), url)
    }

    pub fn get(&self, url: impl AsRef<str>) -> reqwest::RequestBuilder {
        let url = url.as_ref();
        self.get_as(who("GET", url), url)
    }

    /// A POST as `name`.
    pub fn post_as(&self, name: &str, url: impl AsRef<str>) -> reqwest::RequestBuilder {
        self.client.post(url.as_ref()).bearer_auth(self.token(name))
    }

    /// A GET as `name`.
    pub fn get_as(&self, name: &str, url: impl AsRef<str>) -> reqwest::RequestBuilder {
        self.client.get(url.as_ref()).bearer_auth(self.token(name))
    }
}

pub struct Serve {
    pub child: Child,
    pub addr: String,
    pub db: PathBuf,
    /// Every stderr line but the listening line.
    pub stderr: Arc<Mutex<Vec<String>>>,
    /// The test tokens (none for [`Serve::start_bare`]).
    pub tokens: Tokens,
    _dir: Option<tempfile::TempDir>,
}

impl Serve {
    /// A server on a fresh database in a temporary folder.
    pub fn start() -> Serve {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("epec.db");
        let mut s = Serve::start_on(&db, &[]).expect("serve starts");
        s._dir = Some(dir);
        s
    }

    /// A server on a fresh database in a temporary folder, with extra arguments.
    pub fn start_args(extra: &[&str]) -> Serve {
        let dir = tempfile::tempdir().expect("tempdir");
        let db = dir.path().join("epec.db");
        let mut s = Serve::start_on(&db, extra).expect("serve starts");
        s._dir = Some(dir);
        s
    }

    /// A server on `db` with extra arguments; `Err` with its stderr when it exits before
    /// it listens.
    pub fn start_on(db: &Path, extra: &[&str]) -> Result<Serve, String> {
        Serve::start_with(db, extra, "warn")
    }

    /// [`Serve::start_on`] with a log filter.
    pub fn start_with(db: &Path, extra: &[&str], rust_log: &str) -> Result<Serve, String> {
        let tokens = ensure_tokens(db);
        let mut s = Serve::start_bare(db, extra, rust_log)?;
        s.tokens = tokens;
        Ok(s)
    }

    /// A server on `db` without making test tokens first.
    pub fn start_bare(db: &Path, extra: &[&str], rust_log: &str) -> Result<Serve, String> {
        let mut child = Command::new(BIN)
            .args(["serve", "--bind", "127.0.0.1:0", "--db"])
            .arg(db)
            .args(extra)
            .env("RUST_LOG", rust_log)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn serve");
        let stderr = child.stderr.take().expect("stderr");
        let mut lines = BufReader::new(stderr).lines();
        let mut seen = String::new();
        let addr = loop {
            match lines.next() {
                Some(Ok(line)) => {
                    if let Some(rest) = line.split("listening on http://").nth(1) {
                        break rest.split_whitespace().next().expect("addr").to_string();
                    }
                    seen.push_str(&line);
                    seen.push('\n');
                }
                _ => {
                    let _ = child.wait();
                    return Err(seen);
                }
            }
        };
        let stderr: Arc<Mutex<Vec<String>>> =
            Arc::new(Mutex::new(seen.lines().map(str::to_string).collect()));
        let sink = stderr.clone();
        std::thread::spawn(move || {
            for line in lines.map_while(Result::ok) {
                sink.lock().expect("lock").push(line);
            }
        });
        Ok(Serve {
            child,
            addr,
            db: db.to_path_buf(),
            stderr,
            tokens: Arc::default(),
            _dir: None,
        })
    }

    /// A client with the test tokens.
    pub fn api(&self) -> Api {
        Api::new(self.tokens.clone())
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    /// SIGKILL: no shutdown, no flush, as a power cut would stop the process.
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Opportunity's arm model with a 4 cm square tag on the turret (a full-pose fiducial,
/// `tag`, facing along the turret z-axis 3 cm off the turret's axis): the built-in model
/// plus one tool.
pub fn tag_arm_doc() -> serde_json::Value {
    let mut doc: serde_json::Value =
        serde_json::from_str(epec::models::builtin::MER_B_ARM).expect("built-in arm is JSON");
    doc["tools"]
        .as_array_mut()
        .expect("tools")
        .push(serde_json::json!({
        "name": "tag", "kind": "fiducial", "corners": {"square_side_m": 0.04},
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}}));
    doc
}

/// POST a JSON body as the principal `who` picks for the path; the status and the JSON
/// answer (null when it is not JSON).
pub async fn post_json(
    server: &Serve,
    path: &str,
    body: &serde_json::Value,
) -> (reqwest::StatusCode, serde_json::Value) {
    let r = server
        .api()
        .post(server.url(path))
        .json(body)
        .send()
        .await
        .expect("request");
    let st = r.status();
    (st, r.json().await.unwrap_or(serde_json::Value::Null))
}

/// GET as a viewer; the status and the JSON answer (null when it is not JSON).
pub async fn get_json(server: &Serve, path: &str) -> (reqwest::StatusCode, serde_json::Value) {
    let r = server
        .api()
        .get(server.url(path))
        .send()
        .await
        .expect("request");
    let st = r.status();
    (st, r.json().await.unwrap_or(serde_json::Value::Null))
}

/// Deterministic standard-normal draws for noise studies: Box–Muller on a 64-bit LCG, so a
/// test draws the same noise on every machine.
pub struct Gaussian(u64);

impl Gaussian {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Gaussian {
        Gaussian(seed)
    }

    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// One N(0, 1) draw.
    pub fn draw(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Noise of `sigma_px` on both coordinates of a pixel.
    pub fn pixel(&mut self, sigma_px: f64) -> nalgebra::Vector2<f64> {
        let x = self.draw();
        let y = self.draw();
        nalgebra::Vector2::new(x, y) * sigma_px
    }
}

/// The joint-1 offset of the "real" arm, radians.
pub const THETA1_OFFSET_RAD: f64 = 0.004;

/// Sightings of the turret by Opportunity's arm with a joint-1 offset, through the
/// built-in hazcams: a lattice of arm poses, exact pixels, one sol each.
pub fn sighting_bodies() -> Vec<serde_json::Value> {
    let nominal = epec::models::builtin::builtin_rover("mer-b")
        .expect("built in")
        .arm;
    let mut joints = nominal.joints().to_vec();
    joints[0].theta_offset_rad += THETA1_OFFSET_RAD;
    let real = epec::geometry::kinematics::ArmModel::new(
        joints,
        *nominal.rover_from_base(),
        nominal.tools().to_vec(),
    )
    .expect("valid");
    let (l, r) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("built in");
    let mut out = Vec::new();
    for q0 in [-0.15, -0.05, 0.05, 0.15, 0.25] {
        for q1 in [0.35, 0.45, 0.55] {
            for (q2, q3) in [(0.95, 0.05), (1.15, -0.15), (1.05, 0.25)] {
                let q = [q0, q1, q2, q3, 0.3 * q0];
                let p = real.forward("turret", &q).expect("fk").position_m;
                let (Ok(lp), Ok(rp)) = (l.project_point(&p), r.project_point(&p)) else {
                    continue;
                };
                if !(l.contains(&lp) && r.contains(&rp)) {
                    continue;
                }
                out.push(
                    serde_json::json!({"sol": 300 + out.len() as i64, "fiducial": "turret",
                    "joints_rad": q, "stereo_pair": "front_hazcam",
                    "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]}),
                );
            }
        }
    }
    out
}

/// POST `body` as the test principal `who`; the status and the JSON answer (null when it
/// is not JSON).
pub async fn post_as(
    server: &Serve,
    who: &str,
    path: &str,
    body: &serde_json::Value,
) -> (reqwest::StatusCode, serde_json::Value) {
    let r = server
        .api()
        .post_as(who, server.url(path))
        .json(body)
        .send()
        .await
        .expect("request");
    let st = r.status();
    (st, r.json().await.unwrap_or(serde_json::Value::Null))
}

/// GET as the test principal `who`.
pub async fn get_as(
    server: &Serve,
    who: &str,
    path: &str,
) -> (reqwest::StatusCode, serde_json::Value) {
    let r = server
        .api()
        .get_as(who, server.url(path))
        .send()
        .await
        .expect("request");
    let st = r.status();
    (st, r.json().await.unwrap_or(serde_json::Value::Null))
}
