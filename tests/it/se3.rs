//! SE(3) maps and the iterative mean: invariants and closed forms.

use std::f64::consts::PI;

use epec::geometry::se3::{Se3Error, se3_exp, se3_log, se3_mean, so3_exp, so3_log};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;

fn pose(t: [f64; 3], axis_angle: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(t)),
        so3_exp(&Vector3::from(axis_angle)),
    )
}

fn pose_distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let d = a.inverse() * b;
    d.translation.vector.norm().max(d.rotation.angle())
}

proptest! {
    #[test]
    fn se3_log_inverts_exp(
        r0 in -1.0..1.0f64, r1 in -1.0..1.0f64, r2 in -1.0..1.0f64,
        w0 in -1.7..1.7f64, w1 in -1.7..1.7f64, w2 in -1.7..1.7f64,
    ) {
        let xi = Vector6::new(r0, r1, r2, w0, w1, w2);
        prop_assume!(xi.fixed_rows::<3>(3).norm() < PI - 1e-6);
        let back = se3_log(&se3_exp(&xi));
        prop_assert!((back - xi).norm() < 1e-10, "{xi} -> {back}");
    }

    #[test]
    fn the_mean_is_left_invariant(
        g in prop::array::uniform6(-1.0..1.0f64),
        seed in prop::array::uniform3(-0.3..0.3f64),
    ) {
        let samples: Vec<Isometry3<f64>> = (0..7)
            .map(|i| {
                let k = f64::from(i) - 3.0;
                pose([0.1 * k, seed[0] * k, 0.02], [seed[1] * k * 0.3, 0.05 * k, seed[2]])
            })
            .collect();
        let gpose = pose([g[0], g[1], g[2]], [g[3], g[4], g[5]]);
        let moved: Vec<_> = samples.iter().map(|t| gpose * t).collect();
        let m1 = se3_mean(&samples, 1e-13, 100).expect("converges").pose;
        let m2 = se3_mean(&moved, 1e-13, 100).expect("converges").pose;
        prop_assert!(pose_distance(&(gpose * m1), &m2) < 1e-9);
    }
}

#[test]
fn the_mean_of_identical_poses_is_that_pose_after_one_iteration() {
    let t = pose([0.3, -0.1, 0.7], [0.2, -0.4, 1.1]);
    let m = se3_mean(&[t; 5], 1e-12, 10).expect("converges");
    assert!(pose_distance(&m.pose, &t) < 1e-14);
    assert_eq!(m.iterations, 1);
}

#[test]
fn the_mean_of_pure_translations_is_their_arithmetic_mean() {
    let ts = [
        [0.0, 0.0, 0.0],
        [1.0, 2.0, 3.0],
        [-0.5, 0.1, 0.0],
        [0.3, 0.3, 0.9],
    ];
    let poses: Vec<_> = ts.iter().map(|t| pose(*t, [0.0; 3])).collect();
    let m = se3_mean(&poses, 1e-12, 10).expect("converges");
    let expected = Vector3::new(0.2, 0.6, 0.975);
    assert!((m.pose.translation.vector - expected).norm() < 1e-14);
}

#[test]
fn antipodal_rotations_average_to_180_degrees() {
    let a = 170f64.to_radians();
    let poses = [
        pose([0.0; 3], [0.0, 0.0, a]),
        pose([0.0; 3], [0.0, 0.0, -a]),
    ];
    let m = se3_mean(&poses, 1e-12, 100).expect("converges");
    let angle = m.pose.rotation.angle();
    assert!(
        (angle - PI).abs() < 1e-9,
        "mean rotation is {} deg",
        angle.to_degrees()
    );
    let axis = m.pose.rotation.axis().expect("has an axis");
    assert!(axis.z.abs() > 1.0 - 1e-9);
}

#[test]
fn the_mean_reports_non_convergence_with_its_estimate() {
    let poses = [
        pose([0.0; 3], [0.0, 0.0, 0.0]),
        pose([1.0, 0.0, 0.0], [0.0, 2.0, 0.0]),
    ];
    match se3_mean(&poses, 1e-15, 1) {
        Err(Se3Error::NoConvergence {
            iterations,
            last_step,
            ..
        }) => {
            assert_eq!(iterations, 1);
            assert!(last_step > 1e-15);
        }
        other => panic!("expected non-convergence, got {other:?}"),
    }
}

#[test]
fn the_mean_of_noisy_samples_approaches_the_truth() {
    // 90 samples (the Ranger cache size) scattered symmetrically about a true pose.
    let truth = pose([0.5, -0.2, 0.3], [0.1, 0.2, -0.3]);
    let mut samples = Vec::new();
    for i in 0..45 {
        let k = f64::from(i) / 45.0;
        let d = pose(
            [0.002 * (k * 7.0).sin(), 0.001 * (k * 3.0).cos(), 0.003 * k],
            [0.01 * (k * 5.0).cos(), -0.01 * k, 0.005],
        );
        samples.push(truth * d);
        samples.push(truth * d.inverse());
    }
    let m = se3_mean(&samples, 1e-12, 100).expect("converges");
    // Symmetric about the truth up to second-order terms.
    assert!(
        pose_distance(&m.pose, &truth) < 1e-4,
        "{}",
        pose_distance(&m.pose, &truth)
    );
}

#[test]
fn so3_log_of_a_half_turn_has_angle_pi() {
    let q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    assert!((so3_log(&q).norm() - PI).abs() < 1e-15);
}
