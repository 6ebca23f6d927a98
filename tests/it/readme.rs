//! The README runs as written: every command of its command-line section, and its curl
//! walkthrough against a real `epec serve` process, whose answers must match the JSON the
//! README prints to the digits it prints.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{BIN, Serve};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The fenced blocks (language, text) of the README section whose heading starts with
/// `heading`, in order.
fn section_blocks(heading: &str) -> Vec<(String, String)> {
    let readme = std::fs::read_to_string(Path::new(ROOT).join("README.md")).expect("README");
    let start = readme
        .find(&format!("\n## {heading}"))
        .unwrap_or_else(|| panic!("README has no section {heading:?}"));
    let body = &readme[start + 4..];
    let end = body.find("\n## ").unwrap_or(body.len());
    let mut blocks = Vec::new();
    let mut lines = body[..end].lines();
    while let Some(line) = lines.next() {
        if let Some(lang) = line.strip_prefix("```") {
            let mut text = String::new();
            for l in lines.by_ref() {
                if l.starts_with("```") {
                    break;
                }
                text.push_str(l);
                text.push('\n');
            }
            blocks.push((lang.trim().to_string(), text));
        }
    }
    blocks
}

/// Shell commands of a block: continuation lines and lines inside an open single quote
/// are joined; comment lines are dropped (trailing comments are left to the shell).
fn commands(block: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for line in block.lines() {
        if current.is_empty() && (line.trim().is_empty() || line.trim_start().starts_with('#')) {
            continue;
        }
        current.push_str(line);
        current.push('\n');
        let open_quote = ends_inside_single_quote(&current);
        if !(open_quote || line.ends_with('\\')) {
            out.push(current.trim_end().to_string());
            current.clear();
        }
    }
    assert!(current.is_empty(), "unterminated command: {current}");
    out
}

/// Whether shell text ends inside a single-quoted string (a `#` after white space outside
/// quotes starts a comment that runs to the end of its line).
fn ends_inside_single_quote(text: &str) -> bool {
    let mut quoted = false;
    let mut comment = false;
    let mut prev = '\n';
    for c in text.chars() {
        if comment {
            comment = c != '\n';
        } else if c == '\'' {
            quoted = !quoted;
        } else if c == '#' && !quoted && prev.is_whitespace() {
            comment = true;
        }
        prev = c;
    }
    quoted
}

fn is_assignment(cmd: &str) -> bool {
    cmd.split(';').all(|part| {
        let part = part.trim();
        part.split_once('=').is_some_and(|(name, _)| {
            !name.is_empty() && name.chars().all(|c| c.is_ascii_uppercase() || c == '_')
        })
    })
}

/// The folder of the binary under test, first on `PATH`, as the README asks.
fn path_with_epec() -> String {
    let bin_dir = Path::new(BIN).parent().expect("bin dir");
    format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// A scratch folder that looks like the repository's root to the README's commands
/// (`models/`, `examples/`, `tests/` for its label files), so that what they write stays out of the repository.
fn scratch_root() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["models", "examples", "tests"] {
        std::os::unix::fs::symlink(Path::new(ROOT).join(name), dir.path().join(name))
            .expect("symlink");
    }
    let path = dir.path().to_path_buf();
    (dir, path)
}

fn bash(prefix: &[String], cmd: &str, cwd: &Path) -> std::process::Output {
    let script = format!("{}\n{cmd}", prefix.join("\n"));
    Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(cwd)
        .env("PATH", path_with_epec())
        .stdin(Stdio::null())
        .output()
        .expect("run bash")
}

/// Run an assignment line once and return the variables it set, quoted for the shell.
fn assigned(prefix: &[String], cmd: &str, cwd: &Path) -> Vec<String> {
    let names: Vec<&str> = cmd
        .split(';')
        .filter_map(|p| p.trim().split_once('=').map(|(n, _)| n))
        .collect();
    let show: String = names
        .iter()
        .map(|n| format!("printf '%s=%q\\n' {n} \"${{{n}}}\"\n"))
        .collect();
    let out = bash(prefix, &format!("set -e\n{cmd}\n{show}"), cwd);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{cmd}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("text")
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn every_command_of_the_readme_cli_section_runs_as_written() {
    let blocks = section_blocks("Command-line tools");
    let (_dir, cwd) = scratch_root();
    let mut prefix = Vec::new();
    let mut ran = 0;
    for (lang, text) in blocks.iter().filter(|(l, _)| l == "sh") {
        assert_eq!(lang, "sh");
        for cmd in commands(text) {
            if cmd.starts_with("export PATH=") {
                // Stands for what `path_with_epec` does for the binary under test.
                continue;
            }
            if is_assignment(&cmd) {
                prefix.push(cmd);
                continue;
            }
            assert!(cmd.contains("epec "), "not an epec command: {cmd}");
            let out = bash(&prefix, &cmd, &cwd);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{cmd}\nstdout: {}\nstderr: {}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(!out.stdout.is_empty(), "{cmd} printed nothing");
            ran += 1;
        }
    }
    // The section lists 3 camera, 1 stereo, 2 pose, 5 arm and 5 simulate commands; fewer
    // means the parse lost some.
    assert!(ran >= 16, "ran only {ran} commands");
    assert!(
        cwd.join("sim-out").is_dir(),
        "simulate --out wrote its folder"
    );
}

/// Half a unit in the last digit the README prints for `x` (its shortest form); integers
/// are exact.
fn printed_tolerance(x: f64) -> f64 {
    if x.fract() == 0.0 {
        return 0.0;
    }
    let e = format!("{x:e}");
    let (mantissa, exponent) = e.split_once('e').expect("exponent form");
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    let exponent: i32 = exponent.parse().expect("exponent");
    0.5 * 10f64.powi(exponent - decimals) * (1.0 + 1e-9)
}

/// Every member the README prints (except its `"..."` placeholders) is in `actual`, with
/// numbers equal to the printed digits.
fn matches_printed(printed: &Value, actual: &Value, path: &str, misses: &mut Vec<String>) {
    match (printed, actual) {
        (Value::Object(p), Value::Object(a)) => {
            for (k, v) in p {
                if k == "..." {
                    continue;
                }
                match a.get(k) {
                    Some(av) => matches_printed(v, av, &format!("{path}.{k}"), misses),
                    None => misses.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (Value::Array(p), Value::Array(a)) if p.last() == Some(&Value::from("...")) => {
            // A trimmed array: its first items as printed, and at least as many.
            let shown = &p[..p.len() - 1];
            if a.len() < shown.len() {
                misses.push(format!(
                    "{path}: {} items, README shows {} and more",
                    a.len(),
                    shown.len()
                ));
            }
            for (i, (pv, av)) in shown.iter().zip(a).enumerate() {
                matches_printed(pv, av, &format!("{path}[{i}]"), misses);
            }
        }
        (Value::Array(p), Value::Array(a)) => {
            if p.len() != a.len() {
                misses.push(format!(
                    "{path}: {} items, README shows {}",
                    a.len(),
                    p.len()
                ));
            }
            for (i, (pv, av)) in p.iter().zip(a).enumerate() {
                matches_printed(pv, av, &format!("{path}[{i}]"), misses);
            }
        }
        (Value::Number(p), Value::Number(a)) => {
            let (p, a) = (p.as_f64().expect("f64"), a.as_f64().expect("f64"));
            if (p - a).abs() > printed_tolerance(p) {
                misses.push(format!("{path}: {a}, README shows {p}"));
            }
        }
        (p, a) => {
            if p != a {
                misses.push(format!("{path}: {a}, README shows {p}"));
            }
        }
    }
}

#[test]
fn the_curl_walkthrough_runs_against_a_live_server_and_answers_what_the_readme_shows() {
    let server = Serve::start();
    let blocks = section_blocks("The three-sol workflow with curl");
    let (_dir, cwd) = scratch_root();
    let mut prefix: Vec<String> = Vec::new();
    let mut last_output: Option<(String, Value)> = None;
    let (mut ran, mut compared) = (0, 0);
    for (lang, text) in &blocks {
        match lang.as_str() {
            "sh" => {
                for cmd in commands(text) {
                    if is_assignment(&cmd) {
                        // Run once (a token is made once), against the test server's
                        // file; keep the values it set.
                        let cmd =
                            cmd.replace("--db epec.db", &format!("--db '{}'", server.db.display()));
                        prefix.extend(assigned(&prefix, &cmd, &cwd));
                        // The README's port is the default; the test server has its own.
                        prefix.push(format!("API=http://{}", server.addr));
                        continue;
                    }
                    assert!(cmd.starts_with("curl "), "not a curl command: {cmd}");
                    let out = bash(&prefix, &cmd, &cwd);
                    assert_eq!(out.status.code(), Some(0), "{cmd}");
                    // A page saved to a file (`-o FILE`): it must be there, as HTML.
                    if let Some(file) = cmd.split(" -o ").nth(1) {
                        let page = std::fs::read_to_string(cwd.join(file.trim()))
                            .unwrap_or_else(|e| panic!("{cmd}: {e}"));
                        assert!(page.starts_with("<!DOCTYPE html>"), "{cmd}: {page}");
                        ran += 1;
                        continue;
                    }
                    let v: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
                        panic!(
                            "{cmd}: not JSON ({e}): {}",
                            String::from_utf8_lossy(&out.stdout)
                        )
                    });
                    assert!(
                        !v["type"]
                            .as_str()
                            .is_some_and(|t| t.starts_with("urn:epec:problem:")),
                        "{cmd} answered a problem: {v}"
                    );
                    last_output = Some((cmd, v));
                    ran += 1;
                }
            }
            "json" => {
                let printed: Value = serde_json::from_str(text)
                    .unwrap_or_else(|e| panic!("README JSON does not parse ({e}): {text}"));
                let (cmd, actual) = last_output.take().expect("a JSON block follows a command");
                let mut misses = Vec::new();
                matches_printed(&printed, &actual, "", &mut misses);
                assert!(
                    misses.is_empty(),
                    "{cmd}\nanswered {actual}\ndiffers from the README:\n{}",
                    misses.join("\n")
                );
                compared += 1;
            }
            other => panic!("unexpected block language {other:?}"),
        }
    }
    // Observation, plan, approve, uplink, verification; three printed answers.
    assert!(ran >= 5, "ran only {ran} curl commands");
    assert!(compared >= 3, "compared only {compared} answers");
}

#[test]
fn printed_tolerance_is_half_the_last_printed_digit() {
    assert!((printed_tolerance(1.0381845) - 0.5e-7).abs() < 1e-15);
    assert!((printed_tolerance(4.0e-7) - 0.5e-7).abs() < 1e-15);
    assert!((printed_tolerance(0.0082) - 0.5e-4).abs() < 1e-12);
    assert_eq!(printed_tolerance(698.0), 0.0);
}

#[test]
fn healthcheck_exits_0_for_a_live_server_and_1_otherwise() {
    let server = Serve::start();
    let check = |url: &str| {
        Command::new(BIN)
            .args(["healthcheck", "--timeout-s", "5", "--url", url])
            .output()
            .expect("run healthcheck")
    };
    let url = format!("http://{}/healthz", server.addr);
    let ok = check(&url);
    assert_eq!(ok.status.code(), Some(0), "{ok:?}");
    let v: Value = serde_json::from_slice(&ok.stdout).expect("JSON");
    assert_eq!(
        (v["status"].as_u64(), v["body"]["status"].as_str()),
        (Some(200), Some("ok"))
    );
    // Any other page needs a token: not healthy.
    let missing = check(&format!("http://{}/no-such-page", server.addr));
    assert_eq!(missing.status.code(), Some(1));
    let p: Value = serde_json::from_slice(&missing.stderr).expect("problem");
    assert_eq!(p["status"], 401);
    drop(server);
    let down = check(&url);
    assert_eq!(down.status.code(), Some(1), "nothing listens any more");
    let p: Value = serde_json::from_slice(&down.stderr).expect("problem");
    assert_eq!(p["type"], "urn:epec:problem:unhealthy");
    assert_eq!(check("https://127.0.0.1/healthz").status.code(), Some(2));
}

#[test]
fn the_dockerfile_is_in_step_with_the_readme() {
    let docker = std::fs::read_to_string(Path::new(ROOT).join("Dockerfile")).expect("Dockerfile");
    let readme = std::fs::read_to_string(Path::new(ROOT).join("README.md")).expect("README");
    assert!(readme.contains("cargo build --release --locked"));
    assert!(docker.contains("cargo build --release --locked --bin epec"));
    // The dependency layer is cargo-chef's recipe, pinned and installed --locked, so it
    // follows every target of the manifest; the README says so, and how CI replays it.
    assert!(docker.contains("cargo install cargo-chef --version ") && docker.contains(" --locked"));
    assert!(
        docker.contains("FROM chef AS planner")
            && docker.contains("cargo chef prepare --recipe-path recipe.json")
    );
    assert!(
        docker.contains("FROM chef AS build")
            && docker.contains("cargo chef cook --release --locked")
    );
    assert!(readme.contains("cargo-chef") && readme.contains(".ci/docker_replay.py"));
    for line in ["docker build -t epec .", "-v epec-data:/var/lib/epec epec"] {
        assert!(
            readme.contains(line),
            "the README's docker section lacks {line:?}"
        );
    }
    assert!(docker.contains(r#"VOLUME ["/var/lib/epec"]"#) && docker.contains("USER 10001:10001"));
    // The log filter: the README's configuration table, the image, and the binary agree.
    let row = readme
        .lines()
        .find(|l| l.starts_with("| – | `RUST_LOG` |"))
        .expect("RUST_LOG row");
    let readme_filter = row.split('`').nth(3).expect("default in backticks");
    assert!(
        docker.contains(&format!("RUST_LOG={readme_filter}")),
        "Dockerfile's RUST_LOG is not {readme_filter}"
    );
    assert_eq!(readme_filter, epec::cli::DEFAULT_LOG_FILTER);
    // The constant is the filter used without RUST_LOG, or with one that does not parse.
    let parsed: tracing_subscriber::filter::Targets =
        readme_filter.parse().expect("the default parses");
    for rust_log in [
        None,
        Some("info,sqlx=[span{x=1}]=warn"),
        Some("no=such=level"),
    ] {
        assert_eq!(
            format!("{:?}", epec::cli::log_filter(rust_log)),
            format!("{parsed:?}"),
            "{rust_log:?}"
        );
    }
    // The default as the README words it: info, but warnings only from sqlx and tower_http.
    let default = epec::cli::log_filter(None);
    assert!(default.would_enable("epec::api", &tracing::Level::INFO));
    assert!(!default.would_enable("sqlx::query", &tracing::Level::INFO));
    assert!(!default.would_enable("tower_http::trace", &tracing::Level::INFO));
    assert!(default.would_enable("tower_http::trace", &tracing::Level::WARN));
    // A RUST_LOG that parses is the filter: the longest matching target prefix decides.
    let mine = epec::cli::log_filter(Some("warn,epec::api=debug"));
    assert!(mine.would_enable("epec::api::auth", &tracing::Level::DEBUG));
    assert!(!mine.would_enable("epec::store", &tracing::Level::INFO));
    assert!(mine.would_enable("sqlx::query", &tracing::Level::WARN));
    assert!(!mine.would_enable("epec::api", &tracing::Level::TRACE));
    // The health check asks the port the image listens on.
    assert!(docker.contains("EPEC_BIND=0.0.0.0:8080") && docker.contains("EXPOSE 8080"));
    assert!(docker.contains(
        r#"CMD ["/usr/local/bin/epec", "healthcheck", "--url", "http://127.0.0.1:8080/healthz"]"#
    ));
}

/// The requests of a README block: a line `GET /path` or `POST /path` (a role may follow in
/// parentheses) starts one, and the lines after it, up to the next request or command
/// line, are its JSON body. Paths with a placeholder (`{id}`, `[/{id}]`) are left out.
fn requests(block: &str) -> Vec<(String, String, Option<Value>)> {
    let mut out: Vec<(String, String, String)> = Vec::new();
    for line in block.lines() {
        let head = line.split_whitespace().collect::<Vec<_>>();
        match head.as_slice() {
            [m @ ("GET" | "POST"), path, ..] => {
                out.push((m.to_string(), path.to_string(), String::new()));
            }
            [first, ..] if first.starts_with("epec") => {
                out.push((String::new(), String::new(), String::new()));
            }
            _ => {
                if let Some(last) = out.last_mut() {
                    last.2.push_str(line);
                    last.2.push('\n');
                }
            }
        }
    }
    out.into_iter()
        .filter(|(m, path, _)| !m.is_empty() && !path.contains('{') && !path.contains('['))
        .map(|(m, path, body)| {
            let body = (!body.trim().is_empty()).then(|| {
                serde_json::from_str(&body)
                    .unwrap_or_else(|e| panic!("{m} {path}: the README's body ({e}): {body}"))
            });
            (m, path, body)
        })
        .collect()
}

/// Send the requests of the README section `heading` to `server` in order, each with the
/// token of the role that makes it, and compare each answer with the JSON block printed
/// after it (if any). Returns how many requests were sent and how many answers compared.
async fn replay_section(server: &Serve, heading: &str) -> (usize, usize) {
    let mut last: Option<(String, Value)> = None;
    let (mut sent, mut compared) = (0, 0);
    for (lang, text) in section_blocks(heading) {
        match lang.as_str() {
            "text" => {
                for (method, path, body) in requests(&text) {
                    let (st, answer) = if method == "GET" {
                        common::get_json(server, &path).await
                    } else {
                        common::post_json(server, &path, body.as_ref().expect("a body")).await
                    };
                    assert!(st.is_success(), "{method} {path}: {st} {answer}");
                    last = Some((format!("{method} {path}"), answer));
                    sent += 1;
                }
            }
            "json" => {
                let printed: Value = serde_json::from_str(&text)
                    .unwrap_or_else(|e| panic!("README JSON does not parse ({e}): {text}"));
                let (request, actual) = last.take().expect("a JSON block follows a request");
                let mut misses = Vec::new();
                matches_printed(&printed, &actual, "", &mut misses);
                assert!(
                    misses.is_empty(),
                    "{request}\nanswered {actual}\ndiffers from the README:\n{}",
                    misses.join("\n")
                );
                compared += 1;
            }
            _ => {}
        }
    }
    (sent, compared)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_degradation_report_answers_what_the_readme_shows_from_the_service_and_the_cli() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = dir.path().join("epec.db");
    let server = Serve::start_on(&db, &[]).expect("serve");
    // The README's data: that of the reports test.
    let (st, batch) = common::post_json(
        &server,
        "/v1/rovers/mer-b/observations/batch",
        &crate::reports::drift_batch(),
    )
    .await;
    assert_eq!(st, 201, "{batch}");
    let (sent, compared) = replay_section(&server, "Degradation reports").await;
    assert_eq!(
        (sent, compared),
        (1, 1),
        "one report asked for and compared"
    );
    drop(server);
    // The CLI line of the same block, on the file the service left, prints the same.
    let blocks = section_blocks("Degradation reports");
    let cli = blocks[0]
        .1
        .lines()
        .find(|l| l.starts_with("epec report degradation") && !l.contains("--out"))
        .expect("the CLI line");
    let cmd = cli.replace("--db epec.db", &format!("--db '{}'", db.display()));
    let out = bash(&[], &cmd, dir.path());
    assert_eq!(
        out.status.code(),
        Some(0),
        "{cmd}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let actual: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let printed: Value = serde_json::from_str(&blocks[1].1).expect("README JSON");
    let mut misses = Vec::new();
    matches_printed(&printed, &actual, "", &mut misses);
    assert!(misses.is_empty(), "{cmd}:\n{}", misses.join("\n"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_full_pose_and_cached_correction_examples_answer_what_the_readme_shows() {
    let server = Serve::start();
    crate::full_pose::with_tag_arm(&server).await;
    // The README's pixels are the library's projection of the tag it describes, to the
    // three decimals printed.
    let blocks = section_blocks("Full-pose fiducials");
    let (_, _, body) = requests(&blocks[0].1)
        .into_iter()
        .next()
        .expect("the observation");
    let body = body.expect("a body");
    let exact = crate::full_pose::corner_pixels(&crate::full_pose::Q, None);
    let corners = body["corners"].as_array().expect("corners");
    assert_eq!(corners.len(), 4);
    for (shown, exact) in corners.iter().zip(exact.as_array().expect("corners")) {
        for eye in ["left_pixel", "right_pixel"] {
            for k in 0..2 {
                let (a, b) = (
                    shown[eye][k].as_f64().expect("px"),
                    exact[eye][k].as_f64().expect("px"),
                );
                assert!(
                    (a - b).abs() <= 0.0005 + 1e-12,
                    "{eye}[{k}]: README {a}, projection {b}"
                );
            }
        }
    }
    // The cache's example follows a first sighting of the same pose on sol 699, as the
    // README says; then every request of the section, its answers compared.
    let mut first = body.clone();
    first["sol"] = 699.into();
    let (st, obs) = common::post_json(&server, "/v1/rovers/mer-b/observations", &first).await;
    assert_eq!(st, 201, "{obs}");
    let (sent, compared) = replay_section(&server, "Full-pose fiducials").await;
    assert_eq!(
        (sent, compared),
        (2, 2),
        "the observation and the cache, each compared"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_identification_example_answers_what_the_readme_shows() {
    let server = Serve::start();
    // The README's sightings: Opportunity's arm with a joint-1 offset, sols from 300.
    for body in common::sighting_bodies() {
        let (st, obs) = common::post_json(&server, "/v1/rovers/mer-b/observations", &body).await;
        assert_eq!(st, 201, "{obs}");
    }
    let (sent, compared) = replay_section(&server, "Which model is wrong").await;
    assert_eq!((sent, compared), (1, 1), "one identification, compared");
}
