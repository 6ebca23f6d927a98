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
//!
//! `cargo run --release --example tag_study cells` instead sweeps the cell size: tags at
//! 0°, 45°, 60° and 70° of tilt, 0.7 to 1.8 m away (cells of 3.5 down to 0.5 px along the
//! foreshortened axis), 12 renders each at SNR 20, and reports for each how many were
//! found, the bits read wrong, the largest corner error (also as a multiple of the
//! detection's own `pixel_sigma_px`) and the first refusal's reason.

use std::io::Write;

use epec::formats::raster::{self, Depth};
use epec::sim::render::{Exposure, TagScene, render_tag};
use epec::vision::tag::{Tag, TagDetection, TagPrior, detect_tag};
use epec::vision::window::search_window;
use epec::vision::{DetectError, GreyImage};
use nalgebra::{Rotation3, Vector2, Vector3};

const SIDE_M: f64 = 0.04;
const ID: usize = 7;

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 * q).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// One render and its detection.
struct Case {
    image: GreyImage,
    /// The true corners, the layout's order.
    truth: Vec<Vector2<f64>>,
    /// The narrower of the two cell widths at the tag's centre, pixels.
    cell_px: f64,
    found: Result<TagDetection, DetectError>,
    detect_s: f64,
}

/// The `k`th tag of a cell at `(fx, fy)` of the image, `range` metres away.
fn case(
    cam: &epec::geometry::camera::CameraModel,
    k: u64,
    [fx, fy]: [f64; 2],
    range: f64,
    tilt_deg: f64,
    blur: f64,
    snr: f64,
) -> Case {
    let [w, h] = cam.dimensions_px().expect("size");
    let radius = SIDE_M * 5.0 / 8.0 * std::f64::consts::SQRT_2;
    let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    let px = Vector2::new(f64::from(w) * fx, f64::from(h) * fy);
    let (centre, rotation) =
        TagScene::facing(cam, &px, range, sign * tilt_deg, 37.0 * k as f64).expect("in view");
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
    let image = render_tag(cam, w as usize, h as usize, &scene, &exposure).expect("render");
    let at = |x: f64, y: f64| {
        cam.project_point(&(centre + rotation * Vector3::new(x, y, 0.0)))
            .expect("in view")
    };
    let half = SIDE_M / 2.0;
    let truth = [(-half, -half), (half, -half), (half, half), (-half, half)]
        .iter()
        .map(|(x, y)| at(*x, *y))
        .collect();
    let cell = SIDE_M / 8.0;
    let cell_px = (at(cell, 0.0) - at(0.0, 0.0))
        .norm()
        .min((at(0.0, cell) - at(0.0, 0.0)).norm());
    let prior = TagPrior {
        centre_m: centre + Vector3::new(0.008, -0.007, 0.006),
        rotation: Rotation3::new(Vector3::new(0.007, 0.0, 0.012)) * rotation,
    };
    let window = search_window(cam, &prior.centre_m, radius, 0.025, None).expect("window");
    let t0 = std::time::Instant::now();
    let found = detect_tag(
        &image,
        cam,
        &Tag {
            side_m: SIDE_M,
            id: ID,
        },
        &prior,
        &window,
    );
    Case {
        image,
        truth,
        cell_px,
        found,
        detect_s: t0.elapsed().as_secs_f64(),
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let first = args.next();
    let (cam, _) = epec::models::builtin::builtin_pair("mer-b", "front_hazcam").expect("pair");
    if first.as_deref() == Some("cells") {
        cell_sweep(&cam);
        return;
    }
    let n: u64 = first.and_then(|s| s.parse().ok()).unwrap_or(30);
    let dir = args.next().map(std::path::PathBuf::from);
    let mut truth_file = dir.as_ref().map(|d| {
        std::fs::create_dir_all(d).expect("dir");
        std::fs::File::create(d.join("truth.jsonl")).expect("truth.jsonl")
    });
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
                    let at = [
                        0.05 + 0.9 * ((k as f64 * 0.618_034) % 1.0),
                        0.05 + 0.9 * ((k as f64 * 0.754_878 + 0.3) % 1.0),
                    ];
                    let range = 0.5 + 0.4 * ((k as f64 * 0.569_840) % 1.0);
                    let c = case(&cam, k, at, range, tilt, blur, snr);
                    detect_s += c.detect_s;
                    if let Ok(d) = &c.found {
                        found += 1;
                        for (f, t) in d.corners.iter().zip(&c.truth) {
                            errs.push((f - t).norm());
                            bias += f - t;
                        }
                    }
                    if let (Some(dir), Some(file)) = (&dir, truth_file.as_mut()) {
                        let name = format!("b{blur}_s{snr}_t{tilt}_{k}.png");
                        std::fs::write(dir.join(&name), eight_bit_png(&c.image)).expect("write");
                        let ours = c
                            .found
                            .as_ref()
                            .ok()
                            .map(|d| d.corners.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>());
                        let line = serde_json::json!({
                            "file": name, "blur_px": blur, "snr": snr, "tilt_deg": tilt, "id": ID,
                            "corners": c.truth.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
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

/// Found, bits off and the worst corner error as the cells shrink.
fn cell_sweep(cam: &epec::geometry::camera::CameraModel) {
    println!(
        "| blur (px) | tilt | range (m) | narrowest cell (px) | found | bits off | worst corner (px) | worst error / σ | first refusal |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for blur in [0.5, 1.0] {
        for tilt in [0.0, 45.0, 60.0, 70.0] {
            for range in [0.7, 0.9, 1.1, 1.3, 1.5, 1.8] {
                let (mut found, mut bits, mut worst, mut cell) = (0, 0, 0.0f64, f64::INFINITY);
                let mut worst_z = 0.0f64;
                let mut refusal = None;
                for k in 0..12u64 {
                    let at = [
                        0.2 + 0.6 * ((k as f64 * 0.618_034) % 1.0),
                        0.2 + 0.6 * ((k as f64 * 0.754_878 + 0.3) % 1.0),
                    ];
                    let c = case(cam, k, at, range, tilt, blur, 20.0);
                    cell = cell.min(c.cell_px);
                    match &c.found {
                        Ok(d) => {
                            found += 1;
                            bits += d.reading.hamming_bits;
                            for (f, t) in d.corners.iter().zip(&c.truth) {
                                worst = worst.max((f - t).norm());
                                worst_z = worst_z.max((f - t).norm() / d.pixel_sigma_px);
                            }
                        }
                        Err(e) => {
                            refusal.get_or_insert_with(|| {
                                let text = e.to_string();
                                let why = text.split_once(": ").map_or(text.as_str(), |w| w.1);
                                why.chars().take(70).collect::<String>()
                            });
                        }
                    }
                }
                println!(
                    "| {blur} | {tilt}° | {range} | {cell:.2} | {found}/12 | {bits} | {worst:.3} | {worst_z:.1} | {} |",
                    refusal.unwrap_or_default()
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
