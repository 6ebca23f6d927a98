//! The ring detector's accuracy study (issue #26, item 6): rendered rings over the MER-B
//! front hazcam's field, at 0, 0.5 and 1 px of blur, SNR 20, 50 and 200, and tilts of 0°,
//! 30° and 60°. Each cell renders `N` rings (ranges 0.6–1.0 m, positions over the central
//! 90 % of the image in both axes, tilt sign alternating), finds them from an arm
//! prediction 12 mm and 0.01 rad off, and reports the median and 95th percentile of the
//! error against the projected true centre, the mean error (bias) per axis, and how many
//! were found. Beside it, a blob's intensity centroid (background known) on the same
//! renders: what a detector that does not fit through the camera model would answer.
//!
//! `cargo run --release --example detection_study [N]` (default 40) prints a Markdown
//! table; `docs/detection.md` holds its output.

use epec::geometry::kinematics::Polarity;
use epec::sim::render::{Exposure, RingScene, render_ring};
use epec::vision::ring::{Ring, RingPrior, detect_ring};
use epec::vision::window::search_window;
use nalgebra::{Rotation3, Unit, Vector2, Vector3};

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 * q).ceil() as usize).clamp(1, sorted.len()) - 1]
}

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    let (cam, _) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("pair");
    let [w, h] = cam.dimensions_px().expect("size");
    let ring = Ring {
        inner_radius_m: 0.008,
        outer_radius_m: 0.015,
        polarity: Polarity::Bright,
    };
    println!(
        "| blur (px) | SNR | tilt | found | median (px) | 95th pct (px) | bias (px) | centroid median (px) | ms/detection |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for blur in [0.0, 0.5, 1.0] {
        for snr in [20.0, 50.0, 200.0] {
            for tilt in [0.0f64, 30.0, 60.0] {
                let (mut errs, mut cents, mut bias, mut found) =
                    (vec![], vec![], Vector2::zeros(), 0);
                let mut detect_s = 0.0;
                for k in 0..n {
                    let fx = 0.05 + 0.9 * ((k as f64 * 0.618_034) % 1.0);
                    let fy = 0.05 + 0.9 * ((k as f64 * 0.754_878 + 0.3) % 1.0);
                    let range = 0.6 + 0.4 * ((k as f64 * 0.569_840) % 1.0);
                    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                    let px = Vector2::new(f64::from(w) * fx, f64::from(h) * fy);
                    let centre = cam.unproject(&px).expect("ray").at(range);
                    let toward = -(centre - cam.center_m()).normalize();
                    let axis = Unit::new_normalize(toward.cross(&Vector3::z()));
                    let normal =
                        Rotation3::from_axis_angle(&axis, sign * tilt.to_radians()) * toward;
                    let scene = RingScene {
                        centre_m: centre,
                        normal: Unit::new_normalize(normal),
                        inner_radius_m: ring.inner_radius_m,
                        outer_radius_m: ring.outer_radius_m,
                    };
                    let exposure = Exposure {
                        background_dn: 800.0,
                        gradient_dn_per_px: [0.4, -0.25],
                        contrast_dn: 1500.0,
                        blur_px: blur,
                        read_noise_dn: 0.0,
                        gain_e_per_dn: Some(5.0),
                        full_scale_dn: 4095.0,
                        supersample: 8,
                        glints: Vec::new(),
                        seed: 7000 + k,
                    }
                    .with_snr(snr);
                    let img = render_ring(&cam, w as usize, h as usize, &scene, &exposure)
                        .expect("render");
                    let truth = cam.project_point(&centre).expect("projects");
                    let prior = RingPrior {
                        centre_m: centre + Vector3::new(0.008, -0.007, 0.006),
                        normal: Unit::new_normalize(
                            Rotation3::new(Vector3::new(0.007, 0.0, 0.007)) * normal,
                        ),
                    };
                    let win =
                        search_window(&cam, &prior.centre_m, ring.outer_radius_m, 0.025, None)
                            .expect("window");
                    let t = std::time::Instant::now();
                    let d = detect_ring(&img, &cam, &ring, &prior, &win);
                    detect_s += t.elapsed().as_secs_f64();
                    if let Ok(d) = d {
                        found += 1;
                        let e = d.pixel - truth;
                        bias += e;
                        errs.push(e.norm());
                    }
                    // The blob's centroid around the truth (background known here).
                    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
                    let r = 30i64;
                    for l in truth.y as i64 - r..=truth.y as i64 + r {
                        for s in truth.x as i64 - r..=truth.x as i64 + r {
                            let Some(v) = img.get(s, l) else { continue };
                            let bg = 800.0 + 0.4 * s as f64 - 0.25 * l as f64;
                            let v = f64::from(v) - bg;
                            if v > 3.0 * exposure.noise_at_dn(800.0) {
                                sw += v;
                                sx += v * s as f64;
                                sy += v * l as f64;
                            }
                        }
                    }
                    if sw > 0.0 {
                        cents.push((Vector2::new(sx / sw, sy / sw) - truth).norm());
                    }
                }
                errs.sort_by(f64::total_cmp);
                cents.sort_by(f64::total_cmp);
                let b = bias / found.max(1) as f64;
                println!(
                    "| {blur} | {snr} | {tilt}° | {found}/{n} | {:.4} | {:.4} | ({:+.4}, {:+.4}) | {:.3} | {:.1} |",
                    quantile(&errs, 0.5),
                    quantile(&errs, 0.95),
                    b.x,
                    b.y,
                    quantile(&cents, 0.5),
                    detect_s * 1000.0 / n as f64
                );
            }
        }
    }
}
