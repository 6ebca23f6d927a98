//! Cached corrections (Ranger/EASE's caching step): the accepted observations of one arm
//! pose averaged into one estimate, stored beside the history that keeps every member.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::input::{CacheInput, MAX_CACHE_JOINT_TOLERANCE_RAD};
use super::observations::{matrix_of_rows, pose_correction_dto, pose_correction_of_record};
use super::records::{CacheMember, CachedDetail, PoseCorrectionDto, PoseDetail};
use super::{Service, internal};
use crate::epec::cache::{CachedCorrection, average_points, average_poses};
use crate::geometry::se3::{DEFAULT_MEAN_MAX_ITERATIONS, DEFAULT_MEAN_TOLERANCE};
use crate::problem::{Problem, finite_result};
use crate::store::{CachedRecord, NewCached, PoseCorrectionRecord};

/// A stored cached correction with its detail.
#[derive(Debug, Clone, PartialEq)]
pub struct CachedView {
    /// The stored row.
    pub rec: CachedRecord,
    /// Rover name.
    pub rover: String,
    /// What it averaged.
    pub detail: CachedDetail,
    /// Its pose correction (kind `pose`).
    pub pose_correction: Option<PoseCorrectionDto>,
}

fn pose(position: [f64; 3], rotation: &[[f64; 3]; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(position)),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(matrix_of_rows(
            rotation,
        ))),
    )
}

/// Most observations one cached correction averages. The mean's standard error falls as
/// 1/√N: at 1,000 members it is 3 % of one sighting's, far below anything else in the
/// error budget, and the review page lists every member.
pub const MAX_CACHE_MEMBERS: usize = 1000;

impl Service {
    /// The view of a stored cached correction.
    fn cached_view(&self, rec: CachedRecord, rover: String) -> Result<CachedView, Problem> {
        let detail: CachedDetail =
            serde_json::from_str(&rec.data.detail_json).map_err(|e| internal(&e))?;
        let pose_correction = rec
            .data
            .pose_correction
            .as_ref()
            .map(|p| pose_correction_of_record(p, rec.data.correction_m));
        Ok(CachedView {
            rec,
            rover,
            detail,
            pose_correction,
        })
    }

    /// Average the accepted observations of one arm pose (the fiducial, joints within
    /// the tolerance, the current arm model and the named pair's current version) into a
    /// cached correction: on SE(3) when every member is a full-pose sighting, else by
    /// position. The members stay in history.
    ///
    /// # Errors
    /// Not found for an unknown rover; invalid input for an unknown fiducial or stereo
    /// pair, a wrong joint count or a tolerance outside (0, 0.05] rad; `too-few-observations`
    /// when fewer than two observations match; impossible when the SE(3) mean does not
    /// converge.
    pub async fn cache_correction(
        &self,
        rover: &str,
        input: &CacheInput,
    ) -> Result<CachedView, Problem> {
        let models = self.current_models(rover).await?;
        let q = input.joints.as_slice();
        if q.len() != models.arm.joints().len() {
            return Err(Problem::invalid(format!(
                "joints_rad needs {} joint angles, got {}",
                models.arm.joints().len(),
                q.len()
            )));
        }
        if models.arm.tool(&input.fiducial).is_err() {
            return Err(super::unknown("fiducial", &input.fiducial));
        }
        let tol = input.joint_tolerance_rad;
        if !(tol.is_finite() && tol > 0.0 && tol <= MAX_CACHE_JOINT_TOLERANCE_RAD) {
            return Err(Problem::invalid(format!(
                "joint_tolerance_rad must be in (0, {MAX_CACHE_JOINT_TOLERANCE_RAD}] rad, got {tol}"
            ))
            .with("field", serde_json::json!("joint_tolerance_rad")));
        }
        let (pair, _) = self
            .pair_models(models.rover.id, &input.stereo_pair)
            .await?;
        let candidates = self
            .store
            .cache_candidates(models.rover.id, &input.fiducial, models.arm_rec.id, pair.id)
            .await?;
        let mut members = Vec::new();
        let mut poses: Vec<Option<PoseDetail>> = Vec::new();
        let (mut kin, mut seen) = (Vec::new(), Vec::new());
        for c in candidates {
            let joints: Vec<f64> =
                serde_json::from_str(&c.joints_json).map_err(|e| internal(&e))?;
            let same_pose =
                joints.len() == q.len() && joints.iter().zip(q).all(|(a, b)| (a - b).abs() <= tol);
            if !same_pose {
                continue;
            }
            if members.len() == MAX_CACHE_MEMBERS {
                return Err(Problem::invalid(format!(
                    "more than {MAX_CACHE_MEMBERS} stored observations match this pose; a cached correction averages at most {MAX_CACHE_MEMBERS} (the mean's error stops shrinking long before): narrow joint_tolerance_rad"
                ))
                .with("max_members", serde_json::json!(MAX_CACHE_MEMBERS)));
            }
            members.push(CacheMember {
                observation_id: c.id,
                correction_id: c.correction_id,
                sol: c.sol,
            });
            kin.push([c.kin_x_m, c.kin_y_m, c.kin_z_m]);
            seen.push([c.vis_x_m, c.vis_y_m, c.vis_z_m]);
            poses.push(
                c.pose_json
                    .as_deref()
                    .map(serde_json::from_str)
                    .transpose()
                    .map_err(|e| internal(&e))?,
            );
        }
        let all_poses = !poses.is_empty() && poses.iter().all(Option::is_some);
        let some_poses = poses.iter().any(Option::is_some);
        let averaged: CachedCorrection = if all_poses {
            let mut kin_poses = Vec::with_capacity(poses.len());
            let mut seen_poses = Vec::with_capacity(poses.len());
            for ((p, k), s) in poses.iter().flatten().zip(&kin).zip(&seen) {
                kin_poses.push(pose(*k, &p.kinematic_rotation));
                seen_poses.push(pose(*s, &p.stereo_rotation));
            }
            average_poses(
                &kin_poses,
                &seen_poses,
                DEFAULT_MEAN_TOLERANCE,
                DEFAULT_MEAN_MAX_ITERATIONS,
            )
        } else {
            let v = |a: &[[f64; 3]]| a.iter().map(|p| Vector3::from(*p)).collect::<Vec<_>>();
            average_points(&v(&kin), &v(&seen))
        }
        .map_err(|e| {
            Problem::from(e)
                .with("matched", serde_json::json!(members.len()))
                .with("joint_tolerance_rad", serde_json::json!(tol))
        })?;
        let a = &averaged;
        finite_result(
            a.anchor_m
                .iter()
                .chain(a.correction_m.iter())
                .chain(a.kinematic_position_m.iter())
                .chain([&a.spread.position_m])
                .chain(a.spread.running_position_m.iter())
                .chain(a.spread.rotation_rad.iter())
                .copied(),
            "cached correction",
        )?;
        let pose_correction = a
            .pose_correction
            .as_ref()
            .map(pose_correction_dto)
            .transpose()?;
        let n = a.count as f64;
        let detail = CachedDetail {
            joints_rad: q.to_vec(),
            joint_tolerance_rad: tol,
            members: members.clone(),
            kinematic_position_m: a.kinematic_position_m.into(),
            spread_m: a.spread.position_m,
            spread_rad: a.spread.rotation_rad,
            standard_error_m: a.spread.position_m / n.sqrt(),
            running_spread_m: a.spread.running_position_m.clone(),
            plateau_count: a.spread.plateau_count,
            recommended_count: a.spread.plateau_count.map(|p| 2 * p),
            note: (some_poses && !all_poses).then(|| {
                "some members are point sightings of this fiducial, so the cache averages positions only and has no pose correction".to_string()
            }),
            comment: input.comment.clone(),
        };
        let new = NewCached {
            rover_id: models.rover.id,
            fiducial: input.fiducial.clone(),
            arm_model_id: models.arm_rec.id,
            stereo_pair_id: pair.id,
            kind: if all_poses { "pose" } else { "position" },
            count: a.count as i64,
            sol: members.iter().map(|m| m.sol).max().unwrap_or(0),
            anchor_m: a.anchor_m.into(),
            correction_m: a.correction_m.into(),
            pose_correction: pose_correction.as_ref().map(|p| PoseCorrectionRecord {
                rotation: p.rotation,
                pointing_correction_rad: p.pointing_correction_rad,
            }),
            detail_json: serde_json::to_string(&detail).map_err(|e| internal(&e))?,
            actor: input.actor.name().to_string(),
        };
        let (id, created_at) = self.store.insert_cached(&new, input.actor.audit()).await?;
        Ok(CachedView {
            rec: CachedRecord {
                id,
                data: new,
                arm_model_version: models.arm_rec.version,
                stereo_pair: (pair.name.clone(), pair.version),
                created_at,
            },
            rover: models.rover.name.clone(),
            detail,
            pose_correction,
        })
    }

    /// One cached correction of a rover.
    ///
    /// # Errors
    /// Not found for an unknown rover, or an id that is not one of its cached corrections.
    pub async fn cached_correction(&self, rover: &str, id: i64) -> Result<CachedView, Problem> {
        let r = self.rover(rover).await?;
        let rec = self.store.cached(id).await?;
        if rec.data.rover_id != r.id {
            return Err(Problem::from(crate::store::StoreError::NotFound(format!(
                "cached correction {id} of rover {rover}"
            ))));
        }
        self.cached_view(rec, r.name.clone())
    }

    /// A rover's cached corrections by id, after `after_id`, at most `limit`; and the
    /// cursor of the next page.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn cached_corrections(
        &self,
        rover: &str,
        after_id: Option<i64>,
        limit: i64,
    ) -> Result<(Vec<CachedView>, Option<i64>), Problem> {
        let r = self.rover(rover).await?;
        let (recs, next) = self.store.cached_list(r.id, after_id, limit).await?;
        let views = recs
            .into_iter()
            .map(|k| self.cached_view(k, r.name.clone()))
            .collect::<Result<Vec<_>, Problem>>()?;
        Ok((views, next))
    }
}

/// The rotation of a stored pose correction (stored as the fit's rotation, orthonormal
/// to rounding).
pub(super) fn rotation_of(p: &PoseCorrectionRecord) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(matrix_of_rows(&p.rotation))
}
