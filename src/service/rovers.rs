//! Rovers and their versioned models.

use super::Service;
use super::input::{ArmModelText, NewRoverInput, StereoPairText};
use crate::problem::Problem;
use crate::store::{ArmModelRecord, AuditContext, RoverRecord, StereoPairRecord};

/// A rover with its current model versions.
#[derive(Debug, Clone, PartialEq)]
pub struct RoverView {
    /// The rover.
    pub rover: RoverRecord,
    /// Its current arm model.
    pub arm: ArmModelRecord,
    /// Its current stereo pairs.
    pub pairs: Vec<StereoPairRecord>,
}

impl Service {
    async fn rover_view(&self, rover: RoverRecord) -> Result<RoverView, Problem> {
        let arm = self.store.current_arm_model(rover.id).await?;
        let pairs = self.store.current_stereo_pairs(rover.id).await?;
        Ok(RoverView { rover, arm, pairs })
    }

    /// Every rover with its current model versions.
    ///
    /// # Errors
    /// From the store.
    pub async fn rovers(&self) -> Result<Vec<RoverView>, Problem> {
        let mut out = Vec::new();
        for r in self.store.list_rovers().await? {
            out.push(self.rover_view(r).await?);
        }
        Ok(out)
    }

    /// One rover with its current model versions.
    ///
    /// # Errors
    /// Not found for an unknown rover.
    pub async fn rover_detail(&self, name: &str) -> Result<RoverView, Problem> {
        let rover = self.store.rover(name).await?;
        self.rover_view(rover).await
    }

    /// Register a rover with its arm model (version 1) and stereo pairs.
    ///
    /// # Errors
    /// Invalid input for a stereo-pair name given twice; conflict for an existing rover.
    pub async fn create_rover(
        &self,
        input: &NewRoverInput,
        audit: Option<&AuditContext>,
    ) -> Result<RoverView, Problem> {
        for (i, p) in input.pairs.iter().enumerate() {
            let name = p.parts().0;
            if input.pairs[..i].iter().any(|q| q.parts().0 == name) {
                return Err(Problem::invalid(format!(
                    "stereo pair {name:?} is given twice"
                )));
            }
        }
        let pairs: Vec<crate::store::NewPair<'_>> = input.pairs.iter().map(|p| p.parts()).collect();
        let name = input.name.as_str();
        let display = if input.display_name.is_empty() {
            name
        } else {
            input.display_name.as_str()
        };
        let rover = self
            .store
            .create_rover(name, display, &input.notes, input.arm.text(), &pairs, audit)
            .await?;
        self.rover_view(rover).await
    }

    /// Register a new arm-model version, which becomes current (history is kept;
    /// observations and plans record the version they used).
    ///
    /// # Errors
    /// Not found for an unknown rover; conflict when `expected_current_version` is given
    /// and is not the current version.
    pub async fn add_arm_model(
        &self,
        rover: &str,
        arm: &ArmModelText,
        expected_current_version: Option<i64>,
        audit: Option<&AuditContext>,
    ) -> Result<ArmModelRecord, Problem> {
        let rover = self.rover(rover).await?;
        let rec = self
            .store
            .add_arm_model(rover.id, arm.text(), expected_current_version, audit)
            .await?;
        self.set_current_arm(&rec);
        Ok(rec)
    }

    /// Register a stereo pair, or a new version of one, which becomes current.
    ///
    /// # Errors
    /// As [`Service::add_arm_model`].
    pub async fn add_stereo_pair(
        &self,
        rover: &str,
        pair: &StereoPairText,
        expected_current_version: Option<i64>,
        audit: Option<&AuditContext>,
    ) -> Result<StereoPairRecord, Problem> {
        let rover = self.rover(rover).await?;
        let rec = self
            .store
            .add_stereo_pair(rover.id, pair.parts(), expected_current_version, audit)
            .await?;
        self.set_current_pair(&rec);
        Ok(rec)
    }
}
