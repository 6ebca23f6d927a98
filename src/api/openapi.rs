//! The OpenAPI document as the service really behaves.
//!
//! utoipa derives the paths and schemas from the handlers and wire types; this module adds
//! what applies to every operation alike and cannot be said once per handler without
//! repeating it two dozen times: the bearer-token security scheme (and which operations
//! are public), the error statuses each operation can answer (401, 403, 429 and 503 from
//! the request layers; 400, 413, 415 and 422 from a JSON body; 404 from a path; 409 from
//! `Idempotency-Key`), errors as `application/problem+json`, the `Idempotency-Key` header,
//! the sol range, batch sizes, the fk/ik "exactly one of `rover` or `arm_model`", `ik`'s
//! two answer shapes, examples that are valid requests, and the links between the
//! workflow's operations (observation → its GET; placement → approve → uplink →
//! verification).

use serde_json::{Map, Value, json};

use crate::service::input::MAX_SOL;
use crate::service::observations::MAX_BATCH;

const PROBLEM: &str = "application/problem+json";

fn problem_response(description: &str) -> Value {
    json!({
        "description": description,
        "content": {PROBLEM: {"schema": {"$ref": "#/components/schemas/Problem"}}}
    })
}

/// The README's sol-698 observation, a request that succeeds on the built-in `mer-b`.
fn observation_example() -> Value {
    json!({"sol": 698, "fiducial": "turret", "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0],
           "stereo_pair": "front_hazcam", "left_pixel": [503.759, 572.667],
           "right_pixel": [440.874, 572.425]})
}

/// Examples of request bodies, by operation id: each is a request that succeeds on a fresh
/// database (the workflow's in order).
fn request_examples() -> Vec<(&'static str, Value)> {
    vec![
        ("create_observation", observation_example()),
        (
            "create_observation_batch",
            json!({"observations": [observation_example()]}),
        ),
        (
            "create_placement",
            json!({"sol": 699, "tool": "apxs",
                   "target": {"position_m": [1.023, -0.017, 0.345], "azimuth_rad": 0.0,
                              "elevation_rad": std::f64::consts::FRAC_PI_2},
                   "policy": "nearest", "max_distance_m": 0.1, "comment": ""}),
        ),
        (
            "create_cached",
            json!({"fiducial": "turret", "stereo_pair": "front_hazcam",
                   "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0],
                   "comment": "the sol-698 pose, imaged repeatedly"}),
        ),
        ("approve", json!({"sol": 699, "comment": "reviewed"})),
        ("reject", json!({"sol": 699, "comment": "withdrawn"})),
        ("uplink", json!({"sol": 699, "comment": "in the sequence"})),
        (
            "verify",
            json!({"sol": 701, "fiducial": "turret",
                   "joints_rad": [0.085216077, 1.127359316, -1.026139342, -1.672016328, -0.000011017],
                   "stereo_pair": "front_hazcam", "left_pixel": [516.286, 526.998],
                   "right_pixel": [442.047, 526.966]}),
        ),
        (
            "fk",
            json!({"rover": "mer-b", "tool": "turret", "joints_rad": [0.05, 0.45, 1.05, 0.05, 0.0]}),
        ),
        (
            "ik",
            json!({"rover": "mer-b", "tool": "apxs",
                   "target": {"position_m": [1.023, -0.017, 0.345], "azimuth_rad": 0.0,
                              "elevation_rad": std::f64::consts::FRAC_PI_2}}),
        ),
        (
            "project",
            json!({"camera": {"kind": "cahv", "c": [0.0, 0.0, 0.0], "a": [1.0, 0.0, 0.0],
                              "h": [512.0, 500.0, 0.0], "v": [512.0, 0.0, 500.0]},
                   "point_m": [2.0, 0.1, 0.2]}),
        ),
        ("create_token", json!({"name": "pat", "roles": ["planner"]})),
        (
            "waypoint_check",
            json!({"waypoints": [{"position_m": [0.1, 0.0, 0.0]}], "start_m": [0.0, 0.0, 0.0],
                   "consecutive": 2,
                   "measurements": [{"position_m": [0.05, 0.0, 0.0]}, {"position_m": [0.1, 0.02, 0.0]},
                                    {"position_m": [0.11, 0.0, 0.0]}]}),
        ),
    ]
}

/// One link: its name, the target operation, and the response field its path parameter
/// comes from.
type LinkSpec = (&'static str, &'static str, &'static str);

/// Links from an operation's success answer to the operations it enables.
fn links() -> Vec<(&'static str, &'static str, Vec<LinkSpec>)> {
    // (operation, status, links)
    vec![
        (
            "list_rovers",
            "200",
            vec![
                ("GetRover", "get_rover", "items/1/name"),
                ("CreateObservation", "create_observation", "items/1/name"),
                ("CreatePlacement", "create_placement", "items/1/name"),
                ("ListCorrections", "list_corrections", "items/1/name"),
            ],
        ),
        (
            "create_observation",
            "201",
            vec![("GetObservation", "get_observation", "id")],
        ),
        (
            "create_placement",
            "201",
            vec![
                ("GetPlacement", "get_placement", "id"),
                ("Approve", "approve", "id"),
                ("Reject", "reject", "id"),
            ],
        ),
        (
            "approve",
            "200",
            vec![
                ("Uplink", "uplink", "id"),
                ("GetPlacement", "get_placement", "id"),
            ],
        ),
        (
            "uplink",
            "200",
            vec![
                ("Verify", "verify", "id"),
                ("GetPlacement", "get_placement", "id"),
            ],
        ),
        (
            "verify",
            "201",
            vec![("GetPlacement", "get_placement", "placement_id")],
        ),
        (
            "create_rover",
            "201",
            vec![("GetRover", "get_rover", "name")],
        ),
        (
            "create_token",
            "201",
            vec![
                ("GetToken", "get_token", "name"),
                ("RevokeToken", "revoke_token", "name"),
            ],
        ),
    ]
}

/// The path parameter of each link target.
fn path_parameter(operation: &str) -> &'static str {
    match operation {
        "get_rover" | "create_observation" | "create_placement" | "list_corrections" => "rover",
        "get_token" | "revoke_token" => "name",
        _ => "id",
    }
}

fn add_response(responses: &mut Map<String, Value>, status: &str, description: &str) {
    responses
        .entry(status.to_string())
        .or_insert_with(|| problem_response(description));
}

/// Make every operation's description of errors, auth and headers complete.
fn complete_operation(path: &str, method: &str, op: &mut Map<String, Value>) {
    let has_body = op.contains_key("requestBody");
    let params = op
        .get("parameters")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let has_path_param = params.iter().any(|p| p["in"] == "path");
    let has_query = params.iter().any(|p| p["in"] == "query");
    let responses = op
        .entry("responses")
        .or_insert_with(|| json!({}))
        .as_object_mut();
    let Some(responses) = responses else { return };
    // Errors are problem+json.
    for r in responses.values_mut() {
        if let Some(content) = r.get_mut("content").and_then(Value::as_object_mut)
            && let Some(schema) = content.get("application/json").cloned()
            && schema["schema"]["$ref"] == "#/components/schemas/Problem"
        {
            content.remove("application/json");
            content.insert(PROBLEM.to_string(), schema);
        }
    }
    if super::auth::is_public(path) {
        op.insert("security".into(), json!([]));
        return;
    }
    add_response(
        responses,
        "401",
        "No valid bearer token (with `WWW-Authenticate: Bearer`).",
    );
    add_response(
        responses,
        "403",
        "The token lacks the role, names another actor, or the two-person rule forbids the step.",
    );
    add_response(
        responses,
        "429",
        "The token is over its rate limit (with `Retry-After`).",
    );
    add_response(
        responses,
        "503",
        "The request took longer than the service's timeout.",
    );
    if has_body {
        add_response(responses, "400", "The body is not JSON.");
        add_response(responses, "413", "The body is over the size limit.");
        add_response(
            responses,
            "415",
            "The body is not sent as application/json.",
        );
        add_response(
            responses,
            "422",
            "The body has the wrong shape or a value out of range.",
        );
    }
    if has_query {
        add_response(responses, "422", "A query parameter is invalid.");
    }
    if has_path_param {
        add_response(
            responses,
            "404",
            "The resource named in the path does not exist.",
        );
    }
    if method == "post" {
        add_response(
            responses,
            "409",
            "A conflict with what is stored, or an `Idempotency-Key` reused for another request or still in progress.",
        );
        // A path operation with no body (revoke) still reads it as empty.
        if !has_body {
            add_response(responses, "422", "A value is out of range.");
        }
        let header = json!({
            "name": "Idempotency-Key",
            "in": "header",
            "required": false,
            "description": "Carry the request out once: a retry with the same key and body gets the first answer again (`Idempotent-Replayed: true`); the same key with another body is a 409. Kept 48 hours, per token.",
            "schema": {"type": "string", "minLength": 1, "maxLength": 255, "pattern": "^[!-~]+$"}
        });
        let list = op.entry("parameters").or_insert_with(|| json!([]));
        if let Some(list) = list.as_array_mut() {
            list.push(header);
        }
    }
}

/// Constraints in the schemas that utoipa cannot derive.
fn constrain_schemas(schemas: &mut Map<String, Value>) {
    for schema in schemas.values_mut() {
        if let Some(props) = schema.get_mut("properties").and_then(Value::as_object_mut)
            && let Some(sol) = props.get_mut("sol")
        {
            sol["minimum"] = json!(0);
            sol["maximum"] = json!(MAX_SOL);
        }
    }
    if let Some(angle) = schemas
        .get_mut("PlacementRequest")
        .and_then(|s| s.pointer_mut("/properties/max_gravity_angle_rad"))
    {
        angle["minimum"] = json!(0);
        angle["maximum"] = json!(std::f64::consts::PI);
    }
    for name in ["ObservationRequest", "VerificationRequest"] {
        if let Some(t) = schemas
            .get_mut(name)
            .and_then(|s| s.pointer_mut("/properties/temperatures_c"))
        {
            t["maxProperties"] = json!(crate::service::input::MAX_TEMPERATURES);
        }
    }
    for field in ["saturation_fraction", "contrast"] {
        if let Some(t) = schemas
            .get_mut("Detector")
            .and_then(|s| s.pointer_mut(&format!("/properties/{field}")))
        {
            t["minimum"] = json!(0);
            t["maximum"] = json!(1);
        }
    }
    if let Some(t) = schemas
        .get_mut("StereoPairInput")
        .and_then(|s| s.pointer_mut("/properties/pixel_sigma_px"))
    {
        t["exclusiveMinimum"] = json!(0);
        t["maximum"] = json!(crate::service::input::MAX_PIXEL_SIGMA_PX);
    }
    if let Some(t) = schemas
        .get_mut("CacheRequest")
        .and_then(|s| s.pointer_mut("/properties/joint_tolerance_rad"))
    {
        t["exclusiveMinimum"] = json!(0);
        t["maximum"] = json!(crate::service::input::MAX_CACHE_JOINT_TOLERANCE_RAD);
    }
    // Waypoint checks: N's range, rotation bounds, and rotations as 3×3 matrices.
    if let Some(n) = schemas
        .get_mut("WaypointCheckRequest")
        .and_then(|s| s.pointer_mut("/properties/consecutive"))
    {
        n["minimum"] = json!(1);
        n["maximum"] = json!(crate::wire::waypoints::MAX_CONSECUTIVE);
    }
    // (Measurements are bounded by the body limit alone: 1 MiB holds far fewer than the
    // CLI's limit.)
    if let Some(a) = schemas
        .get_mut("WaypointCheckRequest")
        .and_then(|s| s.pointer_mut("/properties/waypoints"))
    {
        a["maxItems"] = json!(crate::wire::waypoints::MAX_WAYPOINTS);
    }
    if let Some(t) = schemas
        .get_mut("Waypoint")
        .and_then(|s| s.pointer_mut("/properties/rotation_tolerance_rad"))
    {
        t["minimum"] = json!(0);
        t["maximum"] = json!(std::f64::consts::PI);
    }
    for name in ["Waypoint", "Measurement"] {
        if let Some(r) = schemas
            .get_mut(name)
            .and_then(|s| s.pointer_mut("/properties/rotation"))
        {
            let description = r.get("description").cloned().unwrap_or(Value::Null);
            *r = json!({
                "description": description,
                "type": ["array", "null"],
                "minItems": 3, "maxItems": 3,
                "items": {"type": "array", "minItems": 3, "maxItems": 3,
                          "items": {"type": "number", "format": "double"}}
            });
        }
    }
    if let Some(obs) = schemas
        .get_mut("ObservationBatchRequest")
        .and_then(|s| s.pointer_mut("/properties/observations"))
    {
        obs["minItems"] = json!(1);
        obs["maxItems"] = json!(MAX_BATCH);
    }
    if let Some(roles) = schemas
        .get_mut("TokenRequest")
        .and_then(|s| s.pointer_mut("/properties/roles"))
    {
        // A role named twice is refused (`Roles::parse`).
        roles["uniqueItems"] = json!(true);
    }
    if let Some(name) = schemas
        .get_mut("CreateRoverRequest")
        .and_then(|s| s.pointer_mut("/properties/name"))
    {
        name["pattern"] = json!("^[a-z0-9][a-z0-9_-]{0,63}$");
    }
    for name in ["FkRequest", "IkRequest"] {
        if let Some(s) = schemas.get_mut(name) {
            // Given means given: `null` is how serde spells "absent", and the schema says
            // the one way.
            s["properties"]["rover"] =
                json!({"type": "string", "description": "Rover name (its current arm model)."});
            s["properties"]["arm_model"] =
                json!({"type": "object", "description": "Or an `epec-arm-model/1` document."});
            s["oneOf"] = json!([
                {"required": ["rover"], "not": {"required": ["arm_model"]}},
                {"required": ["arm_model"], "not": {"required": ["rover"]}}
            ]);
            s["description"] = json!(format!(
                "{} Exactly one of `rover` and `arm_model`.",
                s["description"].as_str().unwrap_or("")
            ));
        }
    }
}

/// A named string enumeration of the contract: its schema name, its values, what it is,
/// and the fields (`Schema.property`, `Schema.property[]` for an array's items) and query
/// parameters (`operation_id?name`) that take it.
struct NamedEnum {
    name: &'static str,
    values: &'static [&'static str],
    what: &'static str,
    fields: &'static [&'static str],
}

/// Every enumeration of the contract, each one schema that its fields reference, so that a
/// generated client has one type per enumeration (not one per field) and its description
/// is written from its values.
const ENUMS: &[NamedEnum] = &[
    NamedEnum {
        name: "Policy",
        values: &["nearest", "idw", "none", "cached"],
        what: "How a plan picks its correction (default `nearest`; `cached` needs `cached_correction_id`)",
        fields: &["PlacementRequest.policy"],
    },
    NamedEnum {
        name: "AppliedPolicy",
        values: &["nearest", "idw", "none", "cached", "iteration"],
        what: "The policy a plan's correction came from (`iteration` for a plan that follows a verification)",
        fields: &["Correction.policy"],
    },
    NamedEnum {
        name: "IdwWeighting",
        values: &["distance", "inverse_covariance"],
        what: "How `idw` weighs its sources (default `distance`)",
        fields: &["PlacementRequest.idw_weighting"],
    },
    NamedEnum {
        name: "AppliedWeighting",
        values: &["distance", "inverse_covariance", "equal"],
        what: "How a plan's sources were weighed (`equal` for a cached correction's members)",
        fields: &["Correction.weighting"],
    },
    NamedEnum {
        name: "Role",
        values: &["viewer", "planner", "reviewer", "operator", "admin"],
        what: "A token's role",
        fields: &[
            "TokenRequest.roles[]",
            "TokenInfo.roles[]",
            "IssuedToken.roles[]",
        ],
    },
    NamedEnum {
        name: "CameraModelKind",
        values: &["cahv", "cahvor", "cahvore"],
        what: "A camera model's kind",
        fields: &["CameraVectors.kind"],
    },
    NamedEnum {
        name: "IdentifiedModel",
        values: &["arm", "camera", "both"],
        what: "Which model an identification fits",
        fields: &["IdentificationRequest.model"],
    },
    NamedEnum {
        name: "PlacementStatus",
        values: &crate::service::placements::PLACEMENT_STATUSES,
        what: "A placement's status in the review workflow",
        fields: &[
            "PlacementResponse.status",
            "Event.to_status",
            "Event.from_status",
            "list_placements?status",
        ],
    },
    NamedEnum {
        name: "VerificationStatus",
        values: &["verified", "needs_iteration"],
        what: "What a verification found",
        fields: &["VerificationResponse.status", "VerificationSummary.status"],
    },
    NamedEnum {
        name: "ObservationPurpose",
        values: &["observation", "verification"],
        what: "Why a sighting was made",
        fields: &["ObservationResponse.purpose"],
    },
    NamedEnum {
        name: "AlertKind",
        values: &["level", "trend", "change"],
        what: "What a degradation alert is about",
        fields: &["Alert.kind"],
    },
    NamedEnum {
        name: "AlertUnit",
        values: &["mm", "mm_per_100_sols"],
        what: "The unit of an alert's value and threshold",
        fields: &["Alert.unit"],
    },
    NamedEnum {
        name: "ChangeKind",
        values: &["step", "slope"],
        what: "A change of the field: the level jumps (`step`) or the trend bends (`slope`)",
        fields: &["Change.kind"],
    },
    NamedEnum {
        name: "CachedKind",
        values: &["pose", "position"],
        what: "A cached correction's mean: SE(3) over full-pose sightings, or of positions",
        fields: &["CachedCorrectionResponse.kind"],
    },
    NamedEnum {
        name: "ProposalKind",
        values: &["arm_model", "stereo_pair"],
        what: "What a model proposal would add",
        fields: &["ModelProposalResponse.kind"],
    },
    NamedEnum {
        name: "ProposalStatus",
        values: &["proposed", "approved"],
        what: "A model proposal's status (`approved` once a second person approved it)",
        fields: &["ModelProposalResponse.status"],
    },
    NamedEnum {
        name: "ParameterUnit",
        values: &["m", "rad", "px"],
        what: "An identified parameter's unit",
        fields: &["IdentifiedParameter.unit"],
    },
    NamedEnum {
        name: "AuditOutcome",
        values: &["ok", "replayed", "refused", "failed"],
        what: "How a request ended",
        fields: &["AuditEntry.outcome"],
    },
    NamedEnum {
        name: "HistoryFormat",
        values: &["json", "csv", "jsonl"],
        what: "A history answer's format (default `json`, one page; `csv` and `jsonl` export the whole filtered history)",
        fields: &["list_corrections?format"],
    },
];

/// The description of an enumeration, written from its values.
fn enum_description(e: &NamedEnum) -> String {
    let values: Vec<String> = e.values.iter().map(|v| format!("`{v}`")).collect();
    format!("{}: one of {}.", e.what, values.join(", "))
}

/// A field's schema made a reference to `name`, keeping its description and whether it
/// may be null.
fn reference(field: &Value, name: &str) -> Value {
    let target = json!({"$ref": format!("#/components/schemas/{name}")});
    let nullable = field["type"]
        .as_array()
        .is_some_and(|t| t.contains(&json!("null")));
    let mut out = if nullable {
        json!({"anyOf": [target, {"type": "null"}]})
    } else {
        json!({"allOf": [target]})
    };
    if let Some(d) = field.get("description") {
        out["description"] = d.clone();
    }
    out
}

/// A schema's property, in its own `properties` or in those of an `allOf` member (a
/// flattened struct).
fn property_mut<'a>(doc: &'a mut Value, schema: &str, property: &str) -> Option<&'a mut Value> {
    let s = doc.pointer_mut(&format!("/components/schemas/{schema}"))?;
    let at = if s.pointer(&format!("/properties/{property}")).is_some() {
        format!("/properties/{property}")
    } else {
        let members = s.get("allOf")?.as_array()?;
        let i = members
            .iter()
            .position(|m| m.pointer(&format!("/properties/{property}")).is_some())?;
        format!("/allOf/{i}/properties/{property}")
    };
    s.pointer_mut(&at)
}

/// Put each [`ENUMS`] schema in the components and point its fields at it.
fn name_enums(doc: &mut Value) {
    for e in ENUMS {
        doc["components"]["schemas"][e.name] = json!({
            "type": "string", "enum": e.values, "description": enum_description(e)
        });
        for field in e.fields {
            if let Some((operation, parameter)) = field.split_once('?') {
                for item in doc["paths"]
                    .as_object_mut()
                    .into_iter()
                    .flat_map(|p| p.values_mut())
                {
                    for op in item
                        .as_object_mut()
                        .into_iter()
                        .flat_map(|i| i.values_mut())
                    {
                        if op["operationId"] != operation {
                            continue;
                        }
                        for p in op["parameters"].as_array_mut().into_iter().flatten() {
                            if p["name"] == parameter {
                                p["schema"] = reference(&p["schema"], e.name);
                            }
                        }
                    }
                }
                continue;
            }
            let (schema, property) = field.split_once('.').unwrap_or((field, ""));
            let (property, items) = match property.strip_suffix("[]") {
                Some(p) => (p, true),
                None => (property, false),
            };
            let Some(slot) = property_mut(doc, schema, property) else {
                continue;
            };
            if items {
                slot["items"] = json!({"$ref": format!("#/components/schemas/{}", e.name)});
            } else {
                *slot = reference(slot, e.name);
            }
        }
    }
}

/// The complete document as JSON.
pub fn document() -> Value {
    use utoipa::OpenApi;
    let mut doc = serde_json::to_value(super::ApiDoc::openapi()).unwrap_or_else(|e| {
        json!({"openapi": "3.1.0", "info": {"title": "epec", "version": "", "description": format!("cannot render: {e}")}, "paths": {}})
    });
    doc["security"] = json!([{"bearer": []}]);
    name_enums(&mut doc);
    doc["tags"] = Value::Array(
        TAGS.iter()
            .map(|(name, description)| json!({"name": name, "description": description}))
            .collect(),
    );
    doc["components"]["securitySchemes"] = json!({
        "bearer": {"type": "http", "scheme": "bearer",
                   "description": "A token from `epec token create` or `POST /v1/tokens`."}
    });
    if let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    {
        constrain_schemas(schemas);
    }
    let examples: std::collections::HashMap<_, _> = request_examples().into_iter().collect();
    let links = links();
    if let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) {
        for (path, item) in paths.iter_mut() {
            let Some(item) = item.as_object_mut() else {
                continue;
            };
            for (method, op) in item.iter_mut() {
                let Some(fields) = op.as_object_mut() else {
                    continue;
                };
                complete_operation(path, method, fields);
                let id = op
                    .get("operationId")
                    .and_then(Value::as_str)
                    .unwrap_or("")
                    .to_string();
                if let Some(example) = examples.get(id.as_str())
                    && let Some(media) = op.pointer_mut("/requestBody/content/application~1json")
                {
                    media["example"] = example.clone();
                }
                for (from, status, targets) in &links {
                    if *from != id {
                        continue;
                    }
                    let mut map = Map::new();
                    for (name, target, field) in targets {
                        let mut link = json!({"operationId": target,
                               "parameters": {path_parameter(target): format!("$response.body#/{field}")}});
                        // The target's example body goes with the link, so that a walk of
                        // the links makes real plans, reviews and uplinks.
                        if let Some(body) = examples.get(target) {
                            link["requestBody"] = body.clone();
                        }
                        map.insert((*name).to_string(), link);
                    }
                    if let Some(r) = op.pointer_mut(&format!("/responses/{status}")) {
                        r["links"] = Value::Object(map);
                    }
                }
                if id == "ik"
                    && let Some(media) = op.pointer_mut("/responses/200/content/application~1json")
                {
                    media["schema"] = json!({"oneOf": [
                        {"$ref": "#/components/schemas/IkSolution"},
                        {"$ref": "#/components/schemas/IkAllResponse"}
                    ]});
                }
            }
        }
    }
    doc
}

/// One tag per resource, in the order a reader meets them; every operation has one of
/// these (`tests/it/openapi.rs` checks it), so generated clients file each call under its
/// resource.
pub const TAGS: [(&str, &str); 10] = [
    (
        "rovers",
        "Rovers and their arm-model and stereo-pair versions.",
    ),
    (
        "observations",
        "Fiducial sightings: each becomes a correction vector.",
    ),
    (
        "corrections",
        "The stored correction vectors: history, near a place, exports.",
    ),
    (
        "placements",
        "Corrected targets and the review workflow: propose, approve, uplink, verify.",
    ),
    (
        "identifications",
        "Which model is wrong: arm and camera fits, their proposals and approval.",
    ),
    (
        "cached corrections",
        "Repeated sightings of one arm pose averaged into one estimate.",
    ),
    (
        "reports",
        "Degradation reports, plots and the plan review page.",
    ),
    (
        "geometry",
        "Stateless camera, stereo, kinematics and waypoint calculations.",
    ),
    (
        "tokens and audit",
        "Bearer tokens and the append-only audit log (admin).",
    ),
    ("service", "Health, readiness and metrics."),
];

/// The document as YAML (the committed `openapi.yaml` is this).
pub fn yaml() -> String {
    serde_norway::to_string(&document())
        .unwrap_or_else(|e| format!("# cannot render the OpenAPI document: {e}\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_enumeration_reaches_each_of_its_fields() {
        let doc = document();
        for e in ENUMS {
            let want = format!("#/components/schemas/{}", e.name);
            for field in e.fields {
                let found = if let Some((operation, parameter)) = field.split_once('?') {
                    doc["paths"]
                        .as_object()
                        .expect("paths")
                        .values()
                        .any(|item| {
                            item.as_object().expect("item").values().any(|op| {
                                op["operationId"] == operation
                                    && op["parameters"].as_array().is_some_and(|ps| {
                                        ps.iter().any(|p| {
                                            p["name"] == parameter
                                                && p["schema"].to_string().contains(&want)
                                        })
                                    })
                            })
                        })
                } else {
                    let (schema, property) = field.split_once('.').expect("Schema.field");
                    let property = property.trim_end_matches("[]");
                    let mut doc = doc.clone();
                    property_mut(&mut doc, schema, property)
                        .is_some_and(|f| f.to_string().contains(&want))
                };
                assert!(found, "{field} does not reference {}", e.name);
            }
            let d = enum_description(e);
            for v in e.values {
                assert!(d.contains(&format!("`{v}`")), "{d}");
            }
        }
    }
}
