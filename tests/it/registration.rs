//! Rigid registration: recovery of known transforms, coplanar sets, reflections.

use epec::geometry::registration::{RegistrationError, fit_rigid};
use epec::geometry::se3::so3_exp;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};

fn square_corners(side_m: f64) -> Vec<Vector3<f64>> {
    let h = side_m / 2.0;
    vec![
        Vector3::new(-h, -h, 0.0),
        Vector3::new(h, -h, 0.0),
        Vector3::new(h, h, 0.0),
        Vector3::new(-h, h, 0.0),
    ]
}

fn apply(t: &Isometry3<f64>, pts: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    pts.iter().map(|p| (t * Point3::from(*p)).coords).collect()
}

#[test]
fn recovers_a_known_transform_from_four_coplanar_corners() {
    let model = square_corners(0.05);
    for (t, w) in [
        ([0.9, -0.1, 0.4], [0.3, -1.2, 2.5]),
        ([0.0, 0.0, 0.0], [3.0, 0.0, 0.0]),
        ([1.0, 2.0, 3.0], [0.0, 0.0, -3.1]),
    ] {
        let truth = Isometry3::from_parts(
            Translation3::from(Vector3::from(t)),
            so3_exp(&Vector3::from(w)),
        );
        let fit = fit_rigid(&model, &apply(&truth, &model)).expect("fits");
        let err = truth.inverse() * fit.observed_from_model;
        assert!(err.translation.vector.norm() < 1e-12);
        assert!(
            err.rotation.angle() < 1e-9,
            "rotation error {}",
            err.rotation.angle()
        );
        assert!(fit.rms_residual_m < 1e-12);
        let r = fit.observed_from_model.rotation.to_rotation_matrix();
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn a_mirrored_point_set_gets_a_proper_rotation_and_a_large_residual() {
    // Non-coplanar model; observed is its mirror image (x → −x), which no rotation makes.
    let model = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.1, 0.0, 0.0),
        Vector3::new(0.0, 0.1, 0.0),
        Vector3::new(0.0, 0.0, 0.1),
    ];
    let observed: Vec<_> = model.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
    let fit = fit_rigid(&model, &observed).expect("fits");
    let r = fit.observed_from_model.rotation.to_rotation_matrix();
    assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
    assert!(fit.rms_residual_m > 0.02, "rms {}", fit.rms_residual_m);
}

#[test]
fn residuals_are_per_point_distances() {
    let model = square_corners(0.1);
    let mut observed = model.clone();
    // Move one corner out of plane; the best fit spreads the error, and each residual is
    // the distance of its own point.
    observed[0].z += 0.004;
    let fit = fit_rigid(&model, &observed).expect("fits");
    let t = fit.observed_from_model;
    for (i, (m, o)) in model.iter().zip(&observed).enumerate() {
        let d = ((t * Point3::from(*m)).coords - o).norm();
        assert!((d - fit.residuals_m[i]).abs() < 1e-15);
    }
    let rms = (fit.residuals_m.iter().map(|r| r * r).sum::<f64>() / 4.0).sqrt();
    assert!((rms - fit.rms_residual_m).abs() < 1e-15);
    // Four points, one moved by 4 mm: the fit can take out at most part of it.
    assert!(fit.rms_residual_m > 0.0005 && fit.rms_residual_m < 0.002);
}

#[test]
fn rejects_too_few_collinear_and_mismatched_sets() {
    let line = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0),
    ];
    assert_eq!(
        fit_rigid(&line, &line),
        Err(RegistrationError::Collinear("model"))
    );
    let two = &square_corners(1.0)[..2];
    assert_eq!(fit_rigid(two, two), Err(RegistrationError::TooFewPoints(2)));
    let sq = square_corners(1.0);
    assert!(matches!(
        fit_rigid(&sq, &sq[..3]),
        Err(RegistrationError::LengthMismatch { .. })
    ));
    let mut bad = sq.clone();
    bad[2].y = f64::NAN;
    assert_eq!(
        fit_rigid(&sq, &bad),
        Err(RegistrationError::NonFinite("observed", 2))
    );
}
