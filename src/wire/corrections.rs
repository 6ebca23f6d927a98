//! The correction history: its query, its items and pages.

use super::*;
use nalgebra::Vector3;

/// Query of `GET /v1/rovers/{rover}/corrections`.
#[derive(
    Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema, utoipa::IntoParams,
)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CorrectionsQuery {
    /// `X,Y,Z` in metres: only vectors anchored within `radius_m` of it.
    pub near: Option<String>,
    /// Radius for `near`, metres (required with it).
    pub radius_m: Option<f64>,
    /// First sol, inclusive.
    pub sol_min: Option<i64>,
    /// Last sol, inclusive.
    pub sol_max: Option<i64>,
    /// Page size, 1–1000 (default 100).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Only vectors that may be applied.
    pub accepted_only: Option<bool>,
    /// `json` (default: one page), or an export of the whole filtered history from
    /// `cursor` on: `csv` (as `Accept: text/csv` asks) or `jsonl` (one JSON object a
    /// line). An export takes no `limit`.
    pub format: Option<String>,
}

/// A correction vector in the history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CorrectionItem {
    /// Correction id.
    pub id: i64,
    /// Sol of its observation.
    pub sol: i64,
    /// Anchor (`p_vis`), metres.
    #[schema(min_items = 3, max_items = 3)]
    pub location_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub correction_norm_m: f64,
    /// Whether it may be applied.
    pub accepted: bool,
    /// Source observation.
    pub observation_id: i64,
    /// Arm-model version it was computed with.
    pub arm_model_version: i64,
    /// Stereo pair and version.
    pub stereo_pair: VersionRef,
    /// 5 cm workspace-cell key.
    pub cell_key: i64,
    /// Distance from `near`, metres (with `near` only).
    pub distance_m: Option<f64>,
    /// Gravity direction in the rover frame when its images were taken (null when not
    /// given).
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Covariance of the correction, m² (stereo from the pair's pixel σ, plus kinematics
    /// from the arm model's joint-reading σ; null for vectors stored before covariances
    /// were kept).
    #[serde(default)]
    pub covariance_m2: Option<[[f64; 3]; 3]>,
    /// Standard deviations along the covariance's principal axes, largest first, m.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub sigma_m: Option<[f64; 3]>,
    /// For a full-pose vector: its pose correction (null for a point vector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_correction: Option<PoseCorrectionDto>,
    /// RFC 3339.
    pub created_at: String,
}

/// A page of correction history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CorrectionPage {
    /// The vectors, by id.
    pub items: Vec<CorrectionItem>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// The wire form of a page of correction history; `near` gives each item its distance.
/// The CLI's `epec history` prints the same.
pub fn correction_page(
    items: Vec<crate::store::CorrectionRecord>,
    next: Option<i64>,
    near: Option<[f64; 3]>,
) -> CorrectionPage {
    let near = near.map(Vector3::from);
    let items = items
        .into_iter()
        .map(|c| {
            // One eigendecomposition gives both the matrix and its axes.
            let covariance = c
                .covariance_m2
                .as_ref()
                .map(crate::service::observations::covariance_view);
            CorrectionItem {
                covariance_m2: covariance.map(|v| v.0),
                sigma_m: covariance.map(|v| v.1),
                pose_correction: crate::service::observations::stored_pose_correction(&c),
                distance_m: near.map(|p| (Vector3::from(c.location_m) - p).norm()),
                id: c.id,
                sol: c.sol,
                location_m: c.location_m,
                correction_m: c.correction_m,
                correction_norm_m: c.norm_m,
                accepted: c.accepted,
                observation_id: c.observation_id,
                arm_model_version: c.arm_model_version,
                stereo_pair: VersionRef {
                    name: c.stereo_pair_name,
                    version: c.stereo_pair_version,
                },
                cell_key: c.cell_key,
                gravity_rover: c.gravity_rover,
                created_at: c.created_at,
            }
        })
        .collect();
    CorrectionPage {
        items,
        next_cursor: next.map(|n| n.to_string()),
    }
}

impl CorrectionPage {
    /// The page as JSON: the bytes `serde_json::to_vec` writes, by a writer that copies
    /// each key as a literal instead of escaping it again for every item. A `near` page
    /// of 20 vectors spent about a sixth of its server instructions escaping keys
    /// (callgrind under `benches/load.sh`'s query), and this is the history's hot path.
    /// Values still go through `serde_json`, so numbers and strings read exactly as
    /// before; `tests` compares the two writers byte for byte.
    pub fn to_json_bytes(&self) -> Vec<u8> {
        // About 760 bytes an item with a covariance.
        let mut out = Vec::with_capacity(64 + 800 * self.items.len());
        out.extend_from_slice(b"{\"items\":[");
        for (i, item) in self.items.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            item.write_json(&mut out);
        }
        out.extend_from_slice(b"],\"next_cursor\":");
        value(&mut out, &self.next_cursor);
        out.push(b'}');
        out
    }
}

/// `v` as `serde_json` writes it, appended to `out`. Writing to a `Vec` cannot fail, and
/// these values (numbers, strings, arrays of numbers, and the pose correction) have no
/// map with non-string keys, the one way serializing them could.
fn value(out: &mut Vec<u8>, v: &impl Serialize) {
    if serde_json::to_writer(&mut *out, v).is_err() {
        out.extend_from_slice(b"null");
    }
}

impl CorrectionItem {
    fn write_json(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(b"{\"id\":");
        value(out, &self.id);
        out.extend_from_slice(b",\"sol\":");
        value(out, &self.sol);
        out.extend_from_slice(b",\"location_m\":");
        value(out, &self.location_m);
        out.extend_from_slice(b",\"correction_m\":");
        value(out, &self.correction_m);
        out.extend_from_slice(b",\"correction_norm_m\":");
        value(out, &self.correction_norm_m);
        out.extend_from_slice(if self.accepted {
            b",\"accepted\":true"
        } else {
            b",\"accepted\":false"
        });
        out.extend_from_slice(b",\"observation_id\":");
        value(out, &self.observation_id);
        out.extend_from_slice(b",\"arm_model_version\":");
        value(out, &self.arm_model_version);
        out.extend_from_slice(b",\"stereo_pair\":{\"name\":");
        value(out, &self.stereo_pair.name);
        out.extend_from_slice(b",\"version\":");
        value(out, &self.stereo_pair.version);
        out.extend_from_slice(b"},\"cell_key\":");
        value(out, &self.cell_key);
        out.extend_from_slice(b",\"distance_m\":");
        value(out, &self.distance_m);
        out.extend_from_slice(b",\"gravity_rover\":");
        value(out, &self.gravity_rover);
        out.extend_from_slice(b",\"covariance_m2\":");
        value(out, &self.covariance_m2);
        out.extend_from_slice(b",\"sigma_m\":");
        value(out, &self.sigma_m);
        if let Some(p) = &self.pose_correction {
            out.extend_from_slice(b",\"pose_correction\":");
            value(out, p);
        }
        out.extend_from_slice(b",\"created_at\":");
        value(out, &self.created_at);
        out.push(b'}');
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn float(rng: &mut rand::rngs::StdRng) -> f64 {
        match rng.random_range(0..10) {
            0 => 0.0,
            1 => -0.0,
            2 => f64::NAN,
            3 => f64::INFINITY,
            4 => 1e-300 * rng.random::<f64>(),
            5 => 1e300 * rng.random::<f64>(),
            6 => f64::from(rng.random_range(-1000..1000)),
            _ => rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-12..4)),
        }
    }

    fn three(rng: &mut rand::rngs::StdRng) -> [f64; 3] {
        [float(rng), float(rng), float(rng)]
    }

    fn item(rng: &mut rand::rngs::StdRng) -> CorrectionItem {
        let some = |rng: &mut rand::rngs::StdRng| rng.random_bool(0.5);
        let text = |rng: &mut rand::rngs::StdRng| -> String {
            let pool = [
                "front_hazcam",
                "a\"b\\c",
                "tab\there",
                "é ü \u{1}\u{1f}",
                "",
                "2026-12-24T00:17:07.949Z",
            ];
            pool[rng.random_range(0..pool.len())].to_string()
        };
        CorrectionItem {
            id: rng.random(),
            sol: rng.random_range(-5..100_000),
            location_m: three(rng),
            correction_m: three(rng),
            correction_norm_m: float(rng),
            accepted: some(rng),
            observation_id: rng.random(),
            arm_model_version: rng.random_range(1..10),
            stereo_pair: VersionRef {
                name: text(rng),
                version: rng.random(),
            },
            cell_key: rng.random(),
            distance_m: some(rng).then(|| float(rng)),
            gravity_rover: some(rng).then(|| three(rng)),
            covariance_m2: some(rng).then(|| [three(rng), three(rng), three(rng)]),
            sigma_m: some(rng).then(|| three(rng)),
            pose_correction: some(rng).then(|| PoseCorrectionDto {
                rotation: [three(rng), three(rng), three(rng)],
                translation_m: three(rng),
                pointing_correction_rad: [float(rng), float(rng)],
                angle_rad: float(rng),
            }),
            created_at: text(rng),
        }
    }

    #[test]
    fn a_page_is_written_byte_for_byte_as_serde_json_writes_it() {
        // Every optional field absent and present, non-finite numbers (null), extreme
        // exponents, and strings that need escaping, over 500 random pages of 0–30 items.
        let mut rng = rand::rngs::StdRng::seed_from_u64(25);
        let mut items_seen = 0;
        for _ in 0..500 {
            let n = rng.random_range(0..30);
            let page = CorrectionPage {
                items: (0..n).map(|_| item(&mut rng)).collect(),
                next_cursor: rng
                    .random_bool(0.5)
                    .then(|| rng.random::<i64>().to_string()),
            };
            items_seen += page.items.len();
            let expected = serde_json::to_vec(&page).expect("serde_json");
            assert_eq!(
                String::from_utf8(page.to_json_bytes()).expect("utf-8"),
                String::from_utf8(expected).expect("utf-8")
            );
        }
        // 500 pages of 0–29 items average 14.5: far fewer would mean the loop tested
        // little.
        assert!(items_seen > 5000, "{items_seen} items");
    }
}
