//! The EPEC paper's simulation environment (DiCicco et al., IEEE Aerospace 2007, §4–6;
//! set-up and comparison in `docs/simulation.md`).
//!
//! Two copies of every model: *nominal* (what the ground software uses) and *perturbed*
//! (the real hardware). One evaluation of a commanded tool position `t`:
//!
//! 1. IK on the nominal arm → joints `q` (seeded with the grid target's own solution, so
//!    a corrected target stays in the same branch);
//! 2. FK on the perturbed arm → where the fiducial really is;
//! 3. project it through the perturbed cameras → pixels (a point outside either image is a
//!    failed sample);
//! 4. unproject through the nominal cameras and triangulate → the *perceived* position.
//!
//! Stage 1 commands the target and takes `c = p_kin − p_vis`; stage 2 commands `t + c`
//! and the final error is `|t − perceived|`. The fiducial is the tool point (the paper's
//! fiducial transform is error-free).
//!
//! **Image noise.** With `pixel_sigma_px > 0` every perceived pixel (both eyes, every
//! look) gets independent Gaussian noise of that σ. Corrections and look-and-move steps
//! use the noisy perception, as the rover would; the *final error* is judged on the exact
//! perception (`t` minus where noise-free cameras would see the tool), which is the
//! positioning error itself, not that error plus one more look's noise. Iterations then
//! converge to a noise floor: after two iterations the error is, to first order, the
//! triangulation noise of the last look, whose mean square is `tr Σ` with
//! `Σ = σ²·J·Jᵀ` the stereo covariance at the target ([`noise_floor_rms_m`]).
//!
//! Members are drawn from a ChaCha8 RNG seeded from `(seed, set, member)`, and their pixel
//! noise from a second stream of the same seed, so a member is the same whatever the
//! thread count and whatever the noise level (tables at different σ compare the same
//! hardware); members run in parallel with rayon and results are gathered in member order.

pub mod bootstrap;
pub mod compare;
pub mod grid;
pub mod perturb;
pub mod render;

use std::borrow::Cow;

use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use crate::epec::locality::{LineFit, fit_line};
use crate::geometry::camera::{CameraKind, CameraModel};
use crate::geometry::kinematics::{ArmModel, IkSettings, IkTarget};
use crate::geometry::stereo::{
    StereoSettings, pixel_jacobian, position_covariance, triangulate_pixels,
};

pub use grid::{Grid, GridSpec, GridTarget, target_grid, target_grid_with};
pub use perturb::{perturb_arm, perturb_camera};

/// One row of the paper's Table 1: standard deviations of the injected errors.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorSet {
    /// `Arm1` … `All3`, or a name from an error-set file.
    pub name: Cow<'static, str>,
    /// DH a and d, millimetres.
    pub arm_length_mm: f64,
    /// DH α and θ offset, degrees.
    pub arm_angle_deg: f64,
    /// Camera centre C, millimetres per axis.
    pub cam_center_mm: f64,
    /// Camera pointing (rotation of the whole camera), degrees per axis.
    pub cam_pointing_deg: f64,
    /// Image centre (hc, vc), pixels.
    pub cam_image_center_px: f64,
    /// Focal length / scale (hs, vs), pixels.
    pub cam_scale_px: f64,
}

const fn set(name: &'static str, arm: (f64, f64), cam: (f64, f64, f64, f64)) -> ErrorSet {
    ErrorSet {
        name: Cow::Borrowed(name),
        arm_length_mm: arm.0,
        arm_angle_deg: arm.1,
        cam_center_mm: cam.0,
        cam_pointing_deg: cam.1,
        cam_image_center_px: cam.2,
        cam_scale_px: cam.3,
    }
}

/// The paper's Table 1 error sets.
pub const TABLE1: [ErrorSet; 9] = [
    set("Arm1", (1.0, 0.5), (0.0, 0.0, 0.0, 0.0)),
    set("Arm2", (1.0, 1.0), (0.0, 0.0, 0.0, 0.0)),
    set("Arm3", (2.5, 1.0), (0.0, 0.0, 0.0, 0.0)),
    set("Cam1", (0.0, 0.0), (1.0, 0.05, 1.0, 5.0)),
    set("Cam2", (0.0, 0.0), (2.5, 0.15, 2.5, 12.5)),
    set("Cam3", (0.0, 0.0), (5.0, 0.30, 5.0, 25.0)),
    set("All1", (1.0, 0.5), (1.0, 0.05, 1.0, 5.0)),
    set("All2", (1.0, 1.0), (2.5, 0.15, 2.5, 12.5)),
    set("All3", (2.5, 1.0), (5.0, 0.30, 5.0, 25.0)),
];

/// A set with no errors at all (for tests: EPEC must then be exact).
pub const ZERO_SET: ErrorSet = set("Zero", (0.0, 0.0), (0.0, 0.0, 0.0, 0.0));

/// The paper's Table 2: mean ± sd of the position error at the target, mm, without and
/// with EPEC.
pub const PAPER_TABLE2: [(&str, [f64; 4]); 9] = [
    ("Arm1", [12.2, 0.7, 0.3, 0.01]),
    ("Arm2", [23.0, 1.2, 0.9, 0.05]),
    ("Arm3", [25.7, 1.5, 1.2, 0.07]),
    ("Cam1", [3.3, 2.0, 0.06, 0.07]),
    ("Cam2", [8.4, 5.4, 0.40, 0.45]),
    ("Cam3", [15.9, 9.7, 1.50, 1.70]),
    ("All1", [4.9, 1.0, 0.09, 0.04]),
    ("All2", [10.8, 3.2, 0.50, 0.35]),
    ("All3", [19.0, 9.4, 1.90, 1.80]),
];

/// Find an error set by name (case-insensitive).
pub fn error_set(name: &str) -> Option<ErrorSet> {
    TABLE1
        .iter()
        .find(|s| s.name.eq_ignore_ascii_case(name))
        .cloned()
}

/// Largest σ an error-set file may give per class. Beyond these a member is no longer a
/// "slightly wrong" model of the same hardware: a 10 mm or 10° σ draws 4σ link errors of
/// 4 cm or 40°, and a 100 px scale σ moves a hazcam's 455 px focal length by 90 % at 4σ.
pub const MAX_LENGTH_SIGMA_MM: f64 = 10.0;
/// Largest angle σ, degrees (arm α, θ offset and camera pointing).
pub const MAX_ANGLE_SIGMA_DEG: f64 = 10.0;
/// Largest image-centre or scale σ, pixels.
pub const MAX_PIXEL_SIGMA_PX: f64 = 100.0;

impl ErrorSet {
    /// Check a set from a file: a name of 1–32 characters, and every σ finite, ≥ 0 and
    /// within the limits above.
    ///
    /// # Errors
    /// A sentence naming the set and the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.name.trim().is_empty() || self.name.chars().count() > 32 {
            return Err("an error set's name must have 1 to 32 characters".into());
        }
        for (field, value, max) in [
            ("arm_length_mm", self.arm_length_mm, MAX_LENGTH_SIGMA_MM),
            ("arm_angle_deg", self.arm_angle_deg, MAX_ANGLE_SIGMA_DEG),
            ("cam_center_mm", self.cam_center_mm, MAX_LENGTH_SIGMA_MM),
            (
                "cam_pointing_deg",
                self.cam_pointing_deg,
                MAX_ANGLE_SIGMA_DEG,
            ),
            (
                "cam_image_center_px",
                self.cam_image_center_px,
                MAX_PIXEL_SIGMA_PX,
            ),
            ("cam_scale_px", self.cam_scale_px, MAX_PIXEL_SIGMA_PX),
        ] {
            if !value.is_finite() || !(0.0..=max).contains(&value) {
                return Err(format!(
                    "error set {:?}: {field} must be a finite σ between 0 and {max}, got {value}",
                    self.name
                ));
            }
        }
        Ok(())
    }
}

/// The simulation's IK settings: the defaults without the near-miss search of
/// [`IkSettings::search_near_misses`]. A commanded target IK cannot reach is a failed
/// sample whatever its best residual, so the 48 extra starts would only refine a number
/// the simulation discards (for an arm outside the IDD family they still run).
pub fn sim_ik_settings() -> IkSettings {
    IkSettings {
        search_near_misses: false,
        ..IkSettings::default()
    }
}

/// The nominal models of the simulation.
#[derive(Debug, Clone)]
pub struct SimModels {
    /// Nominal arm.
    pub arm: ArmModel,
    /// The tool whose point is both the target and the fiducial.
    pub tool: String,
    /// Nominal left camera.
    pub left: CameraModel,
    /// Nominal right camera.
    pub right: CameraModel,
    /// Stereo settings for triangulation.
    pub stereo: StereoSettings,
    /// IK settings.
    pub ik: IkSettings,
    /// σ of the Gaussian noise on every perceived pixel coordinate, pixels (0: exact).
    pub pixel_sigma_px: f64,
}

/// Largest image noise the simulation accepts, pixels: 10 px is far beyond any fiducial
/// detector (MER's were a few tenths of a pixel) and still keeps the noise small against
/// the 40 px image margin of the grid.
pub const MAX_SIM_PIXEL_SIGMA_PX: f64 = 10.0;

impl SimModels {
    /// The paper's setup on Opportunity's models: the MER-B IDD with the MI as tool, and a
    /// CAHV pair from the front hazcam's C, A, H, V (R ignored, O = A), the right eye the
    /// left moved 0.10 m along H' — two identical models 10 cm apart, as in the paper.
    pub fn mer_b() -> SimModels {
        let rover = crate::models::builtin::builtin_rover("mer-b")
            .unwrap_or_else(|| unreachable!("mer-b is built in"));
        let haz = &rover.pairs[0].left.model;
        let mut v = haz.vectors();
        // Exactly unit A so that perturbations of hc, vc, hs, vs are exact.
        v.a = v.a.normalize();
        v.o = v.a;
        let left = CameraModel::new(CameraKind::Cahv, v, haz.dimensions_px())
            .unwrap_or_else(|e| unreachable!("the built-in hazcam is valid: {e}"));
        let right = left.moved_along_h_prime(0.10);
        SimModels {
            arm: rover.arm,
            tool: "mi".into(),
            left,
            right,
            stereo: StereoSettings::default(),
            ik: sim_ik_settings(),
            pixel_sigma_px: 0.0,
        }
    }

    /// An operator's own models (from files or a stored rover): `tool` must be one of the
    /// arm's tools and both cameras must state their image size (a fiducial outside an
    /// image is a failed sample, so the size must be known).
    ///
    /// # Errors
    /// A sentence naming what is missing.
    pub fn new(
        arm: ArmModel,
        tool: &str,
        left: CameraModel,
        right: CameraModel,
    ) -> Result<SimModels, String> {
        arm.tool(tool).map_err(|e| e.to_string())?;
        for (eye, cam) in [("left", &left), ("right", &right)] {
            if cam.dimensions_px().is_none() {
                return Err(format!(
                    "the {eye} camera has no image dimensions; the simulation needs them to tell whether the fiducial is in view"
                ));
            }
        }
        Ok(SimModels {
            arm,
            tool: tool.to_string(),
            left,
            right,
            stereo: StereoSettings::default(),
            ik: sim_ik_settings(),
            pixel_sigma_px: 0.0,
        })
    }

    /// The same models with image noise of `sigma_px` on every perceived pixel.
    ///
    /// # Errors
    /// When σ is not finite or outside `0..=MAX_SIM_PIXEL_SIGMA_PX`.
    pub fn with_pixel_sigma(mut self, sigma_px: f64) -> Result<SimModels, String> {
        if !sigma_px.is_finite() || !(0.0..=MAX_SIM_PIXEL_SIGMA_PX).contains(&sigma_px) {
            return Err(format!(
                "the pixel σ must be finite and between 0 and {MAX_SIM_PIXEL_SIGMA_PX} px, got {sigma_px}"
            ));
        }
        self.pixel_sigma_px = sigma_px;
        Ok(self)
    }
}

/// One member: the real hardware.
#[derive(Debug, Clone)]
pub struct Member {
    /// Perturbed arm.
    pub arm: ArmModel,
    /// Perturbed left camera.
    pub left: CameraModel,
    /// Right camera (errors go in one eye only, as in the paper).
    pub right: CameraModel,
}

/// Draw member `index` of `set`; `None` when the draw gives an invalid model (only for
/// error sets far beyond the paper's, see [`perturb`]).
pub fn draw_member(
    models: &SimModels,
    set: &ErrorSet,
    seed: u64,
    set_index: usize,
    index: usize,
) -> Option<Member> {
    let mut rng = ChaCha8Rng::seed_from_u64(member_seed(seed, set_index, index));
    let arm = perturb_arm(&models.arm, set, &mut rng)?;
    let left = perturb_camera(&models.left, set, &mut rng)?;
    Some(Member {
        arm,
        left,
        right: models.right.clone(),
    })
}

/// SplitMix64 of the three indices: distinct, well-mixed seeds per member.
fn member_seed(seed: u64, set_index: usize, index: usize) -> u64 {
    let mut z = seed
        ^ (set_index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (index as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Stream tags that keep the pixel noise and the bootstrap independent of the member draw.
const NOISE_STREAM: u64 = 0x6E6F_6973_655F_7078;
const BOOTSTRAP_STREAM: u64 = 0x626F_6F74_7374_7270;

/// Gaussian noise on perceived pixels, from its own deterministic stream.
#[derive(Debug, Clone)]
pub struct PixelNoise {
    sigma_px: f64,
    rng: ChaCha8Rng,
}

impl PixelNoise {
    /// Noise of `sigma_px` per coordinate from a stream seeded by `seed`.
    pub fn new(sigma_px: f64, seed: u64) -> PixelNoise {
        PixelNoise {
            sigma_px,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The noise of member `index` of a set: a stream separate from the member's draw.
    pub fn for_member(sigma_px: f64, seed: u64, set_index: usize, index: usize) -> PixelNoise {
        PixelNoise::new(sigma_px, member_seed(seed, set_index, index) ^ NOISE_STREAM)
    }

    fn blur(&mut self, px: &Vector2<f64>) -> Vector2<f64> {
        if self.sigma_px == 0.0 {
            return *px;
        }
        let dx: f64 = StandardNormal.sample(&mut self.rng);
        let dy: f64 = StandardNormal.sample(&mut self.rng);
        px + Vector2::new(dx, dy) * self.sigma_px
    }
}

/// One look at the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perception {
    /// Where the nominal arm puts the tool for the commanded joints, metres.
    pub p_kin_m: Vector3<f64>,
    /// Where the cameras saw it, with the image noise, metres.
    pub seen_m: Vector3<f64>,
    /// Where noise-free cameras would see it, metres (equal to `seen_m` without noise).
    pub exact_m: Vector3<f64>,
}

/// Look at the tool after commanding `commanded_m`. `noise` blurs the pixels of `seen_m`;
/// without it `seen_m = exact_m`. `None` when IK fails or the fiducial leaves an image.
pub fn perceive(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    commanded_m: &Vector3<f64>,
    noise: Option<&mut PixelNoise>,
) -> Option<Perception> {
    let (q, exact_m, seen_m) = sight(models, member, target, commanded_m, noise)?;
    let p_kin_m = models.arm.forward(&models.tool, &q).ok()?.position_m;
    Some(Perception {
        p_kin_m,
        seen_m,
        exact_m,
    })
}

/// The commanded joints and the exact and noisy sightings of [`perceive`], without the
/// nominal arm's forward kinematics (which only the correction needs).
fn sight(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    commanded_m: &Vector3<f64>,
    noise: Option<&mut PixelNoise>,
) -> Option<(Vec<f64>, Vector3<f64>, Vector3<f64>)> {
    let ik_target = IkTarget {
        position_m: *commanded_m,
        azimuth_rad: target.azimuth_rad,
        elevation_rad: target.elevation_rad,
    };
    let q = models
        .arm
        .inverse(
            &models.tool,
            &ik_target,
            Some(&target.joints_rad),
            &models.ik,
        )
        .ok()?
        .joints_rad;
    let truth = member.arm.forward(&models.tool, &q).ok()?.position_m;
    let lp = member.left.project_point(&truth).ok()?;
    let rp = member.right.project_point(&truth).ok()?;
    if !(member.left.contains(&lp) && member.right.contains(&rp)) {
        return None;
    }
    let exact_m = triangulate_pixels(&models.left, &models.right, &lp, &rp, &models.stereo)
        .ok()?
        .point_m;
    let seen_m = match noise {
        Some(n) if n.sigma_px > 0.0 => {
            let (nl, nr) = (n.blur(&lp), n.blur(&rp));
            triangulate_pixels(&models.left, &models.right, &nl, &nr, &models.stereo)
                .ok()?
                .point_m
        }
        _ => exact_m,
    };
    Some((q, exact_m, seen_m))
}

/// The correction measured with the fiducial at `target` (stage 1, from the noisy look),
/// and the error without EPEC there (exact).
pub fn measure(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    noise: Option<&mut PixelNoise>,
) -> Option<(Vector3<f64>, f64)> {
    let p = perceive(models, member, target, &target.position_m, noise)?;
    Some((p.p_kin_m - p.seen_m, (target.position_m - p.exact_m).norm()))
}

/// Final error at `target` when commanding it corrected by `correction_m` (stage 2).
pub fn corrected_error(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    correction_m: &Vector3<f64>,
) -> Option<f64> {
    let (_, exact_m, _) = sight(
        models,
        member,
        target,
        &(target.position_m + correction_m),
        None,
    )?;
    Some((target.position_m - exact_m).norm())
}

/// Errors at `target` after each of `iterations` look-and-move iterations: command
/// `t₁ = t + c`, then `tₖ₊₁ = tₖ + (t − seenₖ)` (the target minus where the cameras saw the
/// tool, noise included); each error is the exact one. `None` when any step fails.
pub fn iterate(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    correction_m: &Vector3<f64>,
    iterations: usize,
    mut noise: Option<&mut PixelNoise>,
) -> Option<Vec<f64>> {
    let mut commanded = target.position_m + correction_m;
    let mut errors = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let p = perceive(models, member, target, &commanded, noise.as_deref_mut())?;
        errors.push((target.position_m - p.exact_m).norm());
        commanded += target.position_m - p.seen_m;
    }
    Some(errors)
}

/// Root-mean-square triangulation error at `target` (metres) for independent pixel noise
/// of `sigma_px` on the four coordinates: `√tr Σ`, `Σ = σ²·J·Jᵀ` with J the analytic
/// pixel Jacobian of the nominal pair. This is the floor the look-and-move iterations
/// converge to. `None` when the target does not project into both images.
pub fn noise_floor_rms_m(models: &SimModels, target: &GridTarget, sigma_px: f64) -> Option<f64> {
    let lp = models.left.project_point(&target.position_m).ok()?;
    let rp = models.right.project_point(&target.position_m).ok()?;
    let cov = position_covariance(
        &models.left,
        &models.right,
        &lp,
        &rp,
        sigma_px,
        &models.stereo,
    )
    .ok()?;
    let rms = cov.trace().max(0.0).sqrt();
    rms.is_finite().then_some(rms)
}

/// How far the triangulated point moves per pixel of disparity at `target` (a shift of the
/// right eye's column), metres per pixel: the ranging sensitivity that sets how much a
/// one-eye camera error costs.
pub fn disparity_sensitivity_m_per_px(models: &SimModels, target: &GridTarget) -> Option<f64> {
    let lp = models.left.project_point(&target.position_m).ok()?;
    let rp = models.right.project_point(&target.position_m).ok()?;
    let jac = pixel_jacobian(&models.left, &models.right, &lp, &rp, &models.stereo).ok()?;
    let s = jac.column(2).norm();
    s.is_finite().then_some(s)
}

/// Mean and sample standard deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for a single value).
    pub sd: f64,
    /// Count.
    pub n: usize,
}

/// Mean and sample sd of `values` (zeros for none).
pub fn stats(values: &[f64]) -> Stats {
    let n = values.len();
    if n == 0 {
        return Stats {
            mean: 0.0,
            sd: 0.0,
            n,
        };
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Stats { mean, sd, n }
}

/// Which reuse anchor a locality sample came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The centre of the arm's workspace (the grid's centroid).
    WorkspaceCentre,
    /// The centre of the cameras' field of view.
    FieldOfViewCentre,
    /// The grid target farthest from the workspace centre.
    WorkspaceEdge,
}

impl Anchor {
    /// All anchors in report order.
    pub const ALL: [Anchor; 3] = [
        Anchor::WorkspaceCentre,
        Anchor::FieldOfViewCentre,
        Anchor::WorkspaceEdge,
    ];

    /// snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Anchor::WorkspaceCentre => "workspace_centre",
            Anchor::FieldOfViewCentre => "fov_centre",
            Anchor::WorkspaceEdge => "workspace_edge",
        }
    }
}

/// One locality sample: a correction measured at an anchor, applied at a grid target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalitySample {
    /// The anchor.
    pub anchor: Anchor,
    /// Member index.
    pub member: usize,
    /// Grid target index.
    pub target: usize,
    /// Distance from the anchor to the target, metres.
    pub distance_m: f64,
    /// Final error at the target, metres.
    pub error_m: f64,
}

/// 95 % bootstrap intervals of a set's at-target figures (see [`bootstrap`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intervals {
    /// Mean error without EPEC, metres.
    pub before_m: Option<[f64; 2]>,
    /// Mean error after one iteration, metres.
    pub after_m: Option<[f64; 2]>,
    /// Mean error after two iterations, metres.
    pub after_two_m: Option<[f64; 2]>,
    /// `mean(before) / mean(after one)`.
    pub reduction: Option<[f64; 2]>,
    /// `mean(before) / mean(after two)`.
    pub reduction_two: Option<[f64; 2]>,
}

/// The results for one error set.
#[derive(Debug, Clone, PartialEq)]
pub struct SetResult {
    /// The set.
    pub set: ErrorSet,
    /// Members drawn.
    pub members: usize,
    /// The image noise of the run, pixels.
    pub pixel_sigma_px: f64,
    /// Error at the target without EPEC, over members, metres.
    pub before_m: Stats,
    /// Error at the target after one EPEC iteration, over members, metres.
    pub after_m: Stats,
    /// Error at the target after a second look-and-move iteration, metres.
    pub after_two_m: Stats,
    /// Per evaluated member, in member order: (member, before, after one, after two), m.
    pub at_target: Vec<(usize, [f64; 3])>,
    /// Bootstrap intervals of the means and reductions.
    pub intervals: Intervals,
    /// RMS triangulation noise at the target for the run's pixel σ, metres.
    pub noise_floor_rms_m: Option<f64>,
    /// Locality samples over all members and anchors.
    pub samples: Vec<LocalitySample>,
    /// Error (mm) against distance (m): linear fit.
    pub linear_mm: Option<LineFit>,
    /// Error (mm) against squared distance (m²): the quadratic fit.
    pub quadratic_mm: Option<LineFit>,
    /// Evaluations that failed (IK, visibility or an invalid draw), of all attempted.
    pub failures: usize,
    /// Correction vectors of member 0 at every grid target (the vector field).
    pub field: Vec<(usize, Vector3<f64>)>,
}

impl SetResult {
    /// `mean(before) / mean(after one)` (infinite when after is zero).
    pub fn reduction(&self) -> f64 {
        ratio(self.before_m.mean, self.after_m.mean)
    }

    /// `mean(before) / mean(after two)`.
    pub fn reduction_two(&self) -> f64 {
        ratio(self.before_m.mean, self.after_two_m.mean)
    }
}

fn ratio(before: f64, after: f64) -> f64 {
    if after > 0.0 {
        before / after
    } else {
        f64::INFINITY
    }
}

/// Run one error set.
pub fn run_set(
    models: &SimModels,
    grid: &Grid,
    set: &ErrorSet,
    set_index: usize,
    members: usize,
    seed: u64,
) -> SetResult {
    let centre = &grid.targets[grid.workspace_centre];
    let anchors = [grid.workspace_centre, grid.fov_centre, grid.workspace_edge];
    let sigma = models.pixel_sigma_px;
    struct MemberOut {
        at_target: Option<[f64; 3]>,
        samples: Vec<LocalitySample>,
        failures: usize,
        field: Vec<(usize, Vector3<f64>)>,
    }
    let outs: Vec<MemberOut> = (0..members)
        .into_par_iter()
        .map(|m| {
            let Some(member) = draw_member(models, set, seed, set_index, m) else {
                return MemberOut {
                    at_target: None,
                    samples: Vec::new(),
                    failures: 1 + anchors.len() * grid.targets.len(),
                    field: Vec::new(),
                };
            };
            let mut noise = PixelNoise::for_member(sigma, seed, set_index, m);
            let mut failures = 0;
            let at_target =
                measure(models, &member, centre, Some(&mut noise)).and_then(|(c, before)| {
                    iterate(models, &member, centre, &c, 2, Some(&mut noise))
                        .map(|e| [before, e[0], e[1]])
                });
            if at_target.is_none() {
                failures += 1;
            }
            let mut samples = Vec::with_capacity(anchors.len() * grid.targets.len());
            for (anchor, &ai) in Anchor::ALL.iter().zip(&anchors) {
                let a = &grid.targets[ai];
                let Some((c, _)) = measure(models, &member, a, Some(&mut noise)) else {
                    failures += grid.targets.len();
                    continue;
                };
                for (ti, t) in grid.targets.iter().enumerate() {
                    match corrected_error(models, &member, t, &c) {
                        Some(error_m) => samples.push(LocalitySample {
                            anchor: *anchor,
                            member: m,
                            target: ti,
                            distance_m: (t.position_m - a.position_m).norm(),
                            error_m,
                        }),
                        None => failures += 1,
                    }
                }
            }
            let field = if m == 0 {
                grid.targets
                    .iter()
                    .enumerate()
                    .filter_map(|(i, t)| {
                        measure(models, &member, t, Some(&mut noise)).map(|(c, _)| (i, c))
                    })
                    .collect()
            } else {
                Vec::new()
            };
            MemberOut {
                at_target,
                samples,
                failures,
                field,
            }
        })
        .collect();
    let mut at_target = Vec::with_capacity(members);
    let mut samples = Vec::new();
    let mut failures = 0;
    let mut field = Vec::new();
    for (m, o) in outs.into_iter().enumerate() {
        if let Some(v) = o.at_target {
            at_target.push((m, v));
        }
        samples.extend(o.samples);
        failures += o.failures;
        if !o.field.is_empty() {
            field = o.field;
        }
    }
    let column = |k: usize| at_target.iter().map(|(_, v)| v[k]).collect::<Vec<f64>>();
    let (before, after, after_two) = (column(0), column(1), column(2));
    let mut boot =
        ChaCha8Rng::seed_from_u64(member_seed(seed, set_index, usize::MAX) ^ BOOTSTRAP_STREAM);
    let intervals = Intervals {
        before_m: bootstrap::mean_interval(&before, &mut boot),
        after_m: bootstrap::mean_interval(&after, &mut boot),
        after_two_m: bootstrap::mean_interval(&after_two, &mut boot),
        reduction: bootstrap::ratio_interval(&before, &after, &mut boot),
        reduction_two: bootstrap::ratio_interval(&before, &after_two, &mut boot),
    };
    let mm: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.distance_m, s.error_m * 1000.0))
        .collect();
    let mm2: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.distance_m * s.distance_m, s.error_m * 1000.0))
        .collect();
    SetResult {
        set: set.clone(),
        members,
        pixel_sigma_px: sigma,
        before_m: stats(&before),
        after_m: stats(&after),
        after_two_m: stats(&after_two),
        at_target,
        intervals,
        noise_floor_rms_m: noise_floor_rms_m(models, centre, sigma),
        linear_mm: fit_line(&mm),
        quadratic_mm: fit_line(&mm2),
        samples,
        failures,
        field,
    }
}

/// The index a set's RNG streams are keyed by: its place in Table 1, or past the table
/// for sets of other names.
pub fn set_index(set: &ErrorSet, position: usize) -> usize {
    TABLE1
        .iter()
        .position(|t| t.name == set.name)
        .unwrap_or(TABLE1.len() + position)
}

/// Run several sets; `progress` is called with the number of sets finished.
pub fn run(
    models: &SimModels,
    grid: &Grid,
    sets: &[ErrorSet],
    members: usize,
    seed: u64,
    mut progress: impl FnMut(usize),
) -> Vec<SetResult> {
    let mut out = Vec::with_capacity(sets.len());
    for (i, s) in sets.iter().enumerate() {
        out.push(run_set(models, grid, s, set_index(s, i), members, seed));
        progress(i + 1);
    }
    out
}

/// How one set's figures vary over repeated studies with different seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSpread {
    /// The set's name.
    pub name: String,
    /// Mean error without EPEC: mean and sd over seeds of each study's mean, metres.
    pub before_m: Stats,
    /// After one iteration, metres.
    pub after_m: Stats,
    /// After two iterations, metres.
    pub after_two_m: Stats,
    /// The one-iteration reduction over seeds.
    pub reduction: Stats,
    /// The two-iteration reduction over seeds.
    pub reduction_two: Stats,
}

/// The spread over seeds: `runs[k]` is the study with the k-th seed, every study over the
/// same sets in the same order.
pub fn spread_over_seeds(runs: &[Vec<SetResult>]) -> Vec<SeedSpread> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    (0..first.len())
        .map(|i| {
            let of = |f: &dyn Fn(&SetResult) -> f64| {
                let v: Vec<f64> = runs.iter().filter_map(|r| r.get(i)).map(f).collect();
                stats(&v)
            };
            SeedSpread {
                name: first[i].set.name.to_string(),
                before_m: of(&|r| r.before_m.mean),
                after_m: of(&|r| r.after_m.mean),
                after_two_m: of(&|r| r.after_two_m.mean),
                reduction: of(&|r| r.reduction()),
                reduction_two: of(&|r| r.reduction_two()),
            }
        })
        .collect()
}

/// The paper's one-iteration reduction for a Table 2 row with a 95 % interval, assuming
/// its 100 members: `r = b/a` with the delta method's relative standard error
/// `√((s_b/b)² + (s_a/a)²)/√100` (before and after treated as independent, which widens
/// the interval when they are positively correlated, as they are).
pub fn paper_reduction_interval(row: &[f64; 4]) -> (f64, [f64; 2]) {
    let [b, sb, a, sa] = *row;
    let r = b / a;
    let rel = ((sb / b).powi(2) + (sa / a).powi(2)).sqrt() / 10.0;
    (r, [r * (1.0 - 1.96 * rel), r * (1.0 + 1.96 * rel)])
}
