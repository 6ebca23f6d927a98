//! The committed `openapi.yaml` says what the service really does: errors as
//! problem+json, every status an operation answers, the bearer scheme, fixed array
//! lengths, ranges, the `Idempotency-Key` header and the workflow's links. The live part
//! sends a spread of good and bad requests to a real server and checks that every status
//! it answers is one the document lists for that operation.

use crate::common;

use std::collections::BTreeSet;
use std::path::Path;

use common::{Serve, observation, plan};
use serde_json::{Value, json};

fn document() -> Value {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("openapi.yaml"))
        .expect("openapi.yaml");
    serde_norway::from_str(&text).expect("YAML")
}

fn operations(doc: &Value) -> Vec<(String, String, Value)> {
    let mut out = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, op) in item.as_object().expect("item") {
            out.push((path.clone(), method.clone(), op.clone()));
        }
    }
    out
}

fn statuses(op: &Value) -> BTreeSet<String> {
    op["responses"]
        .as_object()
        .expect("responses")
        .keys()
        .cloned()
        .collect()
}

#[test]
fn every_operation_documents_its_errors_auth_and_headers() {
    let doc = document();
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    assert_eq!(doc["security"], json!([{"bearer": []}]));
    let public = ["/healthz", "/readyz"];
    for (path, method, op) in operations(&doc) {
        let have = statuses(&op);
        let name = format!("{method} {path}");
        for (status, r) in op["responses"].as_object().expect("responses") {
            if status.starts_with('4') || status.starts_with('5') {
                let content = r["content"].as_object().expect("error content");
                assert!(
                    content.contains_key("application/problem+json")
                        && !content.contains_key("application/json"),
                    "{name} {status}: errors are problem+json"
                );
            }
        }
        if public.contains(&path.as_str()) {
            assert_eq!(op["security"], json!([]), "{name} is public");
            continue;
        }
        for s in ["401", "403", "429", "503"] {
            assert!(have.contains(s), "{name} lacks {s}");
        }
        if op.get("requestBody").is_some() {
            for s in ["400", "413", "415", "422"] {
                assert!(have.contains(s), "{name} lacks {s}");
            }
        }
        if path.contains('{') {
            assert!(have.contains("404"), "{name} lacks 404");
        }
        if method == "post" {
            assert!(have.contains("409"), "{name} lacks 409");
            let params = op["parameters"].as_array().expect("parameters");
            assert!(
                params
                    .iter()
                    .any(|p| p["name"] == "Idempotency-Key" && p["in"] == "header"),
                "{name} lacks the Idempotency-Key header"
            );
        }
    }
}

#[test]
fn schemas_state_lengths_ranges_and_the_one_of_rules() {
    let doc = document();
    let s = &doc["components"]["schemas"];
    for (schema, field, n) in [
        ("ObservationRequest", "left_pixel", 2),
        ("ObservationRequest", "right_pixel", 2),
        ("ObservationResponse", "correction_m", 3),
        ("TargetPose", "position_m", 3),
        ("CameraVectors", "c", 3),
        ("VerificationRequest", "left_pixel", 2),
    ] {
        let p = &s[schema]["properties"][field];
        assert_eq!(
            (p["minItems"].as_u64(), p["maxItems"].as_u64()),
            (Some(n), Some(n)),
            "{schema}.{field}: {p}"
        );
    }
    let cov = &s["TriangulateResponse"]["properties"]["covariance_m2"];
    assert_eq!(
        (cov["minItems"].as_u64(), cov["maxItems"].as_u64()),
        (Some(3), Some(3))
    );
    assert_eq!(cov["items"]["maxItems"].as_u64(), Some(3), "{cov}");
    for schema in [
        "ObservationRequest",
        "PlacementRequest",
        "TransitionRequest",
        "VerificationRequest",
    ] {
        let sol = &s[schema]["properties"]["sol"];
        assert_eq!(
            (sol["minimum"].as_i64(), sol["maximum"].as_i64()),
            (Some(0), Some(epec::service::input::MAX_SOL)),
            "{schema}.sol"
        );
    }
    let batch = &s["ObservationBatchRequest"]["properties"]["observations"];
    assert_eq!(
        (batch["minItems"].as_u64(), batch["maxItems"].as_u64()),
        (Some(1), Some(epec::service::observations::MAX_BATCH as u64))
    );
    for schema in ["FkRequest", "IkRequest"] {
        assert_eq!(
            s[schema]["oneOf"].as_array().map(Vec::len),
            Some(2),
            "{schema}"
        );
    }
    let ik = operations(&doc)
        .into_iter()
        .find(|(p, _, _)| p == "/v1/geometry/ik")
        .expect("ik")
        .2;
    let shapes = &ik["responses"]["200"]["content"]["application/json"]["schema"]["oneOf"];
    assert_eq!(
        shapes.as_array().map(Vec::len),
        Some(2),
        "ik answers one solution or all"
    );
}

#[test]
fn the_workflow_is_linked_with_valid_example_bodies() {
    let doc = document();
    let by_id = |id: &str| {
        operations(&doc)
            .into_iter()
            .find(|(_, _, op)| op["operationId"] == id)
            .unwrap_or_else(|| panic!("no operation {id}"))
            .2
    };
    for (from, status, link, to) in [
        (
            "create_observation",
            "201",
            "GetObservation",
            "get_observation",
        ),
        ("create_placement", "201", "Approve", "approve"),
        ("approve", "200", "Uplink", "uplink"),
        ("uplink", "200", "Verify", "verify"),
    ] {
        let l = &by_id(from)["responses"][status]["links"][link];
        assert_eq!(l["operationId"], to, "{from} → {to}");
    }
    // The examples are the README's requests (the ones the walkthrough test runs).
    let body =
        |id: &str| by_id(id)["requestBody"]["content"]["application/json"]["example"].clone();
    assert_eq!(body("create_observation"), observation(698));
    let mut readme_plan = plan("");
    readme_plan["target"]["elevation_rad"] = json!(std::f64::consts::FRAC_PI_2);
    assert_eq!(body("create_placement"), readme_plan);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_status_the_server_answers_is_documented_for_its_operation() {
    let doc = document();
    let server = Serve::start();
    let api = server.api();
    let documented = |method: &str, template: &str| -> BTreeSet<String> {
        statuses(&doc["paths"][template][method])
    };
    // (method, documented path, concrete path, body, content type)
    let ok_plan = plan("doc");
    let cases: Vec<(&str, &str, String, Option<Value>)> = vec![
        ("get", "/v1/rovers", "/v1/rovers".into(), None),
        ("get", "/v1/rovers/{rover}", "/v1/rovers/nope".into(), None),
        (
            "get",
            "/v1/rovers/{rover}/corrections",
            "/v1/rovers/mer-b/corrections?limit=0".into(),
            None,
        ),
        (
            "get",
            "/v1/placements/{id}",
            "/v1/placements/77".into(),
            None,
        ),
        (
            "post",
            "/v1/rovers/{rover}/observations",
            "/v1/rovers/mer-b/observations".into(),
            Some(observation(698)),
        ),
        (
            "post",
            "/v1/rovers/{rover}/observations",
            "/v1/rovers/mer-b/observations".into(),
            Some(json!({"sol": -1})),
        ),
        (
            "post",
            "/v1/rovers/{rover}/cached-corrections",
            "/v1/rovers/mer-b/cached-corrections".into(),
            Some(json!({"fiducial": "turret", "stereo_pair": "front_hazcam",
                        "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0]})),
        ),
        (
            "get",
            "/v1/rovers/{rover}/cached-corrections",
            "/v1/rovers/mer-b/cached-corrections?limit=0".into(),
            None,
        ),
        (
            "get",
            "/v1/rovers/{rover}/cached-corrections/{id}",
            "/v1/rovers/mer-b/cached-corrections/77".into(),
            None,
        ),
        (
            "post",
            "/v1/rovers/{rover}/placements",
            "/v1/rovers/mer-b/placements".into(),
            Some(ok_plan.clone()),
        ),
        (
            "post",
            "/v1/placements/{id}/uplink",
            "/v1/placements/1/uplink".into(),
            Some(json!({"sol": 699, "comment": ""})),
        ),
        (
            "post",
            "/v1/placements/{id}/approve",
            "/v1/placements/1/approve".into(),
            Some(json!({"sol": 699, "comment": ""})),
        ),
        (
            "post",
            "/v1/placements/{id}/approve",
            "/v1/placements/1/approve".into(),
            Some(json!({"sol": 699, "comment": ""})),
        ),
        (
            "post",
            "/v1/geometry/ik",
            "/v1/geometry/ik".into(),
            Some(json!({"rover": "mer-b", "tool": "apxs", "all": true,
            "target": {"position_m": [1.023, -0.017, 0.345], "azimuth_rad": 0.0, "elevation_rad": std::f64::consts::FRAC_PI_2}})),
        ),
        (
            "post",
            "/v1/geometry/fk",
            "/v1/geometry/fk".into(),
            Some(json!({"tool": "turret", "joints_rad": [0.0, 0.0, 0.0, 0.0, 0.0]})),
        ),
        (
            "post",
            "/v1/tokens",
            "/v1/tokens".into(),
            Some(json!({"name": "viewer", "roles": ["viewer"]})),
        ),
        ("get", "/v1/audit", "/v1/audit?since=never".into(), None),
    ];
    let mut seen = BTreeSet::new();
    for (method, template, path, body) in cases {
        let url = server.url(&path);
        let mut req = if method == "get" {
            api.get(&url)
        } else {
            api.post(&url)
        };
        if let Some(b) = &body {
            req = req.json(b);
        }
        let st = req
            .send()
            .await
            .expect("request")
            .status()
            .as_u16()
            .to_string();
        assert!(
            documented(method, template).contains(&st),
            "{method} {path} answered {st}, which {template} does not document"
        );
        seen.insert(st.clone());
        // The same without a token, and with a token of the wrong role.
        let bare = reqwest::Client::new();
        let r = if method == "get" {
            bare.get(&url)
        } else {
            bare.post(&url)
        };
        let st = r
            .send()
            .await
            .expect("request")
            .status()
            .as_u16()
            .to_string();
        assert!(
            documented(method, template).contains(&st),
            "{method} {path} bare: {st}"
        );
        seen.insert(st);
    }
    // The wrong role.
    let r = api
        .post_as("viewer", server.url("/v1/rovers/mer-b/placements"))
        .json(&plan("viewer's"))
        .send()
        .await
        .expect("request");
    let st = r.status().as_u16().to_string();
    assert!(
        documented("post", "/v1/rovers/{rover}/placements").contains(&st),
        "{st}"
    );
    seen.insert(st);
    // Raw bodies: not JSON, not declared JSON.
    for (ct, body) in [("application/json", "{"), ("text/plain", "{}")] {
        let r = api
            .post(server.url("/v1/rovers/mer-b/observations"))
            .header("content-type", ct)
            .body(body)
            .send()
            .await
            .expect("request");
        let st = r.status().as_u16().to_string();
        assert!(
            documented("post", "/v1/rovers/{rover}/observations").contains(&st),
            "{ct}: {st}"
        );
        seen.insert(st);
    }
    // A spread of statuses was exercised, not one.
    for s in [
        "200", "201", "401", "403", "404", "409", "415", "400", "422",
    ] {
        assert!(seen.contains(s), "no request answered {s}: {seen:?}");
    }
}

/// Every `(path, node)` of a JSON tree, depth first.
fn nodes<'a>(v: &'a Value, path: String, out: &mut Vec<(String, &'a Value)>) {
    out.push((path.clone(), v));
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                nodes(x, format!("{path}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                nodes(x, format!("{path}/{i}"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn one_tag_per_resource_and_names_without_implementation_suffixes() {
    let doc = document();
    let tags: Vec<&str> = doc["tags"]
        .as_array()
        .expect("tags")
        .iter()
        .map(|t| t["name"].as_str().expect("name"))
        .collect();
    assert_eq!(
        tags,
        [
            "rovers",
            "observations",
            "corrections",
            "placements",
            "identifications",
            "cached corrections",
            "reports",
            "geometry",
            "tokens and audit",
            "service"
        ]
    );
    // The resource a path names decides its tag (the most specific match first).
    let resource = |path: &str| -> &str {
        for (part, tag) in [
            ("/cached-corrections", "cached corrections"),
            ("/identifications", "identifications"),
            ("/model-proposals", "identifications"),
            ("/reports/", "reports"),
            (".svg", "reports"),
            ("/review", "reports"),
            ("/corrections", "corrections"),
            ("/observations", "observations"),
            ("/placements", "placements"),
            ("/geometry/", "geometry"),
            ("/waypoints/", "geometry"),
            ("/tokens", "tokens and audit"),
            ("/audit", "tokens and audit"),
            ("/v1/rovers", "rovers"),
        ] {
            if path.contains(part) {
                return tag;
            }
        }
        "service"
    };
    for (path, method, op) in operations(&doc) {
        let tags = op["tags"].as_array().expect("tags");
        assert_eq!(tags.len(), 1, "{method} {path}: {tags:?}");
        assert_eq!(tags[0], resource(&path), "{method} {path}");
    }
    for name in doc["components"]["schemas"]
        .as_object()
        .expect("schemas")
        .keys()
    {
        for suffix in ["Dto", "Doc", "Record"] {
            assert!(!name.ends_with(suffix), "schema {name}");
        }
    }
}

#[test]
fn enumerations_are_named_schemas_whose_fields_list_all_their_values_or_none() {
    let doc = document();
    let schemas = doc["components"]["schemas"].as_object().expect("schemas");
    let enums: Vec<(&String, Vec<&str>)> = schemas
        .iter()
        .filter_map(|(name, s)| {
            s["enum"].as_array().map(|vs| {
                (
                    name,
                    vs.iter()
                        .map(|v| v.as_str().expect("a string value"))
                        .collect(),
                )
            })
        })
        .collect();
    assert!(enums.len() >= 19, "{} named enumerations", enums.len());
    let mut all = Vec::new();
    nodes(&doc, String::new(), &mut all);
    // No enumeration is written out inside a field: each is a schema of its own.
    for (path, node) in &all {
        if node.get("enum").is_some() {
            let top = path.split('/').take(4).collect::<Vec<_>>().join("/");
            assert!(
                path.starts_with("/components/schemas/") && path.matches('/').count() == 3,
                "an inline enum at {path} (under {top})"
            );
        }
    }
    for (name, values) in &enums {
        let description = schemas[name.as_str()]["description"]
            .as_str()
            .expect("description");
        let want = format!("#/components/schemas/{name}");
        let mut referenced = 0;
        for (path, node) in &all {
            let refers = node.get("$ref") == Some(&json!(want));
            if !refers {
                continue;
            }
            referenced += 1;
            // The field is the node holding the reference, or the one holding its
            // allOf/anyOf/items: its own description lists every value or none.
            let parts: Vec<&str> = path.split('/').collect();
            for up in 1..=3.min(parts.len() - 1) {
                let field = doc.pointer(&parts[..parts.len() - up].join("/"));
                let Some(text) = field
                    .and_then(|f| f.get("description"))
                    .and_then(Value::as_str)
                else {
                    continue;
                };
                let listed = values
                    .iter()
                    .filter(|v| text.contains(&format!("`{v}`")))
                    .count();
                assert!(
                    listed == 0 || listed == values.len(),
                    "{path}: its description lists {listed} of {name}'s {} values: {text}",
                    values.len()
                );
                break;
            }
        }
        assert!(referenced >= 1, "{name} is referenced by no field");
        for v in values {
            assert!(
                description.contains(&format!("`{v}`")),
                "{name}: {description}"
            );
        }
    }
}
