//! Placements: plan (sol 2), review, uplink, verify (sol 3), iterate.

use nalgebra::Vector3;

use super::input::{PlacementInput, TargetSpec, TransitionInput, VerificationInput};
use super::observations::RecordedObservation;
use super::records::{
    Correction, PlanDoc, Pointing, Source, TargetPose, TriangulatedTarget, WarningDto,
};
use super::{Service, internal};
use crate::epec::apply::{AppliedCorrection, CorrectionSource, Policy, StoredCorrection};
use crate::epec::plan::{PlanError, PlanRequest, Warning, look_and_move, plan_placement};
use crate::geometry::kinematics::{IkSettings, IkTarget};
use crate::geometry::stereo::{StereoSettings, triangulate_pixels};
use crate::problem::{Category, Problem, finite_result};
use crate::service::auth::Role;
use crate::service::input::Actor;
use crate::store::{
    CorrectionRecord, Currency, EventRecord, Freeze, NewPlacement, NewVerification, PlacementQuery,
    PlacementRecord, Transition, VerificationRecord,
};

/// Every status a placement can have.
pub const PLACEMENT_STATUSES: [&str; 7] = [
    "proposed",
    "approved",
    "uplinked",
    "verified",
    "needs_iteration",
    "rejected",
    "superseded",
];

/// Largest page of the placement queue (each item is a whole placement with its history).
pub const MAX_PLACEMENT_PAGE: i64 = 100;

/// Filters of the placement queue.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlacementFilter {
    /// Only this status.
    pub status: Option<String>,
    /// Only this tool.
    pub tool: Option<String>,
    /// Planned on this sol or later.
    pub sol_min: Option<i64>,
    /// Planned on this sol or earlier.
    pub sol_max: Option<i64>,
    /// Proposed by this token name.
    pub proposed_by: Option<String>,
    /// Older than this placement id (the cursor).
    pub before_id: Option<i64>,
    /// Page size (1 to [`MAX_PLACEMENT_PAGE`]).
    pub limit: i64,
}

/// Default accuracy a placement must reach, metres (MER placements are verified to about
/// a millimetre).
pub const DEFAULT_TOLERANCE_M: f64 = 0.001;

/// A pixel-designated target whose rays miss by more than this gets a warning, metres.
const TARGET_RAY_GAP_WARN_M: f64 = 0.002;

/// The review steps the two-person rule guards: the person who proposed a plan neither
/// approves nor uplinks it. (Rejecting one's own plan is allowed: it only withdraws it.)
pub const TWO_PERSON_STEPS: [&str; 2] = ["approved", "uplinked"];

/// A placement with everything people review about it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementView {
    /// The stored row.
    pub rec: PlacementRecord,
    /// Rover name.
    pub rover: String,
    /// Arm-model version of the plan.
    pub arm_model_version: i64,
    /// The plan as computed.
    pub plan: PlanDoc,
    /// Status changes, oldest first.
    pub history: Vec<EventRecord>,
    /// Verifications, oldest first.
    pub verifications: Vec<VerificationRecord>,
}

/// What a verification found.
#[derive(Debug, Clone, PartialEq)]
pub struct VerificationOutcome {
    /// The verification row.
    pub rec: VerificationRecord,
    /// Distance from where the cameras see the tool to the target, metres.
    pub final_error_m: f64,
    /// `verified` or `needs_iteration`.
    pub status: &'static str,
    /// Tolerance applied, metres.
    pub tolerance_m: f64,
    /// Where the cameras see the tool, `FK(tool) − c`.
    pub vision_tool_position_m: Vector3<f64>,
    /// The verification's observation, as stored.
    pub observation: RecordedObservation,
    /// The next iteration, proposed for review, after a miss.
    pub next_placement: Option<PlacementView>,
    /// Warnings for reviewers.
    pub warnings: Vec<WarningDto>,
    /// Reported minus commanded joints, radians (within the tracking tolerance).
    pub joint_tracking_rad: Vec<f64>,
}

fn warning_dto(w: &Warning) -> WarningDto {
    WarningDto {
        code: w.code.to_string(),
        message: w.message.clone(),
    }
}

fn plan_error(e: PlanError) -> Problem {
    let location = match e {
        PlanError::Target(_) => "target",
        PlanError::Corrected(_) => "corrected_target",
    };
    Problem::from(e.ik().clone()).at(location)
}

/// The stored form of an IK target.
pub fn target_doc(t: &IkTarget) -> TargetPose {
    TargetPose {
        position_m: t.position_m.into(),
        azimuth_rad: t.azimuth_rad,
        elevation_rad: t.elevation_rad,
    }
}

/// An IK target from a stored plan (checked finite: a stored document is data too).
fn stored_target(t: &TargetPose, name: &str) -> Result<IkTarget, Problem> {
    super::input::ik_target(&t.position_m, t.azimuth_rad, t.elevation_rad, name)
}

fn conflict(detail: String) -> Problem {
    Problem::new(Category::Conflict, "conflict", "Conflict", detail)
}

impl Service {
    /// Reported minus commanded joints, each the short way round, checked against the
    /// tracking tolerance: a verification at other joints than the uplinked plan's would
    /// verify a different placement and put a false point into the locality history.
    fn tracking(&self, reported: &[f64], commanded: &[f64]) -> Result<Vec<f64>, Problem> {
        if reported.len() != commanded.len() {
            return Err(Problem::invalid(format!(
                "joints_rad needs {} joint angles, got {}",
                commanded.len(),
                reported.len()
            )));
        }
        let tol = self.settings.tracking_tolerance_rad;
        let diffs: Vec<f64> = reported
            .iter()
            .zip(commanded)
            .map(|(r, c)| crate::geometry::kinematics::wrap_angle(r - c))
            .collect();
        if let Some((i, d)) = diffs.iter().enumerate().find(|(_, d)| d.abs() > tol) {
            return Err(Problem::new(
                Category::InvalidInput,
                "joints-off-plan",
                "Joints differ from the uplinked plan",
                format!(
                    "joints_rad[{i}] differs from the uplinked plan's by {d:.6} rad, beyond the tracking tolerance of {tol} rad: these images do not show this placement; nothing was stored"
                ),
            )
            .with("field", serde_json::json!(format!("joints_rad[{i}]")))
            .with("joint", serde_json::json!(i))
            .with("difference_rad", serde_json::json!(d))
            .with("tracking_tolerance_rad", serde_json::json!(tol)));
        }
        Ok(diffs)
    }

    /// A placement with its history and verifications.
    ///
    /// # Errors
    /// Not found for an unknown id.
    pub async fn placement(&self, id: i64) -> Result<PlacementView, Problem> {
        let rec = self.store.placement(id).await?;
        self.view(rec).await
    }

    async fn view(&self, rec: PlacementRecord) -> Result<PlacementView, Problem> {
        let rover = self.store.rover_by_id(rec.rover_id).await?;
        let arm = self.store.arm_model(rec.arm_model_id).await?;
        let plan: PlanDoc = serde_json::from_str(&rec.plan_json).map_err(|e| internal(&e))?;
        let history = self.store.placement_events(rec.id).await?;
        let verifications = self.store.placement_verifications(rec.id).await?;
        Ok(PlacementView {
            rover: rover.name,
            arm_model_version: arm.version,
            plan,
            history,
            verifications,
            rec,
        })
    }

    /// Check that a placement exists (entry points ask before they read a body, so that an
    /// unknown placement is a 404 whatever was sent).
    ///
    /// # Errors
    /// Not found for an unknown id.
    pub async fn placement_exists(&self, id: i64) -> Result<(), Problem> {
        self.store
            .placement(id)
            .await
            .map(|_| ())
            .map_err(Problem::from)
    }

    /// Plan a corrected placement for review: the target (triangulated when given as
    /// pixels), the stored vectors that correct it, the locality model's predicted error,
    /// IK for the uncorrected and the corrected target, warnings, and the stored plan.
    /// The view's `rec.plan_json` is `serde_json::to_string(&plan)`, the text stored.
    ///
    /// # Errors
    /// Not found for an unknown rover; invalid input for an unknown tool or stereo pair or
    /// pixels off the image; impossible when a target is unreachable; conflict when the
    /// superseded plan cannot be replaced.
    pub async fn plan(&self, rover: &str, input: PlacementInput) -> Result<PlacementView, Problem> {
        let models = self.current_models(rover).await?;
        if models.arm.tool(&input.tool).is_err() {
            return Err(super::unknown("tool", &input.tool));
        }
        let tolerance_m = input.tolerance_m.m();
        let mut extra_warnings = Vec::new();
        let (ik_target, target_pixels, stereo_pair_id) = match &input.target {
            TargetSpec::Pose(t) => (*t, None, None),
            TargetSpec::Pixels {
                sent,
                left,
                right,
                azimuth_rad,
                elevation_rad,
            } => {
                let (pair, cams) = self.pair_models(models.rover.id, &sent.stereo_pair).await?;
                let (lp, rp) = (left.vector(), right.vector());
                let tri =
                    triangulate_pixels(&cams.0, &cams.1, &lp, &rp, &StereoSettings::default())
                        .map_err(|e| Problem::from(e).at("target"))?;
                if tri.ray_gap_m > TARGET_RAY_GAP_WARN_M {
                    extra_warnings.push(WarningDto {
                        code: "target_ray_gap_large".into(),
                        message: format!(
                            "the target's stereo rays miss by {:.6} m: check the designated pixels",
                            tri.ray_gap_m
                        ),
                    });
                }
                for (eye, cam, p) in [("left", &cams.0, lp), ("right", &cams.1, rp)] {
                    if !cam.contains(&p) {
                        return Err(Problem::invalid(format!(
                            "the target's {eye} pixel is outside the image"
                        )));
                    }
                }
                let t = IkTarget {
                    position_m: tri.point_m,
                    azimuth_rad: *azimuth_rad,
                    elevation_rad: *elevation_rad,
                };
                (
                    t,
                    Some(TriangulatedTarget {
                        pixels: sent.clone(),
                        stereo_pair_version: pair.version,
                        ray_gap_m: tri.ray_gap_m,
                    }),
                    Some(pair.id),
                )
            }
        };
        let policy = input.policy;
        let k = match policy {
            Policy::Idw { k, .. } => k,
            _ => 1,
        };
        // Each vector's gravity angle from the rover's now, where both are known.
        let angle_of = |c: &CorrectionRecord| match (&input.gravity_rover, &c.gravity_rover) {
            (Some(now), Some(then)) => Some(now.angle_to_rad(then)),
            _ => None,
        };
        // With an attitude filter, a vector of unknown or too different attitude is
        // passed over (as if it were not there).
        let similar = |c: &CorrectionRecord| match input.max_gravity_angle_rad {
            None => true,
            Some(max) => angle_of(c).is_some_and(|a| a <= max),
        };
        // A cached correction replaces the search: its mean vector, made of its members.
        let cached = match input.cached_correction_id {
            None => None,
            Some(id) => {
                let view = self.cached_correction(rover, id).await?;
                if view.rec.data.arm_model_id != models.arm_rec.id {
                    return Err(conflict(format!(
                        "cached correction {id} was computed with arm model version {}; the current version is {}: cache the pose again",
                        view.rec.arm_model_version, models.arm_rec.version
                    )));
                }
                Some(view)
            }
        };
        let found: Vec<CorrectionRecord> = match (policy.max_distance_m(), &cached) {
            (None, _) | (_, Some(_)) => Vec::new(),
            (Some(radius), None) => self
                .nearest_vectors_where(
                    models.rover.id,
                    models.arm_rec.id,
                    &ik_target.position_m.into(),
                    radius,
                    k,
                    similar,
                )
                .into_iter()
                .map(|(c, _)| c)
                .collect(),
        };
        let radius = policy.max_distance_m().unwrap_or(0.0);
        let fixed = cached.as_ref().map(|view| {
            let anchor = Vector3::from(view.rec.data.anchor_m);
            let d = (anchor - ik_target.position_m).norm();
            let members = &view.detail.members;
            if d > radius {
                return AppliedCorrection {
                    vector_m: Vector3::zeros(),
                    sources: Vec::new(),
                    nearest_accepted_distance_m: Some(d),
                    weighting: "equal",
                };
            }
            AppliedCorrection {
                vector_m: Vector3::from(view.rec.data.correction_m),
                sources: members
                    .iter()
                    .map(|m| CorrectionSource {
                        correction_id: m.correction_id,
                        distance_m: d,
                        sol: m.sol,
                        weight: 1.0 / members.len() as f64,
                    })
                    .collect(),
                nearest_accepted_distance_m: Some(d),
                weighting: "equal",
            }
        });
        // The pointing correction's source: the cached correction's rotation, or the
        // nearest accepted full-pose vector within the radius.
        let mut pointing = Pointing {
            requested: input.apply_pointing_correction,
            applied: false,
            correction_id: None,
            cached_correction_id: None,
            sol: None,
            distance_m: None,
            rotation: None,
            angle_rad: None,
            pointing_change_rad: [0.0, 0.0],
        };
        let mut rotation = None;
        if input.apply_pointing_correction {
            match &cached {
                Some(view) => {
                    let d = (Vector3::from(view.rec.data.anchor_m) - ik_target.position_m).norm();
                    match (&view.rec.data.pose_correction, d <= radius) {
                        (Some(p), true) => {
                            rotation = Some(super::cache::rotation_of(p));
                            pointing.cached_correction_id = Some(view.rec.id);
                            pointing.sol = Some(view.rec.data.sol);
                            pointing.distance_m = Some(d);
                        }
                        (None, _) => extra_warnings.push(WarningDto {
                            code: "pointing_correction_unavailable".into(),
                            message: format!(
                                "cached correction {} averages positions only: the pointing is not corrected",
                                view.rec.id
                            ),
                        }),
                        (Some(_), false) => extra_warnings.push(WarningDto {
                            code: "pointing_correction_unavailable".into(),
                            message: format!(
                                "cached correction {} is {d:.4} m from the target, beyond {radius} m: the pointing is not corrected",
                                view.rec.id
                            ),
                        }),
                    }
                }
                None => {
                    let full_pose = self.nearest_vectors_where(
                        models.rover.id,
                        models.arm_rec.id,
                        &ik_target.position_m.into(),
                        radius,
                        1,
                        |c| c.pose_correction.is_some() && similar(c),
                    );
                    match full_pose.first() {
                        Some((c, d)) => {
                            if let Some(p) = &c.pose_correction {
                                rotation = Some(super::cache::rotation_of(p));
                            }
                            pointing.correction_id = Some(c.id);
                            pointing.sol = Some(c.sol);
                            pointing.distance_m = Some(*d);
                            extra_warnings.push(WarningDto {
                                code: "pointing_from_single_sighting".into(),
                                message: format!(
                                    "the pointing correction comes from one sighting (correction {}), whose rotation carries that sighting's noise (one hazcam sighting of a 4 cm tag scatters by about 0.02 rad): a cached correction of repeated sightings is steadier",
                                    c.id
                                ),
                            });
                        }
                        None => extra_warnings.push(WarningDto {
                            code: "pointing_correction_unavailable".into(),
                            message: format!(
                                "no accepted full-pose vector for this arm model within {radius} m of the target: the pointing is not corrected"
                            ),
                        }),
                    }
                }
            }
            if let Some(r) = &rotation {
                pointing.applied = true;
                pointing.rotation = Some(super::observations::rows(r.matrix()));
                pointing.angle_rad = Some(r.angle());
            }
        }
        if let (Some(max), Some(radius), None) = (
            input.max_gravity_angle_rad,
            policy.max_distance_m(),
            &cached,
        ) {
            let nearest_any = self.nearest_vectors(
                models.rover.id,
                models.arm_rec.id,
                &ik_target.position_m.into(),
                radius,
                1,
            );
            if let Some((c, d)) = nearest_any.first()
                && !similar(c)
            {
                let attitude = match angle_of(c) {
                    Some(a) => format!("its gravity direction is {a:.6} rad from the rover's now"),
                    None => "its attitude is unknown".to_string(),
                };
                extra_warnings.push(WarningDto {
                    code: "attitude_filter_passed_over".into(),
                    message: format!(
                        "the nearest vector (correction {}, {d:.4} m from the target) was passed over by max_gravity_angle_rad = {max}: {attitude}",
                        c.id
                    ),
                });
            }
        }
        let gravity_angles: std::collections::HashMap<i64, f64> = found
            .iter()
            .filter_map(|c| angle_of(c).map(|a| (c.id, a)))
            .collect();
        let candidates: Vec<StoredCorrection> = found
            .into_iter()
            .map(|c| StoredCorrection {
                id: c.id,
                sol: c.sol,
                location_m: Vector3::from(c.location_m),
                correction_m: Vector3::from(c.correction_m),
                accepted: c.accepted,
                covariance_m2: c.covariance_m2.as_ref().map(super::observations::symmetric),
            })
            .collect();
        let locality = self.locality_model(models.rover.id).await?;
        let plan = plan_placement(&PlanRequest {
            arm: &models.arm,
            tool: &input.tool,
            target: ik_target,
            candidates: &candidates,
            policy,
            locality: locality.clone(),
            sol: input.sol.get(),
            ik: IkSettings::default(),
            tolerance_m,
            fixed,
            pointing: rotation,
        })
        .map_err(plan_error)?;
        pointing.pointing_change_rad = plan.pointing_change_rad;
        let p = &plan;
        for (values, quantity) in [
            (
                p.corrected_target.position_m.as_slice(),
                "corrected_target.position_m",
            ),
            (p.correction.vector_m.as_slice(), "correction.vector_m"),
            (p.joints_rad.as_slice(), "joints_rad"),
            (
                p.uncorrected_joints_rad.as_slice(),
                "uncorrected_joints_rad",
            ),
            (p.joint_change_rad.as_slice(), "joint_change_rad"),
            (&p.pointing_change_rad[..], "pointing_change_rad"),
            (
                &[p.position_residual_m, p.pointing_residual_rad][..],
                "IK residuals",
            ),
        ] {
            finite_result(values.iter().copied(), quantity)?;
        }
        finite_result(p.predicted_error_m, "predicted_error_m")?;
        finite_result(p.predicted_error_upper_m, "predicted_error_upper_m")?;
        let mut warnings: Vec<WarningDto> = plan.warnings.iter().map(warning_dto).collect();
        warnings.extend(extra_warnings);
        let doc = PlanDoc {
            target: target_doc(&plan.target),
            target_pixels,
            corrected_target: target_doc(&plan.corrected_target),
            correction: Correction {
                vector_m: plan.correction.vector_m.into(),
                policy: if cached.is_some() {
                    "cached".into()
                } else {
                    policy.name().into()
                },
                max_distance_m: policy.max_distance_m(),
                sources: plan
                    .correction
                    .sources
                    .iter()
                    .map(|s| Source {
                        correction_id: s.correction_id,
                        distance_m: s.distance_m,
                        sol: s.sol,
                        weight: s.weight,
                        gravity_angle_rad: gravity_angles.get(&s.correction_id).copied(),
                    })
                    .collect(),
                nearest_distance_m: plan.correction.nearest_accepted_distance_m,
                gravity_rover: input.gravity_rover.map(|g| g.raw()),
                max_gravity_angle_rad: input.max_gravity_angle_rad,
                cached_correction_id: input.cached_correction_id,
                weighting: Some(plan.correction.weighting.to_string()),
            },
            pointing: Some(pointing),
            joints_rad: plan.joints_rad,
            uncorrected_joints_rad: plan.uncorrected_joints_rad,
            joint_change_rad: plan.joint_change_rad,
            branch: plan.branch,
            position_residual_m: plan.position_residual_m,
            pointing_residual_rad: plan.pointing_residual_rad,
            predicted_error_m: plan.predicted_error_m,
            predicted_error_upper_m: plan.predicted_error_upper_m,
            locality_samples: locality.as_ref().map(|m| m.samples),
            reuse_distance_m: plan.reuse_distance_m,
            locality_floor_m: locality.as_ref().map(|m| m.k0),
            tolerance_m,
            warnings,
        };
        let new = NewPlacement {
            rover_id: models.rover.id,
            sol: input.sol.get(),
            tool: input.tool.clone(),
            arm_model_id: models.arm_rec.id,
            stereo_pair_id,
            iteration: 1,
            previous_placement_id: None,
            plan_json: serde_json::to_string(&doc).map_err(|e| internal(&e))?,
            actor: input.actor.name().to_string(),
            comment: input.comment.clone(),
            audit: input.actor.audit().cloned(),
        };
        let (actor, comment) = (new.actor.clone(), new.comment.clone());
        let rec = match input.supersedes {
            None => self.placements.insert(new).await?,
            Some(old) => {
                let status = self.may_supersede(old, &input.actor).await?;
                self.store
                    .create_placement(&new, Some((old, status.as_str())))
                    .await?
            }
        };
        // Everything the answer holds is known here: build it without reading it back.
        let history = vec![EventRecord {
            id: 0,
            placement_id: rec.id,
            from_status: None,
            to_status: rec.status.clone(),
            actor,
            sol: rec.sol,
            comment,
            at: rec.created_at.clone(),
            content_sha256: None,
        }];
        Ok(PlacementView {
            rover: models.rover.name.clone(),
            arm_model_version: models.arm_rec.version,
            plan: doc,
            history,
            verifications: Vec::new(),
            rec,
        })
    }

    /// Whether `actor` may supersede placement `old`: only its proposer or a reviewer,
    /// and only a reviewer when it is approved (superseding withdraws the approval).
    /// Returns the status it was read in; the store supersedes it only if it still is.
    async fn may_supersede(&self, old: i64, actor: &Actor) -> Result<String, Problem> {
        let rec = self.store.placement(old).await?;
        let reviewer = actor.has(Role::Reviewer);
        let refuse = |why: String| {
            Problem::new(
                Category::Forbidden,
                "supersede-forbidden",
                "May not supersede",
                why,
            )
            .with("proposed_by", serde_json::json!(rec.created_by))
            .with("superseded_status", serde_json::json!(rec.status))
        };
        if rec.status == "approved" && !reviewer {
            return Err(refuse(format!(
                "placement {old} is approved: superseding it withdraws a reviewer's approval, so it needs the reviewer role (token {:?} has none)",
                actor.name()
            )));
        }
        if rec.created_by != actor.name() && !reviewer {
            return Err(refuse(format!(
                "placement {old} was proposed by {:?}: only its proposer or a reviewer may supersede it",
                rec.created_by
            )));
        }
        Ok(rec.status)
    }

    /// A review step: move a placement from one of `from` to `to`, attributed to the
    /// actor with its sol and comment. Approval freezes the uplink product; approval
    /// and uplink need the plan's models to be current and its sources accepted, and
    /// uplink needs the plan to still yield the product that was approved.
    ///
    /// # Errors
    /// Not found for an unknown id; invalid input for a sol before the plan's; conflict
    /// when the placement is not in one of `from`, `stale-model` when a model or source
    /// changed, `content-mismatch` when what would fly is not what was approved.
    pub async fn transition(
        &self,
        id: i64,
        input: &TransitionInput,
        from: &[&str],
        to: &str,
    ) -> Result<PlacementView, Problem> {
        let decision_sol = input.sol.get();
        let current = self.store.placement(id).await?;
        if TWO_PERSON_STEPS.contains(&to) && current.created_by == input.actor.name() {
            return Err(Problem::new(
                Category::Forbidden,
                "two-person-rule",
                "Two-person rule",
                format!(
                    "placement {id} was proposed by {:?}; the person who proposed a plan may not also make it {to} (no role is exempt)",
                    current.created_by
                ),
            )
            .with("created_by", serde_json::json!(current.created_by)));
        }
        if decision_sol < current.sol {
            return Err(Problem::invalid(format!(
                "sol {decision_sol} is before the plan's sol {}",
                current.sol
            )));
        }
        let transition = Transition {
            from,
            to,
            actor: input.actor.name(),
            sol: decision_sol,
            comment: &input.comment,
        };
        let audit = input.actor.audit();
        let rec = if TWO_PERSON_STEPS.contains(&to) {
            let (product, _) = self.rebuild_product(&current).await?;
            let plan: PlanDoc =
                serde_json::from_str(&current.plan_json).map_err(|e| internal(&e))?;
            let pairs: Vec<i64> = current.stereo_pair_id.into_iter().collect();
            let sources = super::uplink::source_ids(&plan);
            let currency = Currency {
                arm_model_id: current.arm_model_id,
                stereo_pair_ids: &pairs,
                source_correction_ids: &sources,
            };
            if to == "uplinked" {
                // What is stored must be what was approved, and what the plan yields now.
                if let (Some(bytes), Some(hash)) =
                    (&current.uplink_product, &current.content_sha256)
                    && super::uplink::sha256_hex(bytes.as_bytes()) != *hash
                {
                    return Err(Problem::new(
                        Category::Conflict,
                        "content-mismatch",
                        "Content mismatch",
                        format!(
                            "placement {id}'s stored uplink product no longer hashes to the {hash} its approval froze; nothing was uplinked"
                        ),
                    ));
                }
                let freeze = Freeze::Uplink {
                    sha256: &product.sha256,
                };
                self.store
                    .transition(id, &transition, Some(&currency), Some(&freeze), audit)
                    .await?
            } else {
                let freeze = Freeze::Approve {
                    product: &product.json,
                    sha256: &product.sha256,
                };
                self.store
                    .transition(id, &transition, Some(&currency), Some(&freeze), audit)
                    .await?
            }
        } else {
            self.store
                .transition(id, &transition, None, None, audit)
                .await?
        };
        self.view(rec).await
    }

    /// A page of a rover's placements, newest first: the reviewer's queue, and what a
    /// client whose answer was lost checks before repeating a request.
    ///
    /// # Errors
    /// Not found for an unknown rover; invalid input for a bad filter or page size.
    pub async fn placement_page(
        &self,
        rover: &str,
        filter: PlacementFilter,
    ) -> Result<(Vec<PlacementView>, Option<i64>), Problem> {
        super::input::page_limit(filter.limit, MAX_PLACEMENT_PAGE)?;
        if let Some(st) = &filter.status
            && !PLACEMENT_STATUSES.contains(&st.as_str())
        {
            return Err(Problem::invalid(format!(
                "status must be one of {}, got {st:?}",
                PLACEMENT_STATUSES.join(", ")
            ))
            .with("field", serde_json::json!("status")));
        }
        if let (Some(a), Some(b)) = (filter.sol_min, filter.sol_max)
            && a > b
        {
            return Err(Problem::invalid(format!(
                "sol_min {a} is after sol_max {b}"
            )));
        }
        let rover = self.rover(rover).await?;
        let (recs, next) = self
            .store
            .placements_page(&PlacementQuery {
                rover_id: rover.id,
                status: filter.status,
                tool: filter.tool,
                sol_min: filter.sol_min,
                sol_max: filter.sol_max,
                proposed_by: filter.proposed_by,
                before_id: filter.before_id,
                limit: filter.limit,
            })
            .await?;
        let mut items = Vec::with_capacity(recs.len());
        for rec in recs {
            items.push(self.view(rec).await?);
        }
        Ok((items, next))
    }

    /// Verify an uplinked placement from the fiducial seen after the move. Within the
    /// tolerance it is `verified`; otherwise `needs_iteration` with the next iteration
    /// proposed for review.
    ///
    /// # Errors
    /// Not found for an unknown id; conflict unless the placement is uplinked; invalid
    /// input as for an observation; impossible when the verification images fail the
    /// quality checks (nothing is stored then).
    pub async fn verify(
        &self,
        id: i64,
        input: &VerificationInput,
    ) -> Result<VerificationOutcome, Problem> {
        let rec = self.store.placement(id).await?;
        if rec.status != "uplinked" {
            return Err(conflict(format!(
                "placement {id} is {}; only an uplinked placement can be verified",
                rec.status
            )));
        }
        let plan: PlanDoc = serde_json::from_str(&rec.plan_json).map_err(|e| internal(&e))?;
        // Judged against the approved tolerance, never one the verification brings.
        let tolerance_m = plan.tolerance_m;
        if let Some(sent) = input.tolerance_m
            && sent.m() != tolerance_m
        {
            return Err(Problem::new(
                Category::InvalidInput,
                "tolerance-mismatch",
                "Tolerance differs from the approved plan's",
                format!(
                    "tolerance_m {} differs from the {tolerance_m} m placement {id} was approved with; a verification is judged against the approved tolerance (omit tolerance_m, or send exactly that); nothing was stored",
                    sent.m()
                ),
            )
            .with("field", serde_json::json!("tolerance_m"))
            .with("approved_tolerance_m", serde_json::json!(tolerance_m)));
        }
        let obs_sol = input.observation.sol.get();
        if obs_sol < rec.sol {
            return Err(Problem::invalid(format!(
                "sol {obs_sol} is before the plan's sol {}",
                rec.sol
            )));
        }
        let joints = input.observation.joints.as_slice();
        let joint_tracking_rad = self.tracking(joints, &plan.joints_rad)?;
        // Verify with the arm model the plan was made with, whatever has been registered since.
        let arm_rec = self.store.arm_model(rec.arm_model_id).await?;
        let arm = self.cache.arm(&arm_rec)?;
        let rover = self.store.rover_by_id(rec.rover_id).await?;
        let models = super::RoverModels {
            rover: std::sync::Arc::new(rover),
            arm_rec: std::sync::Arc::new(arm_rec),
            arm: arm.clone(),
        };
        let computed = self
            .compute(&models, &input.observation, "verification", &[])
            .await?;
        if !computed.new.accepted {
            let codes: Vec<String> = computed
                .flags
                .iter()
                .filter(|f| f.rejects)
                .map(|f| f.code.clone())
                .collect();
            return Err(Problem::new(
                Category::Impossible,
                "verification-observation-rejected",
                "Verification observation rejected",
                format!("the verification images fail the quality checks ({}); nothing was stored, the placement stays uplinked", codes.join(", ")),
            )
            .with("flags", serde_json::to_value(&computed.flags).unwrap_or_default()));
        }
        let target_t = stored_target(&plan.target, "plan.target")?;
        let commanded = stored_target(&plan.corrected_target, "plan.corrected_target")?;
        let step = look_and_move(
            &arm,
            &rec.tool,
            joints,
            &computed.observation.correction_m,
            &target_t,
            &commanded,
            tolerance_m,
        )
        .map_err(Problem::from)?;
        finite_result([step.final_error_m], "final_error_m")?;
        finite_result(
            step.vision_tool_position_m.iter().copied(),
            "vision_tool_position_m",
        )?;
        let mut warnings = Vec::new();
        let next = match &step.next_commanded {
            None => None,
            Some(next_t) => {
                match arm.inverse(&rec.tool, next_t, Some(joints), &IkSettings::default()) {
                    Ok(sol_next) => {
                        let vector: Vector3<f64> = next_t.position_m - target_t.position_m;
                        let doc = PlanDoc {
                            target: plan.target,
                            target_pixels: plan.target_pixels.clone(),
                            corrected_target: target_doc(next_t),
                            correction: Correction {
                                vector_m: vector.into(),
                                policy: "iteration".into(),
                                max_distance_m: None,
                                sources: Vec::new(),
                                nearest_distance_m: None,
                                gravity_rover: input.observation.gravity_rover.map(|g| g.raw()),
                                max_gravity_angle_rad: None,
                                cached_correction_id: None,
                                weighting: None,
                            },
                            pointing: plan.pointing.clone(),
                            joint_change_rad: sol_next
                                .joints_rad
                                .iter()
                                .zip(&plan.uncorrected_joints_rad)
                                .map(|(a, b)| a - b)
                                .collect(),
                            joints_rad: sol_next.joints_rad,
                            uncorrected_joints_rad: plan.uncorrected_joints_rad.clone(),
                            branch: sol_next.branch.label(),
                            position_residual_m: sol_next.position_residual_m,
                            pointing_residual_rad: sol_next.pointing_residual_rad,
                            predicted_error_m: None,
                            predicted_error_upper_m: None,
                            locality_samples: None,
                            reuse_distance_m: None,
                            locality_floor_m: None,
                            tolerance_m: plan.tolerance_m,
                            warnings: vec![WarningDto {
                                code: "iteration".into(),
                                message: format!(
                                    "iteration {} after placement {id} missed by {:.6} m on sol {}: the command moves by the miss seen in the verification images",
                                    rec.iteration + 1,
                                    step.final_error_m,
                                    obs_sol
                                ),
                            }],
                        };
                        Some(NewPlacement {
                            rover_id: rec.rover_id,
                            sol: obs_sol,
                            tool: rec.tool.clone(),
                            arm_model_id: rec.arm_model_id,
                            stereo_pair_id: Some(computed.pair.id),
                            iteration: rec.iteration + 1,
                            previous_placement_id: Some(id),
                            plan_json: serde_json::to_string(&doc).map_err(|e| internal(&e))?,
                            actor: input.actor.name().to_string(),
                            comment: format!(
                                "next iteration proposed by the verification of placement {id}"
                            ),
                            // The verification's own audit row covers the plan it makes.
                            audit: None,
                        })
                    }
                    Err(e) => {
                        warnings.push(WarningDto {
                            code: "next_iteration_unsolvable".into(),
                            message: format!("no next iteration could be planned: {e}"),
                        });
                        None
                    }
                }
            }
        };
        let status = if step.verified {
            "verified"
        } else {
            "needs_iteration"
        };
        let (vrec, correction_id, observed_at) = self
            .store
            .insert_verification(&NewVerification {
                placement_id: id,
                observation: computed.new.clone(),
                final_error_m: step.final_error_m,
                tolerance_m,
                source_distance_m: plan.reuse_distance(),
                status,
                next,
                actor: input.actor.name().to_string(),
                comment: input.comment.clone(),
                joint_tracking_rad: joint_tracking_rad.clone(),
                audit: input.actor.audit().cloned(),
            })
            .await?;
        // Committed: index the vector from what the transaction returned, before any
        // further read that could fail.
        self.commit_vectors([Self::committed_vector(
            &models,
            &computed,
            vrec.observation_id,
            correction_id,
            &observed_at,
        )]);
        self.forget_locality(rec.rover_id);
        let observation = RecordedObservation {
            id: vrec.observation_id,
            correction_id,
            rover: models.rover.name.clone(),
            data: computed.new,
            flags: computed.flags,
            arm_model_version: models.arm_rec.version,
            stereo_pair: (computed.pair.name, computed.pair.version),
            created_at: observed_at,
        };
        let next_placement = match vrec.next_placement_id {
            Some(nid) => Some(self.placement(nid).await?),
            None => None,
        };
        Ok(VerificationOutcome {
            final_error_m: step.final_error_m,
            status,
            tolerance_m,
            vision_tool_position_m: step.vision_tool_position_m,
            observation,
            next_placement,
            warnings,
            joint_tracking_rad,
            rec: vrec,
        })
    }
}
