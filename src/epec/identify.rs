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
//! `Σ|Lᵢ⁻¹rᵢ|² + Σ(δₖ/σₖ)²` with a central-difference Jacobian. Its numerics work in Table 1
//! units (each parameter over its class σ *before* `prior_scale`), so that neither the
//! difference step nor the rank decision moves with the prior: the data Jacobian's SVD in
//! those units sets singular values below [`ROUNDOFF_RANK`] of the largest to zero (they
//! are the difference's round-off, not information), and the damped step, the
//! convergence test and the posterior all come from that SVD stacked with the prior.
//! Success needs the Gauss–Newton model to predict at most [`STUCK_DECREASE`] of the cost
//! still to gain at the point reported, on every exit.
//!
//! **What it reports.** Each delta with its standard error (the posterior covariance
//! `(J̃ᵀJ̃ + P)⁻¹`, inflated by the residual scale `√(χ²/dof)` when that exceeds 1); the
//! parameter combinations the data cannot separate (the SVD of the whitened data Jacobian
//! with columns scaled by the prior σ: a direction whose singular value is below 1 carries
//! less information from the data than from the prior, so its estimate is the prior's, not
//! the data's); the residual before and after; a leave-one-sol-out cross-validated residual
//! (one Gauss–Newton step from the full fit without that sol's sightings, exact for the
//! linearized problem: the held-out whitened residual is `(I − Lₛ)⁻¹rₛ` with `Lₛ` the
//! sol's leverage), with every sol that cannot be predicted named; and the field-shape diagnosis: the share of the fitted correction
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
    /// The class σ before `prior_scale` (Table 1's), in `unit`: the scale the fit's
    /// numerics (difference step, rank, damping) work in.
    pub table_sigma: f64,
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
            table_sigma: sigma,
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
        "the fit did not converge in {iterations} iterations (the Gauss–Newton model still predicts {predicted_decrease:e} of the cost to gain)"
    )]
    NoConvergence {
        /// Iterations made.
        iterations: usize,
        /// The decrease the Gauss–Newton model predicts at the last point, as a fraction
        /// of the cost there.
        predicted_decrease: f64,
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
/// Converged when the Gauss–Newton model (the SVD of the whitened Jacobian stacked with
/// the prior) predicts at most this fraction of the cost still to gain, plus
/// [`DECREASE_FLOOR`] per residual. Checked at the point reported on every exit: a short
/// step or a small change in cost (at a large damping both happen far from the minimum)
/// only says that the iteration is slow.
pub const STUCK_DECREASE: f64 = 1e-9;
/// The absolute part of the convergence test, per whitened residual: a whitened residual
/// carries ~1e-13 of round-off (2e-16 m on positions of ~1 m over σ of ~1 mm), so a
/// predicted gain of 1e-20 each is a million times its round-off and far below anything
/// the estimate could show (it is what lets an exact, zero-cost fit converge).
pub const DECREASE_FLOOR: f64 = 1e-20;
/// Singular values of the whitened Jacobian (Table 1 units) below this fraction of the
/// largest are round-off and set to zero. The central difference with a step of 1e-5 of
/// each Table 1 σ is accurate to ~1e-8 of the Jacobian (round-off 2e-16 m over steps of
/// 1e-8 m to 2e-7 rad; truncation ~h²/6 of the curvature, below 1e-13); 1e-6 keeps a
/// factor 100 above that. Exact degeneracies then stay at 0 whatever `prior_scale` is.
pub const ROUNDOFF_RANK: f64 = 1e-6;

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

/// A sol the leave-one-sol-out check could not predict.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldFailure {
    /// The sol.
    pub sol: i64,
    /// Why, in words.
    pub reason: String,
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
    /// The sols whose sightings could not be predicted without them, and why; the
    /// cross-validated RMS is over the others' sightings.
    pub cross_validation_failures: Vec<FoldFailure>,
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

    /// Step of the central difference for a parameter: 1e-5 of its Table 1 σ whatever
    /// `prior_scale` is (the accuracy this gives is in [`ROUNDOFF_RANK`]'s comment).
    fn step(p: &Parameter) -> f64 {
        (p.table_sigma * 1e-5).max(1e-12)
    }

    /// The whitened data Jacobian (3N × P) at `delta`: central differences at step h.
    fn jacobian(&self, delta: &DVector<f64>) -> Result<DMatrix<f64>, IdentifyError> {
        self.differences(delta, 1.0)
    }

    /// Central differences at `factor` times each parameter's step.
    fn differences(
        &self,
        delta: &DVector<f64>,
        factor: f64,
    ) -> Result<DMatrix<f64>, IdentifyError> {
        let n = self.sightings.len();
        let mut jac = DMatrix::zeros(3 * n, self.params.len());
        for (k, p) in self.params.iter().enumerate() {
            let h = Self::step(p) * factor;
            let at = |x: f64| {
                let mut d = delta.clone();
                d[k] += x;
                self.residuals(&d)
            };
            let (rp, rm) = (at(h)?, at(-h)?);
            for i in 0..n {
                let d = self.whiten[i] * (rp[i] - rm[i]) / (2.0 * h);
                jac.fixed_view_mut::<3, 1>(3 * i, k).copy_from(&d);
            }
        }
        Ok(jac)
    }

    /// An estimate of the error of `jac` (the Jacobian at `delta`) in Table 1 units:
    /// `‖(J_h − J_2h)·S‖_F`, against the central differences at twice the step. Their
    /// difference is three times the truncation error at h, and of the order of the
    /// round-off (which falls as 1/h, so the two differ by about it), so it bounds what
    /// the difference gets wrong, including the noise of an iterative camera model's
    /// solution. Made once per fit, at the nominal models: the error's size depends on the
    /// models' scale and the step, which the fit's small adjustments do not change.
    fn jacobian_error(
        &self,
        delta: &DVector<f64>,
        jac: &DMatrix<f64>,
    ) -> Result<f64, IdentifyError> {
        let wide = self.differences(delta, 2.0)?;
        let mut error2 = 0.0;
        for (k, p) in self.params.iter().enumerate() {
            error2 += ((jac.column(k) - wide.column(k)) * p.table_sigma).norm_squared();
        }
        Ok(error2.sqrt())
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
    let n = sightings.len();
    let table = DVector::from_iterator(np, problem.params.iter().map(|p| p.table_sigma));
    let mut delta = DVector::zeros(np);
    let r0 = problem.residuals(&delta)?;
    let mut r = r0.clone();
    let mut cost = problem.cost(&r, &delta);
    let first = problem.jacobian(&delta)?;
    let error = problem.jacobian_error(&delta, &first)?;
    let (mut spectrum, mut jac) = Spectrum::of((first, error), &table, prior_scale)?;
    let floor = DECREASE_FLOOR * (3 * n) as f64;
    // Marquardt damping in the SVD's basis (see `Spectrum::damped_step`).
    let mut mu = 1e-6;
    let mut iterations = 0;
    let mut converged = false;
    let mut predicted;
    loop {
        let projected = spectrum.projected_gradient(&jac, &problem.whitened(&r), &delta, &table);
        predicted = spectrum.predicted_decrease(&projected);
        if !predicted.is_finite() {
            return Err(IdentifyError::NonFinite("gradient"));
        }
        if predicted <= STUCK_DECREASE * cost + floor {
            converged = true;
            break;
        }
        if iterations == MAX_ITERATIONS {
            break;
        }
        iterations += 1;
        let mut accepted = false;
        for _ in 0..30 {
            let trial = &delta + spectrum.damped_step(&projected, mu).component_mul(&table);
            let rt = match problem.residuals(&trial) {
                Ok(rt) => rt,
                Err(IdentifyError::InvalidModel(_) | IdentifyError::BadSighting { .. }) => {
                    mu *= 10.0;
                    continue;
                }
                Err(e) => return Err(e),
            };
            let ct = problem.cost(&rt, &trial);
            if ct.is_finite() && ct < cost {
                delta = trial;
                r = rt;
                cost = ct;
                mu = (mu * 0.1).max(1e-15);
                accepted = true;
                break;
            }
            mu *= 10.0;
        }
        if !accepted {
            // No step lowers the cost although the model predicts a gain above round-off.
            break;
        }
        (spectrum, jac) = Spectrum::of((problem.jacobian(&delta)?, error), &table, prior_scale)?;
    }
    if !converged {
        return Err(IdentifyError::NoConvergence {
            iterations,
            predicted_decrease: predicted / cost.max(f64::MIN_POSITIVE),
        });
    }
    // The posterior at the estimate, `(J̃ᵀJ̃ + P)⁻¹ = S·V·diag(1/(s² + 1/scale²))·Vᵀ·S`
    // from the SVD (never an inverse of the normal matrix, whose condition number at
    // `prior_scale` 1e6 exceeds what a double holds).
    let posterior = spectrum.posterior(&table);
    let chi2 = problem.whitened(&r).norm_squared();
    // The data's degrees of freedom: 3N residuals less what the fit takes from them,
    // p_eff = tr(J̃ᵀJ̃·(J̃ᵀJ̃ + P)⁻¹) = Σ s²/(1 + s²) over the singular values s of the
    // whitened Jacobian in prior units. With the parameters drawn from their prior, the
    // whitened χ² at the estimate then has expectation 3N − p_eff: a parameter the data
    // pin (s ≫ 1) takes one degree of freedom, one the prior holds (s ≪ 1) none. Floored
    // at 1 so that few sightings against many parameters give a χ² that is not divided
    // by almost nothing.
    let p_eff = spectrum.effective_parameters();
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
    let unidentifiable = weak_directions(&spectrum, &problem.params, prior_scale);
    let rms =
        |v: &[Vector3<f64>]| (v.iter().map(|x| x.norm_squared()).sum::<f64>() / n as f64).sqrt();
    let before = rms(&r0);
    let after = rms(&r);
    let explained = if before > 0.0 {
        1.0 - (after * after) / (before * before)
    } else {
        0.0
    };
    let (cv, cross_validation_failures) = cross_validate(&problem, &jac, &spectrum, &table, &r);
    let shares = diagnose(
        &problem,
        &jac,
        &delta,
        &spectrum,
        &table,
        inflate,
        &unidentifiable,
    );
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
        cross_validation_failures,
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

/// The whitened data Jacobian in Table 1 units, `J̃·S` with `S = diag(table σ)`, by its
/// SVD, with round-off singular values set to zero. Stacked with the prior (`I/scale` in
/// these units) it has the same right singular vectors and singular values
/// `√(s² + 1/scale²)`, so the damped step, the Gauss–Newton decrease, the posterior and
/// the leverages all follow without forming or inverting the normal matrix.
struct Spectrum {
    /// One singular value per parameter (zero rows pad a Jacobian with fewer rows than
    /// parameters), round-off ones 0.
    values: DVector<f64>,
    /// The right singular vectors as columns, in Table 1 units.
    v: DMatrix<f64>,
    /// The prior's singular value in these units, `1/prior_scale`.
    prior: f64,
}

impl Spectrum {
    /// The spectrum of `jac` (whitened, parameter units) and `jac` without its round-off
    /// directions, given the Jacobian's estimated error in Table 1 units.
    fn of(
        (jac, error): (DMatrix<f64>, f64),
        table: &DVector<f64>,
        scale: f64,
    ) -> Result<(Spectrum, DMatrix<f64>), IdentifyError> {
        let (m, np) = jac.shape();
        let mut a = DMatrix::zeros(m.max(np), np);
        a.view_mut((0, 0), (m, np)).copy_from(&jac);
        for k in 0..np {
            a.column_mut(k).scale_mut(table[k]);
        }
        if !a.iter().all(|x| x.is_finite()) {
            return Err(IdentifyError::NonFinite("Jacobian"));
        }
        // The SVD of the n × n triangle of a QR factorization: the same singular values
        // and right vectors as `a`'s, without carrying its 3N rows through the iteration.
        let r = a.clone().qr().r();
        let svd = r
            .try_svd(false, true, f64::EPSILON, 10_000)
            .ok_or(IdentifyError::NonFinite("singular value decomposition"))?;
        let Some(vt) = svd.v_t else {
            return Err(IdentifyError::NonFinite("singular value decomposition"));
        };
        let mut values = svd.singular_values;
        // By Weyl's inequality an exact zero is measured at most ‖E‖₂ ≤ ‖E‖_F, E the
        // Jacobian's error: three times its estimate, and never less than ROUNDOFF_RANK
        // of the largest.
        if !error.is_finite() {
            return Err(IdentifyError::NonFinite("Jacobian"));
        }
        let threshold = (ROUNDOFF_RANK * values.max()).max(3.0 * error);
        let mut cut = Vec::new();
        for (i, s) in values.iter_mut().enumerate() {
            if *s < threshold {
                if *s != 0.0 {
                    cut.push(i);
                }
                *s = 0.0;
            }
        }
        let cleaned = if cut.is_empty() {
            jac
        } else {
            // Project the round-off directions out: J·S·(I − V_c·V_cᵀ), back to units.
            let vc = DMatrix::from_fn(np, cut.len(), |row, c| vt[(cut[c], row)]);
            let scaled = a.rows(0, m).into_owned();
            let kept = &scaled - (&scaled * &vc) * vc.transpose();
            DMatrix::from_fn(m, np, |i, k| kept[(i, k)] / table[k])
        };
        let spectrum = Spectrum {
            values,
            v: vt.transpose(),
            prior: 1.0 / scale,
        };
        Ok((spectrum, cleaned))
    }

    /// The posterior precision along direction i, Table 1 units.
    fn precision(&self, i: usize) -> f64 {
        self.values[i].powi(2) + self.prior.powi(2)
    }

    /// Whether direction i carries at least as much information from the data as from
    /// the prior (singular value ≥ 1 in prior units); round-off directions never do.
    fn informed(&self, i: usize) -> bool {
        self.values[i] > 0.0 && self.values[i] >= self.prior
    }

    /// `Vᵀg`, g the cost's half-gradient `(J̃S)ᵀr̃ + u/scale²` in Table 1 units
    /// (u = δ/S).
    fn projected_gradient(
        &self,
        jac: &DMatrix<f64>,
        rw: &DVector<f64>,
        delta: &DVector<f64>,
        table: &DVector<f64>,
    ) -> DVector<f64> {
        let mut g = jac.transpose() * rw;
        for k in 0..g.len() {
            g[k] = g[k] * table[k] + delta[k] / table[k] * self.prior.powi(2);
        }
        self.v.transpose() * g
    }

    /// The decrease of the cost the Gauss–Newton model predicts, `gᵀ(AᵀA)⁻¹g`.
    fn predicted_decrease(&self, projected: &DVector<f64>) -> f64 {
        (0..projected.len())
            .map(|i| projected[i].powi(2) / self.precision(i))
            .sum()
    }

    /// The damped step in Table 1 units: the Gauss–Newton step `−(AᵀA)⁻¹g` with each
    /// singular direction's component shortened by `1/(1 + μ)`, Marquardt's damping (in
    /// proportion to each direction's own curvature) in the SVD's basis. A damping in
    /// proportion to the largest curvature instead would all but stop the directions the
    /// prior alone holds, whose curvature at `prior_scale` 1e6 is 1e-20 of it.
    fn damped_step(&self, projected: &DVector<f64>, mu: f64) -> DVector<f64> {
        let coefficients = DVector::from_iterator(
            projected.len(),
            (0..projected.len()).map(|i| -projected[i] / (self.precision(i) * (1.0 + mu))),
        );
        &self.v * coefficients
    }

    /// The posterior covariance in parameter units.
    fn posterior(&self, table: &DVector<f64>) -> DMatrix<f64> {
        let np = table.len();
        let inverse = DVector::from_iterator(np, (0..np).map(|i| 1.0 / self.precision(i)));
        let unit = &self.v * DMatrix::from_diagonal(&inverse) * self.v.transpose();
        DMatrix::from_fn(np, np, |i, k| unit[(i, k)] * table[i] * table[k])
    }

    /// `p_eff = Σ s²/(s² + 1/scale²)`.
    fn effective_parameters(&self) -> f64 {
        (0..self.values.len())
            .map(|i| self.values[i].powi(2) / self.precision(i))
            .sum()
    }
}

/// Directions whose data information is below the prior's (singular value below 1 in
/// prior units) or nil (round-off, reported at 0).
fn weak_directions(spectrum: &Spectrum, params: &[Parameter], scale: f64) -> Vec<Combination> {
    let mut out: Vec<Combination> = (0..params.len())
        .filter(|&i| !spectrum.informed(i))
        .map(|i| {
            // Table 1 units and prior units differ by one common factor, so the unit
            // direction is the same in both.
            let v = spectrum.v.column(i);
            let mut parts: Vec<(String, f64)> = params
                .iter()
                .zip(v.iter())
                .filter(|(_, x)| x.abs() >= 0.2)
                .map(|(p, &x)| (p.name.clone(), x))
                .collect();
            parts.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            Combination {
                singular_value: spectrum.values[i] * scale,
                parameters: parts,
            }
        })
        .collect();
    // Weakest first; among equals (the exact degeneracies, all 0, whose basis the SVD
    // picks arbitrarily within their null space) the one with the fewest parameters.
    out.sort_by(|a, b| {
        a.singular_value
            .total_cmp(&b.singular_value)
            .then(a.parameters.len().cmp(&b.parameters.len()))
    });
    out
}

/// Leave-one-sol-out RMS residual over the sols that can be predicted, and the ones that
/// cannot. For each sol, one Gauss–Newton step from the full estimate without that sol's
/// rows predicts its whitened residuals as `(I − Lₛ)⁻¹rₛ`, `Lₛ = WₛWₛᵀ` its leverage with
/// `W = J̃S·V·diag(1/√(s² + 1/scale²))` (the Sherman–Morrison–Woodbury form of the step,
/// exact for the linearized problem).
fn cross_validate(
    problem: &Problem<'_>,
    jac: &DMatrix<f64>,
    spectrum: &Spectrum,
    table: &DVector<f64>,
    r: &[Vector3<f64>],
) -> (Option<f64>, Vec<FoldFailure>) {
    let mut sols: Vec<i64> = problem.sightings.iter().map(|s| s.sol).collect();
    sols.sort_unstable();
    sols.dedup();
    if sols.len() < 2 {
        return (None, Vec::new());
    }
    let np = table.len();
    let mut w = jac.clone();
    for k in 0..np {
        w.column_mut(k).scale_mut(table[k]);
    }
    let root = DVector::from_iterator(np, (0..np).map(|i| 1.0 / spectrum.precision(i).sqrt()));
    let w = w * &spectrum.v * DMatrix::from_diagonal(&root);
    let rw = problem.whitened(r);
    let (mut total, mut counted) = (0.0, 0usize);
    let mut failures = Vec::new();
    for sol in sols {
        let rows: Vec<usize> = problem
            .sightings
            .iter()
            .enumerate()
            .filter(|(_, s)| s.sol == sol)
            .map(|(i, _)| i)
            .collect();
        match held_out(&w, &rw, &rows) {
            Ok(pred) => {
                for (k, &i) in rows.iter().enumerate() {
                    let x = problem.color[i] * pred.fixed_rows::<3>(3 * k);
                    total += x.norm_squared();
                }
                counted += rows.len();
            }
            Err(reason) => failures.push(FoldFailure { sol, reason }),
        }
    }
    let cv = (counted > 0)
        .then(|| (total / counted as f64).sqrt())
        .filter(|x| x.is_finite());
    (cv, failures)
}

/// Smallest eigenvalue of `I − Lₛ` a held-out prediction accepts: below it the sol's own
/// sightings carry all but 1e-9 of the information on some direction, and the other sols'
/// prediction of them is the prior's guess amplified a billion-fold.
const MIN_HELD_OUT: f64 = 1e-9;

/// The whitened held-out residuals `(I − WₛWₛᵀ)⁻¹rₛ` of the sightings `rows` (3 rows of `w`
/// and `rw` each), or why they cannot be predicted.
fn held_out(w: &DMatrix<f64>, rw: &DVector<f64>, rows: &[usize]) -> Result<DVector<f64>, String> {
    let m = 3 * rows.len();
    let mut ws = DMatrix::zeros(m, w.ncols());
    let mut rs = DVector::zeros(m);
    for (k, &i) in rows.iter().enumerate() {
        ws.rows_mut(3 * k, 3).copy_from(&w.rows(3 * i, 3));
        rs.rows_mut(3 * k, 3).copy_from(&rw.rows(3 * i, 3));
    }
    // `(I − WₛWₛᵀ)⁻¹rₛ = rₛ + Wₛ(I − WₛᵀWₛ)⁻¹Wₛᵀrₛ`: the P × P form, whose eigenvalues
    // below 1 are those of the 3k × 3k one, so a sol of many sightings costs O(k·P²),
    // not O(k³).
    let np = w.ncols();
    let complement = DMatrix::identity(np, np) - ws.transpose() * &ws;
    let eig = complement.symmetric_eigen();
    let smallest = eig.eigenvalues.min();
    if !(smallest.is_finite() && smallest >= MIN_HELD_OUT) {
        return Err(format!(
            "its sightings alone determine part of the fit (leverage 1 − {:.1e}), so the other sols cannot predict them",
            smallest.max(0.0)
        ));
    }
    let q = &eig.eigenvectors;
    let inverse = eig.eigenvalues.map(|x| 1.0 / x);
    let pred = &rs
        + &ws * (q * DMatrix::from_diagonal(&inverse) * (q.transpose() * (ws.transpose() * &rs)));
    if pred.iter().all(|x| x.is_finite()) {
        Ok(pred)
    } else {
        Err("its prediction is not finite".into())
    }
}

/// Posterior draws behind the share's standard deviation.
const SHARE_DRAWS: usize = 400;

/// Shares of the fitted field by group, with their sd over posterior draws.
fn diagnose(
    problem: &Problem<'_>,
    jac: &DMatrix<f64>,
    delta: &DVector<f64>,
    spectrum: &Spectrum,
    table: &DVector<f64>,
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
    // Draws from the posterior within the data-determined directions (the complement of
    // `weak_directions`): along each informed singular direction a normal deviate times
    // its posterior σ, `inflate/√(s² + 1/scale²)`, in Table 1 units.
    let informed: Vec<usize> = (0..delta.len()).filter(|&i| spectrum.informed(i)).collect();
    let mut sums = vec![0.0; groups.len()];
    let mut squares = vec![0.0; groups.len()];
    let mut rng = ChaCha8Rng::seed_from_u64(0x6469_6167);
    for _ in 0..SHARE_DRAWS {
        let mut deviation = DVector::zeros(delta.len());
        for &i in &informed {
            let z: f64 = StandardNormal.sample(&mut rng);
            deviation += spectrum.v.column(i) * (z * inflate / spectrum.precision(i).sqrt());
        }
        let draw = delta + deviation.component_mul(table);
        for (k, s) in shares_of(&draw).into_iter().enumerate() {
            sums[k] += s;
            squares[k] += s * s;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sol_that_alone_determines_a_direction_is_named_and_the_others_still_count() {
        // Two parameters, three sightings (9 whitened rows); the leverage rows W have
        // Σ WᵀW ≤ I. Sighting 0 (sol A) carries all of parameter 0's information (its
        // first row is e₀: leverage 1), so held out it has nothing to be predicted from.
        // Sightings 1 and 2 (sol B) have first rows e₁/2 each: on those two rows
        // L = ¼·[[1, 1], [1, 1]], (I − L)⁻¹ = 2·[[¾, ¼], [¼, ¾]] = [[1.5, 0.5], [0.5, 1.5]]
        // by hand, so residuals (1, 0) there come back as (1.5, 0.5).
        let mut w = DMatrix::zeros(9, 2);
        w[(0, 0)] = 1.0;
        w[(3, 1)] = 0.5;
        w[(6, 1)] = 0.5;
        let mut rw = DVector::zeros(9);
        rw[3] = 1.0;
        rw[0] = 0.3;
        let a = held_out(&w, &rw, &[0]);
        assert!(a.as_ref().is_err_and(|e| e.contains("leverage")), "{a:?}");
        let b = held_out(&w, &rw, &[1, 2]).expect("predicted");
        let expected = [1.5, 0.0, 0.0, 0.5, 0.0, 0.0];
        for (k, x) in expected.iter().enumerate() {
            assert!((b[k] - x).abs() < 1e-12, "{k}: {} against {x}", b[k]);
        }
    }
}
