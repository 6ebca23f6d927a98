//! Correction vectors keyed by workspace location: an R*Tree over their anchors and an
//! integer cell key per 5 cm cell.

use super::{Store, StoreError};

/// Edge of a workspace cell, metres.
pub const CELL_SIZE_M: f64 = 0.05;

/// The integer key of the 5 cm cell containing `p`: each axis index `floor(p/0.05)` is
/// offset by 2²⁰ and packed into 21 bits, x highest (`(ix << 42) | (iy << 21) | iz`), which
/// covers ±52 km per axis. Neighbouring cells differ by 1 in z, 2²¹ in y and 2⁴² in x.
pub fn cell_key(p: &[f64; 3]) -> i64 {
    const OFFSET: i64 = 1 << 20;
    const MASK: i64 = (1 << 21) - 1;
    let idx = |v: f64| (((v / CELL_SIZE_M).floor() as i64) + OFFSET).clamp(0, MASK);
    (idx(p[0]) << 42) | (idx(p[1]) << 21) | idx(p[2])
}

/// A stored correction vector.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionRecord {
    /// Row id.
    pub id: i64,
    /// Rover row id.
    pub rover_id: i64,
    /// Source observation.
    pub observation_id: i64,
    /// Sol of the observation.
    pub sol: i64,
    /// Arm-model row used.
    pub arm_model_id: i64,
    /// Stereo-pair row used.
    pub stereo_pair_id: i64,
    /// Anchor (`p_vis`), metres.
    pub location_m: [f64; 3],
    /// `p_kin − p_vis`, metres.
    pub correction_m: [f64; 3],
    /// Its length, metres.
    pub norm_m: f64,
    /// 5 cm cell key.
    pub cell_key: i64,
    /// Whether it may be applied.
    pub accepted: bool,
    /// RFC 3339.
    pub created_at: String,
    /// Version number of its arm model.
    pub arm_model_version: i64,
    /// Name of its stereo pair.
    pub stereo_pair_name: String,
    /// Version of its stereo pair.
    pub stereo_pair_version: i64,
    /// Gravity direction in the rover frame when its images were taken, when known.
    pub gravity_rover: Option<[f64; 3]>,
    /// The fiducial (tool frame) it was measured with.
    pub fiducial: String,
    /// For a full-pose observation: the rotation and pointing of its pose correction.
    pub pose_correction: Option<PoseCorrectionRecord>,
    /// Its covariance, m², upper triangle `xx, xy, xz, yy, yz, zz` (none for vectors
    /// stored before covariances were kept).
    pub covariance_m2: Option<[f64; 6]>,
}

/// The rotation part of a full-pose correction, as stored with its vector (the
/// translation is the vector itself).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseCorrectionRecord {
    /// `R_kin·R_visᵀ`, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Azimuth and elevation of the fiducial's z-axis, kinematic minus seen, radians.
    pub pointing_correction_rad: [f64; 2],
}

impl PoseCorrectionRecord {
    /// The stored text (JSON; shortest round-trip digits, so exact).
    ///
    /// # Errors
    /// [`StoreError::Corrupt`] for a non-finite value, which JSON cannot hold.
    pub fn to_json(&self) -> Result<String, StoreError> {
        serde_json::to_string(self)
            .map_err(|e| StoreError::Corrupt(format!("pose correction: {e}")))
    }

    /// Read the stored text.
    ///
    /// # Errors
    /// [`StoreError::Corrupt`].
    pub fn from_json(text: &str) -> Result<Self, StoreError> {
        serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("pose correction: {e}")))
    }
}

/// Each selected correction packed into one text field: integers as decimals, reals with
/// `printf('%!.17g')` (17 significant digits round-trip an f64 exactly; checked by
/// `tests/it/store.rs`), fields separated by U+001F and rows by U+001E. sqlx-sqlite hands
/// every result row from its worker thread to the async side separately, so one packed row
/// per query instead of one per vector makes the history pages and the start-up index load
/// several times faster. (`near` and nearest lookups of the running service are answered
/// from its in-memory spatial index, not from here; the R*Tree queries below stay for the
/// store's own tests and tools.) The stereo-pair name comes last and may not hold control
/// characters. The gravity components come before it, each empty when unknown (`printf`
/// would print a null as `0.0`), then the fiducial in hexadecimal (a tool name may hold
/// any character), then the pose correction's JSON (empty for a point vector; JSON of
/// numbers holds no control characters), then the six covariance entries (each empty when
/// unknown).
const PACKED_ROW: &str = "c.id || char(31) || c.rover_id || char(31) || c.observation_id || char(31) || c.sol
    || char(31) || c.arm_model_id || char(31) || c.stereo_pair_id
    || char(31) || printf('%!.17g', c.x_m) || char(31) || printf('%!.17g', c.y_m) || char(31) || printf('%!.17g', c.z_m)
    || char(31) || printf('%!.17g', c.cx_m) || char(31) || printf('%!.17g', c.cy_m) || char(31) || printf('%!.17g', c.cz_m)
    || char(31) || printf('%!.17g', c.norm_m) || char(31) || c.cell_key || char(31) || c.accepted || char(31) || c.created_at
    || char(31) || a.version || char(31) || s.version
    || char(31) || CASE WHEN c.gravity_x_rover IS NULL THEN '' ELSE printf('%!.17g', c.gravity_x_rover) END || char(31) || CASE WHEN c.gravity_y_rover IS NULL THEN '' ELSE printf('%!.17g', c.gravity_y_rover) END
    || char(31) || CASE WHEN c.gravity_z_rover IS NULL THEN '' ELSE printf('%!.17g', c.gravity_z_rover) END
    || char(31) || hex(ifnull(c.fiducial, '')) || char(31) || ifnull(c.pose_correction_json, '')
    || char(31) || CASE WHEN c.cov_xx_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_xx_m2) END
    || char(31) || CASE WHEN c.cov_xy_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_xy_m2) END
    || char(31) || CASE WHEN c.cov_xz_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_xz_m2) END
    || char(31) || CASE WHEN c.cov_yy_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_yy_m2) END
    || char(31) || CASE WHEN c.cov_yz_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_yz_m2) END
    || char(31) || CASE WHEN c.cov_zz_m2 IS NULL THEN '' ELSE printf('%!.17g', c.cov_zz_m2) END
    || char(31) || s.name";

/// The model tables every correction query joins to `c`.
const JOIN_MODELS: &str =
    "JOIN arm_models a ON a.id = c.arm_model_id JOIN stereo_pairs s ON s.id = c.stereo_pair_id";

fn corrupt(what: &str) -> StoreError {
    StoreError::Corrupt(format!("packed correction row: {what}"))
}

/// Text from SQLite's `hex()` of it (upper-case digits, two per UTF-8 byte).
fn unhex(h: &str) -> Option<String> {
    let b = h.as_bytes();
    if !b.len().is_multiple_of(2) {
        return None;
    }
    let digit = |c: u8| (c as char).to_digit(16);
    let bytes: Option<Vec<u8>> = b
        .chunks(2)
        .map(|p| Some((digit(p[0])? * 16 + digit(p[1])?) as u8))
        .collect();
    String::from_utf8(bytes?).ok()
}

fn parse_packed(text: Option<String>) -> Result<Vec<CorrectionRecord>, StoreError> {
    let Some(text) = text else {
        return Ok(Vec::new());
    };
    text.split('\u{1e}')
        .map(|row| {
            let f: Vec<&str> = row.split('\u{1f}').collect();
            if f.len() != 30 {
                return Err(corrupt(&format!("{} fields", f.len())));
            }
            let int = |i: usize| {
                f[i].parse::<i64>()
                    .map_err(|_| corrupt(&format!("field {i} = {:?}", f[i])))
            };
            let real = |i: usize| {
                f[i].parse::<f64>()
                    .map_err(|_| corrupt(&format!("field {i} = {:?}", f[i])))
            };
            Ok(CorrectionRecord {
                id: int(0)?,
                rover_id: int(1)?,
                observation_id: int(2)?,
                sol: int(3)?,
                arm_model_id: int(4)?,
                stereo_pair_id: int(5)?,
                location_m: [real(6)?, real(7)?, real(8)?],
                correction_m: [real(9)?, real(10)?, real(11)?],
                norm_m: real(12)?,
                cell_key: int(13)?,
                accepted: int(14)? != 0,
                created_at: f[15].to_string(),
                arm_model_version: int(16)?,
                stereo_pair_version: int(17)?,
                gravity_rover: match (f[18], f[19], f[20]) {
                    ("", "", "") => None,
                    _ => Some([real(18)?, real(19)?, real(20)?]),
                },
                fiducial: unhex(f[21]).ok_or_else(|| corrupt("fiducial"))?,
                pose_correction: match f[22] {
                    "" => None,
                    text => Some(PoseCorrectionRecord::from_json(text)?),
                },
                covariance_m2: if f[23..29].iter().all(|x| x.is_empty()) {
                    None
                } else {
                    Some([
                        real(23)?,
                        real(24)?,
                        real(25)?,
                        real(26)?,
                        real(27)?,
                        real(28)?,
                    ])
                },
                stereo_pair_name: f[29].to_string(),
            })
        })
        .collect()
}

row_struct! {
    /// The stereo quality of a vector's observation, for exports.
    #[derive(Debug, Clone, PartialEq)]
    pub struct ObservationQuality {
        /// Observation id.
        pub id: i64,
        /// Stereo ray gap, metres.
        pub ray_gap_m: f64,
        /// Angle between the rays, radians.
        pub convergence_angle_rad: f64,
        /// Predicted position σ, metres.
        pub predicted_sigma_m: f64,
        /// Reprojection residual, left image, pixels.
        pub reprojection_left_px: f64,
        /// Reprojection residual, right image, pixels.
        pub reprojection_right_px: f64,
        /// Quality flags as stored (JSON).
        pub flags_json: String,
    }
}

/// A correction-history query.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CorrectionQuery {
    /// Rover row id.
    pub rover_id: i64,
    /// Only vectors anchored within `radius_m` of this point.
    pub near: Option<([f64; 3], f64)>,
    /// Only vectors computed with this arm-model row.
    pub arm_model_id: Option<i64>,
    /// Only accepted vectors.
    pub accepted_only: bool,
    /// Sol range, inclusive.
    pub sol_min: Option<i64>,
    /// Sol range, inclusive.
    pub sol_max: Option<i64>,
    /// Only ids greater than this (the cursor).
    pub after_id: Option<i64>,
    /// At most this many.
    pub limit: i64,
}

impl Store {
    /// Corrections matching `q`, by id; `next_cursor` is the last id when more may follow.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn corrections(
        &self,
        q: &CorrectionQuery,
    ) -> Result<(Vec<CorrectionRecord>, Option<i64>), StoreError> {
        let limit = q.limit.max(1);
        let (center, radius) = q.near.unwrap_or(([0.0; 3], -1.0));
        let near = i64::from(q.near.is_some());
        // With `near`, the R*Tree drives the query (see `nearest_corrections`).
        let filters = "AND (?7 IS NULL OR c.arm_model_id = ?7)
               AND (?8 = 0 OR c.accepted = 1)
               AND (?9 IS NULL OR c.sol >= ?9)
               AND (?10 IS NULL OR c.sol <= ?10)
               AND (?11 IS NULL OR c.id > ?11)";
        let inner = if q.near.is_some() {
            format!(
                "SELECT {PACKED_ROW} AS row, c.id AS id FROM corrections_rtree r JOIN corrections c ON c.id = r.id {JOIN_MODELS}
                 WHERE +c.rover_id = ?1 AND ?2 = 1
                   AND r.min_x <= ?3 + ?6 AND r.max_x >= ?3 - ?6
                   AND r.min_y <= ?4 + ?6 AND r.max_y >= ?4 - ?6
                   AND r.min_z <= ?5 + ?6 AND r.max_z >= ?5 - ?6
                   AND (c.x_m - ?3) * (c.x_m - ?3) + (c.y_m - ?4) * (c.y_m - ?4) + (c.z_m - ?5) * (c.z_m - ?5) <= ?6 * ?6
                   {filters}
                 ORDER BY c.id LIMIT ?12"
            )
        } else {
            // Walk the primary key from the cursor; the unary + keeps SQLite from using the
            // rover index and sorting every page (6.5 s to load 100,000 vectors, against 1 s).
            format!(
                "SELECT {PACKED_ROW} AS row, c.id AS id FROM corrections c {JOIN_MODELS}
                 WHERE +c.rover_id = ?1 AND ?2 = 0 AND ?3 = ?3 AND ?4 = ?4 AND ?5 = ?5 AND ?6 = ?6
                   {filters}
                 ORDER BY c.id LIMIT ?12"
            )
        };
        let sql = format!("SELECT group_concat(row, char(30) ORDER BY id) FROM ({inner})");
        let packed: Option<String> = sqlx::query_scalar(&sql)
            .bind(q.rover_id)
            .bind(near)
            .bind(center[0])
            .bind(center[1])
            .bind(center[2])
            .bind(radius)
            .bind(q.arm_model_id)
            .bind(i64::from(q.accepted_only))
            .bind(q.sol_min)
            .bind(q.sol_max)
            .bind(q.after_id)
            .bind(limit + 1)
            .fetch_one(&self.pool)
            .await?;
        Ok(super::split_page(parse_packed(packed)?, limit, |c| c.id))
    }

    /// The `k` corrections nearest `point` within `max_radius_m` (nearest first; equal
    /// distances go to the latest sol, then the latest id). The search starts at 1/16 of
    /// the radius and doubles: once `k` vectors lie within radius r nothing outside r can be
    /// nearer, so the answer is exact while dense stores read only a few rows.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn nearest_corrections(
        &self,
        rover_id: i64,
        arm_model_id: i64,
        point: &[f64; 3],
        max_radius_m: f64,
        k: usize,
    ) -> Result<Vec<(CorrectionRecord, f64)>, StoreError> {
        let k = k.max(1) as i64;
        let mut radius = max_radius_m / 16.0;
        loop {
            radius = radius.min(max_radius_m);
            // Driven from the R*Tree; the unary + keeps SQLite from scanning the rover's
            // whole index instead (54x slower at 40,000 vectors).
            let sql = format!(
                "SELECT group_concat(row, char(30) ORDER BY d, sol DESC, id DESC) FROM (
                   SELECT {PACKED_ROW} AS row, c.id AS id, c.sol AS sol,
                          (c.x_m - ?1) * (c.x_m - ?1) + (c.y_m - ?2) * (c.y_m - ?2) + (c.z_m - ?3) * (c.z_m - ?3) AS d
                   FROM corrections_rtree r JOIN corrections c ON c.id = r.id {JOIN_MODELS}
                   WHERE r.min_x <= ?1 + ?4 AND r.max_x >= ?1 - ?4
                     AND r.min_y <= ?2 + ?4 AND r.max_y >= ?2 - ?4
                     AND r.min_z <= ?3 + ?4 AND r.max_z >= ?3 - ?4
                     AND +c.rover_id = ?5 AND +c.arm_model_id = ?6 AND c.accepted = 1
                     AND (c.x_m - ?1) * (c.x_m - ?1) + (c.y_m - ?2) * (c.y_m - ?2) + (c.z_m - ?3) * (c.z_m - ?3) <= ?4 * ?4
                   ORDER BY d, c.sol DESC, c.id DESC
                   LIMIT ?7)"
            );
            let packed: Option<String> = sqlx::query_scalar(&sql)
                .bind(point[0])
                .bind(point[1])
                .bind(point[2])
                .bind(radius)
                .bind(rover_id)
                .bind(arm_model_id)
                .bind(k)
                .fetch_one(&self.pool)
                .await?;
            let rows = parse_packed(packed)?;
            if rows.len() as i64 >= k || radius >= max_radius_m {
                return Ok(rows
                    .into_iter()
                    .map(|c| {
                        let d = ((c.location_m[0] - point[0]).powi(2)
                            + (c.location_m[1] - point[1]).powi(2)
                            + (c.location_m[2] - point[2]).powi(2))
                        .sqrt();
                        (c, d)
                    })
                    .collect());
            }
            radius *= 2.0;
        }
    }

    /// The stereo quality of these observations, by id (ids not found are left out).
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn observation_quality(
        &self,
        observation_ids: &[i64],
    ) -> Result<Vec<ObservationQuality>, StoreError> {
        let ids = serde_json::to_string(observation_ids)
            .map_err(|e| StoreError::Corrupt(e.to_string()))?;
        Ok(sqlx::query_as::<_, ObservationQuality>(
            "SELECT id, ray_gap_m, convergence_angle_rad, predicted_sigma_m, reprojection_left_px,
                    reprojection_right_px, flags_json
             FROM observations WHERE id IN (SELECT value FROM json_each(?)) ORDER BY id",
        )
        .bind(ids)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Corrections by id, in one query (ids not found are left out), by id.
    ///
    /// # Errors
    /// [`StoreError::Sqlx`].
    pub async fn corrections_by_id(
        &self,
        ids: &[i64],
    ) -> Result<Vec<CorrectionRecord>, StoreError> {
        if ids.is_empty() {
            return Ok(Vec::new());
        }
        let ids = serde_json::to_string(ids).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        let sql = format!(
            "SELECT group_concat(row, char(30) ORDER BY id) FROM (
               SELECT {PACKED_ROW} AS row, c.id AS id FROM corrections c {JOIN_MODELS}
               WHERE c.id IN (SELECT value FROM json_each(?)))"
        );
        let packed: Option<String> = sqlx::query_scalar(&sql)
            .bind(ids)
            .fetch_one(&self.pool)
            .await?;
        parse_packed(packed)
    }

    /// A correction by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn correction(&self, id: i64) -> Result<CorrectionRecord, StoreError> {
        let sql = format!("SELECT {PACKED_ROW} FROM corrections c {JOIN_MODELS} WHERE c.id = ?");
        let packed: Option<String> = sqlx::query_scalar(&sql)
            .bind(id)
            .fetch_optional(&self.pool)
            .await?;
        parse_packed(packed)?
            .pop()
            .ok_or_else(|| StoreError::NotFound(format!("correction {id}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_keys_step_by_one_cell_per_axis() {
        let base = cell_key(&[1.01, -0.02, 0.26]);
        assert_eq!(cell_key(&[1.04, -0.001, 0.29]), base, "same 5 cm cell");
        assert_eq!(cell_key(&[1.01, -0.02, 0.31]) - base, 1);
        assert_eq!(cell_key(&[1.01, 0.01, 0.26]) - base, 1 << 21);
        assert_eq!(cell_key(&[1.06, -0.02, 0.26]) - base, 1 << 42);
    }
}
