//! Reports against a running service and from the CLI: the degradation report and its
//! plot, the field plot, the exports, the locality plot.

use std::process::Command;

use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::Vector3;
use serde_json::{Value, json};

use crate::common;

/// Sol of the step put into the test data.
const STEP_SOL: i64 = 130;

/// An observation whose pixels show the fiducial at `p_kin − c`, with the joints moved a
/// little per index so that anchors differ.
fn observation(sol: i64, i: usize, c: Vector3<f64>) -> Value {
    let arm = builtin_rover("mer-b").expect("rover").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let q = [
        0.05 + 0.004 * (i % 5) as f64,
        0.45 + 0.004 * (i / 5 % 5) as f64,
        1.05,
        0.05,
        0.0,
    ];
    let p = arm.forward("turret", &q).expect("fk").position_m - c;
    let lp = l.project_point(&p).expect("left");
    let rp = r.project_point(&p).expect("right");
    json!({"sol": sol, "fiducial": "turret", "joints_rad": q, "stereo_pair": "front_hazcam",
           "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]})
}

/// 3 vectors a sol on sols 100..160: Table 3's vector, then 2 mm longer from
/// [`STEP_SOL`] on, with a deterministic ±0.2 mm wobble so the fits have residuals.
pub(crate) fn drift_batch() -> Value {
    let base = Vector3::new(-0.00499736, -0.00470137, -0.00100508);
    let unit = base.normalize();
    let mut items = Vec::new();
    let mut i = 0;
    for sol in 100..160 {
        for _ in 0..3 {
            let wobble = 0.0002 * ((i * 7919 % 11) as f64 / 5.0 - 1.0);
            let step = if sol >= STEP_SOL { 0.002 } else { 0.0 };
            items.push(observation(sol, i, base + unit * (step + wobble)));
            i += 1;
        }
    }
    json!({ "observations": items })
}

async fn get(api: &common::Api, url: &str) -> (u16, String, String) {
    let r = api.get(url).send().await.expect("get");
    let status = r.status().as_u16();
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    (status, ct, r.text().await.expect("body"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reports_plots_and_exports_from_the_service_and_the_cli() {
    let keep = tempfile::tempdir().expect("dir");
    let db = keep.path().join("epec.db");
    let server = common::Serve::start_on(&db, &[]).expect("serve");
    let api = server.api();
    let r = api
        .post(server.url("/v1/rovers/mer-b/observations/batch"))
        .json(&drift_batch())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let batch: Value = r.json().await.expect("json");
    let items = batch["items"].as_array().expect("items");
    assert_eq!(items.len(), 180);
    assert!(items.iter().all(|o| o["accepted"] == true), "all accepted");

    // The report finds the 2 mm step at its sol (the per-sol medians have ±0.2 mm of
    // wobble, so the split is unambiguous), and names the versions it read.
    let (st, ct, text) = get(&api, &server.url("/v1/rovers/mer-b/reports/degradation")).await;
    assert_eq!(st, 200, "{text}");
    assert!(ct.starts_with("application/json"));
    let rep: Value = serde_json::from_str(&text).expect("json");
    let change = &rep["overall"]["change"];
    assert_eq!(change["kind"], "step", "{change}");
    let sol = change["sol"].as_i64().expect("sol");
    assert!((sol - STEP_SOL).abs() <= 5, "{sol}");
    assert!((change["shift_mm"].as_f64().expect("shift") - 2.0).abs() < 0.3);
    assert!(rep["overall"]["trend"]["slope_mm_per_100_sols"].is_number());
    assert_eq!(
        rep["overall"]["trend"]["ci_mm_per_100_sols"]
            .as_array()
            .map(Vec::len),
        Some(2)
    );
    assert!(
        rep["overall"]["alerts"]
            .as_array()
            .expect("alerts")
            .iter()
            .any(|a| a["kind"] == "change" && a["cell"].is_null())
    );
    assert_eq!(
        rep["versions"],
        json!({"arm_model_versions": [1], "stereo_pairs": [{"name": "front_hazcam", "version": 1}]})
    );
    assert_eq!(rep["overall"]["vectors"], 180);
    assert_eq!(rep["overall"]["per_sol"].as_array().map(Vec::len), Some(60));
    let cells = rep["cells"].as_array().expect("cells");
    assert!(!cells.is_empty());
    let cell_vectors: i64 = cells
        .iter()
        .map(|c| c["vectors"].as_i64().expect("n"))
        .sum();
    assert_eq!(cell_vectors, 180, "every vector in exactly one cell");
    for c in cells {
        assert!(c["key"].is_i64() && c["centre_m"].as_array().map(Vec::len) == Some(3));
    }
    // Filters: another tool has no vectors (a report of nothing, not an error); a sol
    // range before the step has no change; a bad setting is a 422.
    let (st, _, text) = get(
        &api,
        &server.url("/v1/rovers/mer-b/reports/degradation?tool=apxs"),
    )
    .await;
    assert_eq!(st, 200);
    let none: Value = serde_json::from_str(&text).expect("json");
    assert_eq!(none["overall"]["vectors"], 0);
    assert_eq!(
        none["overall"]["trend"]["slope_mm_per_100_sols"],
        Value::Null
    );
    let (_, _, text) = get(
        &api,
        &server.url("/v1/rovers/mer-b/reports/degradation?sol_max=125&threshold_mm=5"),
    )
    .await;
    let early: Value = serde_json::from_str(&text).expect("json");
    assert_eq!(
        early["overall"]["change"]["sol"],
        Value::Null,
        "{}",
        early["overall"]["change"]
    );
    assert_eq!(early["settings"]["threshold_mm"], 5.0);
    // Table 3's vector is 6.9 mm: above a 5 mm threshold.
    let level = early["overall"]["alerts"]
        .as_array()
        .expect("alerts")
        .iter()
        .find(|a| a["kind"] == "level")
        .expect("level alert");
    assert_eq!(level["threshold"], 5.0);
    assert_eq!(level["sol"], 125);
    for bad in [
        "cell_m=0",
        "threshold_mm=-1",
        "sol_min=9&sol_max=3",
        "recent_sols=0",
        "bogus=1",
    ] {
        let (st, ct, text) = get(
            &api,
            &server.url(&format!("/v1/rovers/mer-b/reports/degradation?{bad}")),
        )
        .await;
        assert_eq!(st, 422, "{bad}: {text}");
        assert!(ct.starts_with("application/problem+json"), "{bad}");
    }
    let (st, _, _) = get(&api, &server.url("/v1/rovers/nope/reports/degradation")).await;
    assert_eq!(st, 404);

    // The plot: SVG, with labelled axes and the change marked.
    let (st, ct, svg) = get(
        &api,
        &server.url("/v1/rovers/mer-b/reports/degradation.svg"),
    )
    .await;
    assert_eq!(st, 200);
    assert_eq!(ct, "image/svg+xml");
    assert!(
        svg.starts_with("<svg") && svg.contains("width=\"800\""),
        "{}",
        &svg[..100.min(svg.len())]
    );
    for text in [
        "sol",
        "magnitude (mm)",
        "x component (mm)",
        "change from sol",
        "Theil-Sen",
    ] {
        assert!(svg.contains(text), "{text}");
    }
    let key = cells[0]["key"].as_i64().expect("key");
    let (st, _, svg) = get(
        &api,
        &server.url(&format!(
            "/v1/rovers/mer-b/reports/degradation.svg?cell={key}"
        )),
    )
    .await;
    assert_eq!(st, 200);
    assert!(svg.contains(&format!("cell {key}")));
    let (st, _, _) = get(
        &api,
        &server.url("/v1/rovers/mer-b/reports/degradation.svg?cell=1"),
    )
    .await;
    assert_eq!(st, 404);
    let (st, ct, svg) = get(
        &api,
        &server.url("/v1/rovers/mer-b/corrections/field.svg?sol_min=100"),
    )
    .await;
    assert_eq!(st, 200);
    assert_eq!(ct, "image/svg+xml");
    assert!(
        svg.contains("180 vectors, sols 100 to 159")
            && svg.contains("rover y (m)")
            && svg.contains(" mm"),
        "field"
    );

    // Exports: the whole history as CSV and JSON lines, value for value the JSON history.
    let (_, _, page) = get(&api, &server.url("/v1/rovers/mer-b/corrections?limit=1000")).await;
    let page: Value = serde_json::from_str(&page).expect("json");
    let history = page["items"].as_array().expect("items");
    let r = api
        .get(server.url("/v1/rovers/mer-b/corrections"))
        .header("accept", "text/csv")
        .send()
        .await
        .expect("csv");
    assert_eq!(r.status(), 200);
    assert!(
        r.headers()["content-type"]
            .to_str()
            .expect("ct")
            .starts_with("text/csv")
    );
    let csv = r.text().await.expect("text");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header[0], "correction_id");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 180);
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    for (row, item) in rows.iter().zip(history) {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[col("correction_id")], item["id"].to_string());
        for (i, axis) in ["cx_m", "cy_m", "cz_m"].into_iter().enumerate() {
            let v: f64 = row[col(axis)].parse().expect("number");
            assert_eq!(
                v.to_bits(),
                item["correction_m"][i].as_f64().expect("c").to_bits(),
                "{axis}"
            );
        }
        assert_eq!(row[col("fiducial")], "turret");
        assert_eq!(row[col("stereo_pair")], "front_hazcam");
        let gap: f64 = row[col("ray_gap_m")].parse().expect("gap");
        assert!(gap.is_finite() && gap >= 0.0);
    }
    let (st, ct, jsonl) = get(
        &api,
        &server.url("/v1/rovers/mer-b/corrections?format=jsonl&sol_min=150"),
    )
    .await;
    assert_eq!(st, 200);
    assert_eq!(ct, "application/x-ndjson");
    let lines: Vec<Value> = jsonl
        .lines()
        .map(|l| serde_json::from_str(l).expect("line"))
        .collect();
    assert_eq!(lines.len(), 30);
    assert!(
        lines
            .iter()
            .all(|l| l["sol"].as_i64().is_some_and(|s| s >= 150))
    );
    let (st, _, _) = get(
        &api,
        &server.url("/v1/rovers/mer-b/corrections?format=csv&limit=5"),
    )
    .await;
    assert_eq!(st, 422);
    let (st, _, _) = get(&api, &server.url("/v1/rovers/mer-b/corrections?format=xml")).await;
    assert_eq!(st, 422);

    // The locality plot of a plan.
    let r = api
        .post(server.url("/v1/rovers/mer-b/placements"))
        .json(&common::plan("locality"))
        .send()
        .await
        .expect("plan");
    assert_eq!(r.status(), 201);
    let plan: Value = r.json().await.expect("json");
    let (st, ct, svg) = get(
        &api,
        &server.url(&format!("/v1/placements/{}/locality.svg", plan["id"])),
    )
    .await;
    assert_eq!(st, 200);
    assert_eq!(ct, "image/svg+xml");
    assert!(svg.contains("this plan") && svg.contains("distance from the reused vector (mm)"));
    let (st, _, _) = get(&api, &server.url("/v1/placements/999/locality.svg")).await;
    assert_eq!(st, 404);

    // Through review to a verification: the review page then shows the verification and
    // the whole history with its actors.
    let id = plan["id"].as_i64().expect("id");
    for step in ["approve", "uplink"] {
        let r = api
            .post(server.url(&format!("/v1/placements/{id}/{step}")))
            .json(&json!({"sol": 699, "comment": format!("{step} ok")}))
            .send()
            .await
            .expect(step);
        assert_eq!(r.status(), 200, "{step}");
    }
    let q: Vec<f64> = plan["joints_rad"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|v| v.as_f64().expect("joint"))
        .collect();
    let c = &plan["correction"]["vector_m"];
    let c = Vector3::new(
        c[0].as_f64().expect("x"),
        c[1].as_f64().expect("y"),
        c[2].as_f64().expect("z"),
    );
    // The cameras see the fiducial where the plan's own correction says it is: the tool
    // is then on the target (final error ~0, verified).
    let arm = builtin_rover("mer-b").expect("rover").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("pair");
    let p = arm.forward("turret", &q).expect("fk").position_m - c;
    let (lp, rp) = (
        l.project_point(&p).expect("left"),
        r.project_point(&p).expect("right"),
    );
    let r = api
        .post(server.url(&format!("/v1/placements/{id}/verification")))
        .json(&json!({"sol": 701, "fiducial": "turret", "joints_rad": q, "stereo_pair": "front_hazcam",
                      "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]}))
        .send()
        .await
        .expect("verify");
    assert_eq!(r.status(), 201);
    let verification: Value = r.json().await.expect("json");
    assert_eq!(verification["status"], "verified", "{verification}");
    let (st, _, page) = get(&api, &server.url(&format!("/v1/placements/{id}/review"))).await;
    assert_eq!(st, 200);
    assert!(
        page.contains("<table id=\"verifications\">"),
        "a verification table"
    );
    assert!(page.contains("class=\"t ok\">verified</td>"), "its status");
    for who in ["planner", "reviewer", "operator", "verifier"] {
        assert!(
            page.contains(&format!("<td class=\"t\">{who}</td>")),
            "{who} in the history"
        );
    }
    // The verification's own vector (sol 701) is in the report now; the CLI below must
    // answer this one.
    let (_, _, text) = get(&api, &server.url("/v1/rovers/mer-b/reports/degradation")).await;
    let rep: Value = serde_json::from_str(&text).expect("json");
    assert_eq!(rep["overall"]["vectors"], 181);

    // The CLI on the same file (once the service has let it go) answers the same report,
    // and writes the plots.
    server.kill();
    // EPEC_KEEP_DB keeps the file for a look (the README's report was made from it).
    if let Ok(keep_as) = std::env::var("EPEC_KEEP_DB") {
        let out = Command::new(common::BIN)
            .args(["backup", "--db"])
            .arg(&db)
            .arg("--out")
            .arg(keep_as)
            .output()
            .expect("backup");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = Command::new(common::BIN)
        .args(["report", "degradation", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b"])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(cli, rep, "the CLI and the API answer the same report");
    let dir = tempfile::tempdir().expect("dir");
    let out = Command::new(common::BIN)
        .args(["report", "degradation", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b", "--out"])
        .arg(dir.path())
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["degradation.json", "degradation.svg", "field.svg"] {
        let text = std::fs::read_to_string(dir.path().join(f)).expect(f);
        assert!(!text.is_empty(), "{f}");
    }
    let out = Command::new(common::BIN)
        .args(["report", "review", "--db"])
        .arg(&db)
        .args(["--placement", &plan["id"].to_string(), "--out"])
        .arg(dir.path())
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(dir.path().join(format!("review-{}.html", plan["id"])))
        .expect("page");
    assert!(
        page.starts_with("<!DOCTYPE html>") && page.contains(&format!("Placement {}", plan["id"]))
    );
    let svg = std::fs::read_to_string(dir.path().join(format!("locality-{}.svg", plan["id"])))
        .expect("plot");
    assert!(svg.contains("this plan"));
    let out = Command::new(common::BIN)
        .args(["report", "review", "--db"])
        .arg(&db)
        .args(["--placement", "999", "--out"])
        .arg(dir.path())
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2), "an unknown placement");
    let out = Command::new(common::BIN)
        .args(["history", "--db"])
        .arg(&db)
        // The API's CSV was read before the verification added a vector on sol 701.
        .args(["--rover", "mer-b", "--format", "csv", "--sol-max", "160"])
        .output()
        .expect("run");
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        csv,
        "the CLI export is the API's"
    );
    let out = Command::new(common::BIN)
        .args(["report", "degradation", "--db"])
        .arg(&db)
        .args(["--rover", "mer-b", "--cell-m", "0"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let p: Value = serde_json::from_slice(&out.stderr).expect("problem");
    assert!(
        p["detail"].as_str().is_some_and(|d| d.contains("cell_m")),
        "{p}"
    );
}
