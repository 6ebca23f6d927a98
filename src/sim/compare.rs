//! The comparison study the EPEC paper announced: EPEC against DH-Tune, HIPS and both, on
//! the paper's error sets, from the same few fiducial sightings.
//!
//! For each member (the "real hardware" of a set), `N` sightings are taken at grid targets
//! spread over the workspace: the nominal arm is commanded to the target, the real arm
//! goes where it goes, and the real cameras see it with pixel noise (and the joints are
//! read with the arm model's encoder σ). Every method then plans for every grid target and
//! is judged by the **true** final positioning error: the distance from the real tool to
//! the physical point the operator designated. The designated point `X` is a grid target;
//! the operator designates it by its pixels in the real cameras, which the ground software
//! triangulates with the cameras it believes in:
//!
//! * `none`: nominal cameras and arm, no correction;
//! * `epec`: nominal models, plus the correction vector of the nearest sighting;
//! * `dh_tune`: nominal cameras, the arm fitted by `epec::identify` (scope arm);
//! * `hips`: the cameras fitted (scope camera), the nominal arm;
//! * `both`: both fitted.

use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use super::{ErrorSet, Grid, SimModels, Stats, bootstrap, draw_member, stats};
use crate::epec::identify::{Models, PriorSigmas, Scope, Sighting, identify};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::{ArmModel, IkTarget};
use crate::geometry::stereo::triangulate_pixels;

/// The methods compared, in report order.
pub const METHODS: [&str; 5] = ["none", "epec", "dh_tune", "hips", "both"];

/// One method's figures for one set.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodResult {
    /// Method name (one of [`METHODS`]).
    pub method: &'static str,
    /// Mean true error over the grid targets, per member: mean and sd over members,
    /// metres.
    pub error_m: Stats,
    /// 95 % bootstrap interval of the mean over members, metres.
    pub ci95_m: Option<[f64; 2]>,
    /// (distance to the nearest sighting, true error), every evaluated target of every
    /// member, metres.
    pub samples: Vec<(f64, f64)>,
    /// Members whose fit failed (no convergence) for this method.
    pub failed_fits: usize,
}

/// The comparison for one set.
#[derive(Debug, Clone, PartialEq)]
pub struct SetComparison {
    /// The set.
    pub set: ErrorSet,
    /// Members drawn.
    pub members: usize,
    /// Sightings per member.
    pub sightings: usize,
    /// Pixel σ of the sightings.
    pub pixel_sigma_px: f64,
    /// Per method, in [`METHODS`] order.
    pub methods: Vec<MethodResult>,
}

struct Believed<'a> {
    arm: &'a ArmModel,
    left: &'a CameraModel,
    right: &'a CameraModel,
}

/// Command the tool to the target designated by `px` with the believed models (plus a
/// correction), and return where the real arm puts it.
fn place(
    models: &SimModels,
    believed: &Believed<'_>,
    real_arm: &ArmModel,
    seed_joints: &[f64],
    px: (&Vector2<f64>, &Vector2<f64>),
    target: &super::GridTarget,
    correction_m: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let designated = triangulate_pixels(believed.left, believed.right, px.0, px.1, &models.stereo)
        .ok()?
        .point_m;
    let ik = IkTarget {
        position_m: designated + correction_m,
        azimuth_rad: target.azimuth_rad,
        elevation_rad: target.elevation_rad,
    };
    let q = believed
        .arm
        .inverse(&models.tool, &ik, Some(seed_joints), &models.ik)
        .ok()?
        .joints_rad;
    Some(real_arm.forward(&models.tool, &q).ok()?.position_m)
}

/// Run the comparison for one set.
#[allow(clippy::too_many_arguments)]
pub fn compare_set(
    models: &SimModels,
    grid: &Grid,
    set: &ErrorSet,
    set_index: usize,
    members: usize,
    sightings: usize,
    pixel_sigma_px: f64,
    seed: u64,
) -> SetComparison {
    let n_obs = sightings.clamp(1, grid.targets.len());
    let stride = (grid.targets.len() / n_obs).max(1);
    let observed: Vec<usize> = (0..n_obs)
        .map(|k| (k * stride) % grid.targets.len())
        .collect();
    // Per member: per method, (mean error, samples) or a failed fit.
    type PerMethod = Vec<Option<(f64, Vec<(f64, f64)>)>>;
    let outs: Vec<Option<PerMethod>> = (0..members)
        .into_par_iter()
        .map(|m| {
            let member = draw_member(models, set, seed, set_index, m)?;
            let mut rng = ChaCha8Rng::seed_from_u64(
                seed ^ 0x636f_6d70 ^ ((set_index as u64) << 32) ^ m as u64,
            );
            let noise = Normal::new(0.0, pixel_sigma_px.max(f64::MIN_POSITIVE)).ok()?;
            let mut sights = Vec::new();
            let mut anchors = Vec::new();
            for &i in &observed {
                let t = &grid.targets[i];
                let stood: Vec<f64> = t
                    .joints_rad
                    .iter()
                    .zip(models.arm.joints())
                    .map(|(q, j)| {
                        q + Normal::new(0.0, j.encoder_sigma_rad)
                            .map_or(0.0, |n| n.sample(&mut rng))
                    })
                    .collect();
                let p = member.arm.forward(&models.tool, &stood).ok()?.position_m;
                let mut lp = member.left.project_point(&p).ok()?;
                let mut rp = member.right.project_point(&p).ok()?;
                if pixel_sigma_px > 0.0 {
                    lp += Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
                    rp += Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
                }
                if !(member.left.contains(&lp) && member.right.contains(&rp)) {
                    continue;
                }
                let seen =
                    triangulate_pixels(&models.left, &models.right, &lp, &rp, &models.stereo)
                        .ok()?
                        .point_m;
                let kin = models
                    .arm
                    .forward(&models.tool, &t.joints_rad)
                    .ok()?
                    .position_m;
                anchors.push((t.position_m, kin - seen));
                sights.push(Sighting {
                    sol: i as i64,
                    fiducial: models.tool.clone(),
                    joints_rad: t.joints_rad.clone(),
                    left_px: lp,
                    right_px: rp,
                    pixel_sigma_px: if pixel_sigma_px > 0.0 {
                        pixel_sigma_px
                    } else {
                        0.3
                    },
                });
            }
            let nominal = Models {
                arm: &models.arm,
                left: &models.left,
                right: &models.right,
            };
            let fit = |scope| identify(nominal, &sights, scope, &PriorSigmas::default(), 1.0).ok();
            let (arm_fit, cam_fit, both_fit) =
                (fit(Scope::Arm), fit(Scope::Camera), fit(Scope::Both));
            let believed: [Option<Believed<'_>>; 5] = [
                Some(Believed {
                    arm: &models.arm,
                    left: &models.left,
                    right: &models.right,
                }),
                Some(Believed {
                    arm: &models.arm,
                    left: &models.left,
                    right: &models.right,
                }),
                arm_fit.as_ref().map(|f| Believed {
                    arm: &f.arm,
                    left: &models.left,
                    right: &models.right,
                }),
                cam_fit.as_ref().map(|f| Believed {
                    arm: &models.arm,
                    left: &f.left,
                    right: &f.right,
                }),
                both_fit.as_ref().map(|f| Believed {
                    arm: &f.arm,
                    left: &f.left,
                    right: &f.right,
                }),
            ];
            let mut per: PerMethod = Vec::with_capacity(METHODS.len());
            for (k, b) in believed.iter().enumerate() {
                let Some(b) = b else {
                    per.push(None);
                    continue;
                };
                let mut samples = Vec::with_capacity(grid.targets.len());
                for t in &grid.targets {
                    let (Ok(lp), Ok(rp)) = (
                        member.left.project_point(&t.position_m),
                        member.right.project_point(&t.position_m),
                    ) else {
                        continue;
                    };
                    let nearest = anchors
                        .iter()
                        .min_by(|a, c| {
                            (a.0 - t.position_m)
                                .norm()
                                .total_cmp(&(c.0 - t.position_m).norm())
                        })
                        .copied();
                    let (distance, correction) = match (k, nearest) {
                        (1, Some((a, c))) => ((a - t.position_m).norm(), c),
                        (_, Some((a, _))) => ((a - t.position_m).norm(), Vector3::zeros()),
                        (_, None) => (f64::NAN, Vector3::zeros()),
                    };
                    if let Some(real) = place(
                        models,
                        b,
                        &member.arm,
                        &t.joints_rad,
                        (&lp, &rp),
                        t,
                        &correction,
                    ) {
                        samples.push((distance, (real - t.position_m).norm()));
                    }
                }
                if samples.is_empty() {
                    per.push(None);
                    continue;
                }
                let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
                per.push(Some((mean, samples)));
            }
            Some(per)
        })
        .collect();
    let mut boot = ChaCha8Rng::seed_from_u64(seed ^ 0x626f_6f74 ^ set_index as u64);
    let methods = METHODS
        .iter()
        .enumerate()
        .map(|(k, &method)| {
            let mut means = Vec::new();
            let mut samples = Vec::new();
            let mut failed = 0;
            for o in &outs {
                match o.as_ref().and_then(|per| per[k].as_ref()) {
                    Some((mean, s)) => {
                        means.push(*mean);
                        samples.extend(s.iter().copied());
                    }
                    None => failed += 1,
                }
            }
            MethodResult {
                method,
                error_m: stats(&means),
                ci95_m: bootstrap::mean_interval(&means, &mut boot),
                samples,
                failed_fits: failed,
            }
        })
        .collect();
    SetComparison {
        set: set.clone(),
        members,
        sightings: n_obs,
        pixel_sigma_px,
        methods,
    }
}
