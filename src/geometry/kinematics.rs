//! Serial-arm kinematics in standard Denavit–Hartenberg form, and inverse kinematics for
//! 5-DOF arms aimed at a tool position plus pointing direction.
//!
//! Link `i` is `Rz(θᵢ)·Tz(dᵢ)·Tx(aᵢ)·Rx(αᵢ)` with `θᵢ = qᵢ + offsetᵢ` (`docs/arm.md`). The
//! arm's base transform places frame 0 in the rover frame; each tool (instrument or
//! fiducial) is a fixed transform from the last link's frame (the turret).
//!
//! Inverse kinematics (`docs/arm.md`): the target is `(x, y, z, azimuth, elevation)`, the
//! tool point and the direction of the tool's z-axis. The solver takes closed-form
//! candidates for the MER IDD family (yaw, three parallel pitches, yaw — derived in
//! [`idd_candidates`]), polishes each with damped Newton steps on the exact model, and
//! falls back to a deterministic multi-start search for arms outside that family. A
//! solution is reported only when its residuals meet the tolerances; every failure is a
//! typed error carrying the best residual reached.

use std::f64::consts::{PI, TAU};

use nalgebra::{
    IsometryMatrix3, Matrix3, Matrix5, Matrix6xX, Rotation3, Translation3, Vector3, Vector5,
};
use thiserror::Error;

use super::is_finite3;

/// The most joints an arm model may have.
pub const MAX_JOINTS: usize = 8;

/// One revolute joint in standard DH.
#[derive(Debug, Clone, PartialEq)]
pub struct DhJoint {
    /// Joint name (for reports).
    pub name: String,
    /// Link length a, metres.
    pub a_m: f64,
    /// Link offset d, metres.
    pub d_m: f64,
    /// Link twist α, radians.
    pub alpha_rad: f64,
    /// Added to the joint angle: θ = q + offset, radians.
    pub theta_offset_rad: f64,
    /// Optional `[min, max]` on the joint angle q, radians.
    pub limits_rad: Option<[f64; 2]>,
    /// Standard deviation of the joint's angle reading (encoder or resolver), radians:
    /// what the covariance of a correction vector takes for the kinematic side.
    pub encoder_sigma_rad: f64,
}

/// Default joint-reading σ, radians: a milliradian, the order of the MER IDD's joint
/// readback (its joints settle to a few milliradians of their command).
pub const DEFAULT_ENCODER_SIGMA_RAD: f64 = 0.001;

/// Largest joint-reading σ accepted, radians: 0.1 rad (6°) is no encoder at all.
pub const MAX_ENCODER_SIGMA_RAD: f64 = 0.1;

/// What a tool frame is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToolKind {
    /// A science instrument (or the turret origin).
    Instrument,
    /// A fiducial seen by the cameras.
    Fiducial,
}

/// A named frame fixed to the last link.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolFrame {
    /// The tool's name, unique within the arm.
    pub name: String,
    /// Instrument or fiducial.
    pub kind: ToolKind,
    /// The tool's pose in the last link's (turret) frame.
    pub turret_from_tool: IsometryMatrix3<f64>,
    /// A fiducial's corner layout in its own frame, metres, in the order observations
    /// give the corners' pixels; empty for a point fiducial (and every instrument).
    pub corners_m: Vec<Vector3<f64>>,
    /// What the fiducial looks like in the images, for the detector; `None` when its
    /// pixels are read by other means.
    pub appearance: Option<Appearance>,
}

/// Whether a ring is brighter or darker than what surrounds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Polarity {
    /// Brighter than its surround.
    Bright,
    /// Darker than its surround.
    Dark,
}

/// The AprilTag families known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TagFamily {
    /// 36-bit codes at Hamming distance 11: 587 ids.
    Tag36h11,
}

impl TagFamily {
    /// How many ids the family has.
    pub fn ids(self) -> u32 {
        match self {
            TagFamily::Tag36h11 => 587,
        }
    }
}

/// What a fiducial looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Appearance {
    /// An annulus in the fiducial's x–y plane, centred on its origin (the Mössbauer
    /// spectrometer's ring, or any round mark). `inner_radius_m` 0 is a disc.
    Ring {
        /// Inner radius, metres (0 to just below the outer).
        inner_radius_m: f64,
        /// Outer radius, metres.
        outer_radius_m: f64,
        /// Bright or dark against its surround.
        polarity: Polarity,
    },
    /// An AprilTag in the fiducial's x–y plane; its corner layout is the square of the
    /// black border's outer edge (`corners`).
    AprilTag {
        /// The family.
        family: TagFamily,
        /// The tag's id within the family.
        id: u32,
    },
}

/// Largest ring radius accepted, metres: a ring on an arm's turret is centimetres across,
/// so half a metre is already a unit error.
pub const MAX_RING_RADIUS_M: f64 = 0.5;

/// Smallest ring width accepted, metres: a tenth of a millimetre, below what any camera
/// that sees the arm resolves.
pub const MIN_RING_WIDTH_M: f64 = 1e-4;

/// An appearance must belong to a fiducial and be consistent: a ring's radii finite with
/// `0 ≤ inner < outer ≤` [`MAX_RING_RADIUS_M`] and at least [`MIN_RING_WIDTH_M`] apart; a
/// tag's id within its family, and its corner layout the four corners of a square in the
/// x–y plane, centred, in the documented order.
fn check_appearance(t: &ToolFrame) -> Result<(), KinematicsError> {
    let bad = |m: String| Err(KinematicsError::InvalidModel(m));
    let Some(a) = t.appearance else {
        return Ok(());
    };
    if t.kind != ToolKind::Fiducial {
        return bad(format!(
            "tool {:?}: only a fiducial can have an appearance",
            t.name
        ));
    }
    match a {
        Appearance::Ring {
            inner_radius_m: r1,
            outer_radius_m: r2,
            ..
        } => {
            if !(r1.is_finite() && r2.is_finite() && r1 >= 0.0 && r2 <= MAX_RING_RADIUS_M) {
                return bad(format!(
                    "fiducial {:?}: ring radii must be finite, in [0, {MAX_RING_RADIUS_M}] m; got {r1} and {r2}",
                    t.name
                ));
            }
            if r2 - r1 < MIN_RING_WIDTH_M {
                return bad(format!(
                    "fiducial {:?}: the ring's outer radius ({r2} m) must exceed its inner ({r1} m) by at least {MIN_RING_WIDTH_M} m",
                    t.name
                ));
            }
        }
        Appearance::AprilTag { family, id } => {
            if id >= family.ids() {
                return bad(format!(
                    "fiducial {:?}: tag id {id} is beyond the family's {} ids",
                    t.name,
                    family.ids()
                ));
            }
            let square = t.corners_m.len() == 4 && {
                let h = t.corners_m[1].x;
                let expect = [(-h, -h), (h, -h), (h, h), (-h, h)];
                h > 0.0
                    && t.corners_m.iter().zip(expect).all(|(c, (x, y))| {
                        (c.x - x).abs() <= 1e-12 && (c.y - y).abs() <= 1e-12 && c.z == 0.0
                    })
            };
            if !square {
                return bad(format!(
                    "fiducial {:?}: an AprilTag needs corners.square_side_m (the black border's outer edge)",
                    t.name
                ));
            }
        }
    }
    Ok(())
}

/// Most corners a fiducial layout may have.
pub const MAX_CORNERS: usize = 64;

/// Why a kinematic model or computation was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// The model is unusable.
    #[error("invalid arm model: {0}")]
    InvalidModel(String),
    /// No tool of that name.
    #[error("unknown tool {0:?}")]
    UnknownTool(String),
    /// The joint vector has the wrong length.
    #[error("expected {expected} joint angles, got {got}")]
    WrongJointCount {
        /// Joints in the model.
        expected: usize,
        /// Joints given.
        got: usize,
    },
    /// A joint angle or target value was NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// A joint angle is beyond [`MAX_JOINT_ANGLE_RAD`] in magnitude.
    #[error("joint {joint} is {value_rad} rad, beyond ±{MAX_JOINT_ANGLE_RAD} rad")]
    JointAngleTooLarge {
        /// 0-based joint index.
        joint: usize,
        /// The angle.
        value_rad: f64,
    },
    /// A joint angle is outside its limits.
    #[error("joint {joint} ({name}) is {value_rad} rad, outside its limits [{min_rad}, {max_rad}]")]
    OutsideLimits {
        /// 0-based joint index.
        joint: usize,
        /// Joint name.
        name: String,
        /// The angle.
        value_rad: f64,
        /// Lower limit.
        min_rad: f64,
        /// Upper limit.
        max_rad: f64,
    },
}

/// Largest joint angle accepted as input (FK joints, IK seeds), radians: 16 turns. A MER
/// IDD joint turns less than one revolution, so a larger value is a unit or data error;
/// and far beyond it an angle loses the precision the IK tolerances need (a seed of 1e16
/// rad has an f64 spacing of 2 rad), which once let a seeded solve answer joints that
/// miss the target by 0.15 m.
pub const MAX_JOINT_ANGLE_RAD: f64 = 100.0;

/// Largest DH length (`a`, `d`) and tool offset accepted, metres. Planetary arms are about
/// a metre long; ten metres admits any manipulator a rover carries, while a value like
/// 1e308 (which once made every FK result infinite, stored as null) is refused.
pub const MAX_LINK_M: f64 = 10.0;

/// Largest base offset from the rover-frame origin, metres.
pub const MAX_OFFSET_M: f64 = 100.0;

/// Largest DH angle (`α`, θ offset) accepted, radians: one turn either way.
pub const MAX_MODEL_ANGLE_RAD: f64 = std::f64::consts::TAU;

/// Largest a-priori arm error accepted, metres: beyond 20 cm the image detector's
/// "window" is most of a hazcam image, and a search would find whatever is brightest.
pub const MAX_A_PRIORI_ERROR_M: f64 = 0.2;

/// A validated serial arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    joints: Vec<DhJoint>,
    rover_from_base: IsometryMatrix3<f64>,
    tools: Vec<ToolFrame>,
    // cos α and sin α per joint, cached for FK speed.
    alpha_cs: Vec<(f64, f64)>,
    a_priori_error_m: Option<f64>,
}

/// A corner layout must belong to a fiducial, hold 3 to [`MAX_CORNERS`] finite points
/// within [`MAX_LINK_M`] of the fiducial's origin, and not lie on one line (a rigid fit
/// could not find the rotation about that line).
fn check_corners(t: &ToolFrame) -> Result<(), KinematicsError> {
    let bad = |m: String| Err(KinematicsError::InvalidModel(m));
    if t.corners_m.is_empty() {
        return Ok(());
    }
    if t.kind != ToolKind::Fiducial {
        return bad(format!(
            "tool {:?}: only a fiducial can have corners",
            t.name
        ));
    }
    let n = t.corners_m.len();
    if !(3..=MAX_CORNERS).contains(&n) {
        return bad(format!(
            "fiducial {:?}: a corner layout has 3 to {MAX_CORNERS} points, got {n}",
            t.name
        ));
    }
    if let Some(i) = t
        .corners_m
        .iter()
        .position(|p| !(p.iter().all(|x| x.is_finite()) && p.amax() <= MAX_LINK_M))
    {
        return bad(format!(
            "fiducial {:?}: corner {i} must be finite and within {MAX_LINK_M} m of the fiducial",
            t.name
        ));
    }
    for i in 0..n {
        if let Some(j) = (i + 1..n).find(|&j| t.corners_m[i] == t.corners_m[j]) {
            return bad(format!(
                "fiducial {:?}: corners {i} and {j} are the same point",
                t.name
            ));
        }
    }
    // Fitting the layout onto itself runs exactly the checks a fit of observed corners
    // will need (here: not collinear).
    if let Err(e) = super::registration::fit_rigid(&t.corners_m, &t.corners_m) {
        return bad(format!("fiducial {:?}: corner layout: {e}", t.name));
    }
    Ok(())
}

/// A tool pose in the rover frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolPose {
    /// Tool point, metres.
    pub position_m: Vector3<f64>,
    /// Tool rotation (columns are the tool axes in the rover frame).
    pub rotation: Matrix3<f64>,
    /// `atan2(R[1][2], R[0][2])`, radians.
    pub azimuth_rad: f64,
    /// `atan2(R[2][2], hypot(R[0][2], R[1][2]))`, radians (positive is down in MER's frame).
    pub elevation_rad: f64,
}

/// The tool z-axis direction for an azimuth and elevation (the inverse of
/// [`ToolPose::azimuth_rad`] and [`ToolPose::elevation_rad`]).
pub fn pointing_direction(azimuth_rad: f64, elevation_rad: f64) -> Vector3<f64> {
    let (se, ce) = elevation_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    Vector3::new(ce * ca, ce * sa, se)
}

/// The azimuth and elevation of a direction (the inverse of [`pointing_direction`]):
/// `atan2(y, x)` and `atan2(z, hypot(x, y))`, radians.
pub fn azimuth_elevation_of(direction: &Vector3<f64>) -> (f64, f64) {
    let (x, y, z) = (direction.x, direction.y, direction.z);
    (y.atan2(x), z.atan2(x.hypot(y)))
}

/// The azimuth and elevation of a rotation's z-axis (MER's definition of a tool's pointing).
pub fn azimuth_elevation(r: &Matrix3<f64>) -> (f64, f64) {
    azimuth_elevation_of(&r.column(2).into_owned())
}

/// Frames along the chain for one joint vector: frame k's origin and z-axis in the rover
/// frame (k = 0 is the base), and the tool pose.
struct Chain {
    origins: [Vector3<f64>; MAX_JOINTS + 1],
    z_axes: [Vector3<f64>; MAX_JOINTS + 1],
    x_axes: [Vector3<f64>; MAX_JOINTS + 1],
    tool: IsometryMatrix3<f64>,
}

impl ArmModel {
    /// Build and validate an arm.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`] for no joints or more than [`MAX_JOINTS`],
    /// non-finite parameters, limits with `min ≥ max`, no tools, or duplicate tool names.
    pub fn new(
        joints: Vec<DhJoint>,
        rover_from_base: IsometryMatrix3<f64>,
        tools: Vec<ToolFrame>,
    ) -> Result<Self, KinematicsError> {
        let bad = |m: String| Err(KinematicsError::InvalidModel(m));
        if joints.is_empty() || joints.len() > MAX_JOINTS {
            return bad(format!(
                "an arm needs 1 to {MAX_JOINTS} joints, got {}",
                joints.len()
            ));
        }
        for (i, j) in joints.iter().enumerate() {
            if ![j.a_m, j.d_m, j.alpha_rad, j.theta_offset_rad]
                .iter()
                .all(|x| x.is_finite())
            {
                return bad(format!("joint {i} has a non-finite DH parameter"));
            }
            if j.a_m.abs() > MAX_LINK_M || j.d_m.abs() > MAX_LINK_M {
                return bad(format!(
                    "joint {i}: a_m and d_m must be within ±{MAX_LINK_M} m, got {} and {}",
                    j.a_m, j.d_m
                ));
            }
            if j.alpha_rad.abs() > MAX_MODEL_ANGLE_RAD
                || j.theta_offset_rad.abs() > MAX_MODEL_ANGLE_RAD
            {
                return bad(format!(
                    "joint {i}: alpha_rad and theta_offset_rad must be within ±2π, got {} and {}",
                    j.alpha_rad, j.theta_offset_rad
                ));
            }
            if !(j.encoder_sigma_rad.is_finite()
                && (0.0..=MAX_ENCODER_SIGMA_RAD).contains(&j.encoder_sigma_rad))
            {
                return bad(format!(
                    "joint {i}: encoder_sigma_rad must be in [0, {MAX_ENCODER_SIGMA_RAD}] rad, got {}",
                    j.encoder_sigma_rad
                ));
            }
            if let Some([lo, hi]) = j.limits_rad
                && !(lo.is_finite() && hi.is_finite() && lo < hi)
            {
                return bad(format!(
                    "joint {i} limits must be finite with min < max, got [{lo}, {hi}]"
                ));
            }
        }
        if !pose_is_finite(&rover_from_base) {
            return bad("rover_from_base is not finite".into());
        }
        if rover_from_base.translation.vector.amax() > MAX_OFFSET_M {
            return bad(format!(
                "rover_from_base's translation must be within ±{MAX_OFFSET_M} m"
            ));
        }
        if tools.is_empty() {
            return bad("an arm needs at least one tool frame".into());
        }
        for (i, t) in tools.iter().enumerate() {
            if tools[..i].iter().any(|u| u.name == t.name) {
                return bad(format!("duplicate tool name {:?}", t.name));
            }
            if !pose_is_finite(&t.turret_from_tool) {
                return bad(format!("tool {:?} has a non-finite transform", t.name));
            }
            if t.turret_from_tool.translation.vector.amax() > MAX_LINK_M {
                return bad(format!(
                    "tool {:?} must be within {MAX_LINK_M} m of the turret",
                    t.name
                ));
            }
            check_corners(t)?;
            check_appearance(t)?;
        }
        let alpha_cs = joints
            .iter()
            .map(|j| (j.alpha_rad.cos(), j.alpha_rad.sin()))
            .collect();
        Ok(ArmModel {
            joints,
            rover_from_base,
            tools,
            alpha_cs,
            a_priori_error_m: None,
        })
    }

    /// The model with the arm's a-priori placement error: how far from its kinematic
    /// position the arm may put a fiducial before any correction, metres. The image
    /// detector's search window is sized from it when a request gives none.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`] for a value that is not finite or lies outside
    /// `[0, MAX_A_PRIORI_ERROR_M]`.
    pub fn with_a_priori_error_m(mut self, error_m: Option<f64>) -> Result<Self, KinematicsError> {
        if let Some(e) = error_m
            && !(e.is_finite() && (0.0..=MAX_A_PRIORI_ERROR_M).contains(&e))
        {
            return Err(KinematicsError::InvalidModel(format!(
                "a_priori_error_m must be in [0, {MAX_A_PRIORI_ERROR_M}] m, got {e}"
            )));
        }
        self.a_priori_error_m = error_m;
        Ok(self)
    }

    /// The arm's a-priori placement error, metres, when the model gives one.
    pub fn a_priori_error_m(&self) -> Option<f64> {
        self.a_priori_error_m
    }

    /// The joints.
    pub fn joints(&self) -> &[DhJoint] {
        &self.joints
    }

    /// The base transform.
    pub fn rover_from_base(&self) -> &IsometryMatrix3<f64> {
        &self.rover_from_base
    }

    /// The tool frames.
    pub fn tools(&self) -> &[ToolFrame] {
        &self.tools
    }

    /// Find a tool frame by name.
    ///
    /// # Errors
    /// [`KinematicsError::UnknownTool`].
    pub fn tool(&self, name: &str) -> Result<&ToolFrame, KinematicsError> {
        self.tools
            .iter()
            .find(|t| t.name == name)
            .ok_or_else(|| KinematicsError::UnknownTool(name.to_string()))
    }

    fn check_joints(&self, q: &[f64]) -> Result<(), KinematicsError> {
        if q.len() != self.joints.len() {
            return Err(KinematicsError::WrongJointCount {
                expected: self.joints.len(),
                got: q.len(),
            });
        }
        if !q.iter().all(|x| x.is_finite()) {
            return Err(KinematicsError::NonFinite("joint angles"));
        }
        if let Some((joint, &value_rad)) = q
            .iter()
            .enumerate()
            .find(|(_, x)| x.abs() > MAX_JOINT_ANGLE_RAD)
        {
            return Err(KinematicsError::JointAngleTooLarge { joint, value_rad });
        }
        Ok(())
    }

    /// Check `q` against the joint limits.
    ///
    /// # Errors
    /// [`KinematicsError::OutsideLimits`] for the first joint outside its limits, and the
    /// errors of a malformed joint vector.
    pub fn check_limits(&self, q: &[f64]) -> Result<(), KinematicsError> {
        self.check_joints(q)?;
        for (i, (j, &x)) in self.joints.iter().zip(q).enumerate() {
            if let Some([lo, hi]) = j.limits_rad
                && (x < lo || x > hi)
            {
                return Err(KinematicsError::OutsideLimits {
                    joint: i,
                    name: j.name.clone(),
                    value_rad: x,
                    min_rad: lo,
                    max_rad: hi,
                });
            }
        }
        Ok(())
    }

    fn link(&self, i: usize, q: f64) -> IsometryMatrix3<f64> {
        let j = &self.joints[i];
        let (ca, sa) = self.alpha_cs[i];
        let (st, ct) = (q + j.theta_offset_rad).sin_cos();
        #[rustfmt::skip]
        let r = Matrix3::new(
            ct, -st * ca, st * sa,
            st, ct * ca, -ct * sa,
            0.0, sa, ca,
        );
        IsometryMatrix3::from_parts(
            Translation3::new(j.a_m * ct, j.a_m * st, j.d_m),
            Rotation3::from_matrix_unchecked(r),
        )
    }

    /// The last link's (turret) frame in the rover frame.
    fn turret(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        let mut t = self.rover_from_base;
        for (i, &qi) in q.iter().enumerate() {
            t *= self.link(i, qi);
        }
        t
    }

    fn chain(&self, tool: &ToolFrame, q: &[f64]) -> Chain {
        let mut origins = [Vector3::zeros(); MAX_JOINTS + 1];
        let mut z_axes = [Vector3::zeros(); MAX_JOINTS + 1];
        let mut x_axes = [Vector3::zeros(); MAX_JOINTS + 1];
        let mut t = self.rover_from_base;
        let record = |t: &IsometryMatrix3<f64>,
                      k: usize,
                      o: &mut [Vector3<f64>; MAX_JOINTS + 1],
                      z: &mut [Vector3<f64>; MAX_JOINTS + 1],
                      x: &mut [Vector3<f64>; MAX_JOINTS + 1]| {
            let m = t.rotation.matrix();
            o[k] = t.translation.vector;
            z[k] = m.column(2).into_owned();
            x[k] = m.column(0).into_owned();
        };
        record(&t, 0, &mut origins, &mut z_axes, &mut x_axes);
        for (i, &qi) in q.iter().enumerate() {
            t *= self.link(i, qi);
            record(&t, i + 1, &mut origins, &mut z_axes, &mut x_axes);
        }
        Chain {
            origins,
            z_axes,
            x_axes,
            tool: t * tool.turret_from_tool,
        }
    }

    /// Forward kinematics of a named tool.
    ///
    /// # Errors
    /// [`KinematicsError::UnknownTool`], and [`KinematicsError::WrongJointCount`] or
    /// [`KinematicsError::NonFinite`] for a malformed joint vector. Limits are not checked
    /// here (recorded joint angles are facts, whatever the model's limits say).
    pub fn forward(&self, tool: &str, q: &[f64]) -> Result<ToolPose, KinematicsError> {
        let tool = self.tool(tool)?;
        self.check_joints(q)?;
        Ok(self.forward_frame(tool, q))
    }

    /// Forward kinematics for a tool frame already looked up, with `q` already checked.
    fn forward_frame(&self, tool: &ToolFrame, q: &[f64]) -> ToolPose {
        let t = self.turret(q) * tool.turret_from_tool;
        let rotation = *t.rotation.matrix();
        let (azimuth_rad, elevation_rad) = azimuth_elevation(&rotation);
        ToolPose {
            position_m: t.translation.vector,
            rotation,
            azimuth_rad,
            elevation_rad,
        }
    }

    /// The 6×n geometric Jacobian of a tool: rows 0–2 are d(position)/dq (m/rad), rows
    /// 3–5 the angular velocity per unit joint rate, both in the rover frame.
    ///
    /// # Errors
    /// As [`ArmModel::forward`].
    pub fn jacobian(&self, tool: &str, q: &[f64]) -> Result<Matrix6xX<f64>, KinematicsError> {
        let tool = self.tool(tool)?;
        self.check_joints(q)?;
        let chain = self.chain(tool, q);
        let p = chain.tool.translation.vector;
        let mut j = Matrix6xX::zeros(q.len());
        for i in 0..q.len() {
            let z = chain.z_axes[i];
            let lin = z.cross(&(p - chain.origins[i]));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        Ok(j)
    }

    /// The covariance of a tool point from the joints' reading σ:
    /// `J_p·diag(σ²)·J_pᵀ`, m², with `J_p` the position rows of the Jacobian.
    ///
    /// # Errors
    /// As [`ArmModel::forward`].
    pub fn position_covariance(
        &self,
        tool: &str,
        q: &[f64],
    ) -> Result<Matrix3<f64>, KinematicsError> {
        let j = self.jacobian(tool, q)?;
        let mut cov = Matrix3::zeros();
        for (i, joint) in self.joints.iter().enumerate() {
            let col = j.fixed_view::<3, 1>(0, i);
            cov += col * col.transpose() * joint.encoder_sigma_rad.powi(2);
        }
        Ok(cov)
    }
}

fn pose_is_finite(t: &IsometryMatrix3<f64>) -> bool {
    is_finite3(&t.translation.vector) && t.rotation.matrix().iter().all(|x| x.is_finite())
}

// ---------------------------------------------------------------------------------------
// Inverse kinematics
// ---------------------------------------------------------------------------------------

/// A 5-number IK target: tool point and pointing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTarget {
    /// Tool point in the rover frame, metres.
    pub position_m: Vector3<f64>,
    /// Azimuth of the tool z-axis, radians.
    pub azimuth_rad: f64,
    /// Elevation of the tool z-axis, radians.
    pub elevation_rad: f64,
}

/// IK tolerances and effort.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSettings {
    /// A solution's position residual must be at most this, metres.
    pub position_tolerance_m: f64,
    /// A solution's pointing residual must be at most this, radians.
    pub pointing_tolerance_rad: f64,
    /// Newton/LM iterations per start.
    pub max_iterations: usize,
    /// When an arm of the IDD family misses the target by under 1 mm with every
    /// closed-form candidate, also polish 48 spread-out starts: the best residual then
    /// reported for the unreachable target is the best of a wider search, and a solution
    /// the closed form missed by round-off would be found. A caller that only needs to
    /// know whether the target is reachable (the simulation, which counts a miss as a
    /// failed sample whatever its residual) may switch it off; arms outside the family
    /// always use the spread-out starts.
    pub search_near_misses: bool,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            position_tolerance_m: 1e-9,
            pointing_tolerance_rad: 1e-9,
            max_iterations: 60,
            search_near_misses: true,
        }
    }
}

/// The configuration branch of a yaw–pitch–pitch–pitch–yaw arm: three signs that only
/// change through a singularity. Each is `+1`, `-1`, or `0` when the joint vector sits on
/// the singularity itself (then it is compatible with either side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Branch {
    /// `+1` when the wrist centre is in front of the azimuth axis (along the first link's
    /// x-axis), `-1` behind it.
    pub shoulder: i8,
    /// Sign of `sin θ₃` (elbow bend).
    pub elbow: i8,
    /// Sign of `z₄·(z₁ × u)`, with `z₄` the turret axis, `z₁` the pitch axis and `u` the
    /// tool direction (wrist flip).
    pub wrist: i8,
}

impl Branch {
    /// True when the two branches agree wherever both are defined.
    pub fn compatible(&self, other: &Branch) -> bool {
        let ok = |a: i8, b: i8| a == 0 || b == 0 || a == b;
        ok(self.shoulder, other.shoulder)
            && ok(self.elbow, other.elbow)
            && ok(self.wrist, other.wrist)
    }

    /// A short label such as `front/elbow+/wrist-`.
    pub fn label(&self) -> String {
        let s = match self.shoulder {
            1 => "front",
            -1 => "back",
            _ => "shoulder-singular",
        };
        let sign = |x: i8| match x {
            1 => "+",
            -1 => "-",
            _ => "0",
        };
        format!("{s}/elbow{}/wrist{}", sign(self.elbow), sign(self.wrist))
    }
}

/// A solved IK target.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint angles q, radians.
    pub joints_rad: Vec<f64>,
    /// Distance from the tool point to the target, metres.
    pub position_residual_m: f64,
    /// Angle between the tool z-axis and the target direction, radians.
    pub pointing_residual_rad: f64,
    /// The configuration branch.
    pub branch: Branch,
    /// Solution minus seed (after choosing each angle's turn nearest the seed), when a
    /// seed was given.
    pub joint_change_rad: Option<Vec<f64>>,
}

/// Why IK found no acceptable solution.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IkError {
    /// The model or the inputs are unusable.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// IK needs exactly five joints.
    #[error("IK needs a 5-joint arm, this one has {0}")]
    NotFiveJoints(usize),
    /// No joint vector brings the tool to the target.
    #[error(
        "target unreachable: best position residual {position_residual_m} m, pointing residual {pointing_residual_rad} rad"
    )]
    Unreachable {
        /// Best position residual reached, metres.
        position_residual_m: f64,
        /// Pointing residual at that point, radians.
        pointing_residual_rad: f64,
        /// The joints of the best attempt.
        best_joints_rad: Vec<f64>,
    },
    /// Solutions exist, but every one violates a joint limit.
    #[error("all {count} solutions violate joint limits (first: {first})")]
    OutsideLimits {
        /// How many solutions were found before limits.
        count: usize,
        /// The limit violated by the solution nearest the preference.
        first: Box<KinematicsError>,
    },
    /// Solutions exist within limits, but none in the seed's configuration branch.
    #[error(
        "no solution in the seed's branch {seed_branch}; solutions exist only in {available:?}"
    )]
    BranchUnavailable {
        /// The seed's branch label.
        seed_branch: String,
        /// Labels of the branches that do have solutions.
        available: Vec<String>,
    },
}

impl IkError {
    /// The best position and pointing residual reached, where the failure has them.
    pub fn residuals(&self) -> Option<(f64, f64)> {
        match self {
            IkError::Unreachable {
                position_residual_m,
                pointing_residual_rad,
                ..
            } => Some((*position_residual_m, *pointing_residual_rad)),
            _ => None,
        }
    }
}

/// Two unit vectors perpendicular to `u` and to each other.
fn tangent_basis(u: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = u.cross(&helper).normalize();
    let e2 = u.cross(&e1);
    (e1, e2)
}

/// Weight that turns a pointing error (rad) into metres when the two are compared by the
/// least-squares search of an unreachable target: about the length of an instrument.
const POINTING_WEIGHT_M_PER_RAD: f64 = 0.1;

struct Evaluated {
    residual: Vector5<f64>,
    jacobian: Matrix5<f64>,
    position_residual_m: f64,
    pointing_residual_rad: f64,
}

/// One start's outcome.
struct Attempt {
    q: [f64; 5],
    position_residual_m: f64,
    pointing_residual_rad: f64,
    converged: bool,
}

struct Problem<'a> {
    arm: &'a ArmModel,
    tool: &'a ToolFrame,
    target: Vector3<f64>,
    u: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    settings: IkSettings,
}

impl Problem<'_> {
    fn evaluate(&self, q: &[f64; 5]) -> Evaluated {
        self.evaluate_chain(&self.arm.chain(self.tool, q))
    }

    /// The residual, Jacobian and branch at `q` from one pass along the chain (the branch
    /// needs the same frames as the residual, so a caller needing both computes them once).
    fn evaluate_with_branch(&self, q: &[f64; 5]) -> (Evaluated, Branch) {
        let chain = self.arm.chain(self.tool, q);
        (
            self.evaluate_chain(&chain),
            self.arm.branch_of_chain(&chain, q),
        )
    }

    fn evaluate_chain(&self, chain: &Chain) -> Evaluated {
        let p = chain.tool.translation.vector;
        let z = chain.tool.rotation.matrix().column(2).into_owned();
        let dp = p - self.target;
        let w = POINTING_WEIGHT_M_PER_RAD;
        let residual = Vector5::new(dp.x, dp.y, dp.z, w * self.e1.dot(&z), w * self.e2.dot(&z));
        let mut jacobian = Matrix5::zeros();
        for i in 0..5 {
            let axis = chain.z_axes[i];
            let lin = axis.cross(&(p - chain.origins[i]));
            let dz = axis.cross(&z);
            jacobian[(0, i)] = lin.x;
            jacobian[(1, i)] = lin.y;
            jacobian[(2, i)] = lin.z;
            jacobian[(3, i)] = w * self.e1.dot(&dz);
            jacobian[(4, i)] = w * self.e2.dot(&dz);
        }
        Evaluated {
            residual,
            jacobian,
            position_residual_m: dp.norm(),
            pointing_residual_rad: z.cross(&self.u).norm().atan2(z.dot(&self.u)),
        }
    }

    fn solved(&self, e: &Evaluated) -> bool {
        e.position_residual_m <= self.settings.position_tolerance_m
            && e.pointing_residual_rad <= self.settings.pointing_tolerance_rad
    }

    /// Levenberg–Marquardt from `q0`: Newton steps while they reduce the residual, more
    /// damping when they do not.
    fn polish(&self, q0: [f64; 5]) -> Attempt {
        self.polish_from(q0, self.evaluate(&q0))
    }

    /// [`Problem::polish`] from `q0` whose evaluation `e0` is already known.
    fn polish_from(&self, q0: [f64; 5], e0: Evaluated) -> Attempt {
        let mut q = q0;
        let mut e = e0;
        let mut cost = e.residual.norm_squared();
        let mut lambda = 1e-9;
        for _ in 0..self.settings.max_iterations {
            if self.solved(&e) {
                return Attempt {
                    q,
                    position_residual_m: e.position_residual_m,
                    pointing_residual_rad: e.pointing_residual_rad,
                    converged: true,
                };
            }
            let jt = e.jacobian.transpose();
            let jtj = jt * e.jacobian;
            let g = jt * e.residual;
            let mut improved = false;
            for _ in 0..12 {
                let mut a = jtj;
                for k in 0..5 {
                    a[(k, k)] += lambda * (1.0 + jtj[(k, k)]);
                }
                let Some(step) = a.cholesky().map(|c| c.solve(&(-g))) else {
                    lambda *= 10.0;
                    continue;
                };
                let mut trial = q;
                for k in 0..5 {
                    trial[k] += step[k];
                }
                let et = self.evaluate(&trial);
                let ct = et.residual.norm_squared();
                // Accept a step that lowers the cost, or that lands on the target when
                // the direction term is at the mirror solution (z = −u also zeroes it).
                if ct < cost || (ct <= cost && self.solved(&et)) {
                    // A step that barely lowers a non-zero cost means a minimum with a
                    // residual: the target is out of reach and further steps only polish
                    // the report.
                    let stalled = cost - ct <= 1e-10 * cost && !self.solved(&et);
                    q = trial;
                    e = et;
                    cost = ct;
                    if stalled {
                        return Attempt {
                            q,
                            position_residual_m: e.position_residual_m,
                            pointing_residual_rad: e.pointing_residual_rad,
                            converged: false,
                        };
                    }
                    lambda = (lambda * 0.1).max(1e-15);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        let converged = self.solved(&e);
        Attempt {
            q,
            position_residual_m: e.position_residual_m,
            pointing_residual_rad: e.pointing_residual_rad,
            converged,
        }
    }
}

/// Wrap an angle to `(−π, π]`.
pub fn wrap_angle(x: f64) -> f64 {
    let y = x.rem_euclid(TAU);
    if y > PI { y - TAU } else { y }
}

/// Is the arm of the IDD family, for which [`idd_candidates`] is complete: five joints,
/// `α₁ = ±π/2`, `α₂ = α₃ = 0`, `α₄ = ±π/2`, `a₄ = a₅ = 0`, and a tool whose point lies on
/// its own z-axis through the turret origin.
fn is_idd_family(arm: &ArmModel, tool: &ToolFrame) -> bool {
    const EPS: f64 = 1e-12;
    let j = &arm.joints;
    if j.len() != 5 {
        return false;
    }
    let (c1, c2, c3, c4) = (
        arm.alpha_cs[0].0,
        j[1].alpha_rad,
        j[2].alpha_rad,
        arm.alpha_cs[3].0,
    );
    let t = tool.turret_from_tool.translation.vector;
    let z = tool
        .turret_from_tool
        .rotation
        .matrix()
        .column(2)
        .into_owned();
    c1.abs() < EPS
        && wrap_angle(c2).abs() < EPS
        && wrap_angle(c3).abs() < EPS
        && c4.abs() < EPS
        && j[3].a_m.abs() < EPS
        && j[4].a_m.abs() < EPS
        && t.cross(&z).norm() < EPS
}

/// Closed-form joint candidates for an IDD-family arm (up to 2 shoulder × 2 wrist ×
/// 2 elbow = 8). Derivation, in the base frame:
///
/// 1. The tool point lies on the tool axis, `p = O₅ + L·u`, so the turret origin is
///    `O₅ = p − L·u`.
/// 2. Joints 2–4 rotate about the pitch axis `n = z₁`, which is horizontal in the base
///    frame; `z₄ ⟂ n` and the turret origin's offset along `n` is `d₂ + d₃ + d₄`. Writing
///    `n = sα·(sin θ₁, −cos θ₁, 0)` (with `sα = −sin α₁`) gives
///    `ρ·sin(φ − θ₁) = (d₂+d₃+d₄)/sα` with `(ρ, φ)` the polar form of `O₅`'s x, y: two θ₁.
/// 3. The turret axis `z₄` is perpendicular to `n` and makes a fixed angle with `u`
///    (`z₄·u = κ`, the tool axis's component along the turret axis): two solutions.
/// 4. `O₄ = O₅ − d₅·z₄`, `O₃ = O₄ − d₄·n`; the planar two-link (a₂, a₃) from `O₁` to `O₃`
///    gives two elbows.
/// 5. θ₄ and θ₅ follow from `z₄` and `u` in frames 3 and 4.
///
/// Clamped values are used where a square root or arccosine would be out of range, so an
/// unreachable target still yields the nearest-approach configurations as starting points.
fn idd_candidates(
    arm: &ArmModel,
    tool: &ToolFrame,
    target_base: &Vector3<f64>,
    u_base: &Vector3<f64>,
) -> Vec<Candidate> {
    let j = &arm.joints;
    let (a1, d1) = (j[0].a_m, j[0].d_m);
    let (a2, a3) = (j[1].a_m, j[2].a_m);
    let d_off = j[1].d_m + j[2].d_m + j[3].d_m;
    let (d4, d5) = (j[3].d_m, j[4].d_m);
    let s_alpha1 = -arm.alpha_cs[0].1;
    let (c_alpha1, sn_alpha1) = arm.alpha_cs[0];
    let sin_alpha4 = arm.alpha_cs[3].1;
    let (c_alpha5, s_alpha5) = arm.alpha_cs[4];

    let tt = tool.turret_from_tool;
    let z_tt = tt.rotation.matrix().column(2).into_owned();
    let length = tt.translation.vector.dot(&z_tt);
    // The tool axis in frame 4 before the turret rotation: w = Rx(α₅)·z_tt.
    let w = Vector3::new(
        z_tt.x,
        c_alpha5 * z_tt.y - s_alpha5 * z_tt.z,
        s_alpha5 * z_tt.y + c_alpha5 * z_tt.z,
    );
    let kappa = w.z;
    let o5 = target_base - u_base * length;

    let rho = o5.x.hypot(o5.y);
    let phi = o5.y.atan2(o5.x);
    let k_raw = if rho > 0.0 {
        d_off / (s_alpha1 * rho)
    } else {
        0.0
    };
    let k = k_raw.clamp(-1.0, 1.0);
    let shoulder_exact = k_raw.abs() <= 1.0;
    let asin_k = k.asin();
    let mut out = Vec::with_capacity(8);
    for theta1 in [phi - asin_k, phi - PI + asin_k] {
        let (s1, c1) = theta1.sin_cos();
        let x1 = Vector3::new(c1, s1, 0.0);
        let y1 = Vector3::new(-s1 * c_alpha1, c1 * c_alpha1, sn_alpha1);
        let n = x1.cross(&y1);
        let origin1 = Vector3::new(a1 * c1, a1 * s1, d1);
        // z₄ ⟂ n with z₄·u = κ.
        let u_perp = u_base - n * n.dot(u_base);
        let m = u_perp.norm();
        let (b1, b2) = if m > 1e-12 {
            let b1 = u_perp / m;
            (b1, n.cross(&b1))
        } else {
            // u ∥ n: the turret axis is free; any choice is a valid start.
            (x1, n.cross(&x1))
        };
        let cos_phi = if m > 1e-12 {
            (kappa / m).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let phi4 = cos_phi.acos();
        for sign_w in [1.0, -1.0] {
            let z4 = b1 * cos_phi + b2 * (sign_w * phi4.sin());
            let o4 = o5 - z4 * d5;
            let o3 = o4 - n * d4;
            let wv = o3 - origin1;
            let (wx, wy) = (wv.dot(&x1), wv.dot(&y1));
            let c3_raw = (wx * wx + wy * wy - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
            let c3 = c3_raw.clamp(-1.0, 1.0);
            let exact = shoulder_exact && c3_raw.abs() <= 1.0;
            for sign_e in [1.0, -1.0] {
                let theta3 = sign_e * c3.acos();
                let theta2 = wy.atan2(wx) - (a3 * theta3.sin()).atan2(a2 + a3 * theta3.cos());
                let (s23, c23) = (theta2 + theta3).sin_cos();
                let x3 = x1 * c23 + y1 * s23;
                let y3 = n.cross(&x3);
                // z₄ in frame 3 is Rz(θ₄)·(0, −sin α₄, cos α₄).
                let theta4 = (z4.dot(&x3) / sin_alpha4).atan2(-z4.dot(&y3) / sin_alpha4);
                let (s4, c4) = theta4.sin_cos();
                let x4 = x3 * c4 + y3 * s4;
                let y4 = z4.cross(&x4);
                let theta5 = u_base.dot(&y4).atan2(u_base.dot(&x4)) - w.y.atan2(w.x);
                let thetas = [theta1, theta2, theta3, theta4, theta5];
                let mut q = [0.0; 5];
                for i in 0..5 {
                    q[i] = wrap_angle(thetas[i] - j[i].theta_offset_rad);
                }
                out.push(Candidate { q, exact });
            }
        }
    }
    out
}

/// A closed-form candidate: `exact` when no clamping was needed, so that for an arm of
/// the IDD family it already solves the target; a clamped one is the nearest approach of a
/// branch that cannot reach it.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    q: [f64; 5],
    exact: bool,
}

/// Deterministic spread of starting points for arms outside the IDD family.
fn multistart_seeds(arm: &ArmModel, count: usize) -> Vec<[f64; 5]> {
    // The R₅ low-discrepancy sequence: φ is the positive root of x⁶ = x + 1 and the
    // i-th coordinate steps by φ⁻ⁱ (Roberts, "The unreasonable effectiveness of
    // quasirandom sequences", 2018).
    let mut phi = 1.5f64;
    for _ in 0..40 {
        phi = (1.0 + phi).powf(1.0 / 6.0);
    }
    let alpha: Vec<f64> = (1..=5).map(|i| (1.0 / phi.powi(i)).fract()).collect();
    (0..count)
        .map(|n| {
            let mut q = [0.0; 5];
            for i in 0..5 {
                let frac = (0.5 + alpha[i] * n as f64).fract();
                q[i] = match arm.joints[i].limits_rad {
                    Some([lo, hi]) => lo + frac * (hi - lo),
                    None => -PI + frac * TAU,
                };
            }
            q
        })
        .collect()
}

/// Choose, for each joint, the turn `q + 2πk` that lies within the joint's limits and is
/// nearest `reference`. `None` when some joint has no turn within its limits.
fn fit_turns(arm: &ArmModel, q: &[f64; 5], reference: &[f64; 5]) -> Option<[f64; 5]> {
    let mut out = [0.0; 5];
    for i in 0..5 {
        let near = reference[i] + wrap_angle(q[i] - reference[i]);
        out[i] = match arm.joints[i].limits_rad {
            None => near,
            Some([lo, hi]) => {
                // Candidates near the reference, then any turn inside the limits.
                let mut best: Option<f64> = None;
                let k_lo = ((lo - q[i]) / TAU).ceil() as i64;
                let k_hi = ((hi - q[i]) / TAU).floor() as i64;
                for k in k_lo..=k_hi.min(k_lo + 8) {
                    let c = q[i] + TAU * k as f64;
                    if c >= lo && c <= hi {
                        let better = best
                            .is_none_or(|b| (c - reference[i]).abs() < (b - reference[i]).abs());
                        if better {
                            best = Some(c);
                        }
                    }
                }
                // Tolerate a solution a hair outside a limit (IK round-off).
                if best.is_none() {
                    for c in [lo, hi] {
                        if (wrap_angle(c - q[i])).abs() < 1e-12 {
                            best = Some(c);
                        }
                    }
                }
                best?
            }
        };
    }
    Some(out)
}

fn distance(a: &[f64; 5], b: &[f64; 5]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

impl ArmModel {
    /// The configuration branch of a joint vector for a tool (see [`Branch`]).
    ///
    /// # Errors
    /// As [`ArmModel::forward`]; the arm must have 5 joints.
    pub fn branch(&self, tool: &str, q: &[f64]) -> Result<Branch, IkError> {
        let tool = self.tool(tool)?;
        self.check_joints(q)?;
        if q.len() != 5 {
            return Err(IkError::NotFiveJoints(q.len()));
        }
        Ok(self.branch_of(tool, q))
    }

    fn branch_of(&self, tool: &ToolFrame, q: &[f64]) -> Branch {
        self.branch_of_chain(&self.chain(tool, q), q)
    }

    /// The branch of `q` from its chain (`chain` must be the chain of `q`).
    fn branch_of_chain(&self, chain: &Chain, q: &[f64]) -> Branch {
        const EPS: f64 = 1e-9;
        let sign = |x: f64| -> i8 {
            if x > EPS {
                1
            } else if x < -EPS {
                -1
            } else {
                0
            }
        };
        let wrist_centre = chain.origins[5];
        let shoulder = sign((wrist_centre - chain.origins[1]).dot(&chain.x_axes[1]));
        let elbow = sign((q[2] + self.joints[2].theta_offset_rad).sin());
        let u = chain.tool.rotation.matrix().column(2).into_owned();
        let wrist = sign(chain.z_axes[4].dot(&chain.z_axes[1].cross(&u)));
        Branch {
            shoulder,
            elbow,
            wrist,
        }
    }

    fn problem<'a>(
        &'a self,
        tool: &'a str,
        target: &IkTarget,
        settings: &IkSettings,
    ) -> Result<Problem<'a>, IkError> {
        if self.joints.len() != 5 {
            return Err(IkError::NotFiveJoints(self.joints.len()));
        }
        let tool = self.tool(tool)?;
        if !is_finite3(&target.position_m)
            || !target.azimuth_rad.is_finite()
            || !target.elevation_rad.is_finite()
        {
            return Err(KinematicsError::NonFinite("IK target").into());
        }
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !ok(settings.position_tolerance_m)
            || !ok(settings.pointing_tolerance_rad)
            || settings.max_iterations == 0
        {
            return Err(KinematicsError::InvalidModel(
                "IK tolerances must be positive and finite, with at least one iteration".into(),
            )
            .into());
        }
        let u = pointing_direction(target.azimuth_rad, target.elevation_rad);
        let (e1, e2) = tangent_basis(&u);
        Ok(Problem {
            arm: self,
            tool,
            target: target.position_m,
            u,
            e1,
            e2,
            settings: *settings,
        })
    }

    /// Every distinct solution (within limits), in no particular branch order, plus the
    /// best attempt and the number rejected by limits.
    fn solve_all(
        &self,
        problem: &Problem<'_>,
        reference: &[f64; 5],
    ) -> (Vec<[f64; 5]>, Attempt, Vec<KinematicsError>) {
        let tool = problem.tool;
        let idd = is_idd_family(self, tool);
        let base_inv = self.rover_from_base.inverse();
        let target_base = base_inv * nalgebra::Point3::from(problem.target);
        let u_base = base_inv.rotation * problem.u;
        let starts = idd_candidates(self, tool, &target_base.coords, &u_base);
        let mut found: Vec<[f64; 5]> = Vec::new();
        let mut best: Option<Attempt> = None;
        let consider = |attempt: Attempt, found: &mut Vec<[f64; 5]>, best: &mut Option<Attempt>| {
            if attempt.converged {
                let q = attempt.q.map(wrap_angle);
                let dup = found.iter().any(|f| {
                    f.iter()
                        .zip(&q)
                        .all(|(a, b)| wrap_angle(a - b).abs() < 1e-7)
                });
                if !dup {
                    found.push(q);
                }
            }
            let score = |a: &Attempt| {
                a.position_residual_m + POINTING_WEIGHT_M_PER_RAD * a.pointing_residual_rad
            };
            if best.as_ref().is_none_or(|b| score(&attempt) < score(b)) {
                *best = Some(attempt);
            }
        };
        // Exact candidates first; the clamped ones only when nothing exact converged
        // (they then give the best residual of an unreachable target), and the
        // multi-start search only for arms outside the family or a near miss.
        for c in starts.iter().filter(|c| c.exact || !idd) {
            consider(problem.polish(c.q), &mut found, &mut best);
        }
        if idd && found.is_empty() {
            // Out of reach for every branch: the best residual comes from the clamped
            // candidates nearest the target, and two of them are enough to find it.
            let score = |q: &[f64; 5]| {
                let e = problem.evaluate(q);
                e.position_residual_m + POINTING_WEIGHT_M_PER_RAD * e.pointing_residual_rad
            };
            let mut clamped: Vec<(f64, [f64; 5])> = starts
                .iter()
                .filter(|c| !c.exact)
                .map(|c| (score(&c.q), c.q))
                .collect();
            clamped.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (_, q) in clamped.into_iter().take(2) {
                consider(problem.polish(q), &mut found, &mut best);
            }
        }
        let near_miss =
            found.is_empty() && best.as_ref().is_some_and(|b| b.position_residual_m < 1e-3);
        if !idd || (near_miss && problem.settings.search_near_misses) {
            for s in multistart_seeds(self, 48) {
                consider(problem.polish(s), &mut found, &mut best);
            }
        }
        let mut rejected = Vec::new();
        let mut within = Vec::new();
        for q in found {
            match fit_turns(self, &q, reference) {
                Some(fitted) => within.push(fitted),
                None => {
                    let wrapped = q;
                    if let Err(e) = self.check_limits(&wrapped) {
                        rejected.push(e);
                    }
                }
            }
        }
        let best = best.unwrap_or(Attempt {
            q: *reference,
            position_residual_m: f64::INFINITY,
            pointing_residual_rad: f64::INFINITY,
            converged: false,
        });
        (within, best, rejected)
    }

    fn to_solution(
        &self,
        problem: &Problem<'_>,
        q: [f64; 5],
        seed: Option<&[f64; 5]>,
    ) -> IkSolution {
        let (e, branch) = problem.evaluate_with_branch(&q);
        Self::solution_from(q, &e, branch, seed)
    }

    /// The answer for joints `q` whose evaluation `e` and branch were computed at exactly
    /// `q`.
    fn solution_from(
        q: [f64; 5],
        e: &Evaluated,
        branch: Branch,
        seed: Option<&[f64; 5]>,
    ) -> IkSolution {
        IkSolution {
            joints_rad: q.to_vec(),
            position_residual_m: e.position_residual_m,
            pointing_residual_rad: e.pointing_residual_rad,
            branch,
            joint_change_rad: seed.map(|s| q.iter().zip(s).map(|(a, b)| a - b).collect()),
        }
    }

    fn no_solution(best: Attempt, rejected: Vec<KinematicsError>) -> IkError {
        let count = rejected.len();
        if let Some(first) = rejected.into_iter().next() {
            return IkError::OutsideLimits {
                count,
                first: Box::new(first),
            };
        }
        IkError::Unreachable {
            position_residual_m: best.position_residual_m,
            pointing_residual_rad: best.pointing_residual_rad,
            best_joints_rad: best.q.map(wrap_angle).to_vec(),
        }
    }

    /// For an IDD-family arm each configuration branch (shoulder × elbow × wrist) holds
    /// exactly one solution — the branches are the 2 × 2 × 2 choices of [`idd_candidates`].
    /// So a Newton polish from the seed that converges, stays within the limits and lands
    /// in the seed's own (well-defined) branch has found the unique answer, and the full
    /// enumeration can be skipped. Anything else falls through to it.
    /// A checked seed as a joint array (the problem has checked that the arm has five
    /// joints).
    fn seed_joints(&self, seed: Option<&[f64]>) -> Result<Option<[f64; 5]>, IkError> {
        match seed {
            None => Ok(None),
            Some(s) => {
                self.check_joints(s)?;
                Ok(Some([s[0], s[1], s[2], s[3], s[4]]))
            }
        }
    }

    /// A solution as answered, after its residuals are evaluated once more at exactly the
    /// joints answered (after any change of turn): every path reports success only within
    /// both tolerances.
    fn checked(&self, problem: &Problem<'_>, sol: IkSolution) -> Result<IkSolution, IkError> {
        let within = sol.position_residual_m <= problem.settings.position_tolerance_m
            && sol.pointing_residual_rad <= problem.settings.pointing_tolerance_rad
            && sol.joints_rad.iter().all(|q| q.is_finite());
        if within {
            Ok(sol)
        } else {
            Err(IkError::Unreachable {
                position_residual_m: sol.position_residual_m,
                pointing_residual_rad: sol.pointing_residual_rad,
                best_joints_rad: sol.joints_rad,
            })
        }
    }

    fn seeded_fast_path(&self, problem: &Problem<'_>, seed: &[f64; 5]) -> Option<IkSolution> {
        if !is_idd_family(self, problem.tool) {
            return None;
        }
        // One pass along the chain gives both the seed's branch and the polish's first
        // evaluation; one more, at exactly the joints answered, gives their residuals and
        // branch.
        let (e0, seed_branch) = problem.evaluate_with_branch(seed);
        if seed_branch.shoulder == 0 || seed_branch.elbow == 0 || seed_branch.wrist == 0 {
            return None;
        }
        let attempt = problem.polish_from(*seed, e0);
        if !attempt.converged {
            return None;
        }
        let q = fit_turns(self, &attempt.q, seed)?;
        let (e, branch) = problem.evaluate_with_branch(&q);
        (branch == seed_branch).then(|| Self::solution_from(q, &e, branch, Some(seed)))
    }

    /// Every distinct IK solution within the joint limits, sorted by distance from the
    /// zero joint vector.
    ///
    /// # Errors
    /// [`IkError::Unreachable`] (with the best residual) when there is none,
    /// [`IkError::OutsideLimits`] when every solution violates a limit, and input errors.
    pub fn inverse_all(
        &self,
        tool: &str,
        target: &IkTarget,
        settings: &IkSettings,
    ) -> Result<Vec<IkSolution>, IkError> {
        self.inverse_all_near(tool, target, None, settings)
    }

    /// Every distinct solution, each angle on the turn nearest `seed` (the zero vector
    /// without one), nearest the seed first; with a seed each solution reports its joint
    /// change. Unlike [`ArmModel::inverse`] this lists every branch, so a reviewer sees
    /// what a seeded solve would refuse to flip to.
    ///
    /// # Errors
    /// As [`ArmModel::inverse_all`]; a seed of the wrong length or with non-finite values
    /// is a [`KinematicsError`].
    pub fn inverse_all_near(
        &self,
        tool: &str,
        target: &IkTarget,
        seed: Option<&[f64]>,
        settings: &IkSettings,
    ) -> Result<Vec<IkSolution>, IkError> {
        let problem = self.problem(tool, target, settings)?;
        let seed = self.seed_joints(seed)?;
        let reference = seed.unwrap_or([0.0; 5]);
        let (mut within, best, rejected) = self.solve_all(&problem, &reference);
        if within.is_empty() {
            return Err(Self::no_solution(best, rejected));
        }
        within.sort_by(|a, b| distance(a, &reference).total_cmp(&distance(b, &reference)));
        let mut out = Vec::with_capacity(within.len());
        let mut last_miss = None;
        for q in within {
            match self.checked(&problem, self.to_solution(&problem, q, seed.as_ref())) {
                Ok(sol) => out.push(sol),
                Err(e) => last_miss = Some(e),
            }
        }
        match (out.is_empty(), last_miss) {
            (true, Some(e)) => Err(e),
            _ => Ok(out),
        }
    }

    /// Solve IK for one target.
    ///
    /// Without a seed, returns the solution nearest the zero joint vector. With a seed
    /// (for example the joints of the uncorrected target), returns the solution nearest
    /// the seed among those in the seed's configuration branch, with each angle on the turn
    /// nearest the seed, and reports the joint change; it never returns a solution from
    /// another branch.
    ///
    /// # Errors
    /// [`IkError::BranchUnavailable`] when solutions exist but none in the seed's branch,
    /// and the errors of [`ArmModel::inverse_all`]; a seed of the wrong length or with
    /// non-finite values is a [`KinematicsError`].
    pub fn inverse(
        &self,
        tool: &str,
        target: &IkTarget,
        seed: Option<&[f64]>,
        settings: &IkSettings,
    ) -> Result<IkSolution, IkError> {
        let problem = self.problem(tool, target, settings)?;
        let seed = self.seed_joints(seed)?;
        let reference = seed.unwrap_or([0.0; 5]);
        if let Some(s) = &seed
            && let Some(sol) = self.seeded_fast_path(&problem, s)
        {
            return self.checked(&problem, sol);
        }
        let (mut within, best, rejected) = self.solve_all(&problem, &reference);
        if let Some(s) = &seed {
            // At a singularity the solutions form a continuum and the enumeration holds one
            // arbitrary member of it; the polish from the seed finds the one next to it.
            let attempt = problem.polish(*s);
            if attempt.converged
                && let Some(q) = fit_turns(self, &attempt.q, s)
            {
                within.push(q);
            }
        }
        if within.is_empty() {
            return Err(Self::no_solution(best, rejected));
        }
        let candidates: Vec<[f64; 5]> = match &seed {
            None => within,
            Some(s) => {
                let seed_branch = self.branch_of(problem.tool, s);
                let same: Vec<[f64; 5]> = within
                    .iter()
                    .copied()
                    .filter(|q| self.branch_of(problem.tool, q).compatible(&seed_branch))
                    .collect();
                if same.is_empty() {
                    let mut available: Vec<String> = within
                        .iter()
                        .map(|q| self.branch_of(problem.tool, q).label())
                        .collect();
                    available.sort();
                    available.dedup();
                    return Err(IkError::BranchUnavailable {
                        seed_branch: seed_branch.label(),
                        available,
                    });
                }
                same
            }
        };
        let chosen = candidates
            .into_iter()
            .min_by(|a, b| distance(a, &reference).total_cmp(&distance(b, &reference)))
            .unwrap_or(reference);
        self.checked(&problem, self.to_solution(&problem, chosen, seed.as_ref()))
    }
}

/// Rotation about the y-axis by `angle_rad`.
pub fn rotation_y(angle_rad: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), angle_rad)
}

/// The MER turret-tool transform: a tool at distance `length_m` from the turret origin,
/// at `(L·sin θ, 0, L·cos θ)` and rotated about the turret's y-axis by θ (`docs/arm.md`).
pub fn turret_tool(length_m: f64, angle_rad: f64) -> IsometryMatrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    IsometryMatrix3::from_parts(
        Translation3::new(length_m * s, 0.0, length_m * c),
        rotation_y(angle_rad),
    )
}
