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
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
use utoipa::openapi::{RefOr, Schema};

use crate::service::input::MAX_SOL;
use crate::service::observations::MAX_BATCH;

/// A `rows × cols` matrix of numbers as nested arrays of fixed lengths.
fn matrix(rows: usize, cols: usize) -> RefOr<Schema> {
    let row = ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Number).format(Some(
            utoipa::openapi::SchemaFormat::KnownFormat(utoipa::openapi::KnownFormat::Double),
        )))
        .min_items(Some(cols))
        .max_items(Some(cols));
    RefOr::T(Schema::Array(
        ArrayBuilder::new()
            .items(row)
            .min_items(Some(rows))
            .max_items(Some(rows))
            .description(Some(format!("{rows}×{cols}, row-major")))
            .build(),
    ))
}

/// Schema of a 3×3 matrix.
pub fn matrix_3x3() -> RefOr<Schema> {
    matrix(3, 3)
}

/// Schema of a 2×3 matrix.
pub fn matrix_2x3() -> RefOr<Schema> {
    matrix(2, 3)
}

const PROBLEM: &str = "application/problem+json";

fn problem_response(description: &str) -> Value {
    json!({
        "description": description,
        "content": {PROBLEM: {"schema": {"$ref": "#/components/schemas/ProblemDoc"}}}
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
            && schema["schema"]["$ref"] == "#/components/schemas/ProblemDoc"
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
            .get_mut("DetectorDto")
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
        n["maximum"] = json!(crate::api::waypoints::MAX_CONSECUTIVE);
    }
    // (Measurements are bounded by the body limit alone: 1 MiB holds far fewer than the
    // CLI's limit.)
    if let Some(a) = schemas
        .get_mut("WaypointCheckRequest")
        .and_then(|s| s.pointer_mut("/properties/waypoints"))
    {
        a["maxItems"] = json!(crate::api::waypoints::MAX_WAYPOINTS);
    }
    if let Some(t) = schemas
        .get_mut("WaypointDto")
        .and_then(|s| s.pointer_mut("/properties/rotation_tolerance_rad"))
    {
        t["minimum"] = json!(0);
        t["maximum"] = json!(std::f64::consts::PI);
    }
    for name in ["WaypointDto", "MeasurementDto"] {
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
        roles["items"] = json!({"type": "string", "enum": ["viewer", "planner", "reviewer", "operator", "admin"]});
    }
    if let Some(policy) = schemas
        .get_mut("PlacementRequest")
        .and_then(|s| s.pointer_mut("/properties/policy"))
    {
        // The reuse policies `Policy::parse` knows, and `cached` (with
        // `cached_correction_id`); null: the default, `nearest`.
        policy["enum"] = json!(["nearest", "idw", "none", "cached", null]);
    }
    if let Some(w) = schemas
        .get_mut("PlacementRequest")
        .and_then(|s| s.pointer_mut("/properties/idw_weighting"))
    {
        w["enum"] = json!(["distance", "inverse_covariance", null]);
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

/// The complete document as JSON.
pub fn document() -> Value {
    use utoipa::OpenApi;
    let mut doc = serde_json::to_value(super::ApiDoc::openapi()).unwrap_or_else(|e| {
        json!({"openapi": "3.1.0", "info": {"title": "epec", "version": "", "description": format!("cannot render: {e}")}, "paths": {}})
    });
    doc["security"] = json!([{"bearer": []}]);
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
                        {"$ref": "#/components/schemas/IkSolutionDto"},
                        {"$ref": "#/components/schemas/IkAllResponse"}
                    ]});
                }
            }
        }
    }
    doc
}

/// The document as YAML (the committed `openapi.yaml` is this).
pub fn yaml() -> String {
    serde_norway::to_string(&document())
        .unwrap_or_else(|e| format!("# cannot render the OpenAPI document: {e}\n"))
}
