//! Placements, their transitions and verifications.

use super::*;

/// `POST /v1/rovers/{rover}/placements`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlacementRequest {
    /// Sol the plan is made on.
    pub sol: i64,
    /// Instrument to place.
    pub tool: String,
    /// The designated target.
    pub target: TargetInput,
    /// `nearest` (default), `idw`, `none`, or `cached` with `cached_correction_id`.
    #[serde(default)]
    pub policy: Option<String>,
    /// Reuse radius, metres (default 0.10).
    #[serde(default)]
    pub max_distance_m: Option<f64>,
    /// Neighbours for `idw` (default 4).
    #[serde(default)]
    pub k: Option<usize>,
    /// Accuracy the placement must reach, metres (default 0.001).
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// Who proposes it (or the `X-Epec-Actor` header).
    #[serde(default)]
    pub actor: Option<String>,
    /// Why.
    #[serde(default)]
    pub comment: Option<String>,
    /// A proposed or approved placement this one replaces.
    #[serde(default)]
    pub supersedes: Option<i64>,
    /// The rover's gravity direction in the rover frame now (a unit vector): each
    /// source's angle from it is reported.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Use only vectors whose gravity direction is within this angle of `gravity_rover`,
    /// radians (0 to π; needs `gravity_rover`; vectors of unknown attitude are passed
    /// over).
    #[serde(default)]
    pub max_gravity_angle_rad: Option<f64>,
    /// With `policy` `cached`: the cached correction to apply (its mean vector, and its
    /// rotation when `apply_pointing_correction` is set).
    #[serde(default)]
    pub cached_correction_id: Option<i64>,
    /// Also correct the pointing (azimuth and elevation) with a full-pose correction's
    /// rotation: the cached correction's with `policy` `cached`, else the nearest
    /// accepted full-pose vector within `max_distance_m`. Default false (EPEC's position
    /// correction only, pointing as designated).
    #[serde(default)]
    pub apply_pointing_correction: Option<bool>,
    /// With `policy` `idw`: `distance` (default, weights 1/d) or `inverse_covariance`
    /// (matrix weights Σ⁻¹/d, so each axis leans on the vectors that measured it best;
    /// distance weights when a source has no covariance).
    #[serde(default)]
    pub idw_weighting: Option<String>,
}

/// One status change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Event {
    /// Before (null at creation).
    pub from_status: Option<String>,
    /// After.
    pub to_status: String,
    /// Who.
    pub actor: String,
    /// Sol.
    pub sol: i64,
    /// Why.
    pub comment: String,
    /// RFC 3339.
    pub at: String,
    /// SHA-256 of the uplink product this approval froze or this uplink sent (null for
    /// the other steps).
    #[serde(default)]
    pub content_sha256: Option<String>,
}

/// A verification summary in a placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VerificationSummary {
    /// Verification id.
    pub id: i64,
    /// Sol of the images.
    pub sol: i64,
    /// Final error, metres.
    pub final_error_m: f64,
    /// Tolerance, metres.
    pub tolerance_m: f64,
    /// `verified` or `needs_iteration`.
    pub status: String,
    /// Its observation.
    pub observation_id: i64,
    /// The next iteration's placement.
    pub next_placement_id: Option<i64>,
}

/// A placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlacementResponse {
    /// Placement id.
    pub id: i64,
    /// Rover name.
    pub rover: String,
    /// Sol planned.
    pub sol: i64,
    /// Tool.
    pub tool: String,
    /// `proposed`, `approved`, `uplinked`, `verified`, `needs_iteration`, `rejected` or
    /// `superseded`.
    pub status: String,
    /// 1 for a first plan.
    pub iteration: i64,
    /// The plan this one follows.
    pub previous_placement_id: Option<i64>,
    /// Arm-model version used.
    pub arm_model_version: i64,
    /// The plan.
    #[serde(flatten)]
    pub plan: PlanDoc,
    /// SHA-256 (hex) of the uplink product frozen at approval (null before approval):
    /// `GET /v1/placements/{id}/uplink-product` answers those bytes.
    #[serde(default)]
    pub content_sha256: Option<String>,
    /// Status history, oldest first.
    pub history: Vec<Event>,
    /// Verifications, oldest first.
    pub verifications: Vec<VerificationSummary>,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339.
    pub updated_at: String,
}

/// The fields of a [`PlacementResponse`] before its plan, in its order, for
/// [`PlacementResponse::to_json_bytes`].
#[derive(Serialize)]
struct ResponseHead<'a> {
    id: i64,
    rover: &'a str,
    sol: i64,
    tool: &'a str,
    status: &'a str,
    iteration: i64,
    previous_placement_id: Option<i64>,
    arm_model_version: i64,
}

/// The fields of a [`PlacementResponse`] after its plan, in its order.
#[derive(Serialize)]
struct ResponseTail<'a> {
    content_sha256: &'a Option<String>,
    history: &'a [Event],
    verifications: &'a [VerificationSummary],
    created_at: &'a str,
    updated_at: &'a str,
}

impl PlacementResponse {
    /// The response as JSON, with the plan's fields copied from `plan_json`, the stored
    /// text of the plan, instead of serialized again: the bytes `serde_json::to_vec`
    /// writes for `self` whenever `plan_json` is `serde_json::to_string(&self.plan)`,
    /// which is how a new plan is stored. Re-serializing the flattened plan was about a
    /// tenth of a new placement's server instructions (callgrind under `benches/load.sh`).
    /// `None` when `plan_json` is not a JSON object's text; the caller then serializes.
    /// `tests` compares the two writers byte for byte.
    pub fn to_json_bytes(&self, plan_json: &str) -> Option<Vec<u8>> {
        let fields = plan_json.strip_prefix('{')?.strip_suffix('}')?;
        let head = ResponseHead {
            id: self.id,
            rover: &self.rover,
            sol: self.sol,
            tool: &self.tool,
            status: &self.status,
            iteration: self.iteration,
            previous_placement_id: self.previous_placement_id,
            arm_model_version: self.arm_model_version,
        };
        let tail = ResponseTail {
            content_sha256: &self.content_sha256,
            history: &self.history,
            verifications: &self.verifications,
            created_at: &self.created_at,
            updated_at: &self.updated_at,
        };
        let mut out = Vec::with_capacity(plan_json.len() + 512);
        serde_json::to_writer(&mut out, &head).ok()?;
        // `{…}` of the head without its closing brace, then the plan's fields, then the
        // tail without its opening one.
        out.pop();
        out.push(b',');
        if !fields.trim().is_empty() {
            out.extend_from_slice(fields.as_bytes());
            out.push(b',');
        }
        let start = out.len();
        serde_json::to_writer(&mut out, &tail).ok()?;
        out.remove(start);
        Some(out)
    }
}

/// `POST /v1/placements/{id}/approve | reject | uplink`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitionRequest {
    /// Sol of the decision.
    pub sol: i64,
    /// Why.
    pub comment: String,
    /// Who (or the `X-Epec-Actor` header); required.
    #[serde(default)]
    pub actor: Option<String>,
}

/// `POST /v1/placements/{id}/verification`: the fiducial seen after the move.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VerificationRequest {
    /// Sol of the images.
    pub sol: i64,
    /// Fiducial tool-frame name.
    pub fiducial: String,
    /// Joint angles reported after the move, radians.
    pub joints_rad: Vec<f64>,
    /// Stereo pair name.
    pub stereo_pair: String,
    /// Fiducial pixel, left image `(sample, line)`; with `right_pixel`, for a point
    /// fiducial (or a fiducial's origin). Give these or `corners`.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub left_pixel: Option<[f64; 2]>,
    /// Fiducial pixel, right image.
    #[serde(default)]
    #[schema(min_items = 2, max_items = 2)]
    pub right_pixel: Option<[f64; 2]>,
    /// For a fiducial with a corner layout in the arm model: each corner's pixels, in the
    /// layout's order (in place of `left_pixel` and `right_pixel`). The service
    /// triangulates each corner and fits the fiducial's pose.
    #[serde(default)]
    #[schema(min_items = 1, max_items = 64)]
    pub corners: Option<Vec<CornerPixelsInput>>,
    /// What the fiducial detector reported (`saturation_fraction`, `contrast`, `score`):
    /// any saturated pixel in the fiducial rejects the vector (`saturated`).
    #[serde(default)]
    pub detector: Option<Detector>,
    /// The gravity direction in the rover frame when the images were taken (a unit
    /// vector; its length may differ from 1 by at most 1e-3). Arm droop changes with
    /// tilt, so placements can prefer vectors measured at a similar attitude.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub gravity_rover: Option<[f64; 3]>,
    /// Joint temperatures when the images were taken, °C by name (at most 32; −273.15
    /// to 200 °C).
    #[serde(default)]
    pub temperatures_c: Option<std::collections::BTreeMap<String, f64>>,
    /// Optional, metres. The verification is always judged against the tolerance the plan
    /// was approved with; a value other than that one is refused (422
    /// `tolerance-mismatch`) and nothing is stored.
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// Who (or the `X-Epec-Actor` header); required.
    #[serde(default)]
    pub actor: Option<String>,
    /// Comment.
    #[serde(default)]
    pub comment: Option<String>,
}

/// The outcome of a verification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VerificationResponse {
    /// Verification id.
    pub id: i64,
    /// Placement verified.
    pub placement_id: i64,
    /// `|vision-estimated tool position − target|`, metres.
    pub final_error_m: f64,
    /// `verified` or `needs_iteration`.
    pub status: String,
    /// Tolerance used, metres.
    pub tolerance_m: f64,
    /// Where the cameras see the tool, metres.
    #[schema(min_items = 3, max_items = 3)]
    pub vision_tool_position_m: [f64; 3],
    /// The verification's observation (its vector is stored).
    pub observation: ObservationResponse,
    /// The next iteration, proposed, for a miss.
    pub next_placement: Option<Box<PlacementResponse>>,
    /// Warnings.
    pub warnings: Vec<WarningDto>,
    /// Reported minus uplinked joints, radians, each the short way round. A verification
    /// whose joints differ from the plan's by more than the service's tracking tolerance
    /// (default 0.01 rad) is refused with `joints-off-plan` and stores nothing.
    pub joint_tracking_rad: Vec<f64>,
}

/// A page of a rover's placements, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlacementPage {
    /// The placements.
    pub items: Vec<PlacementResponse>,
    /// Pass as `cursor` for the next (older) page; null on the last.
    pub next_cursor: Option<String>,
}

/// Filters of the placement queue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct PlacementListQuery {
    /// Only this status: proposed, approved, uplinked, verified, needs_iteration,
    /// rejected or superseded.
    pub status: Option<String>,
    /// Only this tool.
    pub tool: Option<String>,
    /// Planned on this sol or later (0 to 1,000,000).
    #[param(minimum = 0, maximum = 1_000_000)]
    pub sol_min: Option<i64>,
    /// Planned on this sol or earlier (0 to 1,000,000).
    #[param(minimum = 0, maximum = 1_000_000)]
    pub sol_max: Option<i64>,
    /// Proposed by this token name.
    pub proposed_by: Option<String>,
    /// At most this many (1 to 100; default 50).
    #[param(minimum = 1, maximum = 100)]
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    type Rng64 = rand::rngs::StdRng;

    /// A plan as the service stores it (one from a load run), and one with pixels, a
    /// pointing correction, a locality model and several sources.
    const PLANS: [&str; 2] = [
        r#"{"target":{"position_m":[1.0136435694554775,-0.22012100257385628,0.38067265051016974],"azimuth_rad":-1.90185886835245,"elevation_rad":0.3868711794442112},"target_pixels":null,"corrected_target":{"position_m":[1.0061550636683583,-0.2241120705967394,0.38112068499190854],"azimuth_rad":-1.90185886835245,"elevation_rad":0.3868711794442112},"correction":{"vector_m":[-0.007488505787119237,-0.003991068022883126,0.00044803448173880156],"policy":"nearest","max_distance_m":0.1,"sources":[{"correction_id":49594,"distance_m":0.0032344508242963537,"sol":1049,"weight":1.0,"gravity_angle_rad":null}],"nearest_distance_m":0.0032344508242963537,"gravity_rover":null,"max_gravity_angle_rad":null,"weighting":"distance"},"joints_rad":[-0.3662023037160447,0.5857826193084782,0.9747795422108155,-0.07578853209197423,0.3883836760716535],"uncorrected_joints_rad":[-0.3517566991154286,0.5753724515412197,0.970555794684127,-0.025880093962172168,0.38739640625823846],"joint_change_rad":[-0.014445604600616058,0.01041016776725845,0.004223747526688526,-0.04990843812980206,0.0009872698134150704],"branch":"front/elbow+/wrist+","position_residual_m":7.893716934925325e-15,"pointing_residual_rad":3.81334135201407e-14,"predicted_error_m":null,"predicted_error_upper_m":null,"locality_samples":null,"reuse_distance_m":0.0032344508242963537,"tolerance_m":0.001,"pointing":{"requested":false,"applied":false,"correction_id":null,"cached_correction_id":null,"sol":null,"distance_m":null,"rotation":null,"angle_rad":null,"pointing_change_rad":[0.0,0.0]},"warnings":[{"code":"stale_correction","message":"the correction was measured on sol 1049, 151 sols before this plan; the arm or cameras may have changed"},{"code":"no_locality_model","message":"too few verifications to predict the error of this reuse"}]}"#,
        r#"{"target":{"position_m":[0.9,0.1,-0.3],"azimuth_rad":0.5,"elevation_rad":-1.2},"target_pixels":{"pixels":{"stereo_pair":"front_hazcam","left_pixel":[512.25,300.5],"right_pixel":[480.0,300.75],"azimuth_rad":0.5,"elevation_rad":-1.2},"stereo_pair_version":2,"ray_gap_m":0.0004},"corrected_target":{"position_m":[0.91,0.09,-0.31],"azimuth_rad":0.52,"elevation_rad":-1.19},"correction":{"vector_m":[0.01,-0.01,-0.01],"policy":"idw","max_distance_m":0.2,"sources":[{"correction_id":7,"distance_m":0.01,"sol":12,"weight":0.75,"gravity_angle_rad":0.02},{"correction_id":9,"distance_m":0.03,"sol":14,"weight":0.25,"gravity_angle_rad":0.04}],"nearest_distance_m":0.01,"gravity_rover":[0.0,0.1,-0.99],"max_gravity_angle_rad":0.1,"cached_correction_id":3,"weighting":"inverse_covariance"},"joints_rad":[0.1,0.2,0.3,0.4,0.5],"uncorrected_joints_rad":[0.1,0.2,0.3,0.4,0.5],"joint_change_rad":[0.0,0.0,0.0,0.0,0.0],"branch":"front/elbow-/wrist-","position_residual_m":1e-15,"pointing_residual_rad":2e-14,"predicted_error_m":0.002,"predicted_error_upper_m":0.004,"locality_samples":12,"reuse_distance_m":0.01,"locality_floor_m":0.0005,"tolerance_m":0.001,"pointing":{"requested":true,"applied":true,"correction_id":7,"cached_correction_id":null,"sol":12,"distance_m":0.01,"rotation":[[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]],"angle_rad":0.001,"pointing_change_rad":[0.001,-0.002]},"warnings":[]}"#,
    ];

    fn text(rng: &mut Rng64) -> String {
        let pool = [
            "mer-b",
            "mossbauer",
            "a\"b\\c",
            "tab\there\nnew line",
            "é ü \u{1}\u{1f} \u{7f} \u{2028}",
            "",
            "2026-12-24T00:17:07.949Z",
        ];
        pool[rng.random_range(0..pool.len())].to_string()
    }

    fn float(rng: &mut Rng64) -> f64 {
        match rng.random_range(0..6) {
            0 => 0.0,
            1 => -0.0,
            2 => 1e-300 * rng.random::<f64>(),
            3 => 1e300 * rng.random::<f64>(),
            _ => rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-12..4)),
        }
    }

    /// `v` with every number and string drawn afresh (integers stay integers).
    fn scramble(v: &mut Value, rng: &mut Rng64) {
        match v {
            Value::Number(n) if n.is_i64() => {
                *v = Value::from(rng.random_range(0..i64::MAX));
            }
            Value::Number(_) => *v = Value::from(float(rng)),
            Value::String(s) => *s = text(rng),
            Value::Array(a) => a.iter_mut().for_each(|x| scramble(x, rng)),
            Value::Object(m) => m.values_mut().for_each(|x| scramble(x, rng)),
            Value::Null | Value::Bool(_) => {}
        }
    }

    fn response(rng: &mut Rng64) -> (PlacementResponse, String) {
        let mut plan: Value =
            serde_json::from_str(PLANS[rng.random_range(0..PLANS.len())]).expect("fixture");
        scramble(&mut plan, rng);
        let plan: PlanDoc = serde_json::from_value(plan).expect("a plan");
        // How the service stores a new plan.
        let plan_json = serde_json::to_string(&plan).expect("serde_json");
        let maybe = |rng: &mut Rng64| rng.random_bool(0.5);
        let response = PlacementResponse {
            id: rng.random(),
            rover: text(rng),
            sol: rng.random_range(0..100_000),
            tool: text(rng),
            status: text(rng),
            iteration: rng.random_range(1..5),
            previous_placement_id: maybe(rng).then(|| rng.random()),
            arm_model_version: rng.random_range(1..10),
            plan,
            content_sha256: maybe(rng).then(|| text(rng)),
            history: (0..rng.random_range(0..5))
                .map(|_| Event {
                    from_status: maybe(rng).then(|| text(rng)),
                    to_status: text(rng),
                    actor: text(rng),
                    sol: rng.random_range(0..100_000),
                    comment: text(rng),
                    at: text(rng),
                    content_sha256: maybe(rng).then(|| text(rng)),
                })
                .collect(),
            verifications: (0..rng.random_range(0..4))
                .map(|_| VerificationSummary {
                    id: rng.random(),
                    sol: rng.random_range(0..100_000),
                    final_error_m: float(rng),
                    tolerance_m: float(rng),
                    status: text(rng),
                    observation_id: rng.random(),
                    next_placement_id: maybe(rng).then(|| rng.random()),
                })
                .collect(),
            created_at: text(rng),
            updated_at: text(rng),
        };
        (response, plan_json)
    }

    #[test]
    fn a_new_placement_is_written_byte_for_byte_as_serde_json_writes_it() {
        // Both plan shapes, every optional field of the response present and absent, and
        // strings that need escaping, over 500 random placements.
        let mut rng = Rng64::seed_from_u64(24);
        let mut histories = 0;
        for _ in 0..500 {
            let (response, plan_json) = response(&mut rng);
            histories += response.history.len();
            let expected = serde_json::to_vec(&response).expect("serde_json");
            let written = response.to_json_bytes(&plan_json).expect("an object");
            assert_eq!(
                String::from_utf8(written).expect("utf-8"),
                String::from_utf8(expected).expect("utf-8")
            );
        }
        // 500 responses of 0–4 events average 2: far fewer would mean the loop tested
        // little.
        assert!(histories > 700, "{histories} events");
    }

    #[test]
    fn a_plan_that_is_not_an_object_is_refused() {
        let (response, _) = response(&mut Rng64::seed_from_u64(1));
        for text in ["", "[]", "{", "}", "null", " {} "] {
            assert!(response.to_json_bytes(text).is_none(), "{text:?}");
        }
        // An empty object adds no fields (and no stray comma).
        let bytes = response.to_json_bytes("{}").expect("an object");
        let value: Value = serde_json::from_slice(&bytes).expect("JSON");
        assert_eq!(value["id"], Value::from(response.id));
    }
}
