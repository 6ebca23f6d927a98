//! The README's two commands share one build: `cargo test --release --locked` after
//! `cargo run --release -- serve` must reuse the service's compiled dependencies and the
//! `epec` library itself. Cargo compiles a crate again whenever the test-only
//! dependencies switch on a feature in it that the service's build left off, and then
//! everything above that crate too, up to the whole library (bitflags' `std`, switched on
//! by rustix under tempfile, once cost a second compile of png and of `epec`).

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Each package of the dependency graph (name and version) with the feature sets it is
/// built with; a package can appear with two sets, built once for the target and once
/// for the build scripts and macros on the host.
fn feature_sets(edges: &str) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let out = Command::new(cargo)
        .args(["tree", "--offline", "--locked", "--prefix", "none"])
        .args(["--manifest-path", &format!("{ROOT}/Cargo.toml")])
        .args(["-e", edges, "-f", "{p} {f}"])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree -e {edges}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut sets: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let line = line.trim().trim_end_matches("(*)").trim_end();
        let mut words = line.splitn(3, ' ');
        let (Some(name), Some(version)) = (words.next(), words.next()) else {
            continue;
        };
        let features = words.next().unwrap_or("").to_owned();
        sets.entry(format!("{name} {version}"))
            .or_default()
            .insert(features);
    }
    sets
}

#[test]
fn the_tests_build_every_dependency_of_the_service_with_the_services_features() {
    let service = feature_sets("normal,build");
    let tests = feature_sets("normal,build,dev");
    // The service's graph has some 300 packages (axum, sqlx, nalgebra and theirs): a
    // parse that found few would make the comparison below vacuous.
    assert!(
        service.len() > 200,
        "only {} packages parsed",
        service.len()
    );
    let mut rebuilt = Vec::new();
    for (package, sets) in &service {
        let with_tests = tests.get(package).cloned().unwrap_or_default();
        for features in sets {
            if !with_tests.contains(features) {
                rebuilt.push(format!(
                    "{package}: [{features}] for the service, {with_tests:?} with the tests"
                ));
            }
        }
    }
    assert!(
        rebuilt.is_empty(),
        "cargo test would compile these (and everything above them) a second time; \
         switch the features on in [dependencies] as Cargo.toml does for the others:\n{}",
        rebuilt.join("\n")
    );
}
