//! Which model is wrong: DH-Tune and HIPS-like identification from stored sightings.
//!
//! EPEC corrects positions and leaves the models alone. The alternatives the EPEC paper
//! names (DiCicco et al., IEEE Aerospace 2007) re-estimate the models instead: *DH-Tune*
//! the arm's Denavit–Hartenberg parameters and base transform, *HIPS* (hybrid
//! image-plane/stereo manipulation) the cameras. Both are fitted here to the same data:
//! every accepted sighting's joints and pixels.
//!
//! **The fit.** For sighting i the disagreement is `rᵢ(δ) = FK_δ(qᵢ) − Tri_δ(pixelsᵢ)`: the
//! fiducial by the adjusted arm minus the fiducial triangulated by the adjusted cameras (at
//! δ = 0 this is the correction vector `cᵢ`). Each `rᵢ` is whitened by its covariance at
//! the nominal models (`Σᵢ = σ²·G·Gᵀ + J_q·diag(σ_enc²)·J_qᵀ`, pixel and encoder noise), and
//! a Gaussian prior pulls every parameter toward its nominal value with the σ of its class
//! (the EPEC paper's Table 1, times `prior_scale`). Levenberg–Marquardt minimizes
//! `Σ|Lᵢ⁻¹rᵢ|² + Σ(δₖ/σₖ)²` with a central-difference Jacobian; success needs the relative
//! cost change and the scaled step both below their tolerances, re-checked at the end.
//!
//! **What it reports.** Each delta with its standard error (the posterior covariance
//! `(J̃ᵀJ̃ + P)⁻¹`, inflated by the residual scale `√(χ²/dof)` when that exceeds 1); the
//! parameter combinations the data cannot separate (the SVD of the whitened data Jacobian
//! with columns scaled by the prior σ: a direction whose singular value is below 1 carries
//! less information from the data than from the prior, so its estimate is the prior's, not
//! the data's); the residual before and after; a leave-one-sol-out cross-validated residual
//! (one Gauss–Newton step from the full fit without that sol's sightings, exact for the
//! linearized problem); and the field-shape diagnosis: the share of the fitted correction
//! field each parameter group explains, `⟨f_g, f⟩/⟨f, f⟩` summed over sightings (shares add
//! to 1; a negative share opposes the rest), with its standard deviation over draws from
//! the posterior.

use nalgebra::{DMatrix, DVector, IsometryMatrix3, Matrix3, Translation3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::geometry::camera::{CameraAdjustment, CameraModel};
use crate::geometry::kinematics::{ArmModel, DhJoint};
use crate::geometry::se3::so3_exp;
use crate::geometry::stereo::{StereoSettings, position_covariance, triangulate_pixels};

/// Which models to adjust.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// DH-Tune: the arm's DH parameters and base transform.
    Arm,
    /// HIPS-like: both cameras' centre, rotation, image centre and scale.
    Camera,
    /// Both.
    Both,
}

impl Scope {
    /// `arm`, `camera` or `both`.
    pub fn name(self) -> &'static str {
        match self {
            Scope::Arm => "arm",
            Scope::Camera => "camera",
            Scope::Both => "both",
        }
    }

    /// Parse `arm`, `camera` or `both`.
    pub fn parse(text: &str) -> Option<Scope> {
        match text {
            "arm" => Some(Scope::Arm),
            "camera" => Some(Scope::Camera),
            "both" => Some(Scope::Both),
            _ => None,
        }
    }

    fn arm(self) -> bool {
        matches!(self, Scope::Arm | Scope::Both)
    }

    fn camera(self) -> bool {
        matches!(self, Scope::Camera | Scope::Both)
    }
}

/// One sighting of a fiducial: the commanded joints and the pixels of both eyes.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    /// The sol it was taken on (the unit of cross-validation).
    pub sol: i64,
    /// The fiducial (a tool of the arm).
    pub fiducial: String,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// Left-eye pixel (sample, line).
    pub left_px: Vector2<f64>,
    /// Right-eye pixel.
    pub right_px: Vector2<f64>,
    /// The pixel noise of the pair, pixels (one σ per coordinate).
    pub pixel_sigma_px: f64,
}

/// Prior standard deviations per parameter class, before `prior_scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorSigmas {
    /// DH a and d, metres (Table 1's arm sets: 1 mm).
    pub link_length_m: f64,
    /// DH α and θ offset, radians (Table 1: 1°).
    pub link_angle_rad: f64,
    /// Base translation per axis, metres. Not in Table 1: 5 mm, the size of the IDD's
    /// mounting tolerances and larger than a camera's, so that a uniform field is read as
    /// the base's before it is read as both cameras moving together.
    pub base_translation_m: f64,
    /// Base rotation per axis, radians (0.5°).
    pub base_rotation_rad: f64,
    /// Camera centre C per axis, metres (Table 1's Cam2: 2.5 mm).
    pub camera_center_m: f64,
    /// Camera rotation per axis, radians (Cam2: 0.15°).
    pub camera_rotation_rad: f64,
    /// Image centre (hc, vc), pixels (Cam2: 2.5 px).
    pub image_center_px: f64,
    /// Scale (hs, vs), pixels (Cam2: 12.5 px).
    pub scale_px: f64,
}

impl Default for PriorSigmas {
    fn default() -> Self {
        PriorSigmas {
            link_length_m: 0.001,
            link_angle_rad: 1f64.to_radians(),
            base_translation_m: 0.005,
            base_rotation_rad: 0.5f64.to_radians(),
            camera_center_m: 0.0025,
            camera_rotation_rad: 0.15f64.to_radians(),
            image_center_px: 2.5,
            scale_px: 12.5,
        }
    }
}

/// Parameter groups of the field-shape diagnosis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// One joint's θ offset (index from 0).
    JointOffset(usize),
    /// Every link's a, d and α.
    Links,
    /// The base transform.
    Base,
    /// Both cameras' centre and rotation.
    CameraPose,
    /// Both cameras' image centre and scale: the ranging terms.
    Intrinsics,
}

impl Group {
    /// A stable machine name.
    pub fn code(self) -> String {
        match self {
            Group::JointOffset(i) => format!("joint{}_offset", i + 1),
            Group::Links => "link_lengths".into(),
            Group::Base => "base".into(),
            Group::CameraPose => "camera_pose".into(),
            Group::Intrinsics => "ranging_intrinsics".into(),
        }
    }

    /// What an operator reads.
    pub fn words(self) -> String {
        match self {
            Group::JointOffset(i) => format!("a joint-{} angle offset", i + 1),
            Group::Links => "link lengths and twists (DH a, d, α)".into(),
            Group::Base => "the arm's base transform".into(),
            Group::CameraPose => "the cameras' position and pointing".into(),
            Group::Intrinsics => {
                "ranging: the cameras' image centre and scale (a disparity error)".into()
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    Joint(usize, JointField),
    BaseTranslation(usize),
    BaseRotation(usize),
    Camera(Eye, CameraField),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum JointField {
    ThetaOffset,
    D,
    A,
    Alpha,
}

/// Which eye.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Eye {
    /// Left.
    Left,
    /// Right.
    Right,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum CameraField {
    Center(usize),
    Rotation(usize),
    Hc,
    Vc,
    Hs,
    Vs,
}

/// One model parameter the fit may adjust.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Stable name, e.g. `joint1.theta_offset_rad`, `base.translation_m.x`, `left.hc_px`.
    pub name: String,
    /// `m`, `rad` or `px`.
    pub unit: &'static str,
    /// Diagnosis group.
    pub group: Group,
    /// Prior σ (after `prior_scale`), in `unit`.
    pub prior_sigma: f64,
    target: Target,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The parameters of a scope for an arm with `joints` joints.
pub fn parameters(scope: Scope, joints: usize, prior: &PriorSigmas, scale: f64) -> Vec<Parameter> {
    let mut out = Vec::new();
    let mut push = |name: String, unit, group, sigma: f64, target| {
        out.push(Parameter {
            name,
            unit,
            group,
            prior_sigma: sigma * scale,
            target,
        })
    };
    if scope.arm() {
        for j in 0..joints {
            let n = j + 1;
            push(
                format!("joint{n}.theta_offset_rad"),
                "rad",
                Group::JointOffset(j),
                prior.link_angle_rad,
                Target::Joint(j, JointField::ThetaOffset),
            );
            push(
                format!("joint{n}.d_m"),
                "m",
                Group::Links,
                prior.link_length_m,
                Target::Joint(j, JointField::D),
            );
            push(
                format!("joint{n}.a_m"),
                "m",
                Group::Links,
                prior.link_length_m,
                Target::Joint(j, JointField::A),
            );
            push(
                format!("joint{n}.alpha_rad"),
                "rad",
                Group::Links,
                prior.link_angle_rad,
                Target::Joint(j, JointField::Alpha),
            );
        }
        for (k, axis) in AXES.iter().enumerate() {
            push(
                format!("base.translation_m.{axis}"),
                "m",
                Group::Base,
                prior.base_translation_m,
                Target::BaseTranslation(k),
            );
        }
        for (k, axis) in AXES.iter().enumerate() {
            push(
                format!("base.rotation_rad.{axis}"),
                "rad",
                Group::Base,
                prior.base_rotation_rad,
                Target::BaseRotation(k),
            );
        }
    }
    if scope.camera() {
        for (eye, label) in [(Eye::Left, "left"), (Eye::Right, "right")] {
            for (k, axis) in AXES.iter().enumerate() {
                push(
                    format!("{label}.c_m.{axis}"),
                    "m",
                    Group::CameraPose,
                    prior.camera_center_m,
                    Target::Camera(eye, CameraField::Center(k)),
                );
            }
            for (k, axis) in AXES.iter().enumerate() {
                push(
                    format!("{label}.rotation_rad.{axis}"),
                    "rad",
                    Group::CameraPose,
                    prior.camera_rotation_rad,
                    Target::Camera(eye, CameraField::Rotation(k)),
                );
            }
            for (field, name, sigma) in [
                (CameraField::Hc, "hc_px", prior.image_center_px),
                (CameraField::Vc, "vc_px", prior.image_center_px),
                (CameraField::Hs, "hs_px", prior.scale_px),
                (CameraField::Vs, "vs_px", prior.scale_px),
            ] {
                push(
                    format!("{label}.{name}"),
                    "px",
                    Group::Intrinsics,
                    sigma,
                    Target::Camera(eye, field),
                );
            }
        }
    }
    out
}

/// Why an identification could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// Too few sightings.
    #[error("an identification needs at least {needed} sightings, got {got}")]
    TooFew {
        /// Required.
        needed: usize,
        /// Given.
        got: usize,
    },
    /// A sighting cannot be evaluated with the nominal models.
    #[error("sighting {index} cannot be used: {reason}")]
    BadSighting {
        /// Its index in the input.
        index: usize,
        /// Why.
        reason: String,
    },
    /// The prior scale is not a finite positive number.
    #[error("prior_scale must be finite and between 1e-3 and 1e6, got {0}")]
    PriorScale(f64),
    /// An adjusted model became invalid during the fit.
    #[error("the fit left the valid models: {0}")]
    InvalidModel(String),
    /// The iteration did not converge.
    #[error(
        "the fit did not converge in {iterations} iterations (relative cost change {relative_change:e})"
    )]
    NoConvergence {
        /// Iterations made.
        iterations: usize,
        /// The last relative cost change.
        relative_change: f64,
    },
    /// A number came out non-finite.
    #[error("the fit produced a non-finite {0}")]
    NonFinite(&'static str),
}

/// The prior scales a fit accepts: from a prior a thousand times tighter than Table 1's
/// (the nominal models all but fixed) to a million times looser (the data alone).
pub const PRIOR_SCALE_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=1e6;

/// Fewest sightings a fit takes.
pub const MIN_SIGHTINGS: usize = 3;
/// Most LM iterations.
pub const MAX_ITERATIONS: usize = 100;
/// Converged when the cost changes by less than this fraction in an accepted step…
pub const COST_TOLERANCE: f64 = 1e-12;
/// …or the step, in prior σ units, is shorter than this.
pub const STEP_TOLERANCE: f64 = 1e-9;
/// When no step lowers the cost, the fit is at its minimum if the quadratic model
/// predicts at most this fraction of the cost still to gain.
pub const STUCK_DECREASE: f64 = 1e-9;

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The parameter.
    pub parameter: Parameter,
    /// Estimated minus nominal, in the parameter's unit.
    pub delta: f64,
    /// Standard error of `delta`.
    pub standard_error: f64,
}

/// A direction in parameter space the data cannot separate.
#[derive(Debug, Clone, PartialEq)]
pub struct Combination {
    /// Its singular value (data information relative to the prior's; below 1 the prior
    /// dominates).
    pub singular_value: f64,
    /// The parameters involved and their loadings (components of the unit direction in
    /// prior-σ units, |loading| ≥ 0.2), largest first.
    pub parameters: Vec<(String, f64)>,
}

/// One group's share of the fitted field.
#[derive(Debug, Clone, PartialEq)]
pub struct Share {
    /// The group.
    pub group: Group,
    /// Share of the fitted field, 0–1 (may be negative when it opposes the rest).
    pub share: f64,
    /// Standard deviation of the share over posterior draws within what the data
    /// determine (see [`Identification::shares`]).
    pub share_sd: f64,
    /// Groups this one shares an unidentifiable combination with: between them the split
    /// of the field is the prior's, not the data's.
    pub confounded_with: Vec<Group>,
}

/// The result of a fit.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The scope fitted.
    pub scope: Scope,
    /// Every parameter's estimate.
    pub estimates: Vec<Estimate>,
    /// Combinations the data cannot separate, weakest first.
    pub unidentifiable: Vec<Combination>,
    /// RMS of |rᵢ| at the nominal models (the correction vectors), metres.
    pub residual_rms_before_m: f64,
    /// RMS of |rᵢ| at the estimate, metres.
    pub residual_rms_after_m: f64,
    /// Whitened χ² per degree of freedom at the estimate: over 3N − p_eff, the 3N
    /// residuals less the effective number of parameters the data determine (at least 1).
    pub chi2_per_dof: f64,
    /// Leave-one-sol-out RMS of |rᵢ| (each sol predicted by the fit without it), metres;
    /// `None` with fewer than two sols.
    pub cross_validated_rms_m: Option<f64>,
    /// Distinct sols.
    pub sols: usize,
    /// Sightings used.
    pub sightings: usize,
    /// Fraction of Σ|cᵢ|² the fit removes, `1 − Σ|rᵢ|²/Σ|cᵢ|²`.
    pub explained_fraction: f64,
    /// The diagnosis: shares by group, largest first. Along an unidentifiable
    /// combination the data cannot say which group moved, so the estimate there is the
    /// prior's split and the draws behind `share_sd` vary only the directions the data
    /// determine; `confounded_with` names the groups such a split involves.
    pub shares: Vec<Share>,
    /// LM iterations used.
    pub iterations: usize,
    /// The adjusted arm.
    pub arm: ArmModel,
    /// The adjusted left camera.
    pub left: CameraModel,
    /// The adjusted right camera.
    pub right: CameraModel,
}

impl Identification {
    /// The diagnosis in a sentence.
    pub fn summary(&self) -> String {
        let mut parts: Vec<String> = self
            .shares
            .iter()
            .filter(|s| s.share >= 0.1)
            .map(|s| {
                format!(
                    "{} explains {:.0} ± {:.0} % of the field",
                    s.group.words(),
                    s.share * 100.0,
                    s.share_sd * 100.0
                )
            })
            .collect();
        if parts.is_empty() {
            parts.push("no parameter group explains as much as 10 % of the field".into());
        }
        let mut text = parts.join("; ");
        text.push_str(&format!(
            ". The fit removes {:.0} % of the correction field (RMS {:.2} mm → {:.2} mm",
            self.explained_fraction * 100.0,
            self.residual_rms_before_m * 1e3,
            self.residual_rms_after_m * 1e3
        ));
        match self.cross_validated_rms_m {
            Some(cv) => text.push_str(&format!(
                "; {:.2} mm on sols left out of the fit).",
                cv * 1e3
            )),
            None => text.push_str(")."),
        }
        if !self.unidentifiable.is_empty() {
            text.push_str(&format!(
                " {} parameter combination(s) cannot be separated by these sightings; their estimates are the prior's.",
                self.unidentifiable.len()
            ));
        }
        text
    }
}

/// The nominal models.
#[derive(Debug, Clone, Copy)]
pub struct Models<'a> {
    /// The arm.
    pub arm: &'a ArmModel,
    /// The left camera.
    pub left: &'a CameraModel,
    /// The right camera.
    pub right: &'a CameraModel,
}

struct Problem<'a> {
    models: Models<'a>,
    params: Vec<Parameter>,
    sightings: &'a [Sighting],
    /// Lᵢ⁻¹ of each sighting's covariance `Σᵢ = LᵢLᵢᵀ`.
    whiten: Vec<Matrix3<f64>>,
    /// Lᵢ, back from whitened units to metres.
    color: Vec<Matrix3<f64>>,
    stereo: StereoSettings,
}

/// Adjusted models for a parameter vector.
struct Adjusted {
    arm: ArmModel,
    left: CameraModel,
    right: CameraModel,
}

impl Problem<'_> {
    fn adjust(&self, delta: &DVector<f64>) -> Result<Adjusted, IdentifyError> {
        let mut joints: Vec<DhJoint> = self.models.arm.joints().to_vec();
        let mut base_t = Vector3::zeros();
        let mut base_w = Vector3::zeros();
        let mut cams = [CameraAdjustment::default(); 2];
        for (p, &d) in self.params.iter().zip(delta.iter()) {
            match p.target {
                Target::Joint(j, f) => {
                    let joint = &mut joints[j];
                    match f {
                        JointField::ThetaOffset => joint.theta_offset_rad += d,
                        JointField::D => joint.d_m += d,
                        JointField::A => joint.a_m += d,
                        JointField::Alpha => joint.alpha_rad += d,
                    }
                }
                Target::BaseTranslation(k) => base_t[k] += d,
                Target::BaseRotation(k) => base_w[k] += d,
                Target::Camera(eye, f) => {
                    let c = &mut cams[eye as usize];
                    match f {
                        CameraField::Center(k) => c.center_m[k] += d,
                        CameraField::Rotation(k) => c.rotation_rad[k] += d,
                        CameraField::Hc => c.hc_px += d,
                        CameraField::Vc => c.vc_px += d,
                        CameraField::Hs => c.hs_px += d,
                        CameraField::Vs => c.vs_px += d,
                    }
                }
            }
        }
        // The base correction acts in the base frame, so that a rotation about its z is
        // exactly a joint-1 offset and a shift along it exactly a change of d₁: the
        // degeneracies are then exact and reported, not hidden in a near-miss.
        let base = self.models.arm.rover_from_base()
            * IsometryMatrix3::from_parts(
                Translation3::from(base_t),
                so3_exp(&base_w).to_rotation_matrix(),
            );
        let arm = ArmModel::new(joints, base, self.models.arm.tools().to_vec())
            .map_err(|e| IdentifyError::InvalidModel(e.to_string()))?;
        let invalid =
            |e: crate::geometry::camera::CameraError| IdentifyError::InvalidModel(e.to_string());
        let left = self.models.left.adjusted(&cams[0]).map_err(invalid)?;
        let right = self.models.right.adjusted(&cams[1]).map_err(invalid)?;
        Ok(Adjusted { arm, left, right })
    }

    /// The kinematic positions, or the triangulated ones, of every sighting.
    fn kinematic(&self, arm: &ArmModel) -> Result<Vec<Vector3<f64>>, IdentifyError> {
        self.sightings
            .iter()
            .enumerate()
            .map(|(i, s)| {
                arm.forward(&s.fiducial, &s.joints_rad)
                    .map(|p| p.position_m)
                    .map_err(|e| IdentifyError::BadSighting {
                        index: i,
                        reason: e.to_string(),
                    })
            })
            .collect()
    }

    fn visual(
        &self,
        left: &CameraModel,
        right: &CameraModel,
    ) -> Result<Vec<Vector3<f64>>, IdentifyError> {
        self.sightings
            .iter()
            .enumerate()
            .map(|(i, s)| {
                triangulate_pixels(left, right, &s.left_px, &s.right_px, &self.stereo)
                    .map(|t| t.point_m)
                    .map_err(|e| IdentifyError::BadSighting {
                        index: i,
                        reason: e.to_string(),
                    })
            })
            .collect()
    }

    /// Unwhitened residuals rᵢ = FK − Tri.
    fn residuals(&self, delta: &DVector<f64>) -> Result<Vec<Vector3<f64>>, IdentifyError> {
        let m = self.adjust(delta)?;
        let k = self.kinematic(&m.arm)?;
        let v = self.visual(&m.left, &m.right)?;
        Ok(k.iter().zip(&v).map(|(a, b)| a - b).collect())
    }

    fn whitened(&self, r: &[Vector3<f64>]) -> DVector<f64> {
        let mut out = DVector::zeros(3 * r.len());
        for (i, (ri, w)) in r.iter().zip(&self.whiten).enumerate() {
            let x = w * ri;
            out.fixed_rows_mut::<3>(3 * i).copy_from(&x);
        }
        out
    }

    /// Step of the central difference for a parameter: 1e-6 of its prior σ (at least
    /// 1e-9), small enough for a truncation error of ~1e-12 of the derivative and large
    /// enough that the round-off (~1e-16·|r|/h) stays below 1e-7 of it.
    fn step(p: &Parameter) -> f64 {
        (p.prior_sigma * 1e-6).max(1e-9)
    }

    /// The whitened data Jacobian (3N × P) at `delta`.
    fn jacobian(&self, delta: &DVector<f64>) -> Result<DMatrix<f64>, IdentifyError> {
        let n = self.sightings.len();
        let mut jac = DMatrix::zeros(3 * n, self.params.len());
        for (k, p) in self.params.iter().enumerate() {
            let h = Self::step(p);
            let mut plus = delta.clone();
            plus[k] += h;
            let mut minus = delta.clone();
            minus[k] -= h;
            let rp = self.residuals(&plus)?;
            let rm = self.residuals(&minus)?;
            for i in 0..n {
                let d = self.whiten[i] * (rp[i] - rm[i]) / (2.0 * h);
                jac.fixed_view_mut::<3, 1>(3 * i, k).copy_from(&d);
            }
        }
        Ok(jac)
    }

    fn prior_precision(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.params.len(),
            self.params
                .iter()
                .map(|p| 1.0 / (p.prior_sigma * p.prior_sigma)),
        )
    }

    fn cost(&self, r: &[Vector3<f64>], delta: &DVector<f64>) -> f64 {
        let data = self.whitened(r).norm_squared();
        let prior: f64 = self
            .params
            .iter()
            .zip(delta.iter())
            .map(|(p, d)| (d / p.prior_sigma).powi(2))
            .sum();
        data + prior
    }
}

/// Fit `scope` to `sightings` with the nominal `models`.
///
/// # Errors
/// [`IdentifyError`]: too few sightings, a sighting the nominal models cannot evaluate, a
/// bad prior scale, or no convergence.
pub fn identify(
    models: Models<'_>,
    sightings: &[Sighting],
    scope: Scope,
    prior: &PriorSigmas,
    prior_scale: f64,
) -> Result<Identification, IdentifyError> {
    if sightings.len() < MIN_SIGHTINGS {
        return Err(IdentifyError::TooFew {
            needed: MIN_SIGHTINGS,
            got: sightings.len(),
        });
    }
    if !prior_scale.is_finite() || !PRIOR_SCALE_RANGE.contains(&prior_scale) {
        return Err(IdentifyError::PriorScale(prior_scale));
    }
    let stereo = StereoSettings::default();
    let mut whiten = Vec::with_capacity(sightings.len());
    let mut color = Vec::with_capacity(sightings.len());
    for (i, s) in sightings.iter().enumerate() {
        let bad = |reason: String| IdentifyError::BadSighting { index: i, reason };
        if !(s.pixel_sigma_px.is_finite() && s.pixel_sigma_px > 0.0) {
            return Err(bad("its pixel σ must be positive".into()));
        }
        let stereo_cov = position_covariance(
            models.left,
            models.right,
            &s.left_px,
            &s.right_px,
            s.pixel_sigma_px,
            &stereo,
        )
        .map_err(|e| bad(e.to_string()))?;
        let kin = models
            .arm
            .position_covariance(&s.fiducial, &s.joints_rad)
            .map_err(|e| bad(e.to_string()))?;
        let chol = (stereo_cov + kin)
            .cholesky()
            .ok_or_else(|| bad("its covariance is not positive definite".into()))?;
        let inv = chol
            .l()
            .try_inverse()
            .ok_or_else(|| bad("its covariance is singular".into()))?;
        whiten.push(inv);
        color.push(chol.l());
    }
    let problem = Problem {
        models,
        params: parameters(scope, models.arm.joints().len(), prior, prior_scale),
        sightings,
        whiten,
        color,
        stereo,
    };
    let np = problem.params.len();
    let precision = problem.prior_precision();
    let mut delta = DVector::zeros(np);
    let r0 = problem.residuals(&delta)?;
    let mut r = r0.clone();
    let mut cost = problem.cost(&r, &delta);
    let mut lambda = 1e-6;
    let mut iterations = 0;
    let mut converged = false;
    let mut last_change = f64::INFINITY;
    let mut jac = problem.jacobian(&delta)?;
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let rw = problem.whitened(&r);
        let mut h = jac.transpose() * &jac;
        let mut g = jac.transpose() * &rw;
        for k in 0..np {
            h[(k, k)] += precision[k];
            g[k] += precision[k] * delta[k];
        }
        let mut accepted = false;
        for _ in 0..20 {
            let mut a = h.clone();
            for k in 0..np {
                a[(k, k)] += lambda * h[(k, k)];
            }
            let Some(chol) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = -chol.solve(&g);
            let trial = &delta + &step;
            let rt = match problem.residuals(&trial) {
                Ok(rt) => rt,
                Err(IdentifyError::InvalidModel(_) | IdentifyError::BadSighting { .. }) => {
                    lambda *= 10.0;
                    continue;
                }
                Err(e) => return Err(e),
            };
            let ct = problem.cost(&rt, &trial);
            if ct.is_finite() && ct <= cost {
                last_change = (cost - ct) / cost.max(f64::MIN_POSITIVE);
                let scaled_step = step
                    .iter()
                    .zip(&problem.params)
                    .map(|(s, p)| (s / p.prior_sigma).powi(2))
                    .sum::<f64>()
                    .sqrt();
                delta = trial;
                r = rt;
                cost = ct;
                lambda = (lambda * 0.1).max(1e-12);
                accepted = true;
                if last_change <= COST_TOLERANCE || scaled_step <= STEP_TOLERANCE {
                    converged = true;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No step lowers the cost: this is the minimum to round-off when the
            // Gauss–Newton model itself predicts no more than a negligible decrease,
            // ½·gᵀH⁻¹g ≤ STUCK_DECREASE·cost (the cost's evaluation carries round-off of
            // about 1e-16 of it per term, so a smaller predicted gain cannot be realized).
            let decrease = h.clone().cholesky().map(|c| 0.5 * g.dot(&c.solve(&g)));
            converged = decrease
                .is_some_and(|d| d.is_finite() && d <= STUCK_DECREASE * cost + f64::MIN_POSITIVE);
            break;
        }
        jac = problem.jacobian(&delta)?;
        if converged {
            break;
        }
    }
    if !converged {
        return Err(IdentifyError::NoConvergence {
            iterations,
            relative_change: last_change,
        });
    }
    // The Jacobian at the estimate (recomputed after the last accepted step above).
    let mut h = jac.transpose() * &jac;
    for k in 0..np {
        h[(k, k)] += precision[k];
    }
    let posterior = h
        .clone()
        .cholesky()
        .ok_or(IdentifyError::NonFinite("posterior covariance"))?
        .inverse();
    let n = sightings.len();
    let chi2 = problem.whitened(&r).norm_squared();
    // The data's degrees of freedom: 3N residuals less what the fit takes from them,
    // p_eff = tr(J̃ᵀJ̃·(J̃ᵀJ̃ + P)⁻¹) = Σ s²/(1 + s²) over the singular values s of the
    // whitened Jacobian in prior units. With the parameters drawn from their prior, the
    // whitened χ² at the estimate then has expectation 3N − p_eff: a parameter the data
    // pin (s ≫ 1) takes one degree of freedom, one the prior holds (s ≪ 1) none. Floored
    // at 1 so that few sightings against many parameters give a χ² that is not divided
    // by almost nothing.
    let p_eff = (jac.transpose() * &jac * &posterior).trace();
    let dof = ((3 * n) as f64 - p_eff).max(1.0);
    let chi2_per_dof = chi2 / dof;
    let inflate = chi2_per_dof.sqrt().max(1.0);
    let estimates: Vec<Estimate> = problem
        .params
        .iter()
        .enumerate()
        .map(|(k, p)| Estimate {
            parameter: p.clone(),
            delta: delta[k],
            standard_error: posterior[(k, k)].max(0.0).sqrt() * inflate,
        })
        .collect();
    let unidentifiable = weak_directions(&jac, &problem.params);
    let rms =
        |v: &[Vector3<f64>]| (v.iter().map(|x| x.norm_squared()).sum::<f64>() / n as f64).sqrt();
    let before = rms(&r0);
    let after = rms(&r);
    let explained = if before > 0.0 {
        1.0 - (after * after) / (before * before)
    } else {
        0.0
    };
    let cv = cross_validate(&problem, &jac, &h, &r);
    let shares = diagnose(&problem, &jac, &delta, &posterior, inflate, &unidentifiable);
    let adjusted = problem.adjust(&delta)?;
    for (what, x) in [
        ("residual", after),
        ("χ²", chi2_per_dof),
        ("cross-validated residual", cv.unwrap_or(0.0)),
    ] {
        if !x.is_finite() {
            return Err(IdentifyError::NonFinite(what));
        }
    }
    if estimates
        .iter()
        .any(|e| !(e.delta.is_finite() && e.standard_error.is_finite()))
    {
        return Err(IdentifyError::NonFinite("estimate"));
    }
    let mut sols: Vec<i64> = sightings.iter().map(|s| s.sol).collect();
    sols.sort_unstable();
    sols.dedup();
    Ok(Identification {
        scope,
        estimates,
        unidentifiable,
        residual_rms_before_m: before,
        residual_rms_after_m: after,
        chi2_per_dof,
        cross_validated_rms_m: cv,
        sols: sols.len(),
        sightings: n,
        explained_fraction: explained,
        shares,
        iterations,
        arm: adjusted.arm,
        left: adjusted.left,
        right: adjusted.right,
    })
}

/// Directions whose data information is below the prior's: singular values < 1 of the
/// whitened Jacobian with columns in prior-σ units.
fn weak_directions(jac: &DMatrix<f64>, params: &[Parameter]) -> Vec<Combination> {
    let np = params.len();
    let mut scaled = jac.clone();
    for (k, p) in params.iter().enumerate() {
        scaled.column_mut(k).scale_mut(p.prior_sigma);
    }
    // The eigen-decomposition of the scaled normal matrix gives the right singular
    // vectors even when there are fewer residual rows than parameters.
    let normal = scaled.transpose() * &scaled;
    let eig = normal.symmetric_eigen();
    let mut out: Vec<Combination> = (0..np)
        .filter_map(|i| {
            let s = eig.eigenvalues[i].max(0.0).sqrt();
            if s >= 1.0 {
                return None;
            }
            let v = eig.eigenvectors.column(i);
            let mut parts: Vec<(String, f64)> = params
                .iter()
                .zip(v.iter())
                .filter(|(_, x)| x.abs() >= 0.2)
                .map(|(p, &x)| (p.name.clone(), x))
                .collect();
            parts.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            Some(Combination {
                singular_value: s,
                parameters: parts,
            })
        })
        .collect();
    out.sort_by(|a, b| a.singular_value.total_cmp(&b.singular_value));
    out
}

/// Leave-one-sol-out RMS residual: for each sol, one Gauss–Newton step from the full
/// estimate without that sol's rows, and the predicted residual of its sightings.
fn cross_validate(
    problem: &Problem<'_>,
    jac: &DMatrix<f64>,
    h: &DMatrix<f64>,
    r: &[Vector3<f64>],
) -> Option<f64> {
    let mut sols: Vec<i64> = problem.sightings.iter().map(|s| s.sol).collect();
    sols.sort_unstable();
    sols.dedup();
    if sols.len() < 2 {
        return None;
    }
    let rw = problem.whitened(r);
    let mut total = 0.0;
    for sol in sols {
        let rows: Vec<usize> = problem
            .sightings
            .iter()
            .enumerate()
            .filter(|(_, s)| s.sol == sol)
            .map(|(i, _)| i)
            .collect();
        let mut js = DMatrix::zeros(3 * rows.len(), jac.ncols());
        let mut rs = DVector::zeros(3 * rows.len());
        for (k, &i) in rows.iter().enumerate() {
            js.rows_mut(3 * k, 3).copy_from(&jac.rows(3 * i, 3));
            rs.rows_mut(3 * k, 3).copy_from(&rw.rows(3 * i, 3));
        }
        let hs = h - js.transpose() * &js;
        let step = hs.cholesky()?.solve(&(js.transpose() * &rs));
        // Whitened predicted residual r_s + J_s·step, back to metres.
        let pred = &rs + &js * step;
        for (k, &i) in rows.iter().enumerate() {
            let x = problem.color[i] * Vector3::new(pred[3 * k], pred[3 * k + 1], pred[3 * k + 2]);
            total += x.norm_squared();
        }
    }
    let cv = (total / problem.sightings.len() as f64).sqrt();
    cv.is_finite().then_some(cv)
}

/// Posterior draws behind the share's standard deviation.
const SHARE_DRAWS: usize = 400;

/// Shares of the fitted field by group, with their sd over posterior draws.
fn diagnose(
    problem: &Problem<'_>,
    jac: &DMatrix<f64>,
    delta: &DVector<f64>,
    posterior: &DMatrix<f64>,
    inflate: f64,
    weak: &[Combination],
) -> Vec<Share> {
    let mut groups: Vec<Group> = problem.params.iter().map(|p| p.group).collect();
    groups.sort();
    groups.dedup();
    // Each sighting's rows of J, back in metres (Lᵢ·J̃ᵢ), so that the shares weigh every
    // millimetre of the field alike.
    let mut metric = jac.clone();
    for (i, l) in problem.color.iter().enumerate() {
        let rows = l * jac.rows(3 * i, 3);
        metric.rows_mut(3 * i, 3).copy_from(&rows);
    }
    let shares_of = |d: &DVector<f64>| -> Vec<f64> {
        // The fitted field: the part of the correction field the parameters explain,
        // f = −J·δ (the sign cancels in the shares), and each group's part f_g.
        let parts: Vec<DVector<f64>> = groups
            .iter()
            .map(|g| {
                let mut dg = d.clone();
                for (k, p) in problem.params.iter().enumerate() {
                    if p.group != *g {
                        dg[k] = 0.0;
                    }
                }
                &metric * dg
            })
            .collect();
        let total: DVector<f64> = parts.iter().fold(DVector::zeros(jac.nrows()), |a, b| a + b);
        let tt = total.norm_squared();
        parts
            .iter()
            .map(|p| if tt > 0.0 { p.dot(&total) / tt } else { 0.0 })
            .collect()
    };
    let point = shares_of(delta);
    // The data-determined subspace, in prior-σ units: eigenvectors of the scaled normal
    // matrix with singular value ≥ 1 (the complement of `weak_directions`).
    let sigma = DVector::from_iterator(delta.len(), problem.params.iter().map(|p| p.prior_sigma));
    let mut scaled = jac.clone();
    for k in 0..delta.len() {
        scaled.column_mut(k).scale_mut(sigma[k]);
    }
    let eig = (scaled.transpose() * &scaled).symmetric_eigen();
    let informed: Vec<usize> = (0..delta.len())
        .filter(|&i| eig.eigenvalues[i] >= 1.0)
        .collect();
    let basis = DMatrix::from_fn(delta.len(), informed.len(), |r, c| {
        eig.eigenvectors[(r, informed[c])]
    });
    let mut sums = vec![0.0; groups.len()];
    let mut squares = vec![0.0; groups.len()];
    if let Some(chol) = (posterior * (inflate * inflate)).cholesky() {
        let l = chol.l();
        let mut rng = ChaCha8Rng::seed_from_u64(0x6469_6167);
        for _ in 0..SHARE_DRAWS {
            let z = DVector::from_iterator(
                delta.len(),
                (0..delta.len()).map(|_| StandardNormal.sample(&mut rng)),
            );
            let deviation = (&l * z).component_div(&sigma);
            let projected = &basis * (basis.transpose() * deviation);
            let draw = delta + projected.component_mul(&sigma);
            for (k, s) in shares_of(&draw).into_iter().enumerate() {
                sums[k] += s;
                squares[k] += s * s;
            }
        }
    }
    let n = SHARE_DRAWS as f64;
    let mut out: Vec<Share> = groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let mean = sums[k] / n;
            let var = (squares[k] / n - mean * mean).max(0.0) * n / (n - 1.0);
            let mut confounded_with: Vec<Group> = Vec::new();
            for c in weak {
                let in_c = |grp: Group| {
                    c.parameters.iter().any(|(name, _)| {
                        problem
                            .params
                            .iter()
                            .any(|p| p.name == *name && p.group == grp)
                    })
                };
                if in_c(*g) {
                    for other in &groups {
                        if other != g && in_c(*other) && !confounded_with.contains(other) {
                            confounded_with.push(*other);
                        }
                    }
                }
            }
            confounded_with.sort();
            Share {
                group: *g,
                share: point[k],
                share_sd: var.sqrt(),
                confounded_with,
            }
        })
        .collect();
    out.sort_by(|a, b| b.share.total_cmp(&a.share));
    out
}
