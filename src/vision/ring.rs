//! Ring fiducials found to a tenth of a pixel, fitted through the camera model.
//!
//! A ring (an annulus of radii `r1 < r2` in the fiducial's x–y plane, centred on its
//! origin) is found in two steps:
//!
//! 1. **Coarse.** The ring as the arm predicts it is drawn as a template and correlated
//!    (normalized cross-correlation) with the image at every whole-pixel shift within the
//!    search window ([`super::window`]). The best shift starts the fit.
//! 2. **Fine.** The fiducial's pose — its centre (two directions across the line of sight
//!    and one along it) and the two tilts of its plane — and the edge's blur are fitted
//!    by Levenberg–Marquardt so that the image the camera model predicts matches the
//!    pixels. Each pixel's ray comes from the camera model (CAHV, CAHVOR or CAHVORE) and
//!    meets the ring's plane at a radius ρ from the centre; the pixel's share of the ring
//!    is `Φ((r2 − ρ)/(g·σ)) − Φ((r1 − ρ)/(g·σ))`, with g the pixel's scale (metres of ρ
//!    per pixel, from its neighbours' ρ) and σ the edge's width in pixels, `√(1/12 + b²)`
//!    for a blur b and the pixel's own footprint. The background (a plane) and the ring's
//!    contrast enter linearly and are solved at every step (variable projection).
//!
//! What is reported is the *centre's* pixel, the fitted centre projected through the
//! model, not the centre of the blob: a ring seen obliquely, or through a fisheye lens, is
//! not centred on its own image.
//!
//! Saturated pixels on the ring are left out of the fit and counted: any one rejects the
//! observation downstream (`saturated`). A fit is accepted only when it converged, the
//! contrast has the ring's polarity and stands [`MIN_CONTRAST_SNR`] times above the
//! image's noise, what remains is noise ([`MAX_RESIDUAL_NOISE`], [`MAX_RESIDUAL_SHARE`]),
//! and the fitted ring lies within the window and the a-priori bound; otherwise the ring
//! is *not found*, and nothing else in the image is taken for it.

use nalgebra::{Matrix3x2, Unit, Vector2, Vector3, Vector4};

use super::GreyImage;
pub use super::fit::noise_dn;
use super::fit::{
    Bounds, Evaluation, Rays, Region, Summary, across_sight, best_shift, jacobian,
    levenberg_marquardt, linear_fit, phi, pixel_sigma, quality,
};
use super::window::{EDGE_MARGIN_PX, PixelRect, SearchWindow};
pub use super::{DetectError, Quality};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::Polarity;

/// The ring's contrast must be at least this many times the image's noise. The study's
/// faintest case is SNR 20; at 5 the fitted centre still scatters by under 0.1 px for a
/// ring of 10 px radius, while pure noise fitted as a ring gives a contrast of about
/// `σ·3/√n` for n ring pixels (a few hundred), far below.
pub const MIN_CONTRAST_SNR: f64 = 5.0;

/// The fit's residual may exceed the image's noise by this factor (plus
/// [`MAX_RESIDUAL_SHARE`] of the contrast). A fit of the right model leaves the noise
/// (factor 1); shot noise makes the ring's pixels noisier than the background's the
/// estimate comes from, by up to √(1 + 1/SNR·…) ≈ 1.2 at the study's levels.
pub const MAX_RESIDUAL_NOISE: f64 = 1.5;

/// The share of the contrast the residual may reach beyond the noise: the edge model's
/// own mismatch (a Gaussian edge for a box pixel and a Gaussian blur) is under 2 % of the
/// contrast; a disc, a bar or another ring fitted as this ring leaves 20 % or more.
pub const MAX_RESIDUAL_SHARE: f64 = 0.05;

/// Widest edge accepted, pixels (σ of blur and pixel footprint together). The accuracy
/// study's worst blur, 1 px, gives 1.04 px; MER's hazcams are sharper. A fit that needs
/// twice that to match has matched a blob, not a ring's edges.
pub const MAX_EDGE_SIGMA_PX: f64 = 2.0;

/// Most oblique view of the ring accepted: the angle between its plane's normal and the
/// line of sight, radians (70°). The accuracy study holds to 60°; at 70° the ring's
/// minor axis is a third of its diameter, and at the 84° of a ring seen edge-on a 3 cm
/// ring at hazcam range is two pixels thin and its centre is found only to tenths of a
/// pixel, so it is refused rather than answered.
pub const MAX_VIEW_ANGLE_RAD: f64 = 70.0 * std::f64::consts::PI / 180.0;

/// σ of the prior on the ring's tilt, radians. The arm's pointing errors are milliradians
/// to a degree; the prior only resolves the tilt's sign ambiguity for a ring seen
/// face-on, where the image cannot.
pub const TILT_PRIOR_SIGMA_RAD: f64 = 0.1;

/// Largest fitted tilt away from the kinematic one, radians (20°): far beyond any arm's
/// pointing error and the tilt's scatter in one image; beyond it the fit has found
/// something else.
pub const MAX_TILT_CHANGE_RAD: f64 = 0.35;

/// A pixel whose share of the ring is above this is "on the fiducial" for saturation.
pub const ON_FIDUCIAL_SHARE: f64 = 0.02;

const MAX_ITERATIONS: usize = 60;
const PARAMS: usize = 6;

/// A ring fiducial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ring {
    /// Inner radius, metres (0: a disc).
    pub inner_radius_m: f64,
    /// Outer radius, metres.
    pub outer_radius_m: f64,
    /// Bright or dark.
    pub polarity: Polarity,
}

/// Where the arm says the ring is, in the camera's (rover) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPrior {
    /// The ring's centre, metres.
    pub centre_m: Vector3<f64>,
    /// The ring plane's normal (the fiducial's z-axis).
    pub normal: Unit<Vector3<f64>>,
}

/// A ring found in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingDetection {
    /// The ring centre's pixel `(sample, line)`.
    pub pixel: Vector2<f64>,
    /// σ of the pixel along its worst axis, from the fit's covariance, pixels.
    pub pixel_sigma_px: f64,
    /// The centre fitted in this image alone (its range is poorly known), metres.
    pub centre_m: Vector3<f64>,
    /// The fitted plane's normal.
    pub normal: Unit<Vector3<f64>>,
    /// The pixels fitted.
    pub fit_rect: PixelRect,
    /// Quality figures.
    pub quality: Quality,
}

fn not_found<T>(why: impl Into<String>) -> Result<T, DetectError> {
    Err(DetectError::NotFound(why.into()))
}

/// The ring's share of every interior pixel of `rays` (the border row and column of the
/// rectangle only give neighbours), row-major over the interior.
fn coverage(
    rays: &Rays,
    ring: &Ring,
    centre: &Vector3<f64>,
    normal: &Vector3<f64>,
    sigma_px: f64,
) -> Vec<f64> {
    let (w, h) = (rays.width(), rays.height());
    let rho: Vec<f64> = rays
        .origin
        .iter()
        .zip(&rays.dir)
        .map(|(o, d)| {
            let den = normal.dot(d);
            if den.abs() < 1e-9 {
                return f64::INFINITY;
            }
            let t = normal.dot(&(centre - o)) / den;
            if t <= 0.0 {
                return f64::INFINITY;
            }
            (o + d * t - centre).norm()
        })
        .collect();
    let mut out = Vec::with_capacity((w - 2) * (h - 2));
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let k = j * w + i;
            let r = rho[k];
            let gx = (rho[k + 1] - rho[k - 1]) / 2.0;
            let gy = (rho[k + w] - rho[k - w]) / 2.0;
            // Metres per pixel (about 1e-3): the squares cannot overflow or underflow,
            // so `hypot`'s care (a tenth of the detector's time) buys nothing.
            let g = (gx * gx + gy * gy).sqrt();
            if !(r.is_finite() && g.is_finite()) {
                out.push(0.0);
                continue;
            }
            let scale = (g * sigma_px).max(f64::MIN_POSITIVE);
            let mut a = phi((ring.outer_radius_m - r) / scale);
            if ring.inner_radius_m > 0.0 {
                a -= phi((ring.inner_radius_m - r) / scale);
            }
            out.push(a);
        }
    }
    out
}

/// The fit: the chart from parameters to a pose, and the pixels.
struct Fit {
    rays: Rays,
    ring: Ring,
    x_ref: Vector3<f64>,
    /// Columns: the 3-D move per pixel of the projected centre, sample then line.
    e_px: Matrix3x2<f64>,
    /// The 3-D move per unit of the depth parameter (one pixel of outer radius).
    e_depth: Vector3<f64>,
    n_ref: Vector3<f64>,
    tilt_axes: [Vector3<f64>; 2],
    /// Interior pixels used (not saturated).
    usable: Vec<bool>,
    /// Interior pixel values.
    data: Vec<f64>,
    /// Interior pixel positions relative to the centre, scaled to about ±1.
    pos: Vec<(f64, f64)>,
    prior_weight: f64,
}

struct Eval {
    residuals: Vec<f64>,
    cost: f64,
    linear: Vector4<f64>,
    coverage: Vec<f64>,
}

impl Evaluation for Eval {
    fn residuals(&self) -> &[f64] {
        &self.residuals
    }

    fn cost(&self) -> f64 {
        self.cost
    }
}

/// Finite-difference steps: pixels, pixels, radius pixels, radians, radians, pixels.
const STEPS: [f64; PARAMS] = [1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-4];

impl Fit {
    fn pose(&self, p: &[f64]) -> (Vector3<f64>, Vector3<f64>, f64) {
        let x = self.x_ref + self.e_px * Vector2::new(p[0], p[1]) + self.e_depth * p[2];
        let w = self.tilt_axes[0] * p[3] + self.tilt_axes[1] * p[4];
        let n = nalgebra::Rotation3::new(w) * self.n_ref;
        let sigma = (1.0 / 12.0 + p[5] * p[5]).sqrt();
        (x, n, sigma)
    }

    fn eval(&self, p: &[f64]) -> Eval {
        let (x, n, sigma) = self.pose(p);
        let coverage = coverage(&self.rays, &self.ring, &x, &n, sigma);
        let Some((lin, mut residuals)) = linear_fit(&coverage, &self.usable, &self.pos, &self.data)
        else {
            return Eval {
                residuals: Vec::new(),
                cost: f64::INFINITY,
                linear: Vector4::zeros(),
                coverage,
            };
        };
        residuals.push(self.prior_weight * p[3]);
        residuals.push(self.prior_weight * p[4]);
        let cost = 0.5 * residuals.iter().map(|r| r * r).sum::<f64>();
        if !cost.is_finite() {
            return Eval {
                residuals: Vec::new(),
                cost: f64::INFINITY,
                linear: Vector4::zeros(),
                coverage,
            };
        }
        Eval {
            residuals,
            cost,
            linear: lin,
            coverage,
        }
    }
}

/// Find the ring in `window` of `image`.
///
/// # Errors
/// [`DetectError::NotFound`] naming why nothing passed; [`DetectError::Camera`] when the
/// model cannot unproject a pixel of the window.
pub fn detect_ring(
    image: &GreyImage,
    camera: &CameraModel,
    ring: &Ring,
    prior: &RingPrior,
    window: &SearchWindow,
) -> Result<RingDetection, DetectError> {
    // A ring the arm holds edge-on to the camera is refused before any search.
    let view = prior
        .normal
        .dot(&(prior.centre_m - camera.center_m()).normalize())
        .abs()
        .clamp(0.0, 1.0)
        .acos();
    if view > MAX_VIEW_ANGLE_RAD {
        return not_found(format!(
            "the arm holds the ring {:.0}° from face-on to this camera, beyond {:.0}°: too oblique to find its centre to a tenth of a pixel",
            view.to_degrees(),
            MAX_VIEW_ANGLE_RAD.to_degrees()
        ));
    }
    let rect = window.rect;
    let noise = noise_dn(image, &rect);
    let p0 = window.predicted_pixel;
    let rt = (window.fiducial_radius_px + EDGE_MARGIN_PX).ceil() as i64;
    let c0 = [p0.x.round() as i64, p0.y.round() as i64];

    // 1. Coarse: the predicted ring as a template, correlated over whole-pixel shifts.
    let trect = PixelRect {
        min_px: [c0[0] - rt - 1, c0[1] - rt - 1],
        max_px: [c0[0] + rt + 1, c0[1] + rt + 1],
    };
    let trays = Rays::new(camera, trect)?;
    let template = coverage(&trays, ring, &prior.centre_m, &prior.normal, 0.6);
    let tw = (trect.width() - 2) as usize;
    let tmean = template.iter().sum::<f64>() / template.len() as f64;
    let tc: Vec<f64> = template.iter().map(|t| t - tmean).collect();
    let tnorm = tc.iter().map(|t| t * t).sum::<f64>().sqrt();
    if tnorm <= 0.0 {
        return not_found("the predicted ring covers no pixel");
    }
    let sign = match ring.polarity {
        Polarity::Bright => 1.0,
        Polarity::Dark => -1.0,
    };
    let reach = window.search_radius_px.ceil() as i64;
    let th = tc.len() / tw;
    let (iw, ih) = (image.width() as i64, image.height() as i64);
    let pixels = image.pixels();
    // The correlation at a whole-pixel shift; `None` where the template leaves the image.
    let ncc_at = |ds: i64, dl: i64| -> Option<f64> {
        if ((ds * ds + dl * dl) as f64).sqrt() > window.search_radius_px + 1.0 {
            return None;
        }
        let (s0, l0) = (trect.min_px[0] + 1 + ds, trect.min_px[1] + 1 + dl);
        if s0 < 0 || l0 < 0 || s0 + tw as i64 > iw || l0 + th as i64 > ih {
            return None;
        }
        // The template is centred (Σt = 0), so Σt·(v − mean) = Σt·v.
        let (mut tv, mut sv, mut svv) = (0.0, 0.0, 0.0);
        for j in 0..th {
            let row = (l0 as usize + j) * iw as usize + s0 as usize;
            for (t, &v) in tc[j * tw..(j + 1) * tw].iter().zip(&pixels[row..row + tw]) {
                let v = f64::from(v);
                tv += t * v;
                sv += v;
                svv += v * v;
            }
        }
        let n = tc.len() as f64;
        let den = svv - sv * sv / n;
        (den > 0.0).then(|| sign * tv / (tnorm * den.sqrt()))
    };
    // Every shift when that is cheap; otherwise every second shift, then every shift
    // around the best. The correlation peak of a ring is as wide as its edge blur plus
    // its width (several pixels), so a 2-pixel grid cannot step over it.
    let shifts = ((2 * reach + 1) * (2 * reach + 1)) as usize;
    let step = if shifts * tc.len() > 4_000_000 { 2 } else { 1 };
    let best = best_shift(reach, step, &ncc_at);
    let Some((_, ds, dl)) = best else {
        return not_found("the ring's template does not fit on the image anywhere in the window");
    };

    // 2. Fine: the pose fitted through the camera model.
    let Some((e, view)) = across_sight(camera, &prior.centre_m)? else {
        return not_found("the projection is degenerate at the predicted position");
    };
    let r2_px = window.fiducial_radius_px.max(1.0) / 1.1;
    let range = (prior.centre_m - camera.center_m()).norm();
    let n_ref = prior.normal.into_inner();
    let a1 = n_ref
        .cross(&if n_ref.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let a2 = n_ref.cross(&a1);
    let mut params = [ds as f64, dl as f64, 0.0, 0.0, 0.0, 0.5];
    let mut result = None;
    for _attempt in 0..2 {
        let x = prior.centre_m
            + e * Vector2::new(params[0], params[1])
            + view * (range / r2_px) * params[2];
        let centre_px = camera.project_point(&x).unwrap_or(p0);
        let cc = [centre_px.x.round() as i64, centre_px.y.round() as i64];
        let Some(Region {
            rays,
            data,
            pos,
            saturated,
        }) = Region::new(image, camera, cc, rt + 2)?
        else {
            return not_found("the ring runs off the image");
        };
        let frect = rays.rect;
        let fit = Fit {
            rays,
            ring: *ring,
            x_ref: prior.centre_m,
            e_px: e,
            e_depth: view * (range / r2_px),
            n_ref,
            tilt_axes: [a1, a2],
            usable: saturated.iter().map(|s| !s).collect(),
            data,
            pos,
            prior_weight: noise.max(1e-6) / TILT_PRIOR_SIGMA_RAD,
        };
        let (p, iterations) = levenberg_marquardt(
            &|q: &[f64]| fit.eval(q),
            &params,
            &Bounds {
                steps: &STEPS,
                lower: &[f64::NEG_INFINITY; PARAMS],
                data_energy: fit.data.iter().map(|d| d * d).sum(),
            },
            MAX_ITERATIONS,
        )
        .map_err(DetectError::NotFound)?;
        params.copy_from_slice(&p);
        let at = fit.eval(&params);
        // Refit once on a region re-centred when the ring moved toward its border.
        let (x, _, _) = fit.pose(&params);
        let moved = camera.project_point(&x).map_or(f64::INFINITY, |q| {
            (q - Vector2::new(cc[0] as f64, cc[1] as f64)).amax()
        });
        result = Some((
            fit_rect_result(&fit, &at, &params, iterations, saturated, noise, camera)?,
            frect,
        ));
        if moved <= 1.0 {
            break;
        }
    }
    let Some((mut det, frect)) = result else {
        return not_found("no fit was made");
    };
    det.fit_rect = frect;
    accept(
        &Candidate {
            quality: &det.quality,
            pixel: det.pixel,
            centre_m: det.centre_m,
            normal: det.normal,
        },
        &Expected {
            what: "ring",
            polarity: ring.polarity,
            centre_m: prior.centre_m,
            normal: prior.normal,
            radius_m: ring.outer_radius_m,
            window,
            full_scale_dn: f64::from(image.full_scale_dn()),
            camera_centre_m: camera.center_m(),
        },
    )?;
    Ok(det)
}

fn fit_rect_result(
    fit: &Fit,
    at: &Eval,
    p: &[f64],
    iterations: usize,
    saturated: Vec<bool>,
    noise: f64,
    camera: &CameraModel,
) -> Result<RingDetection, DetectError> {
    let (x, n, sigma) = fit.pose(p);
    let pixel = camera.project_point(&x)?;
    let lin = at.linear;
    let pixels = at.residuals.len() - 2;
    let ssr: f64 = at.residuals[..pixels].iter().map(|r| r * r).sum();
    let on: Vec<bool> = at.coverage.iter().map(|a| *a > ON_FIDUCIAL_SHARE).collect();
    // Covariance of the pixel: s²(JᵀJ)⁻¹ through the pixel's derivative.
    let eval = |q: &[f64]| fit.eval(q);
    let j = jacobian(&eval, p, at, &STEPS);
    let dof = (pixels as f64 - (PARAMS + 4) as f64).max(1.0);
    let pixel_sigma_px = pixel_sigma(&j, ssr / dof, p, &|q: &[f64]| {
        camera.project_point(&fit.pose(q).0).ok()
    });
    let quality = quality(&Summary {
        residuals: &at.residuals[..pixels],
        linear: lin,
        data: &fit.data,
        usable: &fit.usable,
        on_fiducial: &on,
        saturated: &saturated,
        noise,
        sigma,
        iterations,
    });
    let det = RingDetection {
        pixel,
        pixel_sigma_px,
        centre_m: x,
        normal: Unit::new_normalize(n),
        fit_rect: fit.rays.rect,
        quality,
    };
    let finite = det.pixel.iter().all(|v| v.is_finite())
        && det.centre_m.iter().all(|v| v.is_finite())
        && quality.is_finite();
    if !finite {
        return not_found("the fit gave a value that is not finite");
    }
    Ok(det)
}

/// A fit to be judged.
pub(super) struct Candidate<'a> {
    pub quality: &'a Quality,
    pub pixel: Vector2<f64>,
    pub centre_m: Vector3<f64>,
    pub normal: Unit<Vector3<f64>>,
}

/// What the fit must agree with.
pub(super) struct Expected<'a> {
    /// "ring" or "tag", for the reasons.
    pub what: &'a str,
    pub polarity: Polarity,
    pub centre_m: Vector3<f64>,
    pub normal: Unit<Vector3<f64>>,
    pub radius_m: f64,
    pub window: &'a SearchWindow,
    pub full_scale_dn: f64,
    pub camera_centre_m: Vector3<f64>,
}

/// The gates every fit passes before it is a detection (see the module's text).
pub(super) fn accept(det: &Candidate, expected: &Expected) -> Result<(), DetectError> {
    let what = expected.what;
    let window = expected.window;
    let full_scale_dn = expected.full_scale_dn;
    let q = &det.quality;
    let sign_ok = match expected.polarity {
        Polarity::Bright => q.contrast_dn > 0.0,
        Polarity::Dark => q.contrast_dn < 0.0,
    };
    if !sign_ok {
        return not_found(format!(
            "the best fit has contrast {:.1} DN, of the wrong polarity",
            q.contrast_dn
        ));
    }
    if q.contrast_dn.abs() < MIN_CONTRAST_SNR * q.noise_dn {
        return not_found(format!(
            "the contrast {:.1} DN is below {MIN_CONTRAST_SNR} times the noise {:.2} DN",
            q.contrast_dn.abs(),
            q.noise_dn
        ));
    }
    if q.edge_sigma_px > MAX_EDGE_SIGMA_PX {
        return not_found(format!(
            "the best fit's edge is {:.2} px wide, beyond {MAX_EDGE_SIGMA_PX} px: a blob, not the {what}",
            q.edge_sigma_px
        ));
    }
    // The fitted level must be one the sensor can read (5 % over for the fit's
    // scatter): a brighter "ring" is a blur model straining to match something else.
    let level = q.background_dn + q.contrast_dn;
    if !(-0.05 * full_scale_dn..=1.05 * full_scale_dn).contains(&level) {
        return not_found(format!(
            "the best fit's {what} level {level:.0} DN lies beyond what the sensor reads (0 to {full_scale_dn} DN)"
        ));
    }
    let allowed = MAX_RESIDUAL_NOISE * q.noise_dn + MAX_RESIDUAL_SHARE * q.contrast_dn.abs();
    if q.residual_rms_dn > allowed {
        return not_found(format!(
            "what the {what}'s model leaves ({:.2} DN rms) is more than noise ({allowed:.2} DN allowed): not this {what}",
            q.residual_rms_dn
        ));
    }
    if !window.rect.contains(&det.pixel) {
        return not_found(format!(
            "the best fit's centre ({:.1}, {:.1}) lies outside the window",
            det.pixel.x, det.pixel.y
        ));
    }
    // The centre's range from one image is known only to a few millimetres; twice the
    // bound leaves room for that.
    let off = (det.centre_m - expected.centre_m).norm();
    if off > 2.0 * window.bound_m + expected.radius_m {
        return not_found(format!(
            "the best fit lies {off:.4} m from the kinematic position, beyond the bound {:.4} m",
            window.bound_m
        ));
    }
    let view = det
        .normal
        .dot(&(det.centre_m - expected.camera_centre_m).normalize())
        .abs()
        .clamp(0.0, 1.0)
        .acos();
    if view > MAX_VIEW_ANGLE_RAD {
        return not_found(format!(
            "the {what} is seen {:.0}° from face-on, beyond {:.0}°: too oblique to fit to a tenth of a pixel",
            view.to_degrees(),
            MAX_VIEW_ANGLE_RAD.to_degrees()
        ));
    }
    let tilt = det.normal.dot(&expected.normal).clamp(-1.0, 1.0).acos();
    if tilt > MAX_TILT_CHANGE_RAD {
        return not_found(format!(
            "the best fit is tilted {tilt:.2} rad from the kinematic plane, beyond {MAX_TILT_CHANGE_RAD}"
        ));
    }
    Ok(())
}
