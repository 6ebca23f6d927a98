//! Identifications: which model is wrong, fitted to a rover's stored sightings
//! (`epec::identify`), stored with the observations and model versions used; and the
//! model versions proposed from them, which become current only when a second person
//! approves.

use std::sync::Arc;

use nalgebra::Vector2;

use super::input::{Actor, Sol};
use super::records::{
    CombinationDto, Diagnosis, FoldFailureDto, IdentificationResult, IdentifiedParameter, Loading,
    ProposedCameras, ShareDto,
};
use super::{Service, internal};
use crate::epec::identify::{Identification, Models, PriorSigmas, Scope, Sighting, identify};
use crate::geometry::camera_file::write_model_file;
use crate::models::arm_json::PoseDoc;
use crate::problem::{Category, Problem};
use crate::store::{
    ApprovedModel, IdentificationRecord, NewIdentification, NewVersion, ProposalRecord, StoreError,
};

/// Most sightings one identification takes: 5,000 fit in a few seconds on two cores (the
/// fit is linear in them); narrow the sol range for more.
pub const MAX_IDENTIFICATION_SIGHTINGS: i64 = 5000;

/// What to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyInput {
    /// Which models.
    pub scope: Scope,
    /// First sol (inclusive).
    pub sol_min: Option<Sol>,
    /// Last sol (inclusive).
    pub sol_max: Option<Sol>,
    /// Multiplies every prior σ (1: Table 1's).
    pub prior_scale: f64,
    /// The stereo pair whose sightings to use.
    pub stereo_pair: String,
    /// Who asks.
    pub actor: Actor,
}

/// A stored identification with its result.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentificationView {
    /// The row.
    pub rec: IdentificationRecord,
    /// Rover name.
    pub rover: String,
    /// The observations used.
    pub observation_ids: Vec<i64>,
    /// The result.
    pub result: IdentificationResult,
}

/// A proposed model version.
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalView {
    /// The row.
    pub rec: ProposalRecord,
    /// Rover name.
    pub rover: String,
    /// The proposed model, parsed from the row.
    pub model: serde_json::Value,
}

fn proposal_view(rec: ProposalRecord, rover: String) -> Result<ProposalView, Problem> {
    let model = serde_json::from_str(&rec.model_json).map_err(|e| internal(&e))?;
    Ok(ProposalView { rec, rover, model })
}

fn result_dto(id: &Identification) -> IdentificationResult {
    IdentificationResult {
        parameters: id
            .estimates
            .iter()
            .map(|e| IdentifiedParameter {
                name: e.parameter.name.clone(),
                delta: e.delta,
                standard_error: e.standard_error,
                unit: e.parameter.unit.to_string(),
                prior_sigma: e.parameter.prior_sigma,
                group: e.parameter.group.code(),
            })
            .collect(),
        unidentifiable: id
            .unidentifiable
            .iter()
            .map(|c| CombinationDto {
                singular_value: c.singular_value,
                parameters: c
                    .parameters
                    .iter()
                    .map(|(name, loading)| Loading {
                        name: name.clone(),
                        loading: *loading,
                    })
                    .collect(),
            })
            .collect(),
        residual_rms_before_m: id.residual_rms_before_m,
        residual_rms_after_m: id.residual_rms_after_m,
        cross_validated_rms_m: id.cross_validated_rms_m,
        cross_validation_failures: id
            .cross_validation_failures
            .iter()
            .map(|f| FoldFailureDto {
                sol: f.sol,
                reason: f.reason.clone(),
            })
            .collect(),
        chi2_per_dof: id.chi2_per_dof,
        explained_fraction: id.explained_fraction,
        diagnosis: Diagnosis {
            summary: id.summary(),
            shares: id
                .shares
                .iter()
                .map(|s| ShareDto {
                    group: s.group.code(),
                    description: s.group.words(),
                    share: s.share,
                    share_sd: s.share_sd,
                    confounded_with: s.confounded_with.iter().map(|g| g.code()).collect(),
                })
                .collect(),
        },
        sightings: id.sightings,
        sols: id.sols,
        iterations: id.iterations,
        proposed_arm_model: None,
        proposed_cameras: None,
    }
}

fn identify_problem(e: &crate::epec::identify::IdentifyError) -> Problem {
    use crate::epec::identify::IdentifyError as E;
    match e {
        E::TooFew { .. } | E::BadSighting { .. } | E::PriorScale(_) => {
            Problem::invalid(e.to_string())
        }
        E::NoConvergence { .. } | E::InvalidModel(_) | E::NonFinite(_) => Problem::new(
            Category::Impossible,
            "identification-failed",
            "The identification did not converge",
            e.to_string(),
        ),
    }
}

impl Service {
    fn identification_view(
        &self,
        rec: IdentificationRecord,
        rover: String,
    ) -> Result<IdentificationView, Problem> {
        let result: IdentificationResult =
            serde_json::from_str(&rec.data.result_json).map_err(|e| internal(&e))?;
        let observation_ids: Vec<i64> =
            serde_json::from_str(&rec.data.observation_ids_json).map_err(|e| internal(&e))?;
        Ok(IdentificationView {
            rec,
            rover,
            observation_ids,
            result,
        })
    }

    /// Fit the rover's current models to its accepted point sightings of the named pair
    /// within the sol range, and store the result.
    ///
    /// # Errors
    /// Not found for an unknown rover or pair; invalid input for a bad range, too few or
    /// too many sightings; impossible when the fit does not converge.
    pub async fn identify_models(
        &self,
        rover_name: &str,
        input: &IdentifyInput,
    ) -> Result<IdentificationView, Problem> {
        let (sol_min, sol_max) = (input.sol_min.map(Sol::get), input.sol_max.map(Sol::get));
        if let (Some(a), Some(b)) = (sol_min, sol_max)
            && a > b
        {
            return Err(Problem::invalid(format!(
                "sol_min {a} is after sol_max {b}"
            )));
        }
        let (models, pair, cams) = self
            .current_arm_and_pair(rover_name, &input.stereo_pair)
            .await?;
        // One fit per rover at a time: each takes a core for up to seconds.
        let _running = self.identification_slot(models.rover.id, rover_name)?;
        let rows = self
            .store
            .identification_sightings(
                models.rover.id,
                &input.stereo_pair,
                sol_min,
                sol_max,
                MAX_IDENTIFICATION_SIGHTINGS + 1,
            )
            .await?;
        let ids: Vec<i64> = rows.iter().map(|r| r.id).collect();
        if rows.len() as i64 > MAX_IDENTIFICATION_SIGHTINGS {
            return Err(Problem::invalid(format!(
                "more than {MAX_IDENTIFICATION_SIGHTINGS} sightings in the sol range; narrow it with sol_min and sol_max"
            )));
        }
        let mut sightings = Vec::with_capacity(rows.len());
        for r in &rows {
            let joints: Vec<f64> =
                serde_json::from_str(&r.joints_json).map_err(|e| internal(&e))?;
            sightings.push(Sighting {
                sol: r.sol,
                fiducial: r.fiducial.clone(),
                joints_rad: joints,
                left_px: Vector2::new(r.left_x_px, r.left_y_px),
                right_px: Vector2::new(r.right_x_px, r.right_y_px),
                pixel_sigma_px: r.pixel_sigma_px,
            });
        }
        let arm = Arc::clone(&models.arm);
        let cameras = Arc::clone(&cams);
        let (scope, prior_scale) = (input.scope, input.prior_scale);
        let fitted = tokio::task::spawn_blocking(move || {
            identify(
                Models {
                    arm: &arm,
                    left: &cameras.0,
                    right: &cameras.1,
                },
                &sightings,
                scope,
                &PriorSigmas::default(),
                prior_scale,
            )
        })
        .await
        .map_err(|e| internal(&e))?
        .map_err(|e| identify_problem(&e))?;
        let mut result = result_dto(&fitted);
        let range = match (sol_min, sol_max) {
            (None, None) => "all sols".to_string(),
            (a, b) => format!(
                "sols {}–{}",
                a.map_or("…".into(), |x| x.to_string()),
                b.map_or("…".into(), |x| x.to_string())
            ),
        };
        if matches!(scope, Scope::Arm | Scope::Both) {
            let (mut doc, _) = crate::models::parse_arm_model(&models.arm_rec.model_json)
                .map_err(|e| internal(&e))?;
            for (j, fitted) in doc.joints.iter_mut().zip(fitted.arm.joints()) {
                j.a_m = fitted.a_m;
                j.d_m = fitted.d_m;
                j.alpha_rad = fitted.alpha_rad;
                j.theta_offset_rad = fitted.theta_offset_rad;
            }
            doc.rover_from_base = PoseDoc::from_isometry(fitted.arm.rover_from_base());
            doc.source = format!(
                "{} Adjusted by an identification ({}, {range}, {} sightings) of arm-model version {}.",
                doc.source,
                scope.name(),
                fitted.sightings,
                models.arm_rec.version
            )
            .trim()
            .to_string();
            result.proposed_arm_model = Some(serde_json::to_value(&doc).map_err(|e| internal(&e))?);
        }
        if matches!(scope, Scope::Camera | Scope::Both) {
            let note = vec![format!(
                "Adjusted by an identification ({}, {range}, {} sightings) of {} version {}.",
                scope.name(),
                fitted.sightings,
                pair.name,
                pair.version
            )];
            result.proposed_cameras = Some(ProposedCameras {
                left: write_model_file(&fitted.left, &note),
                right: write_model_file(&fitted.right, &note),
            });
        }
        let new = NewIdentification {
            rover_id: models.rover.id,
            scope: scope.name(),
            sol_min,
            sol_max,
            prior_scale: input.prior_scale,
            arm_model_id: models.arm_rec.id,
            stereo_pair_id: pair.id,
            observation_ids_json: serde_json::to_string(&ids).map_err(|e| internal(&e))?,
            result_json: serde_json::to_string(&result).map_err(|e| internal(&e))?,
            actor: input.actor.name().to_string(),
        };
        let (id, _) = self
            .store
            .insert_identification(&new, input.actor.audit())
            .await?;
        let rec = self.store.identification(id).await?;
        self.identification_view(rec, models.rover.name.clone())
    }

    /// Claim the rover's identification slot; the claim ends when the guard is dropped
    /// (the fit done, failed, or its request gone).
    ///
    /// # Errors
    /// Conflict `identification-running` while another identification of the rover runs.
    fn identification_slot(
        &self,
        rover_id: i64,
        rover_name: &str,
    ) -> Result<IdentificationSlot<'_>, Problem> {
        let mut running = self
            .identifications_running
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if !running.insert(rover_id) {
            return Err(Problem::new(
                Category::Conflict,
                "identification-running",
                "An identification is running",
                format!(
                    "an identification of {rover_name:?} is running; one runs per rover at a time: retry when it has finished"
                ),
            ));
        }
        Ok(IdentificationSlot {
            set: &self.identifications_running,
            rover_id,
        })
    }

    /// One identification of a rover.
    ///
    /// # Errors
    /// Not found for an unknown rover, or an id of another rover.
    pub async fn identification(
        &self,
        rover_name: &str,
        id: i64,
    ) -> Result<IdentificationView, Problem> {
        let rover = self.rover(rover_name).await?;
        let rec = self.store.identification(id).await?;
        if rec.data.rover_id != rover.id {
            // Another rover's: not found for this one.
            return Err(
                StoreError::NotFound(format!("identification {id} of {rover_name:?}")).into(),
            );
        }
        self.identification_view(rec, rover.name.clone())
    }

    /// A rover's identifications by id; the next page's cursor when there are more.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn identifications(
        &self,
        rover_name: &str,
        after: Option<i64>,
        limit: i64,
    ) -> Result<(Vec<IdentificationView>, Option<i64>), Problem> {
        let rover = self.rover(rover_name).await?;
        let (recs, next) = self.store.identifications(rover.id, after, limit).await?;
        let items = recs
            .into_iter()
            .map(|r| self.identification_view(r, rover.name.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok((items, next))
    }

    /// Propose the adjusted models of an identification as new versions: one proposal
    /// per model it adjusted (the arm model, the stereo pair, or both). Nothing becomes
    /// current until a second person approves.
    ///
    /// # Errors
    /// Not found for an unknown rover or identification.
    pub async fn propose_models(
        &self,
        rover_name: &str,
        id: i64,
        actor: &Actor,
    ) -> Result<Vec<ProposalView>, Problem> {
        let view = self.identification(rover_name, id).await?;
        let mut proposals: Vec<(&'static str, String)> = Vec::new();
        if let Some(doc) = &view.result.proposed_arm_model {
            let text = serde_json::to_string(doc).map_err(|e| internal(&e))?;
            proposals.push(("arm_model", text));
        }
        if let Some(cams) = &view.result.proposed_cameras {
            let pair = &view.rec.stereo_pair.0;
            let sigma = self
                .current_arm_and_pair(rover_name, pair)
                .await?
                .1
                .pixel_sigma_px;
            let text = serde_json::to_string(&serde_json::json!({
                "name": pair, "left": cams.left, "right": cams.right, "pixel_sigma_px": sigma,
            }))
            .map_err(|e| internal(&e))?;
            proposals.push(("stereo_pair", text));
        }
        // The siblings are proposed together or not at all.
        self.store
            .insert_proposals(
                id,
                view.rec.data.rover_id,
                &proposals,
                actor.name(),
                actor.audit(),
            )
            .await?
            .into_iter()
            .map(|rec| proposal_view(rec, view.rover.clone()))
            .collect()
    }

    /// Approve a proposal: the model becomes a new version and current. The approver
    /// must not be the proposer (the two-person rule, as for plans).
    ///
    /// # Errors
    /// Not found for an unknown rover or proposal; forbidden for the proposer; conflict
    /// when it was approved already.
    pub async fn approve_proposal(
        &self,
        rover_name: &str,
        proposal_id: i64,
        actor: &Actor,
    ) -> Result<ProposalView, Problem> {
        let rover = self.rover(rover_name).await?;
        let rec = self.store.proposal(proposal_id).await?;
        if rec.rover_id != rover.id {
            return Err(StoreError::NotFound(format!(
                "model proposal {proposal_id} of {rover_name:?}"
            ))
            .into());
        }
        if rec.proposed_by == actor.name() {
            return Err(Problem::new(
                Category::Forbidden,
                "two-person-rule",
                "Two-person rule",
                format!(
                    "model proposal {proposal_id} was made by {:?}; the person who proposed a model may not also approve it (no role is exempt)",
                    rec.proposed_by
                ),
            )
            .with("proposed_by", serde_json::json!(rec.proposed_by)));
        }
        // The check of the status and of the base version, the new version and the
        // proposal's change are one transaction in the store.
        #[derive(serde::Deserialize)]
        struct Pair {
            name: String,
            left: String,
            right: String,
            pixel_sigma_px: f64,
        }
        let made = match rec.kind.as_str() {
            "arm_model" => {
                let doc: crate::models::ArmModelDoc =
                    serde_json::from_str(&rec.model_json).map_err(|e| internal(&e))?;
                let text = super::input::ArmModelText::new(&doc)?;
                self.store
                    .approve_proposal(
                        proposal_id,
                        actor.name(),
                        ApprovedModel::Arm(text.text()),
                        actor.audit(),
                    )
                    .await?
            }
            _ => {
                let p: Pair = serde_json::from_str(&rec.model_json).map_err(|e| internal(&e))?;
                let parse = |t: &str| {
                    crate::formats::camera_from_text(t)
                        .map(|f| (f.model, f.comments))
                        .map_err(|e| internal(&e))
                };
                let (l, lc) = parse(&p.left)?;
                let (r, rc) = parse(&p.right)?;
                let text = super::input::StereoPairText::new(
                    &p.name,
                    (&l, &lc),
                    (&r, &rc),
                    &format!("Approved from model proposal {proposal_id}."),
                )?
                .with_pixel_sigma_px(p.pixel_sigma_px)?;
                self.store
                    .approve_proposal(
                        proposal_id,
                        actor.name(),
                        ApprovedModel::Pair(text.parts()),
                        actor.audit(),
                    )
                    .await?
            }
        };
        // Committed: the current-model cache follows, newest version first.
        match &made {
            NewVersion::Arm(a) => self.set_current_arm(a),
            NewVersion::Pair(p) => self.set_current_pair(p),
        }
        proposal_view(self.store.proposal(proposal_id).await?, rover.name.clone())
    }
}

/// A rover's claim on running an identification; released when dropped.
struct IdentificationSlot<'a> {
    set: &'a std::sync::Mutex<std::collections::HashSet<i64>>,
    rover_id: i64,
}

impl Drop for IdentificationSlot<'_> {
    fn drop(&mut self) {
        self.set
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .remove(&self.rover_id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn one_identification_runs_per_rover_at_a_time() {
        let dir = tempfile::tempdir().expect("tempdir");
        let service = Service::open(&dir.path().join("t.db")).await.expect("open");
        let first = service.identification_slot(1, "mer-b").expect("free");
        let refused = service
            .identification_slot(1, "mer-b")
            .err()
            .expect("a second one of the same rover is refused");
        assert_eq!(refused.slug, "identification-running");
        assert_eq!(refused.category, Category::Conflict);
        // Another rover's runs beside it.
        let other = service
            .identification_slot(2, "mer-a")
            .expect("another rover");
        drop(first);
        let again = service
            .identification_slot(1, "mer-b")
            .expect("free once done");
        drop((other, again));
    }
}
