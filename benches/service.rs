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

/// `POST /v1/rovers/{rover}/observations/from-images` below HTTP (issue #26's ≤ 100 ms
/// target): two 1024 × 1024 16-bit PNG products of a ring rendered through the MER-B
/// front hazcams, decoded, searched and fitted in both eyes, the observation computed
/// and stored with its crops; and the detection alone (`dry_run`). The same for a
/// tag36h11 AprilTag of 4 cm in the ring's place.
fn from_images(c: &mut Criterion) {
    use epec::formats::raster::{Depth, write_png};
    use epec::service::images::{ImageObservationInput, ImageProduct};
    use epec::sim::render::{Exposure, RingScene, TagScene, render_ring, render_tag};
    use nalgebra::Unit;
    let (_dir, rt, service, _) = setup();
    let mut doc: serde_json::Value =
        serde_json::from_str(epec::models::builtin::MER_B_ARM).expect("arm");
    doc["tools"].as_array_mut().expect("tools").push(serde_json::json!({
        "name": "ring", "kind": "fiducial",
        "appearance": {"kind": "ring", "inner_radius_m": 0.008, "outer_radius_m": 0.015, "polarity": "bright"},
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]}}));
    doc["tools"]
        .as_array_mut()
        .expect("tools")
        .push(serde_json::json!({
        "name": "tag", "kind": "fiducial", "corners": {"square_side_m": 0.04},
        "appearance": {"kind": "apriltag", "family": "tag36h11", "id": 3},
        "turret_from_tool": {"translation_m": [0.0, 0.03, 0.05],
                             "rotation": [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]}}));
    let text = epec::wire::convert::arm_model(&doc).expect("arm text");
    rt.block_on(service.add_arm_model("mer-b", &text, None, None))
        .expect("arm model");
    let arm: epec::models::arm_json::ArmModelDoc = serde_json::from_value(doc).expect("doc");
    let q = [0.05, 0.45, 1.05, 0.05, 0.0];
    let fk = arm
        .to_model()
        .expect("arm")
        .forward("ring", &q)
        .expect("fk");
    let arm_error = Vector3::new(-0.005, -0.0047, -0.001);
    let scene = RingScene {
        centre_m: fk.position_m - arm_error,
        normal: Unit::new_normalize(fk.rotation.column(2).into_owned()),
        inner_radius_m: 0.008,
        outer_radius_m: 0.015,
    };
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let fk_tag = arm.to_model().expect("arm").forward("tag", &q).expect("fk");
    let tag_scene = TagScene {
        centre_m: fk_tag.position_m - arm_error,
        rotation: nalgebra::Rotation3::from_matrix(&fk_tag.rotation),
        side_m: 0.04,
        id: 3,
        surround_share: 0.3,
    };
    let exposure = |seed| {
        Exposure {
            background_dn: 700.0,
            gradient_dn_per_px: [0.3, 0.2],
            contrast_dn: 1800.0,
            blur_px: 0.5,
            read_noise_dn: 0.0,
            gain_e_per_dn: Some(5.0),
            full_scale_dn: 4095.0,
            supersample: 8,
            glints: Vec::new(),
            seed,
        }
        .with_snr(50.0)
    };
    let png = |cam: &epec::geometry::camera::CameraModel, seed| {
        let img = render_ring(cam, 1024, 1024, &scene, &exposure(seed)).expect("render");
        write_png(&img, Depth::Sixteen).expect("png")
    };
    let tag_png = |cam: &epec::geometry::camera::CameraModel, seed| {
        let img = render_tag(cam, 1024, 1024, &tag_scene, &exposure(seed)).expect("render");
        write_png(&img, Depth::Sixteen).expect("png")
    };
    let input = ImageObservationInput {
        left: ImageProduct {
            name: "l.png".into(),
            bytes: png(&l, 1),
            detached_label: None,
        },
        right: ImageProduct {
            name: "r.png".into(),
            bytes: png(&r, 2),
            detached_label: None,
        },
        fiducial: "ring".into(),
        sol: Some(900),
        joints_rad: Some(q.to_vec()),
        stereo_pair: Some("front_hazcam".into()),
        arm_error_m: None,
    };
    let tag_input = ImageObservationInput {
        left: ImageProduct {
            name: "l.png".into(),
            bytes: tag_png(&l, 1),
            detached_label: None,
        },
        right: ImageProduct {
            name: "r.png".into(),
            bytes: tag_png(&r, 2),
            detached_label: None,
        },
        fiducial: "tag".into(),
        ..input.clone()
    };
    let mut group = c.benchmark_group("service/from_images");
    group.sample_size(20);
    group.bench_function("record_two_1024_png", |b| {
        b.iter(|| {
            rt.block_on(service.record_from_images("mer-b", black_box(&input), None))
                .expect("records")
        })
    });
    group.bench_function("detect_only_two_1024_png", |b| {
        b.iter(|| {
            rt.block_on(service.detect_in_images("mer-b", black_box(&input)))
                .expect("detects")
        })
    });
    group.bench_function("record_tag_two_1024_png", |b| {
        b.iter(|| {
            rt.block_on(service.record_from_images("mer-b", black_box(&tag_input), None))
                .expect("records")
        })
    });
    group.bench_function("detect_tag_only_two_1024_png", |b| {
        b.iter(|| {
            rt.block_on(service.detect_in_images("mer-b", black_box(&tag_input)))
                .expect("detects")
        })
    });
    group.bench_function("decode_only_two_1024_png", |b| {
        b.iter(|| {
            (
                epec::formats::raster::read(black_box(&input.left.bytes), "l").expect("l"),
                epec::formats::raster::read(black_box(&input.right.bytes), "r").expect("r"),
            )
        })
    });
    group.finish();
    rt.block_on(service.store.close());
}

criterion_group!(benches, record, identify_1000, from_images);
criterion_main!(benches);
