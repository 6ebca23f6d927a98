//! Waypoint completion by plane crossing through the CLI and the API: the same JSON in,
//! the same answer out, worked by hand from the rule `u·w ≤ 0` for N consecutive readings.

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::{Value, json};

use crate::common;

fn cli(input: &Value) -> (Option<i32>, Value, Value) {
    cli_text(&input.to_string())
}

fn cli_text(input: &str) -> (Option<i32>, Value, Value) {
    let mut child = Command::new(common::BIN)
        .args(["waypoint", "check"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("wait");
    let parse = |b: &[u8]| serde_json::from_slice(b).unwrap_or(Value::Null);
    (out.status.code(), parse(&out.stdout), parse(&out.stderr))
}

/// A square path: out 0.1 m along x, then 0.1 m along y, then back. Readings, by hand,
/// with N = 2: 0: x 0.05 (approaching); 1: x 0.1, exactly on the plane (crossed, run 1);
/// 2: x 0.098 (short: the run restarts); 3: x 0.101 with a 3 cm sideways error (crossed:
/// the plane ignores it, run 1); 4: x 0.1005 (run 2) → the first waypoint completes at 4.
/// The second waypoint's approach is +y from (0.1, 0, 0) and its readings start at 5: 5: y
/// 0.05; 6: y 0.1, on its plane (run 1); 7: y 0.11 (run 2) → completes at 7. The third
/// (back to the start) has no readings left.
fn square() -> Value {
    json!({
        "waypoints": [{"position_m": [0.1, 0.0, 0.0]}, {"position_m": [0.1, 0.1, 0.0]},
                      {"position_m": [0.0, 0.0, 0.0]}],
        "start_m": [0.0, 0.0, 0.0],
        "consecutive": 2,
        "measurements": [
            {"position_m": [0.05, 0.0, 0.0]}, {"position_m": [0.1, 0.0, 0.0]},
            {"position_m": [0.098, 0.0, 0.0]}, {"position_m": [0.101, 0.03, 0.0]},
            {"position_m": [0.1005, -0.01, 0.0]},
            {"position_m": [0.1, 0.05, 0.0]}, {"position_m": [0.1, 0.1, 0.0]},
            {"position_m": [0.099, 0.11, 0.0]}
        ]
    })
}

fn expected_square() -> Value {
    json!({"waypoints": [
        {"achieved": true, "measurement_index": 4},
        {"achieved": true, "measurement_index": 7},
        {"achieved": false, "measurement_index": null}]})
}

#[test]
fn the_cli_reports_each_waypoint_by_the_plane_rule() {
    let (code, out, err) = cli(&square());
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out, expected_square());
    // A rotation bound: readings 1 and 2 cross but 1 is turned 0.02 rad about z.
    let (c, s) = (0.02f64.cos(), 0.02f64.sin());
    let turned = json!([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]);
    let eye = json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let bounded = json!({
        "waypoints": [{"position_m": [0.1, 0.0, 0.0], "rotation_tolerance_rad": 0.01}],
        "start_m": [0.0, 0.0, 0.0], "consecutive": 2,
        "measurements": [
            {"position_m": [0.11, 0.0, 0.0], "rotation": turned},
            {"position_m": [0.11, 0.0, 0.0], "rotation": eye},
            {"position_m": [0.11, 0.0, 0.0], "rotation": eye}]});
    let (code, out, _) = cli(&bounded);
    assert_eq!(code, Some(0));
    assert_eq!(out["waypoints"][0]["measurement_index"], 2);
    // u = 0 (a waypoint at the start), a bad N, a non-rotation: exit 2 with a problem.
    let mut zero = square();
    zero["waypoints"][0]["position_m"] = json!([0.0, 0.0, 0.0]);
    let mut n0 = square();
    n0["consecutive"] = json!(0);
    let mut reflect = bounded.clone();
    reflect["measurements"][0]["rotation"] =
        json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
    // JSON has no NaN or infinity: a string stands for one and is refused by type, an
    // exponent past f64 by range. Finite positions 2e308 apart overflow `u·w` to ∞ and
    // are refused too, naming the pair (not answered as "not achieved").
    let mut nan = square();
    nan["start_m"] = json!([0.0, "NaN", 0.0]);
    let mut far = square();
    far["start_m"] = json!([-1e308, 0.0, 0.0]);
    far["waypoints"][0]["position_m"] = json!([1e308, 0.0, 0.0]);
    for (bad, what) in [
        (zero, "approach"),
        (n0, "consecutive"),
        (reflect, "reflection"),
        (nan, "expected f64"),
        (far, "waypoint 0 against measurement 0: u·w is not finite"),
    ] {
        let (code, out, err) = cli(&bad);
        assert_eq!(code, Some(2), "{what}: {out}");
        assert!(
            err["detail"].as_str().is_some_and(|d| d.contains(what)),
            "{what}: {err}"
        );
    }
    let huge = square().to_string().replacen(
        "\"start_m\":[0.0,0.0,0.0]",
        "\"start_m\":[0.0,1e999,0.0]",
        1,
    );
    assert!(huge.contains("1e999"), "{huge}");
    let (code, out, err) = cli_text(&huge);
    assert_eq!(code, Some(2), "{out}");
    assert!(
        err["detail"]
            .as_str()
            .is_some_and(|d| d.contains("out of range")),
        "{err}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_api_answers_what_the_cli_answers() {
    let server = common::Serve::start();
    let api = server.api();
    let r = api
        .post(server.url("/v1/waypoints/check"))
        .json(&square())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.expect("json");
    assert_eq!(v, expected_square());
    let mut zero = square();
    zero["waypoints"][1]["position_m"] = json!([0.1, 0.0, 0.0]);
    let r = api
        .post(server.url("/v1/waypoints/check"))
        .json(&zero)
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 422);
    let p: Value = r.json().await.expect("problem");
    assert!(
        p["detail"]
            .as_str()
            .is_some_and(|d| d.contains("waypoint 1")),
        "{p}"
    );
}
