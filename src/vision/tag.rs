//! AprilTag fiducials (tag36h11) found, read and fitted through the camera model, their
//! corners to a tenth of a pixel.
//!
//! The arm says where the tag is and how it is turned, so the detector does not hunt
//! the whole image for quadrilaterals, as a general AprilTag detector does; it works in
//! the search window ([`super::window`]), in three steps:
//!
//! 1. **Coarse.** The tag as the arm predicts it (its white border, black border and
//!    data cells) is drawn as a template and correlated (normalized cross-correlation,
//!    over the tag's own pixels only) with the image at every whole-pixel shift within
//!    the window.
//! 2. **Fine.** The tag's pose — its centre (two directions across the line of sight and
//!    one along it), the two tilts of its plane and its turn in the plane — and the
//!    edges' blur are fitted by Levenberg–Marquardt so that the image the camera model
//!    predicts matches the pixels. Each pixel's ray meets the tag's plane at `(x, y)`
//!    cells from the centre; a cell's share of the pixel is the product of two blurred
//!    steps, `[Φ((x₁ − x)/(gₓσ)) − Φ((x₀ − x)/(gₓσ))]·[…y…]`, with gₓ the cells of x per
//!    pixel (from the neighbours' x) and σ the edge's width in pixels, `√(1/12 + b²)`.
//!    That is exact along every edge and smooths only the cells' corners. The background
//!    (a plane at the black level), the white level and the level of the half cell of
//!    surround beyond the white border enter linearly and are solved at every step.
//! 3. **Read.** Each data cell's centre is projected through the model and its pixel
//!    compared with halfway between black and white there; the 36 bits are matched
//!    against the family ([`super::tag36h11`]).
//!
//! The corners reported are the black border's outer corners, the fitted pose's
//! `(±s/2, ±s/2, 0)` projected through the model, in the layout's order: (−s/2, −s/2),
//! (s/2, −s/2), (s/2, s/2), (−s/2, s/2). A tag is found only when the fit passes the
//! ring's gates ([`super::ring`]: contrast, noise, edge, level, window, bound, view) and
//! its cells read as the arm model's id, unturned, within [`MAX_HAMMING_BITS`]; another
//! tag, or this one mounted turned, is *not found*, and nothing else is taken for it.

use nalgebra::{Matrix3x2, Rotation3, Unit, Vector2, Vector3, Vector4};

use super::fit::{
    Bounds, Evaluation, Rays, Region, Summary, across_sight, best_shift, jacobian, least_squares,
    levenberg_marquardt, median, noise_dn, phi, pixel_sigma, quality,
};
use super::ring::{Candidate, Expected, TILT_PRIOR_SIGMA_RAD, accept};
use super::tag36h11::{self, BORDER_CELLS, DATA_CELLS, Reading};
use super::window::{EDGE_MARGIN_PX, PixelRect, SearchWindow};
use super::{DetectError, GreyImage, Quality};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::Polarity;

/// Most data cells that may read wrong. The family corrects up to 5 (its codes are 11
/// apart); AprilTag's own detector accepts 2 by default, which keeps the chance that
/// noise or another pattern reads as a given id far below one in a million (a random
/// pattern lies within 2 bits of one of a code's four turns with probability
/// 4·(1 + 36 + 630)/2³⁶ ≈ 4e-8).
pub const MAX_HAMMING_BITS: u32 = 2;

/// Smallest cell accepted, pixels, along the narrower (foreshortened) axis. The finest
/// pattern a tag carries, cells alternating black and white, has a period of two cells;
/// the pixel grid resolves periods of two pixels and longer (its Nyquist limit). Cells
/// under a pixel alias: the pattern the pixels record is no longer the tag's, and no
/// reader can tell its cells apart. The matched-filter reading holds down to that limit:
/// in the cell sweep (`cargo run --release --example tag_study cells`, docs/detection.md)
/// tags with cells of 1.1–1.75 px at 60° read with no cell wrong at 0.5 px of blur, and
/// at 1 px of blur misread only as refusals, never as the tag.
pub const MIN_CELL_PX: f64 = 1.0;

/// Cells from the centre to the white border's outer edge.
const WHITE_EDGE_CELLS: f64 = 5.0;

/// The fit takes the pixels within this many cells of the centre (along x or y): the
/// tag and half a cell of its surround.
const FIT_EXTENT_CELLS: f64 = 5.5;

/// The narrowest edge, pixels: the pixel's own footprint (a box of 1 px has σ `√(1/12)`),
/// the edge of an image with no blur at all. Below it the model's edge would be sharper
/// than a pixel can record, and the pose would lose its sub-pixel hold.
const MIN_EDGE_SIGMA_PX: f64 = 0.288_675_134_594_812_9;

/// The coarse step's best correlation must reach this. The predicted tag against the
/// tag itself, shifted by up to half a pixel and turned by the arm's pointing error,
/// correlates at 0.8 or more; noise at SNR 20 lowers that by under 1 %. Clutter and
/// plain background correlate far lower, and are then refused without a fit.
pub const MIN_TEMPLATE_CORRELATION: f64 = 0.5;

/// Most data cells that may read wrong at the coarse pose (whole-pixel shift, the arm's
/// turn) before the fine fit is tried. A tag there reads within a few cells; a random
/// pattern differs from a given code in 18 ± 3 cells, so this refuses nearly all clutter
/// before its costly fit, and the fine reading's [`MAX_HAMMING_BITS`] still decides.
pub const COARSE_MAX_HAMMING_BITS: u32 = 8;

const MAX_ITERATIONS: usize = 80;
const PARAMS: usize = 7;

/// Finite-difference steps: pixels, pixels, depth, radians (tilts and turn), pixels.
const STEPS: [f64; PARAMS] = [1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5, 1e-4];

/// Lower bounds: only the edge's width has one.
const LOWER: [f64; PARAMS] = [
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
    MIN_EDGE_SIGMA_PX,
];

/// An AprilTag of the tag36h11 family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tag {
    /// The black border's outer side, metres.
    pub side_m: f64,
    /// The tag's id.
    pub id: usize,
}

/// Where the arm says the tag is, in the camera's (rover) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagPrior {
    /// The tag's centre, metres.
    pub centre_m: Vector3<f64>,
    /// The tag's axes (x right and y up seen from the front, z toward the viewer).
    pub rotation: Rotation3<f64>,
}

/// A tag found in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagDetection {
    /// The four corners' pixels `(sample, line)`, in the layout's order.
    pub corners: [Vector2<f64>; 4],
    /// The centre's pixel.
    pub pixel: Vector2<f64>,
    /// σ of the worst corner along its worst axis, from the fit's covariance, pixels.
    pub pixel_sigma_px: f64,
    /// The centre fitted in this image alone (its range is poorly known), metres.
    pub centre_m: Vector3<f64>,
    /// The fitted axes.
    pub rotation: Rotation3<f64>,
    /// The pixels fitted.
    pub fit_rect: PixelRect,
    /// What the cells read.
    pub reading: Reading,
    /// Quality figures (the contrast is white minus black).
    pub quality: Quality,
}

/// The 10 × 10 cells' levels (1 white, 0 black) from the top-left seen from the front.
fn pattern(code: u64) -> [[f64; 10]; 10] {
    let mut v = [[0.0; 10]; 10];
    for (row, line) in v.iter_mut().enumerate() {
        for (col, cell) in line.iter_mut().enumerate() {
            let white_border = row == 0 || row == 9 || col == 0 || col == 9;
            let black_border = row == 1 || row == 8 || col == 1 || col == 8;
            *cell = if white_border {
                1.0
            } else if black_border {
                0.0
            } else if tag36h11::is_white(code, row - 2, col - 2) {
                1.0
            } else {
                0.0
            };
        }
    }
    v
}

/// Every interior pixel's model: its plane position in cells (`None` where the ray
/// misses), its share of white, and its share of the surround.
struct Shares {
    cells: Vec<Option<(f64, f64)>>,
    white: Vec<f64>,
    surround: Vec<f64>,
    /// The edges' widths in cells along x and y (`gₓσ`, `g_yσ`); 0 where not modelled.
    widths: Vec<(f64, f64)>,
}

/// The shares over the interior of `rays` (the border row and column only give
/// neighbours), row-major.
fn shares(
    rays: &Rays,
    levels: &[[f64; 10]; 10],
    cell_m: f64,
    centre: &Vector3<f64>,
    rotation: &Rotation3<f64>,
    sigma_px: f64,
    only: Option<&[bool]>,
) -> Shares {
    let (w, h) = (rays.width(), rays.height());
    let (ax, ay, az) = (
        rotation * Vector3::x(),
        rotation * Vector3::y(),
        rotation * Vector3::z(),
    );
    let xy: Vec<Option<(f64, f64)>> = rays
        .meet_plane(centre, &az)
        .into_iter()
        .map(|p| {
            p.map(|p| {
                let d = p - centre;
                (d.dot(&ax) / cell_m, d.dot(&ay) / cell_m)
            })
        })
        .collect();
    let n = (w - 2) * (h - 2);
    let mut out = Shares {
        cells: Vec::with_capacity(n),
        white: Vec::with_capacity(n),
        surround: Vec::with_capacity(n),
        widths: Vec::with_capacity(n),
    };
    // `phi` is 0 or 1 itself beyond ±8.5 blur widths.
    let step = |e: f64, s: f64| phi(e / s);
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let k = j * w + i;
            if only.is_some_and(|o| !o[(j - 1) * (w - 2) + i - 1]) {
                out.cells.push(xy[k]);
                out.white.push(0.0);
                out.surround.push(0.0);
                out.widths.push((0.0, 0.0));
                continue;
            }
            let (Some((x, y)), Some(l), Some(r), Some(u), Some(d)) =
                (xy[k], xy[k - 1], xy[k + 1], xy[k - w], xy[k + w])
            else {
                out.cells.push(None);
                out.white.push(0.0);
                out.surround.push(0.0);
                out.widths.push((0.0, 0.0));
                continue;
            };
            let gx = (0.5 * (r.0 - l.0)).hypot(0.5 * (d.0 - u.0));
            let gy = (0.5 * (r.1 - l.1)).hypot(0.5 * (d.1 - u.1));
            let (sx, sy) = (
                (gx * sigma_px).max(f64::MIN_POSITIVE),
                (gy * sigma_px).max(f64::MIN_POSITIVE),
            );
            // fx[c]: the share left of the edge x = c − 5; fy[r]: above y = 5 − r.
            let mut fx = [0.0; 11];
            let mut fy = [0.0; 11];
            for e in 0..11 {
                fx[e] = step(e as f64 - 5.0 - x, sx);
                fy[e] = step(5.0 - e as f64 - y, sy);
            }
            // Only the cells whose steps are not flat reach the pixel.
            let cols = (0..10).filter(|&c| fx[c + 1] != fx[c]);
            let (c_lo, c_hi) = (cols.clone().min().unwrap_or(0), cols.max().unwrap_or(0));
            let mut white = 0.0;
            for (row, line) in levels.iter().enumerate() {
                let ey = fy[row] - fy[row + 1];
                if ey == 0.0 {
                    continue;
                }
                let mut acc = 0.0;
                for col in c_lo..=c_hi {
                    if line[col] > 0.0 {
                        acc += fx[col + 1] - fx[col];
                    }
                }
                white += acc * ey;
            }
            let inside = (fx[10] - fx[0]) * (fy[0] - fy[10]);
            out.cells.push(Some((x, y)));
            out.white.push(white);
            out.surround.push(1.0 - inside);
            out.widths.push((sx, sy));
        }
    }
    out
}

/// The fit: the chart from parameters to a pose, and the pixels.
struct Fit {
    rays: Rays,
    /// The tag's id and its cells' levels.
    id: usize,
    levels: [[f64; 10]; 10],
    cell_m: f64,
    x_ref: Vector3<f64>,
    /// Columns: the 3-D move per pixel of the projected centre, sample then line.
    e_px: Matrix3x2<f64>,
    /// The 3-D move per unit of the depth parameter.
    e_depth: Vector3<f64>,
    r_ref: Rotation3<f64>,
    /// The two tilt axes and the normal (the turn's axis) at the reference.
    axes: [Vector3<f64>; 3],
    usable: Vec<bool>,
    data: Vec<f64>,
    pos: Vec<(f64, f64)>,
    prior_weight: f64,
}

struct Eval {
    residuals: Vec<f64>,
    cost: f64,
    /// Black level, its two slopes, white minus black, surround minus black.
    linear: [f64; 5],
    shares: Shares,
}

impl Evaluation for Eval {
    fn residuals(&self) -> &[f64] {
        &self.residuals
    }

    fn cost(&self) -> f64 {
        self.cost
    }
}

impl Fit {
    fn pose(&self, p: &[f64]) -> (Vector3<f64>, Rotation3<f64>, f64) {
        let x = self.x_ref + self.e_px * Vector2::new(p[0], p[1]) + self.e_depth * p[2];
        let w = self.axes[0] * p[3] + self.axes[1] * p[4] + self.axes[2] * p[5];
        let r = Rotation3::new(w) * self.r_ref;
        // The edge's width itself is the parameter, held at or above the pixel's
        // footprint (`√(1/12 + b²)` in a blur b would be flat in b at b = 0).
        let sigma = p[6];
        (x, r, sigma)
    }

    fn eval(&self, p: &[f64]) -> Eval {
        let (x, r, sigma) = self.pose(p);
        if sigma.is_nan() || sigma < MIN_EDGE_SIGMA_PX {
            return Eval {
                residuals: Vec::new(),
                cost: f64::INFINITY,
                linear: [0.0; 5],
                shares: Shares {
                    cells: Vec::new(),
                    white: Vec::new(),
                    surround: Vec::new(),
                    widths: Vec::new(),
                },
            };
        }
        let shares = shares(
            &self.rays,
            &self.levels,
            self.cell_m,
            &x,
            &r,
            sigma,
            Some(&self.usable),
        );
        let row = |k: usize| {
            let (u, v) = self.pos[k];
            nalgebra::SVector::<f64, 5>::new(1.0, u, v, shares.white[k], shares.surround[k])
        };
        let usable: Vec<bool> = self
            .usable
            .iter()
            .zip(&shares.cells)
            .map(|(u, c)| *u && c.is_some())
            .collect();
        let bad = |shares| Eval {
            residuals: Vec::new(),
            cost: f64::INFINITY,
            linear: [0.0; 5],
            shares,
        };
        if usable != self.usable {
            return bad(shares);
        }
        let Some((lin, mut residuals)) =
            least_squares(self.data.len(), &self.usable, &self.data, &row)
        else {
            return bad(shares);
        };
        residuals.push(self.prior_weight * p[3]);
        residuals.push(self.prior_weight * p[4]);
        let cost = 0.5 * residuals.iter().map(|r| r * r).sum::<f64>();
        if !cost.is_finite() {
            return bad(shares);
        }
        Eval {
            residuals,
            cost,
            linear: [lin[0], lin[1], lin[2], lin[3], lin[4]],
            shares,
        }
    }
}

/// Bilinear interpolation of the image at a sub-pixel position.
fn sample(image: &GreyImage, p: &Vector2<f64>) -> Option<f64> {
    let (s0, l0) = (p.x.floor(), p.y.floor());
    let (ts, tl) = (p.x - s0, p.y - l0);
    let (s0, l0) = (s0 as i64, l0 as i64);
    let v = |s, l| image.get(s, l).map(f64::from);
    Some(
        (1.0 - tl) * ((1.0 - ts) * v(s0, l0)? + ts * v(s0 + 1, l0)?)
            + tl * ((1.0 - ts) * v(s0, l0 + 1)? + ts * v(s0 + 1, l0 + 1)?),
    )
}

/// Find `tag` in `window` of `image`.
///
/// # Errors
/// [`DetectError::NotFound`] naming why nothing passed; [`DetectError::Camera`] when the
/// model cannot unproject a pixel of the window.
pub fn detect_tag(
    image: &GreyImage,
    camera: &CameraModel,
    tag: &Tag,
    prior: &TagPrior,
    window: &SearchWindow,
) -> Result<TagDetection, DetectError> {
    let not_found = |why: String| Err(DetectError::NotFound(why));
    if tag.id >= tag36h11::FAMILY_SIZE || !(tag.side_m.is_finite() && tag.side_m > 0.0) {
        return not_found(format!(
            "tag id {} or side {} m is not one of the family's",
            tag.id, tag.side_m
        ));
    }
    let normal = Unit::new_normalize(prior.rotation * Vector3::z());
    let to_tag = (prior.centre_m - camera.center_m()).normalize();
    // A tag seen from behind shows its back; one edge-on cannot be fitted.
    if normal.dot(&to_tag) >= 0.0 {
        return not_found("the arm holds the tag facing away from this camera".into());
    }
    let view = normal.dot(&to_tag).abs().clamp(0.0, 1.0).acos();
    if view > super::ring::MAX_VIEW_ANGLE_RAD {
        return not_found(format!(
            "the arm holds the tag {:.0}° from face-on to this camera, beyond {:.0}°",
            view.to_degrees(),
            super::ring::MAX_VIEW_ANGLE_RAD.to_degrees()
        ));
    }
    let cell_m = tag.side_m / BORDER_CELLS as f64;
    let levels = pattern(tag36h11::CODES[tag.id]);
    let rect = window.rect;
    let noise = noise_dn(image, &rect);
    let p0 = window.predicted_pixel;
    let rt = (window.fiducial_radius_px + EDGE_MARGIN_PX).ceil() as i64;
    let c0 = [p0.x.round() as i64, p0.y.round() as i64];

    // 1. Coarse: the predicted tag as a template, over its own pixels.
    let trect = PixelRect {
        min_px: [c0[0] - rt - 1, c0[1] - rt - 1],
        max_px: [c0[0] + rt + 1, c0[1] + rt + 1],
    };
    let trays = Rays::new(camera, trect)?;
    let t = shares(
        &trays,
        &levels,
        cell_m,
        &prior.centre_m,
        &prior.rotation,
        0.6,
        None,
    );
    let tw = (trect.width() - 2) as usize;
    let on_tag: Vec<usize> = (0..t.white.len())
        .filter(|&k| t.cells[k].is_some_and(|(x, y)| x.abs().max(y.abs()) <= WHITE_EDGE_CELLS))
        .collect();
    if on_tag.len() < 16 {
        return not_found("the predicted tag covers too few pixels to find".into());
    }
    let tmean = on_tag.iter().map(|&k| t.white[k]).sum::<f64>() / on_tag.len() as f64;
    // (column, row, centred template value) of the tag's pixels.
    let template: Vec<(i64, i64, f64)> = on_tag
        .iter()
        .map(|&k| ((k % tw) as i64, (k / tw) as i64, t.white[k] - tmean))
        .collect();
    let tnorm = template.iter().map(|t| t.2 * t.2).sum::<f64>().sqrt();
    if tnorm <= 0.0 {
        return not_found("the predicted tag shows no contrast".into());
    }
    let reach = window.search_radius_px.ceil() as i64;
    let (iw, ih) = (image.width() as i64, image.height() as i64);
    let pixels = image.pixels();
    let (tx0, ty0) = (trect.min_px[0] + 1, trect.min_px[1] + 1);
    let ncc_at = |ds: i64, dl: i64| -> Option<f64> {
        if ((ds * ds + dl * dl) as f64).sqrt() > window.search_radius_px + 1.0 {
            return None;
        }
        let (s0, l0) = (tx0 + ds, ty0 + dl);
        let th = trect.height() - 2;
        if s0 < 0 || l0 < 0 || s0 + tw as i64 > iw || l0 + th > ih {
            return None;
        }
        let (mut tv, mut sv, mut svv) = (0.0, 0.0, 0.0);
        for &(i, j, c) in &template {
            let v = f64::from(pixels[((l0 + j) * iw + s0 + i) as usize]);
            tv += c * v;
            sv += v;
            svv += v * v;
        }
        let n = template.len() as f64;
        let den = svv - sv * sv / n;
        (den > 0.0).then(|| tv / (tnorm * den.sqrt()))
    };
    // As for the ring: every second shift when the search is large, then every shift
    // around the best. A tag's correlation peak is a cell wide, at least 1.5 px.
    let shifts = ((2 * reach + 1) * (2 * reach + 1)) as usize;
    let step = if shifts * template.len() > 4_000_000 {
        2
    } else {
        1
    };
    let best = best_shift(reach, step, &ncc_at);
    let Some((ncc, ds, dl)) = best else {
        return not_found(
            "the tag's template does not fit on the image anywhere in the window".into(),
        );
    };
    if ncc < MIN_TEMPLATE_CORRELATION {
        return not_found(format!(
            "nothing in the window looks like the tag: the best correlation with it is {ncc:.2}, below {MIN_TEMPLATE_CORRELATION}"
        ));
    }

    // 2. Fine: the pose fitted through the camera model.
    let Some((e, _)) = across_sight(camera, &prior.centre_m)? else {
        return not_found("the projection is degenerate at the predicted position".into());
    };
    // The cells read at the coarse pose: clutter is refused before its fit.
    let coarse_centre = prior.centre_m + e * Vector2::new(ds as f64, dl as f64);
    let coarse = read_coarse(image, camera, &coarse_centre, &prior.rotation, cell_m)?;
    if (coarse ^ tag36h11::CODES[tag.id]).count_ones() > COARSE_MAX_HAMMING_BITS {
        judge(&tag36h11::nearest(coarse), tag, COARSE_MAX_HAMMING_BITS)?;
        return not_found(format!(
            "the cells read more than {COARSE_MAX_HAMMING_BITS} bits from tag {} where the template fits best",
            tag.id
        ));
    }
    let size_px = window.fiducial_radius_px.max(1.0);
    let range = (prior.centre_m - camera.center_m()).norm();
    let n_ref = normal.into_inner();
    let a1 = prior.rotation * Vector3::x();
    let a2 = prior.rotation * Vector3::y();
    // The edge starts at a blur of 0.5 px with the pixel's footprint: √(1/12 + 0.25).
    let mut params = vec![ds as f64, dl as f64, 0.0, 0.0, 0.0, 0.0, 0.577];
    let mut result = None;
    for _attempt in 0..2 {
        let fit = {
            let x = prior.centre_m
                + e * Vector2::new(params[0], params[1])
                + to_tag * (range / size_px) * params[2];
            let centre_px = camera.project_point(&x).unwrap_or(p0);
            let cc = [centre_px.x.round() as i64, centre_px.y.round() as i64];
            let Some(Region {
                rays,
                data,
                pos,
                saturated,
            }) = Region::new(image, camera, cc, rt + 2)?
            else {
                return not_found("the tag runs off the image".into());
            };
            let mut fit = Fit {
                rays,
                id: tag.id,
                levels,
                cell_m,
                x_ref: prior.centre_m,
                e_px: e,
                e_depth: to_tag * (range / size_px),
                r_ref: prior.rotation,
                axes: [a1, a2, n_ref],
                usable: vec![true; data.len()],
                data,
                pos,
                prior_weight: noise.max(1e-6) / TILT_PRIOR_SIGMA_RAD,
            };
            // The pixels fitted: the tag and half a cell of surround where the fit
            // starts, not saturated.
            let (x, r, sigma) = fit.pose(&params);
            let start = shares(&fit.rays, &levels, cell_m, &x, &r, sigma, None);
            fit.usable = start
                .cells
                .iter()
                .zip(&saturated)
                .map(|(c, sat)| {
                    !sat && c.is_some_and(|(x, y)| x.abs().max(y.abs()) <= FIT_EXTENT_CELLS)
                })
                .collect();
            (fit, saturated, cc)
        };
        let (fit, saturated, cc) = fit;
        let (p, iterations) = levenberg_marquardt(
            &|q: &[f64]| fit.eval(q),
            &params,
            &Bounds {
                steps: &STEPS,
                lower: &LOWER,
                data_energy: fit
                    .data
                    .iter()
                    .zip(&fit.usable)
                    .filter(|(_, u)| **u)
                    .map(|(d, _)| d * d)
                    .sum(),
            },
            MAX_ITERATIONS,
        )
        .map_err(DetectError::NotFound)?;
        params = p;
        let at = fit.eval(&params);
        let (x, _, _) = fit.pose(&params);
        let moved = camera.project_point(&x).map_or(f64::INFINITY, |q| {
            (q - Vector2::new(cc[0] as f64, cc[1] as f64)).amax()
        });
        let mut det = summarise(&fit, &at, &params, iterations, &saturated, noise, camera)?;
        det.reading = read_cells(camera, &fit, &at, &params)?;
        result = Some(det);
        if moved <= 1.0 {
            break;
        }
    }
    let Some(det) = result else {
        return not_found("no fit was made".into());
    };
    // 3. The cells must read as the arm model's tag.
    judge(&det.reading, tag, MAX_HAMMING_BITS)?;
    accept(
        &Candidate {
            quality: &det.quality,
            pixel: det.pixel,
            centre_m: det.centre_m,
            normal: Unit::new_normalize(det.rotation * Vector3::z()),
        },
        &Expected {
            what: "tag",
            polarity: Polarity::Bright,
            centre_m: prior.centre_m,
            normal,
            radius_m: WHITE_EDGE_CELLS * cell_m * std::f64::consts::SQRT_2,
            window,
            full_scale_dn: f64::from(image.full_scale_dn()),
            camera_centre_m: camera.center_m(),
        },
    )?;
    Ok(det)
}

/// Whether a reading is the arm model's tag, unturned, within `max_bits`; if not, why.
fn judge(r: &Reading, tag: &Tag, max_bits: u32) -> Result<(), DetectError> {
    if r.id != tag.id || r.hamming_bits > max_bits {
        return Err(DetectError::NotFound(format!(
            "the cells read as tag {} ({} bits off, {} quarter turn(s)), not the arm model's tag {}",
            r.id, r.hamming_bits, r.quarter_turns, tag.id
        )));
    }
    if r.quarter_turns != 0 {
        return Err(DetectError::NotFound(format!(
            "tag {} is mounted {} quarter turn(s) clockwise, seen from its front, from the arm model's corner layout",
            tag.id, r.quarter_turns
        )));
    }
    Ok(())
}

/// The detection a converged fit makes (its reading still to come).
fn summarise(
    fit: &Fit,
    at: &Eval,
    p: &[f64],
    iterations: usize,
    saturated: &[bool],
    noise: f64,
    camera: &CameraModel,
) -> Result<TagDetection, DetectError> {
    let not_found = |why: &str| DetectError::NotFound(why.into());
    let (x, r, sigma) = fit.pose(p);
    let half = tag_half_side(fit);
    let corner_of = |x: &Vector3<f64>, r: &Rotation3<f64>, k: usize| {
        let (cx, cy) = CORNER_SIGNS[k];
        camera.project_point(&(x + r * Vector3::new(cx * half, cy * half, 0.0)))
    };
    let mut corners = [Vector2::zeros(); 4];
    for (k, c) in corners.iter_mut().enumerate() {
        *c = corner_of(&x, &r, k)?;
    }
    let pixel = camera.project_point(&x)?;
    let pixels = at.residuals.len() - 2;
    let ssr: f64 = at.residuals[..pixels].iter().map(|r| r * r).sum();
    let on: Vec<bool> = at
        .shares
        .cells
        .iter()
        .map(|c| c.is_some_and(|(x, y)| x.abs().max(y.abs()) <= WHITE_EDGE_CELLS))
        .collect();
    let quality = quality(&Summary {
        residuals: &at.residuals[..pixels],
        linear: Vector4::new(at.linear[0], at.linear[1], at.linear[2], at.linear[3]),
        data: &fit.data,
        usable: &fit.usable,
        on_fiducial: &on,
        saturated,
        noise,
        sigma,
        iterations,
    });
    let eval = |q: &[f64]| fit.eval(q);
    let j = jacobian(&eval, p, at, &STEPS);
    let dof = (pixels as f64 - (PARAMS + 5) as f64).max(1.0);
    let mut pixel_sigma_px: f64 = 0.0;
    for k in 0..4 {
        let s = pixel_sigma(&j, ssr / dof, p, &|q: &[f64]| {
            let (x, r, _) = fit.pose(q);
            corner_of(&x, &r, k).ok()
        });
        pixel_sigma_px = pixel_sigma_px.max(s);
    }
    let finite = corners
        .iter()
        .chain([&pixel])
        .all(|c| c.iter().all(|v| v.is_finite()))
        && x.iter().all(|v| v.is_finite())
        && quality.is_finite();
    if !finite {
        return Err(not_found("the fit gave a value that is not finite"));
    }
    Ok(TagDetection {
        corners,
        pixel,
        pixel_sigma_px,
        centre_m: x,
        rotation: r,
        fit_rect: fit.rays.rect,
        reading: Reading {
            id: usize::MAX,
            quarter_turns: 0,
            hamming_bits: u32::MAX,
        },
        quality,
    })
}

/// The corners' signs `(x, y)` in the layout's order.
const CORNER_SIGNS: [(f64, f64); 4] = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];

fn tag_half_side(fit: &Fit) -> f64 {
    0.5 * BORDER_CELLS as f64 * fit.cell_m
}

/// The pixel of the centre of cell (`row`, `col`) of the 10 × 10 tag (white border
/// included, from the top-left seen from the front) at a pose.
fn cell_pixel(
    camera: &CameraModel,
    centre: &Vector3<f64>,
    rotation: &Rotation3<f64>,
    cell_m: f64,
    row: usize,
    col: usize,
) -> Result<Vector2<f64>, DetectError> {
    let x = col as f64 - 4.5;
    let y = 4.5 - row as f64;
    Ok(camera.project_point(&(centre + rotation * Vector3::new(x * cell_m, y * cell_m, 0.0)))?)
}

fn sample_or_off(image: &GreyImage, p: &Vector2<f64>) -> Result<f64, DetectError> {
    sample(image, p)
        .ok_or_else(|| DetectError::NotFound("a cell of the tag lies off the image".into()))
}

/// Read the data cells at a pose against halfway between the median black-border and
/// white-border cells.
fn read_coarse(
    image: &GreyImage,
    camera: &CameraModel,
    centre: &Vector3<f64>,
    rotation: &Rotation3<f64>,
    cell_m: f64,
) -> Result<u64, DetectError> {
    let ring_of = |row: usize, col: usize| row.min(col).min(9 - row).min(9 - col);
    let (mut black, mut white) = (Vec::new(), Vec::new());
    for row in 0..10 {
        for col in 0..10 {
            let v = || -> Result<f64, DetectError> {
                sample_or_off(
                    image,
                    &cell_pixel(camera, centre, rotation, cell_m, row, col)?,
                )
            };
            match ring_of(row, col) {
                0 => white.push(v()?),
                1 => black.push(v()?),
                _ => {}
            }
        }
    }
    let threshold = 0.5 * (median(&mut black) + median(&mut white));
    let mut code = 0u64;
    for row in 2..8 {
        for col in 2..8 {
            let v = sample_or_off(
                image,
                &cell_pixel(camera, centre, rotation, cell_m, row, col)?,
            )?;
            code = (code << 1) | u64::from(v > threshold);
        }
    }
    Ok(code)
}

/// Read the data cells at the fitted pose. Each cell is tested as a matched filter: the
/// fitted model image is compared with the same image with that one cell's level flipped,
/// over every pixel the cell reaches (its share of each pixel, blur included), and the
/// cell reads as whichever fits the pixels better. Under blur, a lone cell of 2 px never
/// reaches halfway between black and white at its centre, but its share of the pixels
/// still tells white from black.
fn read_cells(
    camera: &CameraModel,
    fit: &Fit,
    at: &Eval,
    p: &[f64],
) -> Result<Reading, DetectError> {
    let (x0, r, _) = fit.pose(p);
    let centre_of =
        |row: usize, col: usize| cell_pixel(camera, &x0, &r, fit.cell_m, row + 2, col + 2);
    let cell_px = (centre_of(0, 1)? - centre_of(0, 0)?)
        .norm()
        .min((centre_of(1, 0)? - centre_of(0, 0)?).norm());
    if cell_px < MIN_CELL_PX {
        return Err(DetectError::NotFound(format!(
            "the tag's cells are {cell_px:.2} px wide, below the {MIN_CELL_PX} px that can be read"
        )));
    }
    let contrast = at.linear[3];
    let cells = DATA_CELLS * DATA_CELLS;
    // Σ share·residual and Σ share² per cell.
    let (mut a, mut b) = (vec![0.0; cells], vec![0.0; cells]);
    let mut residual = at.residuals.iter();
    for k in 0..fit.usable.len() {
        if !fit.usable[k] {
            continue;
        }
        let Some(res) = residual.next() else { break };
        let (Some((x, y)), (sx, sy)) = (at.shares.cells[k], at.shares.widths[k]) else {
            continue;
        };
        if sx <= 0.0 || sy <= 0.0 {
            continue;
        }
        // The data cells span x and y from −3 to 3 cells.
        let ex: Vec<f64> = (0..=DATA_CELLS)
            .map(|e| phi((e as f64 - 3.0 - x) / sx))
            .collect();
        let ey: Vec<f64> = (0..=DATA_CELLS)
            .map(|e| phi((3.0 - e as f64 - y) / sy))
            .collect();
        for row in 0..DATA_CELLS {
            let sy_share = ey[row] - ey[row + 1];
            if sy_share < 1e-9 {
                continue;
            }
            for col in 0..DATA_CELLS {
                let share = (ex[col + 1] - ex[col]) * sy_share;
                if share > 1e-9 {
                    a[row * DATA_CELLS + col] += share * res;
                    b[row * DATA_CELLS + col] += share * share;
                }
            }
        }
    }
    let expected = tag36h11::CODES[fit.id];
    let mut code = 0u64;
    for row in 0..DATA_CELLS {
        for col in 0..DATA_CELLS {
            let k = row * DATA_CELLS + col;
            let white = tag36h11::is_white(expected, row, col);
            // Flipping the cell moves the model by ±contrast·share (+ to white).
            let delta = if white { -1.0 } else { 1.0 };
            let change = 2.0 * delta * contrast * a[k] + contrast * contrast * b[k];
            let read_white = if change < 0.0 { !white } else { white };
            code = (code << 1) | u64::from(read_white);
        }
    }
    Ok(tag36h11::nearest(code))
}
