//! The AprilTag detector's accuracy study (issue #26, item 6): rendered tag36h11 tags
//! (4 cm, id 7) over the MER-B front hazcam's field, at 0, 0.5 and 1 px of blur, SNR 20,
//! 50 and 200, and tilts of 0°, 30°, 45° and 60°. Each cell renders `N` tags (ranges
//! 0.5–0.9 m, positions over the central 90 % of the image in both axes, tilt sign
//! alternating, any turn in the plane), finds them from an arm prediction 12 mm and
//! 0.014 rad off, and reports the median and 95th percentile of the four corners' error
//! against the projected true corners, the mean error (bias) per axis, how many were
//! found, and the time per detection.
//!
//! `cargo run --release --example tag_study [N] [DIR]` (default 30) prints a Markdown
//! table. With `DIR`, every render is also written there as an 8-bit PNG, with
//! `truth.jsonl` (the true corners in the layout's order, and this detector's), for
//! `benches/opencv/compare_aruco.py` to run OpenCV's detector on the same images.

use std::io::Write;

use epec::formats::raster::{self, Depth};
use epec::sim::render::{Exposure, TagScene, render_tag};
use epec::vision::GreyImage;
use epec::vision::tag::{Tag, TagPrior, detect_tag};
use epec::vision::window::search_window;
use nalgebra::{Matrix3, Rotation3, Unit, Vector2, Vector3};

const SIDE_M: f64 = 0.04;
const ID: usize = 7;

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 * q).ceil() as usize).clamp(1, sorted.len()) - 1]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(30);
    let dir = args.next().map(std::path::PathBuf::from);
    let mut truth_file = dir.as_ref().map(|d| {
        std::fs::create_dir_all(d).expect("dir");
        std::fs::File::create(d.join("truth.jsonl")).expect("truth.jsonl")
    });
    let (cam, _) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("pair");
    let [w, h] = cam.dimensions_px().expect("size");
    let radius = SIDE_M * 5.0 / 8.0 * std::f64::consts::SQRT_2;
    println!(
        "| blur (px) | SNR | tilt | found | median (px) | 95th pct (px) | bias (px) | ms/detection |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for blur in [0.0, 0.5, 1.0] {
        for snr in [20.0, 50.0, 200.0] {
            for tilt in [0.0f64, 30.0, 45.0, 60.0] {
                let (mut errs, mut bias, mut found) = (vec![], Vector2::zeros(), 0);
                let mut detect_s = 0.0;
                for k in 0..n {
                    let fx = 0.05 + 0.9 * ((k as f64 * 0.618_034) % 1.0);
                    let fy = 0.05 + 0.9 * ((k as f64 * 0.754_878 + 0.3) % 1.0);
                    let range = 0.5 + 0.4 * ((k as f64 * 0.569_840) % 1.0);
                    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                    let px = Vector2::new(f64::from(w) * fx, f64::from(h) * fy);
                    let centre = cam.unproject(&px).expect("ray").at(range);
                    let z = -(centre - cam.center_m()).normalize();
                    let above = cam
                        .unproject(&(px + Vector2::new(0.0, -5.0)))
                        .expect("ray")
                        .at(range);
                    let y = (above - centre - z * (above - centre).dot(&z)).normalize();
                    let upright = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
                        y.cross(&z),
                        y,
                        z,
                    ]));
                    let across = Unit::new_normalize(z.cross(&Vector3::new(0.3, 0.2, 1.0)));
                    let rotation = Rotation3::from_axis_angle(&across, sign * tilt.to_radians())
                        * Rotation3::from_axis_angle(
                            &Unit::new_normalize(z),
                            (37.0 * k as f64).to_radians(),
                        )
                        * upright;
                    let scene = TagScene {
                        centre_m: centre,
                        rotation,
                        side_m: SIDE_M,
                        id: ID,
                        surround_share: 0.3,
                    };
                    let exposure = Exposure {
                        background_dn: 600.0,
                        gradient_dn_per_px: [0.4, -0.25],
                        contrast_dn: 1800.0,
                        blur_px: blur,
                        read_noise_dn: 0.0,
                        gain_e_per_dn: Some(5.0),
                        full_scale_dn: 4095.0,
                        supersample: 8,
                        glints: Vec::new(),
                        seed: 9000 + k,
                    }
                    .with_snr(snr);
                    let img = render_tag(&cam, w as usize, h as usize, &scene, &exposure)
                        .expect("render");
                    let half = SIDE_M / 2.0;
                    let truth: Vec<Vector2<f64>> =
                        [(-half, -half), (half, -half), (half, half), (-half, half)]
                            .iter()
                            .map(|(x, y)| {
                                cam.project_point(&(centre + rotation * Vector3::new(*x, *y, 0.0)))
                                    .expect("corner")
                            })
                            .collect();
                    let prior = TagPrior {
                        centre_m: centre + Vector3::new(0.008, -0.007, 0.006),
                        rotation: Rotation3::new(Vector3::new(0.007, 0.0, 0.012)) * rotation,
                    };
                    let window =
                        search_window(&cam, &prior.centre_m, radius, 0.025, None).expect("window");
                    let t0 = std::time::Instant::now();
                    let d = detect_tag(
                        &img,
                        &cam,
                        &Tag {
                            side_m: SIDE_M,
                            id: ID,
                        },
                        &prior,
                        &window,
                    );
                    detect_s += t0.elapsed().as_secs_f64();
                    if let Ok(d) = &d {
                        found += 1;
                        for (f, t) in d.corners.iter().zip(&truth) {
                            errs.push((f - t).norm());
                            bias += f - t;
                        }
                    }
                    if let (Some(dir), Some(file)) = (&dir, truth_file.as_mut()) {
                        let name = format!("b{blur}_s{snr}_t{tilt}_{k}.png");
                        std::fs::write(dir.join(&name), eight_bit_png(&img)).expect("write");
                        let ours = d
                            .as_ref()
                            .ok()
                            .map(|d| d.corners.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>());
                        let line = serde_json::json!({
                            "file": name, "blur_px": blur, "snr": snr, "tilt_deg": tilt, "id": ID,
                            "corners": truth.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
                            "epec_corners": ours,
                        });
                        writeln!(file, "{line}").expect("truth");
                    }
                }
                errs.sort_by(f64::total_cmp);
                let b = bias / (4 * found.max(1)) as f64;
                println!(
                    "| {blur} | {snr} | {tilt}° | {found}/{n} | {:.4} | {:.4} | ({:+.4}, {:+.4}) | {:.1} |",
                    quantile(&errs, 0.5),
                    quantile(&errs, 0.95),
                    b.x,
                    b.y,
                    1e3 * detect_s / n as f64
                );
            }
        }
    }
}

/// The image scaled from its full scale to 8 bits, as OpenCV's detector takes it.
fn eight_bit_png(img: &GreyImage) -> Vec<u8> {
    let scale = 255.0 / img.full_scale_dn();
    let px: Vec<f32> = img
        .pixels()
        .iter()
        .map(|v| (v * scale).round().clamp(0.0, 255.0))
        .collect();
    let eight = GreyImage::new(img.width(), img.height(), px, 255.0).expect("image");
    raster::write_png(&eight, Depth::Eight).expect("png")
}
