//! The uplink product: what a reviewer approves, frozen, and what goes to the sequencing
//! tools, byte for byte.
//!
//! At approval the plan's uplink content (rover, tool, sol, corrected target, joints,
//! branch, tolerance, the correction with its sources, and the arm-model and stereo-pair
//! versions) is written as canonical JSON (RFC 8785, the JSON Canonicalization Scheme:
//! object members sorted, numbers in their shortest round-trip form, no white space) and
//! hashed with SHA-256. The product and its hash are stored with the plan. Uplink, `epec
//! check` and `/readyz` rebuild the content from the immutable plan row and compare it
//! with what was frozen: a plan row, model row or product that changed since approval is
//! found, and never flies.

use serde_json::{Value, json};
use sha2::Digest;

use super::records::PlanDoc;
use super::{Service, hex, internal};
use crate::problem::{Category, Problem};
use crate::store::{Currency, PlacementRecord, PlanVersions};

/// The format name every product carries.
pub const PRODUCT_FORMAT: &str = "epec-uplink-product/1";

/// A product and its hash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Product {
    /// Canonical JSON (RFC 8785).
    pub json: String,
    /// SHA-256 of `json`, lowercase hex.
    pub sha256: String,
}

/// The SHA-256 of `bytes`, lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&sha2::Sha256::digest(bytes))
}

/// The uplink content of a plan as a JSON value (before canonicalization).
pub fn content(
    rec: &PlacementRecord,
    rover: &str,
    plan: &PlanDoc,
    versions: &PlanVersions,
) -> Value {
    let c = &plan.correction;
    json!({
        "format": PRODUCT_FORMAT,
        "placement_id": rec.id,
        "rover": rover,
        "tool": rec.tool,
        "sol": rec.sol,
        "iteration": rec.iteration,
        "corrected_target": {
            "position_m": plan.corrected_target.position_m,
            "azimuth_rad": plan.corrected_target.azimuth_rad,
            "elevation_rad": plan.corrected_target.elevation_rad,
        },
        "joints_rad": plan.joints_rad,
        "branch": plan.branch,
        "tolerance_m": plan.tolerance_m,
        "correction": {
            "vector_m": c.vector_m,
            "policy": c.policy,
            "cached_correction_id": c.cached_correction_id,
            "sources": c.sources.iter().map(|s| json!({
                "correction_id": s.correction_id,
                "sol": s.sol,
                "distance_m": s.distance_m,
                "weight": s.weight,
            })).collect::<Vec<_>>(),
        },
        "arm_model_version": versions.arm.0,
        "stereo_pairs": versions.pairs.iter().map(|(_, name, v, _)| json!({
            "name": name,
            "version": v,
        })).collect::<Vec<_>>(),
    })
}

/// Canonical JSON of `value` and its hash.
///
/// # Errors
/// Internal when the value cannot be canonicalized (a non-finite number cannot reach
/// here: every stored number was checked finite before it was stored).
pub fn freeze(value: &Value) -> Result<Product, Problem> {
    let json = serde_jcs::to_string(value).map_err(|e| internal(&e))?;
    let sha256 = sha256_hex(json.as_bytes());
    Ok(Product { json, sha256 })
}

/// The correction vectors a plan applies.
pub fn source_ids(plan: &PlanDoc) -> Vec<i64> {
    plan.correction
        .sources
        .iter()
        .map(|s| s.correction_id)
        .collect()
}

/// One plan whose frozen product does not match what it should be.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// Placement id.
    pub placement_id: i64,
    /// What differs.
    pub detail: String,
}

/// What the integrity check found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IntegrityReport {
    /// Plans checked.
    pub checked: usize,
    /// Plans whose product or hash does not match.
    pub mismatches: Vec<Mismatch>,
}

impl Service {
    /// The stereo pairs a plan depends on beyond its sources': its pixel target's.
    fn target_pairs(rec: &PlacementRecord) -> Vec<i64> {
        rec.stereo_pair_id.into_iter().collect()
    }

    /// The uplink product of a stored plan, rebuilt from its row, and the versions it
    /// names (with what is current now).
    ///
    /// # Errors
    /// Internal when the plan or a referenced row is unreadable.
    pub async fn rebuild_product(
        &self,
        rec: &PlacementRecord,
    ) -> Result<(Product, PlanVersions), Problem> {
        let plan: PlanDoc = serde_json::from_str(&rec.plan_json).map_err(|e| internal(&e))?;
        let rover = self.store.rover_by_id(rec.rover_id).await?;
        let pairs = Self::target_pairs(rec);
        let sources = source_ids(&plan);
        let versions = self
            .store
            .plan_versions(
                rec.rover_id,
                &Currency {
                    arm_model_id: rec.arm_model_id,
                    stereo_pair_ids: &pairs,
                    source_correction_ids: &sources,
                },
            )
            .await?;
        let product = freeze(&content(rec, &rover.name, &plan, &versions))?;
        Ok((product, versions))
    }

    /// The frozen uplink product of an approved (or later) plan: the bytes and their hash.
    ///
    /// # Errors
    /// Not found for an unknown placement; conflict `not-approved` when it has no frozen
    /// product.
    pub async fn uplink_product(&self, id: i64) -> Result<Product, Problem> {
        let rec = self.store.placement(id).await?;
        match (rec.uplink_product, rec.content_sha256) {
            (Some(json), Some(sha256)) => Ok(Product { json, sha256 }),
            _ => Err(Problem::new(
                Category::Conflict,
                "not-approved",
                "No uplink product",
                format!(
                    "placement {id} is {}: a product is frozen only when a plan is approved",
                    rec.status
                ),
            )),
        }
    }

    /// Check frozen plans: the stored product hashes to the stored hash, and the product
    /// rebuilt from the plan row is the stored product, byte for byte. With `all`, every
    /// plan ever approved (`epec check`); otherwise the approved and uplinked ones, those
    /// that can still fly (`/readyz`, whose work then stays with the live plans).
    ///
    /// # Errors
    /// From the database.
    pub async fn check_integrity(&self, all: bool) -> Result<IntegrityReport, Problem> {
        let rows = self.store.frozen_placements(all).await?;
        let mut mismatches = Vec::new();
        for rec in &rows {
            let id = rec.id;
            let (Some(stored), Some(hash)) = (&rec.uplink_product, &rec.content_sha256) else {
                mismatches.push(Mismatch {
                    placement_id: id,
                    detail: format!(
                        "placement {id} is {} but has no frozen product (approved before products were frozen?)",
                        rec.status
                    ),
                });
                continue;
            };
            let of_stored = sha256_hex(stored.as_bytes());
            if &of_stored != hash {
                mismatches.push(Mismatch {
                    placement_id: id,
                    detail: format!(
                        "the stored product hashes to {of_stored}, but the approval recorded {hash}"
                    ),
                });
                continue;
            }
            match self.rebuild_product(rec).await {
                Ok((p, _)) if &p.json == stored => {}
                Ok((p, _)) => mismatches.push(Mismatch {
                    placement_id: id,
                    detail: format!(
                        "the plan row now yields a product hashing to {}, but the approval froze {hash}",
                        p.sha256
                    ),
                }),
                Err(e) => mismatches.push(Mismatch {
                    placement_id: id,
                    detail: format!("the plan cannot be rebuilt: {}", e.detail),
                }),
            }
        }
        Ok(IntegrityReport {
            checked: rows.len(),
            mismatches,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_json_follows_rfc_8785() {
        // RFC 8785 §3.2.2.3 (numbers as ECMAScript prints them) and §3.2.3 (members
        // sorted by their UTF-16 code units), with the RFC's own examples of numbers.
        let v = json!({"b": [1e21, 1e-7, 0.000001, 1.0, -0.0, 4.5, 2.0e-3],
                       "a": {"z": true, "\u{20ac}": "€", "\r": null}, "A": "x"});
        let p = freeze(&v).expect("canonical");
        assert_eq!(
            p.json,
            "{\"A\":\"x\",\"a\":{\"\\r\":null,\"z\":true,\"€\":\"€\"},\"b\":[1e+21,1e-7,0.000001,1,0,4.5,0.002]}"
        );
        // The hash is of exactly those bytes (SHA-256 of "abc", FIPS 180-2 B.1).
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(p.sha256, sha256_hex(p.json.as_bytes()));
    }

    #[test]
    fn the_same_content_in_another_member_order_freezes_to_the_same_bytes() {
        let a: Value = serde_json::from_str(r#"{"x": 1.5, "y": [1, 2], "z": {"b": 1, "a": 2}}"#)
            .expect("json");
        let b: Value = serde_json::from_str(r#"{"z": {"a": 2, "b": 1}, "y": [1, 2], "x": 1.50}"#)
            .expect("json");
        assert_eq!(freeze(&a).expect("a"), freeze(&b).expect("b"));
    }
}
