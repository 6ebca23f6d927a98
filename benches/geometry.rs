//! Criterion benchmarks of the geometry layer (issue targets in benches/README.md).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use epec::geometry::camera::{CameraKind, CameraModel};
use epec::geometry::kinematics::{IkSettings, IkTarget};
use epec::geometry::registration::fit_rigid;
use epec::geometry::se3::{se3_exp, se3_mean};
use epec::geometry::stereo::{StereoSettings, triangulate_pixels};
use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::{Isometry3, Vector2, Vector3, Vector6};

fn cameras() -> Vec<(&'static str, CameraModel)> {
    let (haz, _) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let (nav, _) = builtin_pair("mer-b", "navcam").expect("built in");
    let cahv =
        CameraModel::new(CameraKind::Cahv, nav.vectors(), nav.dimensions_px()).expect("valid");
    vec![("cahv", cahv), ("cahvor", nav), ("cahvore", haz)]
}

fn camera(c: &mut Criterion) {
    for (name, cam) in cameras() {
        let v = cam.vectors();
        let ip = cam.internal();
        let p = v.c + v.a * 1.2 + ip.h_prime * 0.3 + ip.v_prime * 0.2;
        let px = cam.project_point(&p).expect("visible");
        c.bench_function(&format!("camera/project/{name}"), |b| {
            b.iter(|| cam.project_point(black_box(&p)))
        });
        c.bench_function(&format!("camera/project_with_jacobian/{name}"), |b| {
            b.iter(|| cam.project(black_box(&p)))
        });
        c.bench_function(&format!("camera/unproject/{name}"), |b| {
            b.iter(|| cam.unproject(black_box(&px)))
        });
    }
}

fn stereo(c: &mut Criterion) {
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let p = Vector3::new(1.2, 0.0, 0.5);
    let lp = l.project_point(&p).expect("visible");
    let rp = r.project_point(&p).expect("visible");
    let s = StereoSettings::default();
    c.bench_function("stereo/triangulate_pixels/cahvore", |b| {
        b.iter(|| triangulate_pixels(&l, &r, black_box(&lp), black_box(&rp), &s))
    });
}

fn poses(c: &mut Criterion) {
    let truth = se3_exp(&Vector6::new(0.5, -0.2, 0.3, 0.1, 0.2, -0.3));
    let samples: Vec<Isometry3<f64>> = (0..90)
        .map(|i| {
            let k = f64::from(i) / 90.0;
            truth
                * se3_exp(&Vector6::new(
                    0.002 * (k * 7.0).sin(),
                    0.001 * (k * 3.0).cos(),
                    0.003 * (k - 0.5),
                    0.01 * (k * 5.0).cos(),
                    -0.01 * (k - 0.5),
                    0.005 * (k * 11.0).sin(),
                ))
        })
        .collect();
    c.bench_function("se3/mean_of_90", |b| {
        b.iter(|| se3_mean(black_box(&samples), 1e-12, 100))
    });
    let model = [
        Vector3::new(-0.025, -0.025, 0.0),
        Vector3::new(0.025, -0.025, 0.0),
        Vector3::new(0.025, 0.025, 0.0),
        Vector3::new(-0.025, 0.025, 0.0),
    ];
    let observed: Vec<Vector3<f64>> = model
        .iter()
        .map(|m| (truth * nalgebra::Point3::from(*m)).coords)
        .collect();
    c.bench_function("registration/fit_4_points", |b| {
        b.iter(|| fit_rigid(black_box(&model), black_box(&observed)))
    });
}

fn kinematics(c: &mut Criterion) {
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let q = [0.3, 0.8, -1.2, 0.4, 0.2];
    c.bench_function("kinematics/fk/mi", |b| {
        b.iter(|| arm.forward("mi", black_box(&q)))
    });
    // Targets from FK of a fixed spread of joint vectors.
    let mut state = 1u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * std::f64::consts::PI
    };
    let targets: Vec<IkTarget> = (0..256)
        .map(|_| {
            let q = [next(), next(), next(), next(), next()];
            let p = arm.forward("mi", &q).expect("fk");
            IkTarget {
                position_m: p.position_m,
                azimuth_rad: p.azimuth_rad,
                elevation_rad: p.elevation_rad,
            }
        })
        .collect();
    let settings = IkSettings::default();
    let mut i = 0;
    c.bench_function("kinematics/ik/mi", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            arm.inverse("mi", black_box(&targets[i]), None, &settings)
        })
    });
    let seed = q;
    let p = arm.forward("mi", &seed).expect("fk");
    let corrected = IkTarget {
        position_m: p.position_m + Vector3::new(0.004, -0.003, 0.002),
        azimuth_rad: p.azimuth_rad,
        elevation_rad: p.elevation_rad,
    };
    c.bench_function("kinematics/ik_seeded/mi", |b| {
        b.iter(|| arm.inverse("mi", black_box(&corrected), Some(&seed), &settings))
    });
    let _ = Vector2::<f64>::zeros();
}

/// An observation with its covariance, and the part of it that the covariance of the
/// correction adds to what was computed before (the kinematic covariance and the
/// significance test; the stereo covariance was already computed for the predicted σ).
fn observations(c: &mut Criterion) {
    use epec::epec::observation::mahalanobis_squared;
    use epec::epec::{ObservationInput, QualitySettings, observe};
    let arm = builtin_rover("mer-b").expect("built in").arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").expect("built in");
    let q = [0.05, 0.45, 1.05, 0.05, 0.0];
    let p = arm.forward("turret", &q).expect("fk").position_m + Vector3::new(0.005, 0.0047, 0.001);
    let input = ObservationInput {
        joints_rad: q.to_vec(),
        fiducial: "turret".into(),
        left_pixel: l.project_point(&p).expect("visible"),
        right_pixel: r.project_point(&p).expect("visible"),
    };
    let settings = QualitySettings::default();
    c.bench_function("epec/observe/point_hazcam", |b| {
        b.iter(|| observe(&arm, &l, &r, black_box(&input), &settings))
    });
    let obs = observe(&arm, &l, &r, &input, &settings).expect("observes");
    c.bench_function("epec/observe/covariance_added", |b| {
        b.iter(|| {
            let k = arm
                .position_covariance("turret", black_box(&q))
                .expect("fk");
            mahalanobis_squared(&obs.correction_m, &(obs.covariance_m2 + k * 0.0))
        })
    });
}

criterion_group!(benches, camera, stereo, poses, kinematics, observations);
criterion_main!(benches);
