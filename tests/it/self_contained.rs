//! The repository stands alone: nothing in it points to files outside it, and every
//! `docs/….md` it cites exists.

use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Folders and files a user receives (build output and VCS data excluded).
const SCOPE: &[&str] = &[
    "src",
    "tests",
    "docs",
    "models",
    "benches",
    "examples",
    "migrations",
    ".ci",
    "README.md",
    "Cargo.toml",
    "Dockerfile",
    "openapi.yaml",
];

fn text_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .collect();
        entries.sort();
        for e in entries {
            text_files(&e, out);
        }
    } else if std::fs::read_to_string(path).is_ok() {
        out.push(path.to_path_buf());
    }
}

fn files() -> Vec<(String, String)> {
    let mut paths = Vec::new();
    for s in SCOPE {
        text_files(&Path::new(ROOT).join(s), &mut paths);
    }
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("text");
            let rel = p
                .strip_prefix(ROOT)
                .expect("under root")
                .display()
                .to_string();
            (rel, text)
        })
        .collect()
}

#[test]
fn nothing_points_outside_the_repository() {
    // Built from parts so that this file does not match itself.
    let forbidden = [
        ["../", "shared"].concat(),
        ["shared/", "papers"].concat(),
        ["shared/", "docs"].concat(),
        ["shared/", "data"].concat(),
        ["domain", ".md"].concat(),
    ];
    let all = files();
    assert!(all.len() > 50, "scanned only {} files", all.len());
    let mut hits = Vec::new();
    for (path, text) in &all {
        for (n, line) in text.lines().enumerate() {
            for f in &forbidden {
                if line.contains(f.as_str()) {
                    hits.push(format!("{path}:{}: {f}", n + 1));
                }
            }
        }
    }
    assert!(
        hits.is_empty(),
        "references outside the repository:\n{}",
        hits.join("\n")
    );
}

#[test]
fn every_cited_doc_exists() {
    let mut missing = Vec::new();
    let mut cited = 0;
    for (path, text) in files() {
        let mut rest = text.as_str();
        while let Some(i) = rest.find("docs/") {
            let tail = &rest[i..];
            let end = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || "/_-.".contains(c)))
                .unwrap_or(tail.len());
            let name = tail[..end].trim_end_matches('.');
            if name.ends_with(".md") {
                cited += 1;
                if !Path::new(ROOT).join(name).is_file() {
                    missing.push(format!("{path}: {name}"));
                }
            }
            rest = &tail[5..];
        }
    }
    assert!(cited >= 10, "only {cited} citations of docs found");
    assert!(
        missing.is_empty(),
        "cited but missing:\n{}",
        missing.join("\n")
    );
}
