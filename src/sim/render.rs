//! Rendered truth for the detectors: a ring fiducial or an AprilTag drawn through any
//! camera model
//! (CAHV, CAHVOR, CAHVORE) with sub-pixel supersampling, optical blur, a background
//! gradient, shot and read noise, saturation and glints.
//!
//! Every pixel is the mean, under the pixel's box and a Gaussian blur, of the scene at
//! `supersample²` points per pixel. Each point's ray meets the fiducial's plane; the
//! point is on a ring when its radius there lies in `[r1, r2)`, and takes the level of
//! the tag cell it falls in. Rays come from the model at
//! every pixel corner and are interpolated bilinearly between them (the ray field bends
//! by under 1e-3 px across a pixel, even in a fisheye's corner), so an image costs one
//! model inversion per pixel of the ring's neighbourhood, not one per sample. The blur
//! and the pixel's box are one separable kernel, `Φ((t + ½)/b) − Φ((t − ½)/b)` at a
//! sample `t` pixels from the pixel's centre, so the optics blur the scene *before* the
//! pixel integrates it, as in a camera.
//!
//! This is written independently of the detectors (`vision::ring`, `vision::tag`):
//! exact point coverage and a true kernel here, smooth edge models there. Only the
//! tag's code table is shared.

use nalgebra::{Rotation3, Unit, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use thiserror::Error;

use crate::geometry::camera::{CameraError, CameraModel};
use crate::vision::{GreyImage, tag36h11};

/// A ring in the rover frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingScene {
    /// Centre, metres.
    pub centre_m: Vector3<f64>,
    /// The plane's normal.
    pub normal: Unit<Vector3<f64>>,
    /// Inner radius, metres.
    pub inner_radius_m: f64,
    /// Outer radius, metres.
    pub outer_radius_m: f64,
}

/// A saturated glint: a disc of full-scale pixels drawn after the optics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Glint {
    /// Centre, pixels.
    pub pixel: Vector2<f64>,
    /// Radius, pixels.
    pub radius_px: f64,
}

/// The light and the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Exposure {
    /// Background at pixel (0, 0), DN.
    pub background_dn: f64,
    /// Background change per pixel `(sample, line)`, DN.
    pub gradient_dn_per_px: [f64; 2],
    /// The ring's level above the background, DN (negative: a dark ring).
    pub contrast_dn: f64,
    /// σ of the optical blur, pixels.
    pub blur_px: f64,
    /// Read noise σ, DN.
    pub read_noise_dn: f64,
    /// Electrons per DN for shot noise (`None`: no shot noise).
    pub gain_e_per_dn: Option<f64>,
    /// The value a saturated pixel reads, DN.
    pub full_scale_dn: f64,
    /// Samples per pixel along each axis.
    pub supersample: usize,
    /// Glints.
    pub glints: Vec<Glint>,
    /// Noise seed.
    pub seed: u64,
}

impl Exposure {
    /// The noise σ at a level, DN.
    pub fn noise_at_dn(&self, level_dn: f64) -> f64 {
        let shot = self.gain_e_per_dn.map_or(0.0, |g| level_dn.max(0.0) / g);
        (shot + self.read_noise_dn * self.read_noise_dn).sqrt()
    }

    /// The signal-to-noise ratio: |contrast| over the noise at the level halfway between
    /// background and ring.
    pub fn snr(&self) -> f64 {
        let mid = self.background_dn + self.contrast_dn / 2.0;
        self.contrast_dn.abs() / self.noise_at_dn(mid)
    }

    /// Set the read noise so that [`Exposure::snr`] is `snr` (the shot noise kept; when
    /// shot noise alone is already above the target, the read noise becomes 0).
    pub fn with_snr(mut self, snr: f64) -> Exposure {
        let mid = self.background_dn + self.contrast_dn / 2.0;
        let total = self.contrast_dn.abs() / snr;
        let shot = self.gain_e_per_dn.map_or(0.0, |g| mid.max(0.0) / g);
        self.read_noise_dn = (total * total - shot).max(0.0).sqrt();
        self
    }
}

/// A render that cannot be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RenderError {
    /// The model failed on a pixel.
    #[error("camera model: {0}")]
    Camera(#[from] CameraError),
    /// A setting is out of range.
    #[error("{0}")]
    Invalid(String),
}

fn phi(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}

/// The kernel weight of a sample `t` pixels from a pixel's centre.
fn kernel(t: f64, blur_px: f64) -> f64 {
    if blur_px <= 0.0 {
        if t.abs() < 0.5 { 1.0 } else { 0.0 }
    } else {
        phi((t + 0.5) / blur_px) - phi((t - 0.5) / blur_px)
    }
}

/// A tag36h11 AprilTag in the rover frame, with a surround around its white border.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagScene {
    /// The tag's centre, metres.
    pub centre_m: Vector3<f64>,
    /// The tag's axes in the rover frame (x to the right and y up seen from the front,
    /// z toward the viewer).
    pub rotation: Rotation3<f64>,
    /// The black border's outer side, metres (8 cells).
    pub side_m: f64,
    /// The id.
    pub id: usize,
    /// The level of a band two cells wide around the white border, as a share of the
    /// contrast (0: the background's level, as black; 1: as white).
    pub surround_share: f64,
}

impl TagScene {
    /// A tag's pose `range_m` along the ray of `pixel`: upright (its y toward smaller
    /// lines) with its front to the camera, then turned by `turn_deg` about its own z and
    /// tilted by `tilt_deg` about a fixed axis across the line of sight (the sight line
    /// crossed with (0.3, 0.2, 1), so the tilt is exactly `tilt_deg` from face-on).
    /// Returns the centre, metres, and the rotation.
    ///
    /// # Errors
    /// The camera's, when the pixel has no ray.
    pub fn facing(
        camera: &CameraModel,
        pixel: &Vector2<f64>,
        range_m: f64,
        tilt_deg: f64,
        turn_deg: f64,
    ) -> Result<(Vector3<f64>, Rotation3<f64>), CameraError> {
        let centre = camera.unproject(pixel)?.at(range_m);
        let z = -(centre - camera.center_m()).normalize();
        let up = camera
            .unproject(&(pixel + Vector2::new(0.0, -5.0)))?
            .at(range_m)
            - centre;
        let y = (up - z * up.dot(&z)).normalize();
        let upright =
            Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[y.cross(&z), y, z]));
        let across = Unit::new_normalize(z.cross(&Vector3::new(0.3, 0.2, 1.0)));
        let rotation = Rotation3::from_axis_angle(&across, tilt_deg.to_radians())
            * Rotation3::from_axis_angle(&Unit::new_normalize(z), turn_deg.to_radians())
            * upright;
        Ok((centre, rotation))
    }
}

/// Render `width × height` pixels of `scene` seen by `camera`.
///
/// # Errors
/// [`RenderError`] for a supersampling outside 1 to 32, a negative blur or noise, or a
/// model that cannot unproject a pixel near the ring.
pub fn render_ring(
    camera: &CameraModel,
    width: usize,
    height: usize,
    scene: &RingScene,
    exposure: &Exposure,
) -> Result<GreyImage, RenderError> {
    let n = scene.normal.into_inner();
    let a = n
        .cross(&if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let b = n.cross(&a);
    let outline: Vec<Vector3<f64>> = (0..360)
        .map(|k| {
            let t = f64::from(k) * std::f64::consts::TAU / 360.0;
            scene.centre_m + (a * t.cos() + b * t.sin()) * scene.outer_radius_m
        })
        .collect();
    let share = |p: &Vector3<f64>| {
        let rho = (p - scene.centre_m).norm();
        if rho >= scene.inner_radius_m && rho < scene.outer_radius_m {
            1.0
        } else {
            0.0
        }
    };
    let plane = Plane {
        point_m: scene.centre_m,
        normal: n,
    };
    render_planar(camera, width, height, &plane, &outline, &share, exposure)
}

/// Render `width × height` pixels of a tag seen by `camera`: white cells at the
/// background plus the contrast, black ones at the background.
///
/// # Errors
/// As [`render_ring`], and for an id beyond the family or a side that is not positive.
pub fn render_tag(
    camera: &CameraModel,
    width: usize,
    height: usize,
    scene: &TagScene,
    exposure: &Exposure,
) -> Result<GreyImage, RenderError> {
    if scene.id >= tag36h11::FAMILY_SIZE || scene.side_m.is_nan() || scene.side_m <= 0.0 {
        return Err(RenderError::Invalid(
            "the tag needs an id of the family and a positive side".into(),
        ));
    }
    let code = tag36h11::CODES[scene.id];
    let cell = scene.side_m / 8.0;
    // The surround reaches 7 cells from the centre; the outline runs along it.
    let reach = 7.0 * cell;
    let (ax, ay) = (scene.rotation * Vector3::x(), scene.rotation * Vector3::y());
    let mut outline = Vec::new();
    for k in 0..=40 {
        let t = -reach + 2.0 * reach * f64::from(k) / 40.0;
        for (x, y) in [(t, -reach), (t, reach), (-reach, t), (reach, t)] {
            outline.push(scene.centre_m + ax * x + ay * y);
        }
    }
    let share = |p: &Vector3<f64>| {
        let d = p - scene.centre_m;
        let (x, y) = (d.dot(&ax) / cell, d.dot(&ay) / cell);
        if x.abs().max(y.abs()) >= 7.0 {
            return 0.0;
        }
        // Cells from the top-left of the 10 × 10 tag, white border included.
        let (col, row) = ((x + 5.0).floor(), (5.0 - y).floor());
        if !(0.0..10.0).contains(&col) || !(0.0..10.0).contains(&row) {
            return scene.surround_share;
        }
        let (col, row) = (col as usize, row as usize);
        if col == 0 || col == 9 || row == 0 || row == 9 {
            1.0
        } else if col == 1 || col == 8 || row == 1 || row == 8 {
            0.0
        } else if tag36h11::is_white(code, row - 2, col - 2) {
            1.0
        } else {
            0.0
        }
    };
    let plane = Plane {
        point_m: scene.centre_m,
        normal: scene.rotation * Vector3::z(),
    };
    render_planar(camera, width, height, &plane, &outline, &share, exposure)
}

struct Plane {
    point_m: Vector3<f64>,
    normal: Vector3<f64>,
}

/// Render a planar scene whose every point inside `outline` has a share of the contrast
/// (`share`, 0 outside the outline's bounding box in the image).
fn render_planar(
    camera: &CameraModel,
    width: usize,
    height: usize,
    plane: &Plane,
    outline: &[Vector3<f64>],
    share: &dyn Fn(&Vector3<f64>) -> f64,
    exposure: &Exposure,
) -> Result<GreyImage, RenderError> {
    let s = exposure.supersample;
    if !(1..=32).contains(&s) {
        return Err(RenderError::Invalid("supersample must be 1 to 32".into()));
    }
    if !(exposure.blur_px >= 0.0 && exposure.read_noise_dn >= 0.0) {
        return Err(RenderError::Invalid(
            "blur and noise must not be negative".into(),
        ));
    }
    // The scene's bounding box: its outline projected, grown by the kernel's reach.
    let reach = 0.5 + 5.0 * exposure.blur_px;
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in outline {
        let q = camera.project_point(p)?;
        lo = lo.inf(&q);
        hi = hi.sup(&q);
    }
    let n = plane.normal;
    let clamp = |v: f64, max: usize| v.clamp(0.0, max as f64 - 1.0) as usize;
    let s0 = clamp((lo.x - reach - 2.0).floor(), width);
    let l0 = clamp((lo.y - reach - 2.0).floor(), height);
    let s1 = clamp((hi.x + reach + 2.0).ceil(), width);
    let l1 = clamp((hi.y + reach + 2.0).ceil(), height);
    let (rw, rh) = (s1 - s0 + 1, l1 - l0 + 1);

    // Rays at the pixel corners of the region.
    let (cw, ch) = (rw + 1, rh + 1);
    let mut origin = Vec::with_capacity(cw * ch);
    let mut dir = Vec::with_capacity(cw * ch);
    for j in 0..ch {
        for i in 0..cw {
            let px = Vector2::new(s0 as f64 + i as f64 - 0.5, l0 as f64 + j as f64 - 0.5);
            let r = camera.unproject(&px)?;
            origin.push(r.origin_m);
            dir.push(r.direction.into_inner());
        }
    }
    // Point coverage at every sample of the region.
    let (sw, sh) = (rw * s, rh * s);
    let mut cover = vec![0.0f64; sw * sh];
    let inv = 1.0 / s as f64;
    for y in 0..sh {
        let fy = (y as f64 + 0.5) * inv;
        let j = (fy.floor() as usize).min(rh - 1);
        let ty = fy - j as f64;
        for x in 0..sw {
            let fx = (x as f64 + 0.5) * inv;
            let i = (fx.floor() as usize).min(rw - 1);
            let tx = fx - i as f64;
            let k = j * cw + i;
            let w = [
                (1.0 - tx) * (1.0 - ty),
                tx * (1.0 - ty),
                (1.0 - tx) * ty,
                tx * ty,
            ];
            let ks = [k, k + 1, k + cw, k + cw + 1];
            let mut o = Vector3::zeros();
            let mut d = Vector3::zeros();
            for (wi, ki) in w.iter().zip(ks) {
                o += origin[ki] * *wi;
                d += dir[ki] * *wi;
            }
            let den = n.dot(&d);
            if den.abs() < 1e-12 {
                continue;
            }
            let t = n.dot(&(plane.point_m - o)) / den;
            if t <= 0.0 {
                continue;
            }
            cover[y * sw + x] = share(&(o + d * t));
        }
    }
    // The separable kernel from samples to pixel centres. Sample x sits at
    // (x + ½)/s − ½ pixels from the region's first pixel centre.
    let taps = |count: usize, pixels: usize| -> Vec<Vec<(usize, f64)>> {
        (0..pixels)
            .map(|p| {
                let mut v: Vec<(usize, f64)> = (0..count)
                    .filter_map(|x| {
                        let t = (x as f64 + 0.5) * inv - 0.5 - p as f64;
                        let w = kernel(t, exposure.blur_px);
                        (w > 1e-12).then_some((x, w))
                    })
                    .collect();
                let sum: f64 = v.iter().map(|(_, w)| w).sum();
                for (_, w) in &mut v {
                    *w /= sum;
                }
                v
            })
            .collect()
    };
    let tx = taps(sw, rw);
    let ty = taps(sh, rh);
    let mut rows = vec![0.0f64; sh * rw];
    for y in 0..sh {
        for (p, t) in tx.iter().enumerate() {
            rows[y * rw + p] = t.iter().map(|(x, w)| cover[y * sw + x] * w).sum();
        }
    }
    let mut blurred = vec![0.0f64; rh * rw];
    for (q, t) in ty.iter().enumerate() {
        for p in 0..rw {
            blurred[q * rw + p] = t.iter().map(|(y, w)| rows[y * rw + p] * w).sum();
        }
    }
    // Light, noise, saturation.
    let mut rng = ChaCha8Rng::seed_from_u64(exposure.seed);
    let unit = Normal::new(0.0, 1.0).map_err(|e| RenderError::Invalid(e.to_string()))?;
    let mut pixels = Vec::with_capacity(width * height);
    for l in 0..height {
        for sm in 0..width {
            let mut v = exposure.background_dn
                + exposure.gradient_dn_per_px[0] * sm as f64
                + exposure.gradient_dn_per_px[1] * l as f64;
            if (s0..=s1).contains(&sm) && (l0..=l1).contains(&l) {
                v += exposure.contrast_dn * blurred[(l - l0) * rw + (sm - s0)];
            }
            let sigma = exposure.noise_at_dn(v);
            v += sigma * unit.sample(&mut rng);
            for g in &exposure.glints {
                if (Vector2::new(sm as f64, l as f64) - g.pixel).norm() <= g.radius_px {
                    v = exposure.full_scale_dn;
                }
            }
            pixels.push(v.round().clamp(0.0, exposure.full_scale_dn) as f32);
        }
    }
    GreyImage::new(width, height, pixels, exposure.full_scale_dn as f32)
        .map_err(|e| RenderError::Invalid(e.to_string()))
}
