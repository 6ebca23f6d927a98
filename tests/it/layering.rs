//! Dependencies point one way: `api` and `cli` → `service` → `epec`, `geometry`, `store`.
//! The method (`geometry`, `epec`) knows no persistence, transport or async runtime, and
//! the application layer knows no HTTP.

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
    for dir in ["geometry", "epec", "formats"] {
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
