//! The EPEC method (DiCicco et al., *The EPEC Algorithm for Vision Guided Manipulation*,
//! IEEE Aerospace 2007, §3; summarised in `docs/method.md`): correction vectors from fiducial
//! observations, their quality, how they are applied to new targets, how far they can be
//! reused, and when a new vector disagrees with its neighbours.
//!
//! Pure Rust on top of `geometry`: no HTTP, SQL, serde or I/O. The service stores what
//! these functions compute; the simulation drives them with perturbed models.

pub mod apply;
pub mod cache;
pub mod identify;
pub mod locality;
pub mod observation;
pub mod outlier;
pub mod plan;
pub mod pose;
pub mod waypoint;

pub use apply::{AppliedCorrection, CorrectionSource, Policy, StoredCorrection, select_correction};
pub use locality::{LocalityModel, fit_locality};
pub use observation::{Flag, Observation, ObservationInput, QualitySettings, observe};
pub use outlier::{CalibratedOutlierTest, calibrated_outlier_test};
