//! Dependencies point one way: `api` and `cli` → `wire` and `present` → `service` →
//! `epec`, `geometry`, `store`. The method (`geometry`, `epec`) knows no persistence,
//! transport or async runtime; the application layer knows no HTTP; the wire types and the
//! presentation know neither HTTP nor the command line; the command line never reaches
//! the HTTP layer; `api`'s modules import one another without a circle; and a handler is
//! short: it extracts, calls and answers.

use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn sources(dir: &str) -> Vec<(String, String)> {
    fn walk(p: &Path, out: &mut Vec<(String, String)>) {
        if p.is_dir() {
            for e in std::fs::read_dir(p).expect("read dir") {
                walk(&e.expect("entry").path(), out);
            }
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push((
                p.display().to_string(),
                std::fs::read_to_string(p).expect("source"),
            ));
        }
    }
    let mut out = Vec::new();
    walk(&Path::new(ROOT).join("src").join(dir), &mut out);
    assert!(!out.is_empty(), "no sources under src/{dir}");
    out
}

/// Code lines (not comments) of `dir` that mention any of `forbidden`.
fn violations(dir: &str, forbidden: &[&str]) -> Vec<String> {
    let mut hits = Vec::new();
    for (path, text) in sources(dir) {
        for (n, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("//") {
                continue;
            }
            for f in forbidden {
                if code.contains(f) {
                    hits.push(format!("{path}:{}: {f}", n + 1));
                }
            }
        }
    }
    hits
}

#[test]
fn the_method_knows_no_storage_transport_or_runtime() {
    let forbidden = [
        "crate::store",
        "crate::api",
        "crate::service",
        "crate::cli",
        "sqlx",
        "tokio",
        "axum",
        "serde",
        "utoipa",
    ];
    for dir in ["geometry", "epec", "formats", "vision"] {
        let v = violations(dir, &forbidden);
        assert!(v.is_empty(), "src/{dir} depends outward:\n{}", v.join("\n"));
    }
}

#[test]
fn the_application_layer_and_the_store_know_no_http_or_command_line() {
    let forbidden = ["crate::api", "crate::cli", "axum", "StatusCode", "clap"];
    for dir in ["service", "store"] {
        let v = violations(dir, &forbidden);
        assert!(
            v.is_empty(),
            "src/{dir} depends on an entry point:\n{}",
            v.join("\n")
        );
    }
}

#[test]
fn handlers_reach_the_store_only_through_the_application_layer() {
    // `api/mod.rs` may name the store to open and close it; handlers may not use it.
    let v: Vec<String> = violations("api", &["state.store", ".store."])
        .into_iter()
        .filter(|h| !h.contains("api/mod.rs"))
        .collect();
    assert!(
        v.is_empty(),
        "handlers use the store directly:\n{}",
        v.join("\n")
    );
}

#[test]
fn the_wire_types_and_the_presentation_know_no_http_or_command_line() {
    let forbidden = [
        "crate::api",
        "crate::cli",
        "axum",
        "StatusCode",
        "clap",
        "sqlx",
    ];
    for dir in ["wire", "present"] {
        let v = violations(dir, &forbidden);
        assert!(
            v.is_empty(),
            "src/{dir} depends on an entry point:\n{}",
            v.join("\n")
        );
    }
    // The presentation renders what a use case assembled (it may name the records it is
    // given): it holds no service, runs nothing asynchronous and no query of its own.
    let v = violations("present", &["Service", "async fn", ".await", "sqlx"]);
    assert!(
        v.is_empty(),
        "src/present reads data itself:\n{}",
        v.join("\n")
    );
}

#[test]
fn the_command_line_never_imports_the_http_layer() {
    let v = violations("cli", &["crate::api", "axum"]);
    assert!(
        v.is_empty(),
        "src/cli uses the HTTP layer:\n{}",
        v.join("\n")
    );
}

/// The sibling modules of `src/api` that each one names (`super::x`, `crate::api::x`);
/// `mod.rs`, which assembles them, is left out.
fn api_imports() -> Graph {
    let names: Vec<String> = sources("api")
        .iter()
        .filter_map(|(p, _)| {
            Path::new(p)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .filter(|n| n != "mod")
        .collect();
    let mut graph = std::collections::BTreeMap::new();
    for (path, text) in sources("api") {
        let me = Path::new(&path)
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .into_owned();
        if me == "mod" {
            continue;
        }
        let mut uses = std::collections::BTreeSet::new();
        for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for prefix in ["super::", "crate::api::"] {
                for (at, _) in line.match_indices(prefix) {
                    let rest = &line[at + prefix.len()..];
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if names.contains(&name) && name != me {
                        uses.insert(name);
                    }
                }
            }
        }
        graph.insert(me, uses);
    }
    graph
}

type Graph = std::collections::BTreeMap<String, std::collections::BTreeSet<String>>;

/// A circle of `graph`, if it has one: depth first, a node met again on the current path.
fn find_circle(graph: &Graph) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &Graph,
        path: &mut Vec<String>,
        done: &mut std::collections::BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == n) {
            let mut circle = path[at..].to_vec();
            circle.push(n.to_string());
            return Some(circle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for m in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = std::collections::BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn the_http_layer_has_no_import_circle() {
    let graph = api_imports();
    assert!(graph.len() >= 12, "only {} modules found", graph.len());
    // The reader sees the edges it should: every handler module uses `error`.
    assert!(graph["placements"].contains("error"), "{graph:?}");
    if let Some(circle) = find_circle(&graph) {
        panic!("an import circle in src/api: {}", circle.join(" → "));
    }
    // And the search finds a circle when there is one.
    let mut planted = graph.clone();
    planted
        .get_mut("error")
        .expect("error")
        .insert("placements".into());
    let circle = find_circle(&planted).expect("the planted circle");
    assert!(
        circle.contains(&"error".to_string()) && circle.contains(&"placements".to_string()),
        "{circle:?}"
    );
}

#[test]
fn every_handler_is_at_most_40_lines() {
    // A handler is the function under a `#[utoipa::path]` attribute (every route's is).
    let mut handlers = 0;
    for (path, text) in sources("api") {
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if !l.starts_with("#[utoipa::path") {
                continue;
            }
            let start = (i..lines.len())
                .find(|&j| lines[j].contains("fn "))
                .expect("a function follows");
            let mut depth = 0i64;
            let mut opened = false;
            let mut end = start;
            for (j, line) in lines.iter().enumerate().skip(start) {
                depth += line.matches('{').count() as i64 - line.matches('}').count() as i64;
                opened |= line.contains('{');
                if opened && depth == 0 {
                    end = j;
                    break;
                }
            }
            handlers += 1;
            let n = end - start + 1;
            assert!(n <= 40, "{path}:{}: a handler of {n} lines", start + 1);
        }
    }
    // 45 operations, some sharing a module's helper: at least that many handlers.
    assert!(handlers >= 45, "found only {handlers} handlers");
}
