//! Correction vectors keyed by workspace location: an R*Tree over their anchors and an
//! integer cell key per 5 cm cell.

use sqlx::FromRow;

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
}

#[derive(FromRow)]
struct CorrectionRow {
    id: i64,
    rover_id: i64,
    observation_id: i64,
    sol: i64,
    arm_model_id: i64,
    stereo_pair_id: i64,
    x_m: f64,
    y_m: f64,
    z_m: f64,
    cx_m: f64,
    cy_m: f64,
    cz_m: f64,
    norm_m: f64,
    cell_key: i64,
    accepted: i64,
    created_at: String,
    arm_model_version: i64,
    stereo_pair_name: String,
    stereo_pair_version: i64,
}

impl From<CorrectionRow> for CorrectionRecord {
    fn from(r: CorrectionRow) -> Self {
        CorrectionRecord {
            id: r.id,
            rover_id: r.rover_id,
            observation_id: r.observation_id,
            sol: r.sol,
            arm_model_id: r.arm_model_id,
            stereo_pair_id: r.stereo_pair_id,
            location_m: [r.x_m, r.y_m, r.z_m],
            correction_m: [r.cx_m, r.cy_m, r.cz_m],
            norm_m: r.norm_m,
            cell_key: r.cell_key,
            accepted: r.accepted != 0,
            created_at: r.created_at,
            arm_model_version: r.arm_model_version,
            stereo_pair_name: r.stereo_pair_name,
            stereo_pair_version: r.stereo_pair_version,
        }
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
        let sql = if q.near.is_some() {
            "SELECT c.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
             FROM corrections_rtree r
             JOIN corrections c ON c.id = r.id
             JOIN arm_models a ON a.id = c.arm_model_id
             JOIN stereo_pairs s ON s.id = c.stereo_pair_id
             WHERE +c.rover_id = ?1 AND ?2 = 1
               AND r.min_x <= ?3 + ?6 AND r.max_x >= ?3 - ?6
               AND r.min_y <= ?4 + ?6 AND r.max_y >= ?4 - ?6
               AND r.min_z <= ?5 + ?6 AND r.max_z >= ?5 - ?6
               AND (c.x_m - ?3) * (c.x_m - ?3) + (c.y_m - ?4) * (c.y_m - ?4) + (c.z_m - ?5) * (c.z_m - ?5) <= ?6 * ?6
               AND (?7 IS NULL OR c.arm_model_id = ?7)
               AND (?8 = 0 OR c.accepted = 1)
               AND (?9 IS NULL OR c.sol >= ?9)
               AND (?10 IS NULL OR c.sol <= ?10)
               AND (?11 IS NULL OR c.id > ?11)
             ORDER BY c.id
             LIMIT ?12"
        } else {
            "SELECT c.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
             FROM corrections c
             JOIN arm_models a ON a.id = c.arm_model_id
             JOIN stereo_pairs s ON s.id = c.stereo_pair_id
             WHERE c.rover_id = ?1 AND ?2 = 0 AND ?3 = ?3 AND ?4 = ?4 AND ?5 = ?5 AND ?6 = ?6
               AND (?7 IS NULL OR c.arm_model_id = ?7)
               AND (?8 = 0 OR c.accepted = 1)
               AND (?9 IS NULL OR c.sol >= ?9)
               AND (?10 IS NULL OR c.sol <= ?10)
               AND (?11 IS NULL OR c.id > ?11)
             ORDER BY c.id
             LIMIT ?12"
        };
        let rows = sqlx::query_as::<_, CorrectionRow>(sql)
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
        .fetch_all(&self.pool)
        .await?;
        let mut items: Vec<CorrectionRecord> = rows.into_iter().map(Into::into).collect();
        let next = if items.len() as i64 > limit {
            items.truncate(limit as usize);
            items.last().map(|c| c.id)
        } else {
            None
        };
        Ok((items, next))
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
            let rows = sqlx::query_as::<_, CorrectionRow>(
                // Driven from the R*Tree; the unary + keeps SQLite from scanning the
                // rover's whole index instead (54x slower at 40,000 vectors).
                "SELECT c.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
                 FROM corrections_rtree r
                 JOIN corrections c ON c.id = r.id
                 JOIN arm_models a ON a.id = c.arm_model_id
                 JOIN stereo_pairs s ON s.id = c.stereo_pair_id
                 WHERE r.min_x <= ?1 + ?4 AND r.max_x >= ?1 - ?4
                   AND r.min_y <= ?2 + ?4 AND r.max_y >= ?2 - ?4
                   AND r.min_z <= ?3 + ?4 AND r.max_z >= ?3 - ?4
                   AND +c.rover_id = ?5 AND +c.arm_model_id = ?6 AND c.accepted = 1
                   AND (c.x_m - ?1) * (c.x_m - ?1) + (c.y_m - ?2) * (c.y_m - ?2) + (c.z_m - ?3) * (c.z_m - ?3) <= ?4 * ?4
                 ORDER BY (c.x_m - ?1) * (c.x_m - ?1) + (c.y_m - ?2) * (c.y_m - ?2) + (c.z_m - ?3) * (c.z_m - ?3), c.sol DESC, c.id DESC
                 LIMIT ?7",
            )
            .bind(point[0])
            .bind(point[1])
            .bind(point[2])
            .bind(radius)
            .bind(rover_id)
            .bind(arm_model_id)
            .bind(k)
            .fetch_all(&self.pool)
            .await?;
            if rows.len() as i64 >= k || radius >= max_radius_m {
                return Ok(rows
                    .into_iter()
                    .map(|r| {
                        let c = CorrectionRecord::from(r);
                        let d = ((c.location_m[0] - point[0]).powi(2) + (c.location_m[1] - point[1]).powi(2) + (c.location_m[2] - point[2]).powi(2)).sqrt();
                        (c, d)
                    })
                    .collect());
            }
            radius *= 2.0;
        }
    }

    /// A correction by id.
    ///
    /// # Errors
    /// [`StoreError::NotFound`].
    pub async fn correction(&self, id: i64) -> Result<CorrectionRecord, StoreError> {
        sqlx::query_as::<_, CorrectionRow>(
            "SELECT c.*, a.version AS arm_model_version, s.name AS stereo_pair_name, s.version AS stereo_pair_version
             FROM corrections c JOIN arm_models a ON a.id = c.arm_model_id JOIN stereo_pairs s ON s.id = c.stereo_pair_id
             WHERE c.id = ?",
        )
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(Into::into)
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
