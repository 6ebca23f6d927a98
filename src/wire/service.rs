//! Health and readiness.

use super::*;

/// `GET /readyz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Ready {
    /// `ready`.
    pub status: String,
    /// Rovers in the database (read with a real query).
    pub rovers: i64,
    /// Approved and uplinked plans (those that can still fly) whose frozen uplink product
    /// was rebuilt and matched.
    pub frozen_plans_checked: usize,
}

/// `GET /healthz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
    /// Crate version.
    pub version: String,
}
