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
//! Members are drawn from a ChaCha8 RNG seeded from `(seed, set, member)`, so a member is
//! the same whatever the thread count; members run in parallel with rayon and results are
//! gathered in member order.

pub mod grid;
pub mod perturb;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::epec::locality::{LineFit, fit_line};
use crate::geometry::camera::{CameraKind, CameraModel};
use crate::geometry::kinematics::{ArmModel, IkSettings, IkTarget};
use crate::geometry::stereo::{StereoSettings, triangulate_pixels};

pub use grid::{Grid, GridTarget, target_grid};
pub use perturb::{perturb_arm, perturb_camera};

/// One row of the paper's Table 1: standard deviations of the injected errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorSet {
    /// `Arm1` … `All3`.
    pub name: &'static str,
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
        name,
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
        .copied()
        .find(|s| s.name.eq_ignore_ascii_case(name))
}

/// The nominal models of the simulation.
#[derive(Debug, Clone)]
pub struct SimModels {
    /// Nominal arm.
    pub arm: ArmModel,
    /// The tool whose point is both the target and the fiducial.
    pub tool: String,
    /// Nominal left camera (CAHV).
    pub left: CameraModel,
    /// Nominal right camera (CAHV).
    pub right: CameraModel,
    /// Stereo settings for triangulation.
    pub stereo: StereoSettings,
    /// IK settings.
    pub ik: IkSettings,
}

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
            ik: IkSettings::default(),
        }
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

/// Draw member `index` of `set`.
pub fn draw_member(
    models: &SimModels,
    set: &ErrorSet,
    seed: u64,
    set_index: usize,
    index: usize,
) -> Member {
    let mut rng = ChaCha8Rng::seed_from_u64(member_seed(seed, set_index, index));
    let arm = perturb_arm(&models.arm, set, &mut rng);
    let left = perturb_camera(&models.left, set, &mut rng);
    Member {
        arm,
        left,
        right: models.right.clone(),
    }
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

/// Where the cameras perceive the tool after commanding `commanded_m`, and `p_kin`.
/// `None` when IK fails or the fiducial leaves an image.
pub fn perceive(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    commanded_m: &Vector3<f64>,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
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
    let p_kin = models.arm.forward(&models.tool, &q).ok()?.position_m;
    let truth = member.arm.forward(&models.tool, &q).ok()?.position_m;
    let lp = member.left.project_point(&truth).ok()?;
    let rp = member.right.project_point(&truth).ok()?;
    if !(member.left.contains(&lp) && member.right.contains(&rp)) {
        return None;
    }
    let tri = triangulate_pixels(&models.left, &models.right, &lp, &rp, &models.stereo).ok()?;
    Some((p_kin, tri.point_m))
}

/// The correction measured with the fiducial at `target` (stage 1), and the error without
/// EPEC there.
pub fn measure(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
) -> Option<(Vector3<f64>, f64)> {
    let (p_kin, p_vis) = perceive(models, member, target, &target.position_m)?;
    Some((p_kin - p_vis, (target.position_m - p_vis).norm()))
}

/// Final error at `target` when commanding it corrected by `correction_m` (stage 2).
pub fn corrected_error(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    correction_m: &Vector3<f64>,
) -> Option<f64> {
    let (_, p_vis) = perceive(models, member, target, &(target.position_m + correction_m))?;
    Some((target.position_m - p_vis).norm())
}

/// Errors at `target` after each of `iterations` look-and-move iterations: command
/// `t₁ = t + c`, then `tₖ₊₁ = tₖ + (t − perceivedₖ)` (the target minus where the cameras saw
/// the tool). `None` when any step fails.
pub fn iterate(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    correction_m: &Vector3<f64>,
    iterations: usize,
) -> Option<Vec<f64>> {
    let mut commanded = target.position_m + correction_m;
    let mut errors = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let (_, p_vis) = perceive(models, member, target, &commanded)?;
        let miss = target.position_m - p_vis;
        errors.push(miss.norm());
        commanded += miss;
    }
    Some(errors)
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

/// The results for one error set.
#[derive(Debug, Clone, PartialEq)]
pub struct SetResult {
    /// The set.
    pub set: ErrorSet,
    /// Members drawn.
    pub members: usize,
    /// Error at the target without EPEC, over members, metres.
    pub before_m: Stats,
    /// Error at the target after one EPEC iteration, over members, metres.
    pub after_m: Stats,
    /// Error at the target after a second look-and-move iteration, metres.
    pub after_two_m: Stats,
    /// Locality samples over all members and anchors.
    pub samples: Vec<LocalitySample>,
    /// Error (mm) against distance (m): linear fit.
    pub linear_mm: Option<LineFit>,
    /// Error (mm) against squared distance (m²): the quadratic fit.
    pub quadratic_mm: Option<LineFit>,
    /// Evaluations that failed (IK or visibility), of all attempted.
    pub failures: usize,
    /// Correction vectors of member 0 at every grid target (the vector field).
    pub field: Vec<(usize, Vector3<f64>)>,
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
    struct MemberOut {
        at_target: Option<(f64, f64, f64)>,
        samples: Vec<LocalitySample>,
        failures: usize,
        field: Vec<(usize, Vector3<f64>)>,
    }
    let outs: Vec<MemberOut> = (0..members)
        .into_par_iter()
        .map(|m| {
            let member = draw_member(models, set, seed, set_index, m);
            let mut failures = 0;
            let at_target = measure(models, &member, centre).and_then(|(c, before)| {
                iterate(models, &member, centre, &c, 2).map(|e| (before, e[0], e[1]))
            });
            if at_target.is_none() {
                failures += 1;
            }
            let mut samples = Vec::with_capacity(anchors.len() * grid.targets.len());
            for (anchor, &ai) in Anchor::ALL.iter().zip(&anchors) {
                let a = &grid.targets[ai];
                let Some((c, _)) = measure(models, &member, a) else {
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
                    .filter_map(|(i, t)| measure(models, &member, t).map(|(c, _)| (i, c)))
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
    let mut before = Vec::with_capacity(members);
    let mut after = Vec::with_capacity(members);
    let mut after_two = Vec::with_capacity(members);
    let mut samples = Vec::new();
    let mut failures = 0;
    let mut field = Vec::new();
    for o in outs {
        if let Some((b, a, a2)) = o.at_target {
            before.push(b);
            after.push(a);
            after_two.push(a2);
        }
        samples.extend(o.samples);
        failures += o.failures;
        if !o.field.is_empty() {
            field = o.field;
        }
    }
    let mm: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.distance_m, s.error_m * 1000.0))
        .collect();
    let mm2: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.distance_m * s.distance_m, s.error_m * 1000.0))
        .collect();
    SetResult {
        set: *set,
        members,
        before_m: stats(&before),
        after_m: stats(&after),
        after_two_m: stats(&after_two),
        linear_mm: fit_line(&mm),
        quadratic_mm: fit_line(&mm2),
        samples,
        failures,
        field,
    }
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
        let index = TABLE1
            .iter()
            .position(|t| t.name == s.name)
            .unwrap_or(TABLE1.len() + i);
        out.push(run_set(models, grid, s, index, members, seed));
        progress(i + 1);
    }
    out
}
