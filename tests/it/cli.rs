//! Integration tests of the built `epec` binary: outputs, exit codes and JSON problems.

use std::io::Write;
use std::process::{Command, Output, Stdio};

use serde_json::{Value, json};

const BIN: &str = env!("CARGO_BIN_EXE_epec");
const HAZ_L: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/mer-b/front_hazcam_left.cahvore"
);
const HAZ_R: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/mer-b/front_hazcam_right.cahvore"
);
const NAV_L: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/mer-b/navcam_left.cahvor"
);

fn run(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn epec");
    if let Some(text) = stdin {
        child
            .stdin
            .take()
            .expect("stdin")
            .write_all(text.as_bytes())
            .expect("write stdin");
    }
    drop(child.stdin.take());
    child.wait_with_output().expect("wait")
}

fn ok_json(args: &[&str], stdin: Option<&str>) -> Value {
    let out = run(args, stdin);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// Run, expect `code`, and return the JSON problem printed on stderr.
fn problem(args: &[&str], stdin: Option<&str>, code: i32) -> Value {
    let out = run(args, stdin);
    assert_eq!(
        out.status.code(),
        Some(code),
        "stdout {} stderr {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty(), "nothing on stdout on failure");
    let p: Value = serde_json::from_slice(&out.stderr).expect("stderr is a JSON problem");
    for key in ["type", "title", "detail"] {
        assert!(p[key].is_string(), "problem lacks {key}: {p}");
    }
    p
}

fn arr(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn camera_project_then_unproject_round_trips_through_the_binary() {
    let p = ok_json(
        &[
            "camera",
            "project",
            "--model",
            HAZ_L,
            "--point",
            "1.2,-0.1,0.5",
        ],
        None,
    );
    let px = arr(&p["pixel"]);
    assert!(p["range_m"].as_f64().expect("range") > 0.0);
    let j = p["jacobian_px_per_m"].as_array().expect("jacobian");
    assert_eq!(j.len(), 2);
    assert_eq!(arr(&j[0]).len(), 3);
    let pixel = format!("{},{}", px[0], px[1]);
    let r = ok_json(
        &["camera", "unproject", "--model", HAZ_L, "--pixel", &pixel],
        None,
    );
    let (o, d) = (arr(&r["origin_m"]), arr(&r["direction"]));
    // The point lies on the printed ray.
    let v: Vec<f64> = [1.2 - o[0], -0.1 - o[1], 0.5 - o[2]].to_vec();
    let t: f64 = v.iter().zip(&d).map(|(a, b)| a * b).sum();
    let off: f64 = v
        .iter()
        .zip(&d)
        .map(|(a, b)| (a - t * b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(off < 1e-9, "point is {off} m off the ray");
}

#[test]
fn negative_numbers_after_flags_parse() {
    // (−1, 0.5, 0.2) is behind the navcam: parsing succeeds and the computation refuses.
    let p = problem(
        &[
            "camera",
            "project",
            "--model",
            NAV_L,
            "--point",
            "-1,0.5,0.2",
        ],
        None,
        3,
    );
    assert_eq!(p["type"], "urn:epec:problem:behind-camera");
    let r = ok_json(
        &[
            "camera",
            "unproject",
            "--model",
            NAV_L,
            "--pixel",
            "-0.4,-0.25",
        ],
        None,
    );
    assert_eq!(r["in_image"], true);
    let fk = ok_json(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-b",
            "--tool",
            "mi",
            "--joints",
            "-0.5,-1,-2,-0.1,-3",
        ],
        None,
    );
    assert!(fk["position_m"].is_array());
}

#[test]
fn camera_info_prints_kind_dimensions_and_internal_parameters() {
    let p = ok_json(&["camera", "info", "--model", HAZ_L], None);
    assert_eq!(p["kind"], "cahvore");
    assert_eq!(p["cahvore_type"], 3);
    assert_eq!(p["linearity"], 0.37);
    assert_eq!(arr(&p["dimensions_px"]), vec![1024.0, 1024.0]);
    // hs = |A×H| computed by hand from the file's A and H.
    let (a, h): ([f64; 3], [f64; 3]) =
        ([0.703447, -0.005161, 0.710729], [351.362, 452.204, 353.494]);
    let c = [
        a[1] * h[2] - a[2] * h[1],
        a[2] * h[0] - a[0] * h[2],
        a[0] * h[1] - a[1] * h[0],
    ];
    let hs = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    assert!((p["hs_px"].as_f64().expect("hs") - hs).abs() < 1e-9);
}

#[test]
fn behind_the_camera_exits_3_and_bad_input_exits_2() {
    let p = problem(
        &["camera", "project", "--model", NAV_L, "--point", "-1,0,0"],
        None,
        3,
    );
    assert_eq!(p["type"], "urn:epec:problem:behind-camera");
    assert!(p["range_m"].as_f64().expect("range") < 0.0);
    // Behind the rover, 130° off the fisheye hazcam's axis: outside its valid field.
    let p = problem(
        &["camera", "project", "--model", HAZ_L, "--point", "-1,0,0"],
        None,
        3,
    );
    assert_eq!(p["type"], "urn:epec:problem:angle-out-of-bounds");
    problem(
        &["camera", "project", "--model", HAZ_L, "--point", "1,2"],
        None,
        2,
    );
    problem(
        &["camera", "project", "--model", HAZ_L, "--point", "1,nan,2"],
        None,
        2,
    );
    problem(
        &[
            "camera",
            "project",
            "--model",
            "/nonexistent/file",
            "--point",
            "1,2,3",
        ],
        None,
        2,
    );
    problem(&["camera", "frobnicate"], None, 2);
}

#[test]
fn a_malformed_model_file_names_its_line() {
    let dir = tempdir();
    let path = dir.join("bad.cahvor");
    std::fs::write(&path, "Model = CAHVOR\nC = 1 2 3\nA = 1 0 x\n").expect("write");
    let p = problem(
        &["camera", "info", "--model", path.to_str().expect("utf-8")],
        None,
        2,
    );
    assert_eq!(p["line"], 3);
    assert!(p["detail"].as_str().expect("detail").contains("line 3"));
}

/// This thread's scratch folder. The process id alone repeats once ids wrap around, and
/// a folder left by an earlier run then held its database (a token "already exists"), so
/// the name also carries when this test process started.
fn tempdir() -> std::path::PathBuf {
    static STARTED_NS: std::sync::OnceLock<u128> = std::sync::OnceLock::new();
    let started = STARTED_NS.get_or_init(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    });
    let dir = std::env::temp_dir().join(format!(
        "epec-cli-{}-{started}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).expect("mkdir");
    dir
}

#[test]
fn stereo_triangulate_recovers_a_projected_point() {
    let truth = [1.1, 0.05, 0.45];
    let point = format!("{},{},{}", truth[0], truth[1], truth[2]);
    let l = arr(&ok_json(
        &["camera", "project", "--model", HAZ_L, "--point", &point],
        None,
    )["pixel"]);
    let r = arr(&ok_json(
        &["camera", "project", "--model", HAZ_R, "--point", &point],
        None,
    )["pixel"]);
    let t = ok_json(
        &[
            "stereo",
            "triangulate",
            "--left",
            HAZ_L,
            "--right",
            HAZ_R,
            "--left-pixel",
            &format!("{},{}", l[0], l[1]),
            "--right-pixel",
            &format!("{},{}", r[0], r[1]),
            "--sigma-px",
            "0.5",
        ],
        None,
    );
    let p = arr(&t["point_m"]);
    let err: f64 = p
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(err < 1e-9, "error {err}");
    assert!(t["ray_gap_m"].as_f64().expect("gap") < 1e-9);
    assert!(t["convergence_angle_rad"].as_f64().expect("angle") > 0.05);
    let cov = t["covariance_m2"].as_array().expect("cov");
    assert_eq!(cov.len(), 3);
    let diag: Vec<f64> = (0..3).map(|i| arr(&cov[i])[i]).collect();
    assert!(diag.iter().all(|d| *d > 0.0));
}

#[test]
fn stereo_rejects_parallel_rays_with_exit_3() {
    let p = problem(
        &[
            "stereo",
            "triangulate",
            "--left",
            HAZ_L,
            "--right",
            HAZ_L,
            "--left-pixel",
            "500,500",
            "--right-pixel",
            "500,500",
        ],
        None,
        3,
    );
    assert_eq!(p["type"], "urn:epec:problem:parallel-rays");
}

#[test]
fn pose_average_reads_stdin_and_averages_antipodal_rotations_to_a_half_turn() {
    let a = 170f64.to_radians();
    let (c, s) = (a.cos(), a.sin());
    let input = format!(
        r#"{{"poses":[{{"rotation":[[{c},{m},0],[{s},{c},0],[0,0,1]],"translation_m":[0,0,1]}},{{"rotation":[[{c},{s},0],[{m},{c},0],[0,0,1]],"translation_m":[0,0,3]}}]}}"#,
        m = -s
    );
    let out = ok_json(&["pose", "average"], Some(&input));
    let r = out["pose"]["rotation"].as_array().expect("rotation");
    assert!(
        (arr(&r[0])[0] + 1.0).abs() < 1e-9,
        "r00 = {}",
        arr(&r[0])[0]
    );
    assert!((arr(&r[1])[1] + 1.0).abs() < 1e-9);
    assert!(out["iterations"].as_u64().expect("iterations") >= 1);
}

#[test]
fn pose_average_rejects_matrices_that_are_not_rotations() {
    let input = r#"{"poses":[{"rotation":[[1,0.01,0],[0,1,0],[0,0,1]],"translation_m":[0,0,0]}]}"#;
    let p = problem(&["pose", "average"], Some(input), 2);
    assert!(p["detail"].as_str().expect("detail").contains("rotation"));
    let reflection =
        r#"{"poses":[{"rotation":[[1,0,0],[0,1,0],[0,0,-1]],"translation_m":[0,0,0]}]}"#;
    problem(&["pose", "average"], Some(reflection), 2);
    problem(&["pose", "average"], Some(r#"{"poses":[]}"#), 2);
    problem(&["pose", "average"], Some("not json"), 2);
}

#[test]
fn pose_fit_recovers_a_translation_of_coplanar_corners() {
    let input = r#"{"model_points_m":[[0,0,0],[0.05,0,0],[0.05,0.05,0],[0,0.05,0]],
                    "observed_points_m":[[1,2,3],[1.05,2,3],[1.05,2.05,3],[1,2.05,3]]}"#;
    let out = ok_json(&["pose", "fit"], Some(input));
    let t = arr(&out["pose"]["translation_m"]);
    assert!((t[0] - 1.0).abs() < 1e-12 && (t[1] - 2.0).abs() < 1e-12 && (t[2] - 3.0).abs() < 1e-12);
    assert!(out["rms_residual_m"].as_f64().expect("rms") < 1e-12);
    assert_eq!(arr(&out["residuals_m"]).len(), 4);
    problem(
        &["pose", "fit"],
        Some(r#"{"model_points_m":[[0,0,0]],"observed_points_m":[[0,0,0]]}"#),
        2,
    );
}

#[test]
fn arm_fk_at_zero_matches_the_hand_computed_turret_position() {
    let out = ok_json(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-b",
            "--tool",
            "turret",
            "--joints",
            "0,0,0,0,0",
        ],
        None,
    );
    let p = arr(&out["position_m"]);
    // (a1 + a2 + a3, −d4, d1 + d5) + base, from the DH table in docs/arm.md.
    let expected = [
        0.746344 + 0.562450,
        0.098924 - 0.159900,
        -0.028637 - 0.186540,
    ];
    for k in 0..3 {
        assert!((p[k] - expected[k]).abs() < 1e-12, "{p:?}");
    }
    assert!(out["azimuth_rad"].is_number() && out["elevation_rad"].is_number());
    problem(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-b",
            "--tool",
            "nope",
            "--joints",
            "0,0,0,0,0",
        ],
        None,
        2,
    );
    problem(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-z",
            "--tool",
            "mi",
            "--joints",
            "0,0,0,0,0",
        ],
        None,
        2,
    );
    problem(
        &[
            "arm", "fk", "--rover", "mer-b", "--tool", "mi", "--joints", "0,0,0,0",
        ],
        None,
        2,
    );
}

#[test]
fn arm_ik_round_trips_fk_and_lists_all_solutions() {
    let fk = ok_json(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-a",
            "--tool",
            "apxs",
            "--joints",
            "0.3,-0.2,1.1,-0.4,0.7",
        ],
        None,
    );
    let p = arr(&fk["position_m"]);
    let target = format!(
        "{},{},{},{},{}",
        p[0], p[1], p[2], fk["azimuth_rad"], fk["elevation_rad"]
    );
    let ik = ok_json(
        &[
            "arm",
            "ik",
            "--rover",
            "mer-a",
            "--tool",
            "apxs",
            "--target",
            &target,
            "--seed",
            "0.3,-0.2,1.1,-0.4,0.7",
        ],
        None,
    );
    let q = arr(&ik["joints_rad"]);
    for (a, b) in q.iter().zip([0.3, -0.2, 1.1, -0.4, 0.7]) {
        assert!((a - b).abs() < 1e-8, "{q:?}");
    }
    assert!(ik["position_residual_m"].as_f64().expect("res") <= 1e-9);
    assert!(ik["pointing_residual_rad"].as_f64().expect("res") <= 1e-9);
    let all = ok_json(
        &[
            "arm", "ik", "--rover", "mer-a", "--tool", "apxs", "--target", &target, "--all",
        ],
        None,
    );
    assert!(all["solutions"].as_array().expect("solutions").len() >= 2);
}

#[test]
fn arm_ik_all_with_a_seed_lists_every_branch_nearest_the_seed_first() {
    let q0 = [0.3, -0.2, 1.1, -0.4, 0.7];
    let seed = "0.3,-0.2,1.1,-0.4,0.7";
    let fk = ok_json(
        &[
            "arm", "fk", "--rover", "mer-a", "--tool", "apxs", "--joints", seed,
        ],
        None,
    );
    let p = arr(&fk["position_m"]);
    let target = format!(
        "{},{},{},{},{}",
        p[0], p[1], p[2], fk["azimuth_rad"], fk["elevation_rad"]
    );
    let base = [
        "arm", "ik", "--rover", "mer-a", "--tool", "apxs", "--target", &target, "--all",
    ];
    let plain = ok_json(&base, None);
    let mut args = base.to_vec();
    args.extend(["--seed", seed]);
    let seeded = ok_json(&args, None);
    let sols = seeded["solutions"].as_array().expect("solutions");
    // The seed is itself a solution, so it comes first with no joint change.
    assert_eq!(
        sols.len(),
        plain["solutions"].as_array().expect("plain").len()
    );
    let first = arr(&sols[0]["joints_rad"]);
    for (a, b) in first.iter().zip(q0) {
        assert!((a - b).abs() < 1e-8, "{first:?}");
    }
    assert_eq!(sols[0]["in_seed_branch"], json!(true));
    assert_eq!(sols[0]["branch"], seeded["seed_branch"]);
    // Every entry's change is its joints minus the seed, and the list is ordered by it.
    let mut last = 0.0;
    let mut other_branches = 0;
    for s in sols {
        let q = arr(&s["joints_rad"]);
        let dq = arr(&s["joint_change_rad"]);
        for k in 0..5 {
            assert!((q[k] - q0[k] - dq[k]).abs() < 1e-12);
        }
        let norm = dq.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            norm >= last - 1e-12,
            "not ordered by distance from the seed"
        );
        last = norm;
        if s["in_seed_branch"] == json!(false) {
            other_branches += 1;
        }
    }
    assert!(other_branches >= 1, "the list shows the other branches too");
    // The seed is checked, not ignored.
    let mut bad = base.to_vec();
    bad.extend(["--seed", "0.3,-0.2,1.1"]);
    problem(&bad, None, 2);
}

#[test]
fn arm_ik_unreachable_exits_3_with_its_residual() {
    let p = problem(
        &[
            "arm",
            "ik",
            "--rover",
            "mer-b",
            "--tool",
            "mi",
            "--target",
            "3,0,0,0,1",
        ],
        None,
        3,
    );
    assert_eq!(p["type"], "urn:epec:problem:ik-unreachable");
    assert!(p["position_residual_m"].as_f64().expect("residual") > 1.0);
}

#[test]
fn arm_ik_batch_writes_one_line_per_input_in_order() {
    let fk = ok_json(
        &[
            "arm",
            "fk",
            "--rover",
            "mer-b",
            "--tool",
            "mi",
            "--joints",
            "0.1,0.4,1.0,0.2,0.0",
        ],
        None,
    );
    let p = arr(&fk["position_m"]);
    let good = format!(
        r#"{{"target":[{},{},{},{},{}]}}"#,
        p[0], p[1], p[2], fk["azimuth_rad"], fk["elevation_rad"]
    );
    let input =
        format!("{good}\n{{\"target\":[3,0,0,0,1]}}\n\n{{\"target\":[1,2]}}\nnot json\n{good}\n");
    let mut args = vec!["arm", "ik", "--rover", "mer-b", "--tool", "mi", "--batch"];
    let out = run(&args, Some(&input));
    // Every line is answered, but three failed: exit 3 with the count on stderr.
    assert_eq!(out.status.code(), Some(3));
    let p: Value = serde_json::from_slice(&out.stderr).expect("a JSON problem");
    assert_eq!(p["type"], "urn:epec:problem:batch-incomplete");
    assert_eq!(
        (p["failed"].as_u64(), p["lines"].as_u64()),
        (Some(3), Some(5))
    );
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .expect("utf-8")
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect();
    assert_eq!(lines.len(), 5, "blank lines are not inputs");
    assert!(lines[0]["joints_rad"].is_array());
    assert_eq!(lines[1]["error"]["type"], "urn:epec:problem:ik-unreachable");
    assert_eq!(lines[2]["error"]["type"], "urn:epec:problem:invalid-input");
    assert_eq!(lines[3]["error"]["type"], "urn:epec:problem:invalid-input");
    assert_eq!(lines[4], lines[0]);
    // All lines good: exit 0.
    let out = run(&args, Some(&format!("{good}\n{good}\n")));
    assert_eq!(out.status.code(), Some(0));
    args.push("--all");
    problem(&args, Some(""), 2);
}

#[test]
fn help_exits_0() {
    let out = run(&["--help"], None);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("camera"));
}

#[test]
fn simulate_prints_json_of_the_documented_shape_and_writes_figures() {
    let dir = tempdir().join("sim");
    let out = ok_json(
        &[
            "simulate",
            "--sets",
            "Arm1,Cam1",
            "--members",
            "3",
            "--seed",
            "5",
            "--json",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        None,
    );
    let sets = out["sets"].as_array().expect("sets");
    assert_eq!(sets.len(), 2);
    assert_eq!(sets[0]["name"], "Arm1");
    assert_eq!(sets[0]["members"], 3);
    for key in ["before_mm", "after_mm"] {
        assert!(sets[0]["at_target"][key]["mean"].as_f64().expect("mean") >= 0.0);
        assert!(sets[0]["at_target"][key]["sd"].is_number());
    }
    for (fit, coeff) in [
        ("linear", "slope_mm_per_m"),
        ("quadratic", "coeff_mm_per_m2"),
    ] {
        for key in ["intercept_mm", coeff, "r2"] {
            assert!(sets[1]["locality"][fit][key].is_number(), "{fit}.{key}");
        }
    }
    assert!(out["elapsed_s"].as_f64().expect("elapsed") > 0.0);
    for file in [
        "simulation.json",
        "table2.md",
        "locality_samples.csv",
        "correction_field.csv",
        "error_vs_distance_arm1.svg",
        "correction_field_cam1.svg",
    ] {
        assert!(dir.join(file).metadata().expect(file).len() > 100, "{file}");
    }
    // Same seed, same numbers.
    let again = ok_json(
        &[
            "simulate",
            "--sets",
            "Arm1,Cam1",
            "--members",
            "3",
            "--seed",
            "5",
            "--json",
        ],
        None,
    );
    assert_eq!(again["sets"], out["sets"]);
}

#[test]
fn simulate_prints_a_markdown_table_and_rejects_unknown_sets() {
    let out = run(&["simulate", "--sets", "Arm1", "--members", "2"], None);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        text.contains("| Arm1 | 2 |") && text.contains("12.2 ± 0.7"),
        "{text}"
    );
    problem(&["simulate", "--sets", "Arm9"], None, 2);
    problem(&["simulate", "--members", "0"], None, 2);
}

#[test]
fn simulate_studies_the_operators_own_models_error_sets_and_grid() {
    let dir = tempdir().join("own-sim");
    std::fs::create_dir_all(&dir).expect("mkdir");
    let errors = dir.join("errors.json");
    std::fs::write(
        &errors,
        r#"{"sets": [{"name": "Exact"}, {"name": "Links 0.5 mm", "arm_length_mm": 0.5}]}"#,
    )
    .expect("write");
    let grid = dir.join("grid.json");
    std::fs::write(
        &grid,
        r#"{"x_m": [0.95, 1.05], "y_m": [-0.10, 0.0], "spacing_m": 0.05}"#,
    )
    .expect("write");
    let arm = concat!(env!("CARGO_MANIFEST_DIR"), "/models/mer-b/arm.json");
    let (e, g) = (
        errors.to_str().expect("utf-8"),
        grid.to_str().expect("utf-8"),
    );
    let files = ok_json(
        &[
            "simulate",
            "--errors",
            e,
            "--grid",
            g,
            "--arm-model",
            arm,
            "--left",
            HAZ_L,
            "--right",
            HAZ_R,
            "--members",
            "3",
            "--json",
        ],
        None,
    );
    assert_eq!(files["models"]["source"], "files");
    // A 3 × 3 lattice; the real CAHVORE hazcams see all of it 40 px inside the image.
    let targets = files["grid_targets"].as_u64().expect("count");
    assert!((1..=9).contains(&targets), "{targets}");
    let sets = files["sets"].as_array().expect("sets");
    assert_eq!(sets.len(), 2);
    assert_eq!(sets[0]["name"], "Exact");
    // No error in any model: nothing to correct, and the cameras see the tool exactly
    // where it is (to the IK and triangulation tolerances, far below a micrometre).
    assert!(
        sets[0]["at_target"]["before_mm"]["mean"]
            .as_f64()
            .expect("mean")
            < 1e-6
    );
    let before = sets[1]["at_target"]["before_mm"]["mean"]
        .as_f64()
        .expect("mean");
    let after = sets[1]["at_target"]["after_mm"]["mean"]
        .as_f64()
        .expect("mean");
    assert!(before > 0.1 && after < before, "{before} {after}");
    let ci = &sets[1]["at_target"]["before_mm"]["ci95"];
    assert!(ci[0].as_f64().expect("lo") <= before && before <= ci[1].as_f64().expect("hi"));

    // The same models stored for a rover: a database seeded with the built-in rovers holds
    // exactly these files as mer-b's current arm model and front hazcam pair.
    let db = dir.join("ops.db");
    let db_arg = db.to_str().expect("utf-8");
    let made = run(
        &[
            "token", "create", "--db", db_arg, "--name", "sim", "--role", "viewer",
        ],
        None,
    );
    assert_eq!(made.status.code(), Some(0), "{made:?}");
    let stored = ok_json(
        &[
            "simulate",
            "--errors",
            e,
            "--grid",
            g,
            "--db",
            db_arg,
            "--rover",
            "mer-b",
            "--members",
            "3",
            "--json",
        ],
        None,
    );
    assert_eq!(stored["models"]["source"], "database");
    assert_eq!(stored["models"]["arm_model_version"], 1);
    assert_eq!(stored["models"]["stereo_pair"], "front_hazcam");
    assert_eq!(stored["sets"], files["sets"]);

    // Image noise over several seeds: the spread is reported, and it is not zero.
    let noisy = ok_json(
        &[
            "simulate",
            "--sets",
            "Arm1",
            "--members",
            "5",
            "--seeds",
            "3",
            "--pixel-sigma-px",
            "0.3",
            "--json",
        ],
        None,
    );
    assert_eq!(noisy["seeds"], 3);
    assert_eq!(noisy["pixel_sigma_px"], 0.3);
    let spread = &noisy["seed_spread"][0];
    assert_eq!(spread["name"], "Arm1");
    assert!(spread["after_mm"]["sd"].as_f64().expect("sd") > 0.0);
    let floor = noisy["sets"][0]["at_target"]["noise_floor_rms_mm"]
        .as_f64()
        .expect("floor");
    // Range noise at 0.58 m with f ≈ 455 px and a 0.10 m baseline: Z²/(f·b) ≈ 7.4 mm per
    // pixel of disparity, and a disparity from two coordinates of σ = 0.3 px has
    // σ ≈ 0.42 px: ≈ 3 mm, the dominant axis of the floor.
    assert!((2.0..5.0).contains(&floor), "{floor}");
    let s = noisy["disparity_sensitivity_mm_per_px"]
        .as_f64()
        .expect("s");
    assert!((5.0..10.0).contains(&s), "{s}");
}

#[test]
fn simulate_refuses_bad_files_and_settings_with_a_problem() {
    let dir = tempdir().join("bad-sim");
    std::fs::create_dir_all(&dir).expect("mkdir");
    let file = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p.to_str().expect("utf-8").to_string()
    };
    let negative = file(
        "neg.json",
        r#"{"sets": [{"name": "N", "cam_scale_px": -1}]}"#,
    );
    let p = problem(&["simulate", "--errors", &negative], None, 2);
    assert!(
        p["detail"]
            .as_str()
            .expect("detail")
            .contains("cam_scale_px"),
        "{p}"
    );
    let huge = file(
        "huge.json",
        r#"{"sets": [{"name": "H", "arm_angle_deg": 45}]}"#,
    );
    problem(&["simulate", "--errors", &huge], None, 2);
    let typo = file(
        "typo.json",
        r#"{"sets": [{"name": "T", "arm_lenght_mm": 1}]}"#,
    );
    problem(&["simulate", "--errors", &typo], None, 2);
    let twice = file("twice.json", r#"{"sets": [{"name": "A"}, {"name": "a"}]}"#);
    problem(&["simulate", "--errors", &twice], None, 2);
    let empty = file("empty.json", r#"{"sets": []}"#);
    problem(&["simulate", "--errors", &empty], None, 2);
    let flat = file("flat.json", r#"{"spacing_m": 0}"#);
    problem(&["simulate", "--grid", &flat], None, 2);
    let backwards = file("back.json", r#"{"x_m": [1.3, 0.7]}"#);
    problem(&["simulate", "--grid", &backwards], None, 2);
    let nowhere = file("nowhere.json", r#"{"x_m": [5.0, 5.1], "y_m": [5.0, 5.1]}"#);
    problem(&["simulate", "--grid", &nowhere, "--members", "1"], None, 3);
    for sigma in ["-0.1", "NaN", "inf", "11"] {
        problem(&["simulate", "--pixel-sigma-px", sigma], None, 2);
    }
    problem(&["simulate", "--seeds", "0"], None, 2);
    problem(&["simulate", "--tool", "drill", "--members", "1"], None, 2);
    let missing = dir.join("none.db");
    problem(
        &[
            "simulate",
            "--db",
            missing.to_str().expect("utf-8"),
            "--rover",
            "mer-b",
        ],
        None,
        2,
    );
    problem(&["simulate", "--left", HAZ_L], None, 2);
}

#[test]
fn simulate_compare_sets_epec_beside_dh_tune_and_hips() {
    let dir = tempdir().join("compare");
    let out = ok_json(
        &[
            "simulate",
            "--compare",
            "--sets",
            "Arm2,Cam2",
            "--members",
            "3",
            "--json",
            "--out",
            dir.to_str().expect("utf-8"),
        ],
        None,
    );
    let sets = out["compare"].as_array().expect("sets");
    assert_eq!(sets.len(), 2);
    let mean = |set: &Value, method: &str| {
        set["methods"]
            .as_array()
            .expect("methods")
            .iter()
            .find(|m| m["method"] == method)
            .and_then(|m| m["error_mm"]["mean"].as_f64())
            .unwrap_or(f64::NAN)
    };
    for set in sets {
        assert_eq!(set["sightings"], 12);
        assert_eq!(set["pixel_sigma_px"], 0.3);
        let names: Vec<&str> = set["methods"]
            .as_array()
            .expect("m")
            .iter()
            .filter_map(|m| m["method"].as_str())
            .collect();
        assert_eq!(names, ["none", "epec", "dh_tune", "hips", "both"]);
    }
    // Arm errors: re-estimating the arm removes most of them (Arm2's DH errors move the
    // tool by ~1.5 cm; the tuned arm is left with the sightings' noise, a few mm at most);
    // camera errors: re-estimating the cameras does. Either fit beats no correction.
    let (arm, cam) = (&sets[0], &sets[1]);
    assert!(mean(arm, "dh_tune") < 0.5 * mean(arm, "none"), "{arm}");
    assert!(mean(cam, "hips") < 0.5 * mean(cam, "none"), "{cam}");
    for file in [
        "compare.json",
        "compare.md",
        "compare_arm2.svg",
        "compare_cam2.svg",
    ] {
        assert!(dir.join(file).metadata().expect(file).len() > 100, "{file}");
    }
    problem(
        &["simulate", "--compare", "--compare-sightings", "0"],
        None,
        2,
    );
}
