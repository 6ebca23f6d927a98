//! Camera-model tests: round trips over the whole image, closed forms, Jacobians.

use epec::geometry::camera::{CahvoreType, CameraError, CameraKind, CameraModel, CameraVectors};
use epec::models::builtin::builtin_pair;
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;

fn hazcam_left() -> CameraModel {
    builtin_pair("mer-b", "front_hazcam").expect("built in").0
}

/// A model with its O made unit length: the closed forms are exact inverses of the
/// projection for it, so round trips hold at every distance. (The models as given have
/// |O| − 1 of about 1e-6; `non_unit_axes_are_used_as_given_as_cmod_does` covers those.)
fn unit_o(cam: CameraModel) -> CameraModel {
    let mut v = cam.vectors();
    v.o = v.o.normalize();
    CameraModel::new(cam.kind(), v, cam.dimensions_px()).expect("valid")
}

fn navcam_left() -> CameraModel {
    builtin_pair("mer-b", "navcam").expect("built in").0
}

/// The navcam's C, A, H, V as a linear CAHV model.
fn navcam_cahv() -> CameraModel {
    CameraModel::new(
        CameraKind::Cahv,
        navcam_left().vectors(),
        Some([1024, 1024]),
    )
    .expect("valid")
}

fn with_kind(base: &CameraModel, kind: CameraKind, r: [f64; 3], e: [f64; 3]) -> CameraModel {
    let mut v = base.vectors();
    v.r = Vector3::from(r);
    v.e = Vector3::from(e);
    CameraModel::new(kind, v, base.dimensions_px()).expect("valid")
}

/// Pixel → ray → point at `distance_m` along it → pixel.
fn pixel_round_trip(cam: &CameraModel, px: Vector2<f64>, distance_m: f64) -> f64 {
    let ray = cam.unproject(&px).expect("unproject");
    let p = ray.at(distance_m);
    let back = cam.project_point(&p).expect("project");
    (back - px).norm()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn cahv_pixel_round_trip_over_the_image(x in 0.0..1023.0f64, y in 0.0..1023.0f64, d in 0.05..50.0f64) {
        let err = pixel_round_trip(&navcam_cahv(), Vector2::new(x, y), d);
        prop_assert!(err <= 1e-9, "error {err} px");
    }

    #[test]
    fn cahvor_pixel_round_trip_over_the_image(x in 0.0..1023.0f64, y in 0.0..1023.0f64, d in 0.05..50.0f64) {
        let err = pixel_round_trip(&navcam_left(), Vector2::new(x, y), d);
        prop_assert!(err <= 1e-9, "error {err} px");
    }

    #[test]
    fn cahvore_pixel_round_trip_over_the_image(x in 0.0..1023.0f64, y in 0.0..1023.0f64, d in 0.05..50.0f64) {
        let err = pixel_round_trip(&unit_o(hazcam_left()), Vector2::new(x, y), d);
        prop_assert!(err <= 1e-6, "error {err} px");
    }

    #[test]
    fn cahvore_types_and_linearities_round_trip(
        x in 0.0..1023.0f64, y in 0.0..1023.0f64, d in 0.1..10.0f64,
        which in 0usize..4,
        r1 in -0.02..0.02f64, e0 in -0.002..0.004f64, e1 in -0.002..0.002f64,
    ) {
        let kind = match which {
            0 => CameraKind::Cahvore { model_type: CahvoreType::Perspective, linearity: 1.0 },
            1 => CameraKind::Cahvore { model_type: CahvoreType::Fisheye, linearity: 0.0 },
            2 => CameraKind::Cahvore { model_type: CahvoreType::General, linearity: 0.37 },
            _ => CameraKind::Cahvore { model_type: CahvoreType::General, linearity: -0.2 },
        };
        let cam = with_kind(&unit_o(hazcam_left()), kind, [0.0, r1, -0.005], [e0, e1, 0.0003]);
        let px = Vector2::new(x, y);
        match cam.unproject(&px) {
            Ok(ray) => {
                let back = cam.project_point(&ray.at(d)).expect("a ray's own point projects");
                prop_assert!((back - px).norm() <= 1e-6, "error {} px", (back - px).norm());
            }
            // A perspective-type lens cannot see past 90° from O; the corners of this
            // 124° hazcam geometry are outside what linearity 1 can represent. The fisheye
            // and general types (linearity below 1) reach past 90°, so they must not refuse.
            Err(CameraError::BehindCamera { .. } | CameraError::ThetaOutOfBounds { .. }) if which == 0 => {}
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }

    #[test]
    fn points_project_onto_the_ray_of_their_pixel(
        x in -0.5..1.5f64, y in -1.0..1.0f64, z in 0.2..3.0f64,
    ) {
        // Points in front of each camera, in a box 0.2–3 m along its axis. A CAHV model
        // projects every point in front of its A plane, so the navcam's CAHV model must
        // always be checked; the distorted models may refuse points outside their field.
        let mut checked = 0;
        for (cam, always) in [(unit_o(hazcam_left()), false), (navcam_left(), false), (navcam_cahv(), true)] {
            let v = cam.vectors();
            let ip = cam.internal();
            let p = v.c + v.a * z + ip.h_prime * x * z * 0.5 + ip.v_prime * y * z * 0.5;
            let px = match cam.project_point(&p) {
                Ok(px) => px,
                Err(e) => {
                    prop_assert!(!always, "the CAHV model refused a point in front of it: {e}");
                    continue;
                }
            };
            checked += 1;
            let ray = cam.unproject(&px).expect("unproject");
            let along = (p - ray.origin_m).dot(&ray.direction);
            let off = (p - ray.at(along)).norm();
            prop_assert!(along > 0.0);
            prop_assert!(off <= 1e-9 * (1.0 + along), "point is {off} m off its ray");
        }
        prop_assert!(checked >= 1);
    }
}

#[test]
fn cahvor_with_only_r0_scales_the_image_about_the_axis() {
    // With R = (r0, 0, 0) and O = A, μ = r0 is constant, p' = ζA + (1 + r0)λ, so each pixel
    // moves to centre + (1 + r0)·(undistorted − centre), centre = (hc, vc).
    let base = navcam_cahv();
    // The closed form needs |A| = 1 exactly (the navcam's file A is 1.000001 long).
    let mut v = base.vectors();
    v.a = v.a.normalize();
    v.o = v.a;
    v.r = Vector3::new(0.05, 0.0, 0.0);
    let base = CameraModel::new(CameraKind::Cahv, v, None).expect("valid");
    let cahvor = CameraModel::new(CameraKind::Cahvor, v, None).expect("valid");
    let ip = base.internal();
    let centre = Vector2::new(ip.hc_px, ip.vc_px);
    for p in [
        Vector3::new(2.0, -0.8, -0.6),
        Vector3::new(3.0, -0.2, -1.9),
        Vector3::new(1.5, -1.0, -0.9),
    ] {
        let undistorted = base.project_point(&p).expect("visible");
        let distorted = cahvor.project_point(&p).expect("visible");
        let expected = centre + (undistorted - centre) * 1.05;
        assert!(
            (distorted - expected).norm() < 1e-9,
            "{distorted} vs {expected}"
        );
    }
}

#[test]
fn cahvore_fisheye_without_distortion_is_equidistant() {
    // Type 2 (L = 0) with R = 0, E = 0, O = A: χ = θ, so the pixel's distance from the
    // image centre is hs·θ for square pixels (θ measured from the axis).
    let a = Vector3::new(0.0, 0.0, 1.0);
    let f = 300.0;
    let v = CameraVectors {
        c: Vector3::zeros(),
        a,
        h: Vector3::new(f, 0.0, 0.0) + a * 512.0,
        v: Vector3::new(0.0, f, 0.0) + a * 512.0,
        o: a,
        r: Vector3::zeros(),
        e: Vector3::zeros(),
    };
    let cam = CameraModel::new(
        CameraKind::Cahvore {
            model_type: CahvoreType::Fisheye,
            linearity: 0.0,
        },
        v,
        Some([1024, 1024]),
    )
    .expect("valid");
    for theta in [0.1f64, 0.5, 1.0, 1.4] {
        let p = Vector3::new(theta.sin() * 0.6, theta.sin() * 0.8, theta.cos());
        let px = cam.project_point(&p).expect("visible");
        let r = (px - Vector2::new(512.0, 512.0)).norm();
        assert!(
            (r - f * theta).abs() < 1e-9,
            "θ {theta}: radius {r}, expected {}",
            f * theta
        );
    }
}

fn central_difference_jacobian(cam: &CameraModel, p: &Vector3<f64>) -> nalgebra::Matrix2x3<f64> {
    let h = 1e-6;
    let mut j = nalgebra::Matrix2x3::zeros();
    for k in 0..3 {
        let mut dp = Vector3::zeros();
        dp[k] = h;
        let plus = cam.project_point(&(p + dp)).expect("visible");
        let minus = cam.project_point(&(p - dp)).expect("visible");
        j.set_column(k, &((plus - minus) / (2.0 * h)));
    }
    j
}

#[test]
fn analytic_projection_jacobians_match_central_differences() {
    let fisheye = with_kind(
        &hazcam_left(),
        CameraKind::Cahvore {
            model_type: CahvoreType::Fisheye,
            linearity: 0.0,
        },
        [0.0, -0.01, -0.007],
        [0.0014, 0.0015, 0.0005],
    );
    let negative_l = with_kind(
        &hazcam_left(),
        CameraKind::Cahvore {
            model_type: CahvoreType::General,
            linearity: -0.2,
        },
        [0.0, -0.01, -0.007],
        [0.0014, 0.0015, 0.0005],
    );
    for cam in [
        hazcam_left(),
        navcam_left(),
        navcam_cahv(),
        fisheye,
        negative_l,
    ] {
        let v = cam.vectors();
        let ip = cam.internal();
        for (x, y, z) in [
            (0.0, 0.0, 0.7),
            (0.3, -0.2, 0.9),
            (-0.5, 0.4, 1.5),
            (0.8, 0.7, 0.6),
        ] {
            let p = v.c + v.a * z + ip.h_prime * x * z + ip.v_prime * y * z;
            let analytic = cam.project(&p).expect("visible").jacobian_px_per_m;
            let numeric = central_difference_jacobian(&cam, &p);
            let scale = numeric.abs().max();
            let err = (analytic - numeric).abs().max();
            assert!(
                err <= 1e-6 * scale,
                "{:?} at {p}: analytic {analytic} numeric {numeric}",
                cam.kind()
            );
        }
    }
}

#[test]
fn range_is_the_distance_along_a() {
    let cam = hazcam_left();
    let v = cam.vectors();
    let p = v.c + v.a * 0.8 + cam.internal().h_prime * 0.1;
    let proj = cam.project(&p).expect("visible");
    assert!((proj.range_m - (p - v.c).dot(&v.a)).abs() < 1e-15);
}

#[test]
fn cahvore_ray_origins_move_with_the_pixel() {
    let cam = hazcam_left();
    let centre = cam.unproject(&Vector2::new(512.0, 512.0)).expect("ray");
    let corner = cam.unproject(&Vector2::new(10.0, 10.0)).expect("ray");
    let shift = (corner.origin_m - centre.origin_m).norm();
    // E is of order 1e-3 m: a far-off-axis pixel's entrance pupil moves by a fraction of a
    // millimetre, and along O.
    assert!(shift > 1e-5 && shift < 5e-3, "shift {shift} m");
    let along_o = (corner.origin_m - cam.center_m())
        .normalize()
        .dot(&cam.vectors().o);
    assert!(along_o.abs() > 0.999_999);
}

#[test]
fn contains_uses_the_pixel_centre_convention() {
    let cam = hazcam_left();
    assert!(cam.contains(&Vector2::new(-0.5, -0.5)));
    assert!(cam.contains(&Vector2::new(1023.5, 1023.5)));
    assert!(!cam.contains(&Vector2::new(-0.6, 10.0)));
    assert!(!cam.contains(&Vector2::new(10.0, 1023.6)));
    assert_eq!(
        cam.border_distance_px(&Vector2::new(10.0, 500.0)),
        Some(10.5)
    );
}

#[test]
fn hazcam_refuses_points_where_its_distortion_folds_back() {
    // The sol-4004 hazcam model (docs/cameras.md): R = (3e-6, −0.012015, −0.007525), L = 0.37. The radial map
    // (1+r0)χ + r1χ³ + r2χ⁵ turns over at χ² = (−3r1 − √(9r1² − 20r2(1+r0)))/(10r2), i.e.
    // at θ = atan(Lχ)/L ≈ 1.82 rad. Points just inside project; points beyond are refused.
    let cam = hazcam_left();
    let (r0, r1, r2): (f64, f64, f64) = (3e-6, -0.012015, -0.007525);
    let chi2 = (-3.0 * r1 - (9.0 * r1 * r1 - 20.0 * r2 * (1.0 + r0)).sqrt()) / (10.0 * r2);
    let theta_max = (0.37 * chi2.sqrt()).atan() / 0.37;
    let v = cam.vectors();
    let side = v.o.cross(&Vector3::new(0.0, 0.0, 1.0)).normalize();
    let at = |theta: f64| v.c + (v.o * theta.cos() + side * theta.sin()) * 0.5;
    assert!(cam.project_point(&at(theta_max - 0.05)).is_ok());
    assert!(matches!(
        cam.project_point(&at(theta_max + 0.05)),
        Err(CameraError::ThetaOutOfBounds { .. })
    ));
    // Every pixel of the image is inside the valid field.
    for px in [
        Vector2::new(0.0, 0.0),
        Vector2::new(1023.0, 0.0),
        Vector2::new(0.0, 1023.0),
        Vector2::new(1023.0, 1023.0),
    ] {
        let ray = cam.unproject(&px).expect("corner ray");
        assert!(ray.direction.dot(&v.o).acos() < theta_max);
    }
}

mod file_parser_fuzz {
    //! The camera-file parser on arbitrary and damaged input: it never panics, and every
    //! error names a line that exists (or 0, for the file as a whole).

    use epec::geometry::camera_file::parse_model_file;
    use proptest::prelude::*;

    const HAZCAM: &str = epec::models::builtin::MER_B_HAZCAM_LEFT;

    fn check(text: &str) {
        if let Err(e) = parse_model_file(text) {
            assert!(
                e.line <= text.lines().count(),
                "error names line {} of a {}-line file: {e}",
                e.line,
                text.lines().count()
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
            check(&text);
        }

        #[test]
        fn damaged_real_files_never_panic_and_name_an_existing_line(
            cut in 0usize..2000,
            at in 0usize..2000,
            junk in "[ -~]{0,12}",
        ) {
            // Truncate the real hazcam file, or splice printable junk into it.
            let bytes = HAZCAM.len();
            let cut_at = HAZCAM.char_indices().map(|(i, _)| i).nth(cut % bytes).unwrap_or(bytes);
            check(&HAZCAM[..cut_at]);
            let splice = HAZCAM.char_indices().map(|(i, _)| i).nth(at % bytes).unwrap_or(bytes);
            let damaged = format!("{}{junk}{}", &HAZCAM[..splice], &HAZCAM[splice..]);
            check(&damaged);
        }
    }
}

/// A model with `A` and `O` scaled away from unit length, as published models can be
/// (InSight's IDC CAHVOR has |A| = 0.99957).
fn stretched(base: &CameraModel, a_len: f64, o_len: f64) -> CameraModel {
    let mut v = base.vectors();
    v.a *= a_len / v.a.norm();
    v.o *= o_len / v.o.norm();
    CameraModel::new(base.kind(), v, base.dimensions_px()).expect("a non-unit axis loads")
}

/// JPL's CAHVOR projection written out here, term by term as cmod's
/// `cmod_cahvor_3d_to_2d` computes it, with every vector as given.
fn cmod_cahvor_project(v: &CameraVectors, p: &Vector3<f64>) -> Vector2<f64> {
    let pc = p - v.c;
    let omega = pc.dot(&v.o);
    let lambda = pc - v.o * omega;
    let tau = lambda.dot(&lambda) / (omega * omega);
    let mu = v.r[0] + v.r[1] * tau + v.r[2] * tau * tau;
    let pp = pc + lambda * mu;
    let alpha = pp.dot(&v.a);
    Vector2::new(pp.dot(&v.h) / alpha, pp.dot(&v.v) / alpha)
}

#[test]
fn non_unit_axes_are_used_as_given_as_cmod_does() {
    let insight_like = stretched(&navcam_left(), 0.99957, 1.0003);
    let warnings = insight_like.unit_warnings();
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings[0].contains("|A| = 0.999570"), "{warnings:?}");
    // Nothing renormalized: the vectors come back as given.
    assert!((insight_like.vectors().a.norm() - 0.99957).abs() < 1e-15);
    assert!((insight_like.vectors().o.norm() - 1.0003).abs() < 1e-15);
    let v = insight_like.vectors();
    let ip = insight_like.internal();
    for (x, y, z) in [(0.0, 0.0, 2.0), (0.3, -0.2, 3.0), (-0.4, 0.35, 1.5)] {
        let p = v.c + v.a * z + ip.h_prime * x * z + ip.v_prime * y * z;
        let ours = insight_like.project_point(&p).expect("visible");
        let cmod = cmod_cahvor_project(&v, &p);
        assert!((ours - cmod).norm() < 1e-9, "{ours} vs {cmod}");
        // Round trip, and the Jacobian against central differences (exact for any |O|).
        let ray = insight_like.unproject(&ours).expect("unproject");
        let back = insight_like.project_point(&ray.at(2.0)).expect("project");
        assert!((back - ours).norm() < 1e-8, "{back} vs {ours}");
        let analytic = insight_like.project(&p).expect("visible").jacobian_px_per_m;
        let numeric = central_difference_jacobian(&insight_like, &p);
        assert!((analytic - numeric).abs().max() <= 1e-6 * numeric.abs().max());
    }
    // CAHVORE too (the hazcam with O stretched): round trip and Jacobian.
    let fisheye = stretched(&hazcam_left(), 1.0, 1.0005);
    assert_eq!(fisheye.unit_warnings().len(), 1);
    let (v, ip) = (fisheye.vectors(), fisheye.internal());
    for (x, y, z) in [(0.2, 0.1, 1.0), (-0.6, 0.5, 0.8)] {
        let p = v.c + v.a * z + ip.h_prime * x * z + ip.v_prime * y * z;
        let px = fisheye.project_point(&p).expect("visible");
        // Exact where the ray is refined (a CAHVORE pixel's points are a curve, not a
        // line, for a non-unit O: docs/cameras.md).
        let at = epec::geometry::camera::REFINE_AT_M;
        assert!(pixel_round_trip(&fisheye, px, at) < 1e-9);
        let analytic = fisheye.project(&p).expect("visible").jacobian_px_per_m;
        let numeric = central_difference_jacobian(&fisheye, &p);
        assert!((analytic - numeric).abs().max() <= 1e-6 * numeric.abs().max());
    }
    // A unit model gives no warning; an axis of zero length is refused.
    assert!(hazcam_left().unit_warnings().is_empty());
    let mut z = navcam_left().vectors();
    z.o = Vector3::zeros();
    assert!(matches!(
        CameraModel::new(CameraKind::Cahvor, z, None),
        Err(CameraError::Degenerate(_))
    ));
}

#[test]
fn renormalizing_o_would_move_a_far_off_axis_hazcam_pixel() {
    // The MER hazcam's O as printed (|O| − 1 ≈ 1e-6) against the same O renormalized:
    // far off axis the two models part by tens of micropixels, which is why O is used as
    // given. The bound is loose on purpose: it says the effect exists and is small.
    let cam = hazcam_left();
    let mut unit = cam.vectors();
    unit.o = unit.o.normalize();
    let renormalized = CameraModel::new(cam.kind(), unit, cam.dimensions_px()).expect("valid");
    let (v, ip) = (cam.vectors(), cam.internal());
    let p = v.c + v.a * 0.5 + ip.h_prime * 0.9 * 0.5 + ip.v_prime * 0.9 * 0.5;
    let a = cam.project_point(&p).expect("visible");
    let b = renormalized.project_point(&p).expect("visible");
    let moved = (a - b).norm();
    eprintln!("renormalizing O moves the pixel by {moved:e} px");
    assert!(moved > 1e-6 && moved < 1e-3, "{moved}");
}
