//! Observations from image products: `multipart/form-data` in, the fiducial found in each
//! image, the observation (or, with `dry_run`, only the detections) out; and each stored
//! observation's crops.

use axum::extract::{Multipart, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::auth::Caller;
use super::error::{ApiError, ApiPath};
use super::{ProblemDoc, SharedState, created};
use crate::problem::Problem;
use crate::service::images::{ImageObservationInput, ImageProduct};
use crate::wire::{ImageDetectionResponse, ImageObservationResponse};

/// Most parts a form may have: the nine named, each once.
const MAX_PARTS: usize = 9;

/// Largest text part, bytes: a label is about 25 KB; a megabyte is beyond any.
const MAX_TEXT_PART_BYTES: usize = 1 << 20;

/// The form of `POST /v1/rovers/{rover}/observations/from-images` (for the document).
#[derive(Debug, utoipa::ToSchema)]
#[allow(dead_code)]
pub struct ImageObservationForm {
    /// The left eye's product: a MER PDS3 `.IMG` with its label attached, an image with
    /// a detached label (`left_label`), or a PNG or TIFF (8 or 16 bit grey).
    #[schema(value_type = String, format = Binary)]
    left: Vec<u8>,
    /// The right eye's product.
    #[schema(value_type = String, format = Binary)]
    right: Vec<u8>,
    /// A detached PDS3 label for the left product.
    left_label: Option<String>,
    /// A detached PDS3 label for the right product.
    right_label: Option<String>,
    /// The fiducial's tool-frame name (it must have an `appearance`).
    fiducial: String,
    /// Sol, for images without labels.
    sol: Option<i64>,
    /// Joint angles, radians, as a JSON array, for images without labels.
    joints_rad: Option<String>,
    /// Stereo pair, for images without labels.
    stereo_pair: Option<String>,
    /// The a-priori arm error, metres, at most 0.2 (default: the arm model's
    /// `a_priori_error_m`, else 0.025).
    arm_error_m: Option<f64>,
    /// `true`: answer the detections (200) and store nothing.
    dry_run: Option<bool>,
}

fn form_error(detail: impl Into<String>) -> ApiError {
    ApiError::from(Problem::new(
        crate::problem::Category::InvalidInput,
        "invalid-form",
        "Invalid form",
        detail,
    ))
}

struct Form {
    input: ImageObservationInput,
    dry_run: bool,
}

async fn read_form(mut form: Multipart) -> Result<Form, ApiError> {
    let mut left = None;
    let mut right = None;
    let mut texts: std::collections::BTreeMap<String, String> = Default::default();
    let mut parts = 0;
    while let Some(field) = form
        .next_field()
        .await
        .map_err(|e| form_error(format!("the multipart body: {e}")))?
    {
        parts += 1;
        if parts > MAX_PARTS {
            return Err(form_error(format!("more than {MAX_PARTS} parts")));
        }
        let name = field.name().unwrap_or("").to_string();
        let file = field.file_name().map(str::to_string);
        let bytes = field
            .bytes()
            .await
            .map_err(|e| form_error(format!("part {name:?}: {e}")))?;
        match name.as_str() {
            "left" | "right" => {
                let slot = if name == "left" {
                    &mut left
                } else {
                    &mut right
                };
                if slot.is_some() {
                    return Err(form_error(format!("part {name:?} is given twice")));
                }
                *slot = Some((
                    file.unwrap_or_else(|| format!("{name} image")),
                    bytes.to_vec(),
                ));
            }
            "left_label" | "right_label" | "fiducial" | "sol" | "joints_rad" | "stereo_pair"
            | "arm_error_m" | "dry_run" => {
                if bytes.len() > MAX_TEXT_PART_BYTES {
                    return Err(form_error(format!(
                        "part {name:?} is over {MAX_TEXT_PART_BYTES} bytes"
                    )));
                }
                let text = String::from_utf8(bytes.to_vec())
                    .map_err(|_| form_error(format!("part {name:?} is not UTF-8 text")))?;
                if texts.insert(name.clone(), text).is_some() {
                    return Err(form_error(format!("part {name:?} is given twice")));
                }
            }
            other => return Err(form_error(format!("unknown part {other:?}"))),
        }
    }
    let (Some(left), Some(right)) = (left, right) else {
        return Err(form_error("the parts \"left\" and \"right\" are required"));
    };
    let fiducial = texts
        .remove("fiducial")
        .map(|f| f.trim().to_string())
        .ok_or_else(|| form_error("the part \"fiducial\" is required"))?;
    let sol = texts
        .remove("sol")
        .map(|s| {
            s.trim()
                .parse::<i64>()
                .map_err(|_| form_error(format!("sol {s:?} is not an integer")))
        })
        .transpose()?;
    let joints_rad = texts
        .remove("joints_rad")
        .map(|s| {
            let v: Vec<f64> = serde_json::from_str(&s).map_err(|e| {
                form_error(format!("joints_rad is not a JSON array of numbers: {e}"))
            })?;
            if v.len() > 32 {
                return Err(form_error("joints_rad has more than 32 angles"));
            }
            Ok(v)
        })
        .transpose()?;
    let arm_error_m = texts
        .remove("arm_error_m")
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| form_error(format!("arm_error_m {s:?} is not a number")))
        })
        .transpose()?;
    let dry_run = match texts.remove("dry_run").as_deref().map(str::trim) {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(form_error(format!(
                "dry_run must be true or false, got {other:?}"
            )));
        }
    };
    Ok(Form {
        input: ImageObservationInput {
            left: ImageProduct {
                name: left.0,
                bytes: left.1,
                detached_label: texts.remove("left_label"),
            },
            right: ImageProduct {
                name: right.0,
                bytes: right.1,
                detached_label: texts.remove("right_label"),
            },
            fiducial,
            sol,
            joints_rad,
            stereo_pair: texts.remove("stereo_pair").map(|s| s.trim().to_string()),
            arm_error_m,
        },
        dry_run,
    })
}

/// Post an observation as two image products: the fiducial is found in each image where
/// the arm says it is (its `appearance` in the arm model), and the observation is made
/// from the found pixels. With labels, sol, joints and stereo pair come from them. With
/// `dry_run=true` the detections are answered (200) and nothing is stored.
#[utoipa::path(post, path = "/v1/rovers/{rover}/observations/from-images", tag = "observations",
    request_body(content = ImageObservationForm, content_type = "multipart/form-data"),
    params(("rover" = String, Path, description = "Rover name")),
    responses((status = 201, body = ImageObservationResponse), (status = 200, body = ImageDetectionResponse, description = "`dry_run`: the detections, nothing stored"),
        (status = 404, body = ProblemDoc), (status = 409, body = ProblemDoc, description = "`models-changed`: a stereo pair got a new version during the request; repeat it"), (status = 413, body = ProblemDoc), (status = 422, body = ProblemDoc, description = "Invalid input, or `fiducial-not-found` naming the eye and the window")))]
pub async fn create_observation_from_images(
    State(state): State<SharedState>,
    ApiPath(rover): ApiPath<String>,
    caller: Caller,
    form: Result<Multipart, axum::extract::multipart::MultipartRejection>,
) -> Result<Response, ApiError> {
    state.rover(&rover).await?;
    let actor = caller.actor(None)?;
    let form =
        form.map_err(|e| form_error(format!("the body must be multipart/form-data: {e}")))?;
    let form = read_form(form).await?;
    if form.dry_run {
        let found = state.detect_in_images(&rover, &form.input).await?;
        return Ok(axum::Json(crate::wire::image_detection_response(&found)).into_response());
    }
    let (recorded, found) = state
        .record_from_images(&rover, &form.input, actor.audit())
        .await?;
    let doc = ImageObservationResponse {
        observation: crate::wire::observation_response(recorded)?,
        detections: crate::wire::detections(&found),
    };
    Ok(created(format!("/v1/observations/{}", doc.observation.id), doc).into_response())
}

/// One eye's crop of an observation made from images (at most 128 × 128 pixels), with
/// the found pixel marked by a green cross and the predicted one by a red ring.
#[utoipa::path(get, path = "/v1/observations/{id}/crops/{eye}", tag = "observations",
    params(("id" = i64, Path, description = "Observation id"), ("eye" = String, Path, description = "`left.png` or `right.png`")),
    responses((status = 200, content_type = "image/png", body = String), (status = 404, body = ProblemDoc)))]
pub async fn get_crop(
    State(state): State<SharedState>,
    ApiPath((id, eye)): ApiPath<(i64, String)>,
) -> Result<Response, ApiError> {
    let eye = eye.strip_suffix(".png").unwrap_or("");
    let view = state.observation_crop(id, eye).await?;
    let png = crate::present::crops::marked_png(&view).map_err(|e| ApiError::internal(&e))?;
    Ok((StatusCode::OK, [(header::CONTENT_TYPE, "image/png")], png).into_response())
}
