//! A real `epec serve` process for integration tests: its own database file, a free
//! loopback port, and its stderr drained so it never blocks.

#![allow(dead_code, reason = "each test crate uses the helpers it needs")]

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

pub struct Serve {
    pub child: Child,
    pub addr: String,
    pub db: PathBuf,
    /// Every stderr line after the listening line.
    pub stderr: Arc<Mutex<Vec<String>>>,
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

    /// A server on `db` with extra arguments; `Err` with its stderr when it exits before
    /// it listens.
    pub fn start_on(db: &Path, extra: &[&str]) -> Result<Serve, String> {
        Serve::start_with(db, extra, "warn")
    }

    /// [`Serve::start_on`] with a log filter.
    pub fn start_with(db: &Path, extra: &[&str], rust_log: &str) -> Result<Serve, String> {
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
        let stderr: Arc<Mutex<Vec<String>>> = Arc::default();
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
            _dir: None,
        })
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
