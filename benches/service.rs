//! The work of `POST /v1/rovers/{rover}/observations` below HTTP: `Service::record_observation`
//! on a real SQLite file (WAL, synchronous=FULL, as served), against the covariance
//! propagation alone (issue #14: covariances may add at most 20 % to the endpoint).
//!
//! The observations cycle through 400 arm poses 2–6 cm apart, each sighted 5 mm off its
//! kinematic position, so every record runs the outlier test against a realistic
//! neighbourhood rather than against thousands of copies of one vector.

use criterion::{Criterion, criterion_group, criterion_main};
use epec::models::builtin::builtin_pair;
use epec::models::builtin_rover;
use epec::service::Service;
use epec::wire::ObservationRequest;
use epec::wire::convert::observation;
use nalgebra::Vector3;
use std::hint::black_box;

fn requests() -> Vec<ObservationRequest> {
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let mut out = Vec::new();
    for i in 0..20 {
        for k in 0..20 {
            let q = [
                -0.15 + 0.015 * i as f64,
                0.40 + 0.01 * k as f64,
                1.05,
                0.05,
                0.0,
            ];
            let p = arm.forward("turret", &q).expect("fk").position_m
                + Vector3::new(0.005, 0.0047, 0.001);
            let (Ok(lp), Ok(rp)) = (l.project_point(&p), r.project_point(&p)) else {
                continue;
            };
            if !(l.contains(&lp) && r.contains(&rp)) {
                continue;
            }
            let body = serde_json::json!({
                "sol": 100 + (i * 20 + k) as i64, "fiducial": "turret", "joints_rad": q,
                "stereo_pair": "front_hazcam", "left_pixel": [lp.x, lp.y],
                "right_pixel": [rp.x, rp.y]});
            out.push(serde_json::from_value(body).expect("a valid request"));
        }
    }
    out
}

/// A service on a fresh database file in a temporary folder, its runtime, and the
/// observation inputs of [`requests`].
fn setup() -> (
    tempfile::TempDir,
    tokio::runtime::Runtime,
    Service,
    Vec<epec::service::input::ObservationInput>,
) {
    let dir = tempfile::tempdir().expect("temp dir");
    let db = dir.path().join("bench.db");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let service = rt.block_on(Service::open(&db)).expect("opens");
    let inputs = requests()
        .iter()
        .map(|r| observation(r).expect("converts"))
        .collect();
    (dir, rt, service, inputs)
}

fn record(c: &mut Criterion) {
    let (_dir, rt, service, inputs) = setup();
    assert!(inputs.len() >= 100, "{} poses in view", inputs.len());
    let mut i = 0;
    c.bench_function("service/record_observation/point_hazcam", |b| {
        b.iter(|| {
            i += 1;
            rt.block_on(service.record_observation(
                "mer-b",
                black_box(&inputs[i % inputs.len()]),
                None,
            ))
            .expect("records")
        })
    });
    rt.block_on(service.store.close());

    // The covariance propagation alone: the stereo part (the analytic pixel Jacobian,
    // σ²·G·Gᵀ) and the kinematic part (encoder σ through the arm Jacobian).
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let q = [0.05, 0.45, 1.05, 0.05, 0.0];
    let p = arm.forward("turret", &q).expect("fk").position_m;
    let (lp, rp) = (
        l.project_point(&p).expect("visible"),
        r.project_point(&p).expect("visible"),
    );
    let settings = epec::geometry::stereo::StereoSettings::default();
    c.bench_function(
        "service/record_observation/covariance_propagation_alone",
        |b| {
            b.iter(|| {
                let s = epec::geometry::stereo::position_covariance(
                    &l,
                    &r,
                    black_box(&lp),
                    black_box(&rp),
                    0.3,
                    &settings,
                )
                .expect("covariance");
                let k = arm
                    .position_covariance("turret", black_box(&q))
                    .expect("fk");
                s + k
            })
        },
    );
    // The ray gap's σ for the noise-scaled gate (eight more unproject-and-triangulate
    // evaluations).
    c.bench_function("service/record_observation/ray_gap_sigma_alone", |b| {
        b.iter(|| {
            epec::geometry::stereo::ray_gap_sigma_m(
                &l,
                &r,
                black_box(&lp),
                black_box(&rp),
                0.3,
                &settings,
            )
            .expect("σ")
        })
    });
}

/// `POST /v1/rovers/{rover}/identifications` below HTTP over 1,000 stored sightings (the
/// issue's ≤ 2 s target): loading them, the fit (scope both, 46 parameters), the
/// diagnosis's posterior draws, and storing the result.
fn identify_1000(c: &mut Criterion) {
    use epec::epec::identify::Scope;
    use epec::service::identify::IdentifyInput;
    use epec::service::input::Actor;
    let (_dir, rt, service, inputs) = setup();
    let mut accepted = 0;
    let mut i = 0;
    while accepted < 1000 {
        let rec = rt
            .block_on(service.record_observation("mer-b", &inputs[i % inputs.len()], None))
            .expect("records");
        if rec.data.accepted {
            accepted += 1;
        }
        i += 1;
        assert!(i < 5000, "too few sightings accepted");
    }
    let mut group = c.benchmark_group("service/identify");
    group.sample_size(10);
    for (scope, name) in [(Scope::Arm, "arm"), (Scope::Both, "both")] {
        let input = IdentifyInput {
            scope,
            sol_min: None,
            sol_max: None,
            prior_scale: 1.0,
            stereo_pair: "front_hazcam".into(),
            actor: Actor::local("bench", "placement.create").expect("actor"),
        };
        group.bench_function(format!("1000_sightings_{name}"), |b| {
            b.iter(|| {
                rt.block_on(service.identify_models("mer-b", black_box(&input)))
                    .expect("fits")
            })
        });
    }
    group.finish();
    rt.block_on(service.store.close());
}

criterion_group!(benches, record, identify_1000);
criterion_main!(benches);
