//! The AprilTag detector against rendered truth: the pixel convention and the corners'
//! order against an independent rasterisation, the targets across the hazcam field, a
//! saturated glint, another tag or a turned one refused, and no tag found in a thousand
//! windows that hold none (other tags among them).

use epec::geometry::camera::{CameraKind, CameraModel, CameraVectors};
use epec::sim::render::{Exposure, Glint, TagScene, render_tag};
use epec::vision::tag::{Tag, TagDetection, TagPrior, detect_tag};
use epec::vision::tag36h11::{self, CODES};
use epec::vision::window::search_window;
use epec::vision::{DetectError, GreyImage};
use nalgebra::{Matrix3, Rotation3, Unit, Vector2, Vector3};

const SIDE_M: f64 = 0.04;
const ID: usize = 7;

fn hazcam() -> CameraModel {
    epec::models::builtin::builtin_pair("mer-b", "front_hazcam")
        .expect("pair")
        .0
}

fn exposure(blur_px: f64, snr: f64, seed: u64) -> Exposure {
    Exposure {
        background_dn: 600.0,
        gradient_dn_per_px: [0.4, -0.25],
        contrast_dn: 1800.0,
        blur_px,
        read_noise_dn: 0.0,
        gain_e_per_dn: Some(5.0),
        full_scale_dn: 4095.0,
        supersample: 8,
        glints: Vec::new(),
        seed,
    }
    .with_snr(snr)
}

/// A tag at `range_m` along the ray of `pixel`, upright and facing the camera, then
/// turned by `turn_deg` in its plane and tilted by `tilt_deg` about an axis across the
/// line of sight.
fn scene_at(
    camera: &CameraModel,
    pixel: Vector2<f64>,
    range_m: f64,
    tilt_deg: f64,
    turn_deg: f64,
) -> TagScene {
    let (centre, rotation) =
        TagScene::facing(camera, &pixel, range_m, tilt_deg, turn_deg).expect("in view");
    TagScene {
        centre_m: centre,
        rotation,
        side_m: SIDE_M,
        id: ID,
        surround_share: 0.3,
    }
}

/// What the arm would predict: the scene's pose off by about 12 mm and 0.014 rad.
fn prior_of(centre_m: Vector3<f64>, rotation: Rotation3<f64>) -> TagPrior {
    TagPrior {
        centre_m: centre_m + Vector3::new(0.008, -0.007, 0.006),
        rotation: Rotation3::new(Vector3::new(0.007, 0.0, 0.012)) * rotation,
    }
}

fn detect(
    image: &GreyImage,
    camera: &CameraModel,
    prior: &TagPrior,
    id: usize,
) -> Result<TagDetection, DetectError> {
    // The white border's corner: 5 cells of the 8 in the side, from the centre.
    let radius = SIDE_M * 5.0 / 8.0 * std::f64::consts::SQRT_2;
    let w = search_window(camera, &prior.centre_m, radius, 0.025, None).expect("window");
    detect_tag(image, camera, &Tag { side_m: SIDE_M, id }, prior, &w)
}

/// The true corners' pixels in the layout's order.
fn true_corners(camera: &CameraModel, scene: &TagScene) -> [Vector2<f64>; 4] {
    let h = SIDE_M / 2.0;
    [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(x, y)| {
        camera
            .project_point(&(scene.centre_m + scene.rotation * Vector3::new(x, y, 0.0)))
            .expect("corner")
    })
}

#[test]
fn the_first_pixels_centre_is_0_0_and_the_corners_come_in_the_layouts_order() {
    // A pinhole (CAHV) looking along z, f = 400 px: an upright tag facing it at z = 1 m
    // images as an exact square of side 16 px (2 px cells), drawn here by area (16 × 16
    // points per pixel), pixel (s, l) covering [s − ½, s + ½] × [l − ½, l + ½]. Upright
    // seen from the front puts the tag's y up, toward smaller lines, so its corner
    // (−s/2, −s/2) is the square's bottom-left: (c − 8, c + 8) in pixels.
    let (f, hc, vc) = (400.0, 80.0, 60.0);
    let cam = CameraModel::new(
        CameraKind::Cahv,
        CameraVectors {
            c: Vector3::zeros(),
            a: Vector3::z(),
            h: Vector3::new(f, 0.0, hc),
            v: Vector3::new(0.0, f, vc),
            o: Vector3::z(),
            r: Vector3::zeros(),
            e: Vector3::zeros(),
        },
        Some([200, 160]),
    )
    .expect("cahv");
    let cell_px = SIDE_M * f / 8.0;
    let code = CODES[ID];
    for centre_px in [
        Vector2::new(90.0, 70.0),
        Vector2::new(90.5, 70.25),
        Vector2::new(101.3, 55.5),
    ] {
        let mut px = Vec::with_capacity(200 * 160);
        for l in 0..160 {
            for s in 0..200 {
                let mut white = 0;
                for j in 0..16 {
                    for i in 0..16 {
                        let x = s as f64 - 0.5 + (i as f64 + 0.5) / 16.0;
                        let y = l as f64 - 0.5 + (j as f64 + 0.5) / 16.0;
                        // Cells of the 10 × 10 tag from its top-left, white border
                        // included; the surround is black.
                        let col = ((x - centre_px.x) / cell_px + 5.0).floor();
                        let row = ((y - centre_px.y) / cell_px + 5.0).floor();
                        if !(0.0..10.0).contains(&col) || !(0.0..10.0).contains(&row) {
                            continue;
                        }
                        let (col, row) = (col as usize, row as usize);
                        let is_white = if col == 0 || col == 9 || row == 0 || row == 9 {
                            true
                        } else if col == 1 || col == 8 || row == 1 || row == 8 {
                            false
                        } else {
                            tag36h11::is_white(code, row - 2, col - 2)
                        };
                        white += usize::from(is_white);
                    }
                }
                px.push((500.0 + 2000.0 * white as f64 / 256.0) as f32);
            }
        }
        let img = GreyImage::new(200, 160, px, 4095.0).expect("image");
        let c3 = Vector3::new((centre_px.x - hc) / f, (centre_px.y - vc) / f, 1.0);
        let upright = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            Vector3::x(),
            -Vector3::y(),
            -Vector3::z(),
        ]));
        let d = detect(&img, &cam, &prior_of(c3, upright), ID).expect("found");
        let h = SIDE_M * f / 2.0;
        let expected =
            [(-h, h), (h, h), (h, -h), (-h, -h)].map(|(x, y)| centre_px + Vector2::new(x, y));
        for (k, (found, truth)) in d.corners.iter().zip(&expected).enumerate() {
            // A half-pixel convention error would be 0.5 px off, a corner out of order
            // 16 px. What this image with no blur at all leaves is the edge model's own
            // bias: a Gaussian edge of the pixel's σ, √(1/12), against a box pixel's
            // linear ramp. An edge d from a pixel centre covers ½ + d of it, which the
            // Gaussian matches at σ·Φ⁻¹(½ + d); the gap peaks at 0.057 px near d = 0.3,
            // and every edge of an axis-aligned tag has the same phase, so a corner may
            // be off by up to 0.057·√2 = 0.08 px (under blur the gap vanishes; the field
            // study below holds 0.05 px at 0.5 px of blur).
            assert!(
                (found - truth).norm() < 0.1,
                "centre {centre_px:?}, corner {k}: found {found:?}, truth {truth:?}"
            );
        }
        assert_eq!(d.reading.id, ID);
        assert_eq!(d.reading.hamming_bits, 0);
    }
}

#[test]
fn across_the_hazcam_field_the_corners_are_found_to_the_targets() {
    let cam = hazcam();
    let [w, h] = cam.dimensions_px().expect("size");
    let n = 60u64;
    let (mut found, mut errors) = (0, Vec::new());
    for k in 0..n {
        // A low-discrepancy walk over the central 90 % of the field (golden-ratio steps),
        // ranges 0.5–0.9 m, tilts 0°, 15°, 30° and 45° alternating in sign, any turn.
        let fx = 0.05 + 0.9 * ((k as f64 * 0.618_034) % 1.0);
        let fy = 0.05 + 0.9 * ((k as f64 * 0.754_878 + 0.3) % 1.0);
        let range = 0.5 + 0.4 * ((k as f64 * 0.569_840) % 1.0);
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let tilt = sign * 45.0 * (k % 4) as f64 / 3.0;
        let px = Vector2::new(f64::from(w) * fx, f64::from(h) * fy);
        let scene = scene_at(&cam, px, range, tilt, 37.0 * k as f64);
        let img = render_tag(
            &cam,
            w as usize,
            h as usize,
            &scene,
            &exposure(0.5, 50.0, 2000 + k),
        )
        .expect("render");
        let truth = true_corners(&cam, &scene);
        if let Ok(d) = detect(&img, &cam, &prior_of(scene.centre_m, scene.rotation), ID) {
            found += 1;
            errors.extend(d.corners.iter().zip(&truth).map(|(f, t)| f - t));
        }
    }
    // The target: found in at least 99 % of windows that hold the tag (all 60).
    assert_eq!(found, n, "found {found} of {n}");
    let mut norms: Vec<f64> = errors.iter().map(|e| e.norm()).collect();
    norms.sort_by(f64::total_cmp);
    let q = |p: f64| norms[((norms.len() as f64 * p).ceil() as usize).clamp(1, norms.len()) - 1];
    // The targets at SNR 50, 0.5 px blur, tilts up to 45°.
    assert!(q(0.5) <= 0.05, "median {:.4} px", q(0.5));
    assert!(q(0.95) <= 0.15, "95th percentile {:.4} px", q(0.95));
    // Bias: the mean corner error per axis. One corner's error scatters by about
    // 0.02 px, so the mean of 240 by about 0.0015 px; 0.02 px is a twenty-fifth of a
    // half-pixel convention slip.
    let mean = errors.iter().sum::<Vector2<f64>>() / errors.len() as f64;
    assert!(mean.amax() <= 0.02, "bias {mean:?}");
}

#[test]
fn oblique_tags_are_read_down_to_cells_of_a_pixel_and_refused_below() {
    // Tags at 60°, 0.7 to 2.5 m from the hazcam, turned in their plane so that the tilt
    // foreshortens one cell axis (by cos 60° = 0.5) or both less: their narrower cell is
    // about 0.5 to 2 px wide. The finest pattern a tag carries (cells alternating) has a
    // period of two cells, and the pixels resolve periods of two pixels and longer, so a
    // cell of a pixel or more can be read and one well under cannot:
    // * cells of 1.2 px or more: found, every time, as the arm model's tag (1.5 px was
    //   the old gate, which refused the 60° tags the study renders at 0.9 m);
    // * cells of 0.9 px or less: not found, whether the gate (measured at the fitted pose,
    //   hence the margin) or the reading refuses them;
    // * whatever is found has its corners within 0.3 px, the pixel σ the service assumes
    //   for a pair that states none, which the observation's covariance is built on.
    let cam = hazcam();
    let [w, h] = cam.dimensions_px().expect("size");
    let centre_px = Vector2::new(f64::from(w) * 0.45, f64::from(h) * 0.55);
    let (mut readable, mut unreadable, mut between) = (0, 0, 0);
    let mut k = 0;
    for range in [0.7, 0.8, 1.0, 2.2, 2.5] {
        for turn in [0.0, 30.0, 60.0, 90.0] {
            k += 1;
            let scene = scene_at(&cam, centre_px, range, 60.0, turn);
            let img = render_tag(
                &cam,
                w as usize,
                h as usize,
                &scene,
                &exposure(0.5, 50.0, 4000 + k),
            )
            .expect("render");
            let at = |x: f64, y: f64| {
                cam.project_point(&(scene.centre_m + scene.rotation * Vector3::new(x, y, 0.0)))
                    .expect("in view")
            };
            let cell = SIDE_M / 8.0;
            let cell_px = (at(cell, 0.0) - at(0.0, 0.0))
                .norm()
                .min((at(0.0, cell) - at(0.0, 0.0)).norm());
            let found = detect(&img, &cam, &prior_of(scene.centre_m, scene.rotation), ID);
            if let Ok(d) = &found {
                assert_eq!(d.reading.id, ID);
                for (f, t) in d.corners.iter().zip(&true_corners(&cam, &scene)) {
                    assert!(
                        (f - t).norm() < 0.3,
                        "{range} m, turn {turn}°, cells {cell_px:.2} px: corner off by {:.3} px",
                        (f - t).norm()
                    );
                }
            }
            if cell_px >= 1.2 {
                readable += 1;
                assert!(
                    found.is_ok(),
                    "{range} m, turn {turn}°, cells {cell_px:.2} px: {:?}",
                    found.err()
                );
            } else if cell_px <= 0.9 {
                unreadable += 1;
                assert!(
                    matches!(found, Err(DetectError::NotFound(_))),
                    "{range} m, turn {turn}°, cells {cell_px:.2} px: found"
                );
            } else {
                between += 1;
            }
        }
    }
    eprintln!(
        "cells of 1.2 px or more: {readable}; 0.9 px or less: {unreadable}; between: {between}"
    );
    assert!(
        readable >= 8 && unreadable >= 4,
        "{readable} readable, {unreadable} not"
    );
}

#[test]
fn a_glint_on_the_tag_is_counted_and_another_or_a_turned_tag_is_not_taken() {
    let cam = hazcam();
    let [w, h] = cam.dimensions_px().expect("size");
    let scene = scene_at(&cam, Vector2::new(600.0, 420.0), 0.7, 20.0, 10.0);
    let truth = true_corners(&cam, &scene);
    let centre = cam.project_point(&scene.centre_m).expect("centre");
    let prior = prior_of(scene.centre_m, scene.rotation);
    // A glint on the tag, and one 40 px away (the tag is about 26 px across).
    for (glint, saturated) in [(centre, true), (centre + Vector2::new(0.0, 40.0), false)] {
        let mut exp = exposure(0.5, 50.0, 21);
        exp.glints = vec![Glint {
            pixel: glint,
            radius_px: 1.5,
        }];
        let img = render_tag(&cam, w as usize, h as usize, &scene, &exp).expect("render");
        let d = detect(&img, &cam, &prior, ID).expect("found");
        assert_eq!(d.quality.saturated_pixels > 0, saturated, "{:?}", d.quality);
        // Saturated pixels are left out of the fit, so the corners still hold.
        for (f, t) in d.corners.iter().zip(&truth) {
            assert!((f - t).norm() < 0.1, "{:?}", f - t);
        }
    }
    // Another id where this one is expected, and this one turned a quarter: not found,
    // each for what it is.
    let other = TagScene {
        id: ID + 100,
        ..scene
    };
    let img = render_tag(
        &cam,
        w as usize,
        h as usize,
        &other,
        &exposure(0.5, 50.0, 22),
    )
    .expect("render");
    match detect(&img, &cam, &prior, ID) {
        Err(DetectError::NotFound(why)) => {
            assert!(why.contains(&format!("read as tag {}", ID + 100)), "{why}")
        }
        other => panic!("another tag was taken for tag {ID}: {other:?}"),
    }
    let z = Unit::new_normalize(scene.rotation * Vector3::z());
    let turned = TagScene {
        rotation: Rotation3::from_axis_angle(&z, std::f64::consts::FRAC_PI_2) * scene.rotation,
        ..scene
    };
    let img = render_tag(
        &cam,
        w as usize,
        h as usize,
        &turned,
        &exposure(0.5, 50.0, 23),
    )
    .expect("render");
    match detect(&img, &cam, &prior, ID) {
        // A quarter turn counter-clockwise is three clockwise.
        Err(DetectError::NotFound(why)) => assert!(why.contains("3 quarter turn(s)"), "{why}"),
        other => panic!("a turned tag was taken: {other:?}"),
    }
}

#[test]
fn no_tag_is_found_in_a_thousand_windows_that_hold_none() {
    // One hazcam image strewn with what is not tag 7: other tags of the same size (ids
    // 0–99 but 7), checkerboards of the tag's cell size, dark squares of the tag's black
    // border, and bright discs, over a background gradient and noise (SNR 50). Every
    // hundredth window is centred on another tag, the likeliest to be taken for it.
    let cam = hazcam();
    let [w, h] = cam.dimensions_px().expect("size");
    let (w, h) = (w as usize, h as usize);
    let exp = exposure(0.5, 50.0, 77);
    let mut rng = 4242u64;
    let mut next = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut px: Vec<f64> = (0..w * h)
        .map(|k| 600.0 + 0.4 * (k % w) as f64 - 0.25 * (k / w) as f64)
        .collect();
    let mut others = Vec::new();
    for k in 0..300usize {
        let centre = Vector2::new(
            40.0 + next() * (w as f64 - 80.0),
            40.0 + next() * (h as f64 - 80.0),
        );
        if k % 3 == 0 {
            // Another tag, drawn by the renderer alone on a black canvas, then added.
            let id = (k / 3) % 100;
            if id == ID {
                continue;
            }
            let mut scene = scene_at(&cam, centre, 0.7, 30.0 * next() - 15.0, 360.0 * next());
            scene.id = id;
            let mut e = exp.clone();
            e.background_dn = 0.0;
            e.gradient_dn_per_px = [0.0, 0.0];
            e.read_noise_dn = 0.0;
            e.gain_e_per_dn = None;
            let img = render_tag(&cam, w, h, &scene, &e).expect("render");
            for (v, t) in px.iter_mut().zip(img.pixels()) {
                *v += f64::from(*t);
            }
            others.push(centre);
            continue;
        }
        let size = 6.0 + 10.0 * next();
        let (cx, cy) = (centre.x, centre.y);
        for l in (cy - size - 2.0) as usize..(cy + size + 2.0) as usize {
            for s in (cx - size - 2.0) as usize..(cx + size + 2.0) as usize {
                let (x, y) = (s as f64 - cx, l as f64 - cy);
                px[l * w + s] += match k % 3 {
                    1 if x.abs().max(y.abs()) < size => {
                        // A checkerboard of 3 px cells, or a dark square.
                        if k % 2 == 0 {
                            let (i, j) = ((x / 3.0).floor() as i64, (y / 3.0).floor() as i64);
                            if (i + j) % 2 == 0 { 1800.0 } else { 0.0 }
                        } else {
                            -500.0
                        }
                    }
                    2 if x.hypot(y) < size => 1800.0,
                    _ => 0.0,
                };
            }
        }
    }
    let noise = exp.noise_at_dn(600.0 + 900.0);
    let mut g = 99u64;
    let values: Vec<f32> = px
        .iter()
        .map(|v| {
            // Box–Muller from a second stream.
            g = g
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u1 = ((g >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
            g = g
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u2 = (g >> 11) as f64 / (1u64 << 53) as f64;
            let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            (v + noise * n).round().clamp(0.0, 4095.0) as f32
        })
        .collect();
    let img = GreyImage::new(w, h, values, 4095.0).expect("image");
    let (mut tested, mut false_found) = (0, Vec::new());
    for k in 0..1000u64 {
        let p = if k % 100 == 0 && !others.is_empty() {
            others[(k / 100) as usize % others.len()]
        } else {
            let fx = 0.05 + 0.9 * ((k as f64 * 0.618_034) % 1.0);
            let fy = 0.05 + 0.9 * ((k as f64 * 0.754_878 + 0.1) % 1.0);
            Vector2::new(w as f64 * fx, h as f64 * fy)
        };
        let scene = scene_at(&cam, p, 0.7, 0.0, 0.0);
        tested += 1;
        if let Ok(d) = detect(&img, &cam, &prior_of(scene.centre_m, scene.rotation), ID) {
            false_found.push((p, d.pixel, d.reading));
        }
    }
    assert_eq!(tested, 1000);
    assert!(others.len() >= 90, "{} other tags drawn", others.len());
    assert!(
        false_found.is_empty(),
        "{} false detections, first {:?}",
        false_found.len(),
        false_found.first()
    );
}
