//! `epec detect` and `epec observe --left/--right`: the fiducial found in two image
//! products, printed, or recorded as an observation.

use std::path::{Path, PathBuf};

use super::{Output, own, with_service};
use crate::problem::Problem;
use crate::service::images::{ImageObservationInput, ImageProduct};

/// Largest image product read from a file, bytes: the service's default image body
/// limit (32 MiB), which holds two 1024 × 1024 16-bit MER products with room.
pub const MAX_PRODUCT_BYTES: u64 = 32 << 20;

/// The images and what the labels do not say.
#[derive(Debug, Clone, clap::Args)]
pub struct ImageArgs {
    /// The left eye's product: a MER `.IMG` (label attached), an image with a detached
    /// label (`--left-label`), or a PNG or TIFF.
    #[arg(long)]
    pub left: Option<PathBuf>,
    /// The right eye's product.
    #[arg(long)]
    pub right: Option<PathBuf>,
    /// A detached PDS3 label for the left product.
    #[arg(long)]
    pub left_label: Option<PathBuf>,
    /// A detached PDS3 label for the right product.
    #[arg(long)]
    pub right_label: Option<PathBuf>,
    /// The fiducial's tool-frame name (it needs an `appearance` in the arm model).
    #[arg(long)]
    pub fiducial: Option<String>,
    /// Sol, for images without labels.
    #[arg(long)]
    pub sol: Option<i64>,
    /// Joint angles, radians, comma-separated, for images without labels.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub joints: Option<Vec<f64>>,
    /// Stereo pair, for images without labels.
    #[arg(long)]
    pub stereo_pair: Option<String>,
    /// The a-priori arm error, metres (default 0.025).
    #[arg(long)]
    pub arm_error_m: Option<f64>,
}

/// Arguments of `epec detect`.
#[derive(Debug, clap::Args)]
pub struct DetectArgs {
    /// The service's SQLite database file.
    #[arg(long)]
    pub db: PathBuf,
    /// Rover name.
    #[arg(long)]
    pub rover: String,
    /// The images.
    #[command(flatten)]
    pub images: ImageArgs,
    /// Print the detections as JSON (the `dry_run` answer of `from-images`).
    #[arg(long)]
    pub json: bool,
}

fn read_product(path: &Path, label: Option<&Path>) -> Result<ImageProduct, Problem> {
    let meta = std::fs::metadata(path)
        .map_err(|e| Problem::invalid(format!("cannot read {}: {e}", path.display())))?;
    if meta.len() > MAX_PRODUCT_BYTES {
        return Err(Problem::invalid(format!(
            "{} is {} bytes, beyond the {MAX_PRODUCT_BYTES} an image product may be",
            path.display(),
            meta.len()
        )));
    }
    let bytes = std::fs::read(path)
        .map_err(|e| Problem::invalid(format!("cannot read {}: {e}", path.display())))?;
    let detached_label = label.map(super::read_text).transpose()?;
    Ok(ImageProduct {
        name: path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
        bytes,
        detached_label,
    })
}

impl ImageArgs {
    /// The use case's input; `None` when no image is given.
    ///
    /// # Errors
    /// Invalid input for one image without the other, no fiducial, or an unreadable file.
    pub fn input(&self) -> Result<Option<ImageObservationInput>, Problem> {
        let (left, right) = match (&self.left, &self.right) {
            (None, None) => return Ok(None),
            (Some(l), Some(r)) => (l, r),
            _ => return Err(Problem::invalid("give both --left and --right")),
        };
        let fiducial = self
            .fiducial
            .clone()
            .ok_or_else(|| Problem::invalid("--fiducial is required with images"))?;
        Ok(Some(ImageObservationInput {
            left: read_product(left, self.left_label.as_deref())?,
            right: read_product(right, self.right_label.as_deref())?,
            fiducial,
            sol: self.sol,
            joints_rad: self.joints.clone(),
            stereo_pair: self.stereo_pair.clone(),
            arm_error_m: self.arm_error_m,
        }))
    }
}

fn summary(r: &crate::wire::ImageDetectionResponse) -> String {
    let mut out = format!(
        "fiducial {} on sol {}, stereo pair {}\n",
        r.fiducial, r.sol, r.stereo_pair
    );
    for (eye, d) in [("left", &r.detections.left), ("right", &r.detections.right)] {
        let q = &d.quality;
        out.push_str(&format!(
            "{eye:5} {}: found ({:.3}, {:.3}) ±{:.3} px, predicted ({:.1}, {:.1}), window samples {}–{} lines {}–{}\n      contrast {:.3} ({:.0} DN, noise {:.1} DN), edge σ {:.2} px, fit residual {:.3} px, score {:.4}, saturated {}\n",
            d.product_id,
            d.pixel[0],
            d.pixel[1],
            d.pixel_sigma_px,
            d.predicted_pixel[0],
            d.predicted_pixel[1],
            d.window.min_px[0],
            d.window.max_px[0],
            d.window.min_px[1],
            d.window.max_px[1],
            q.michelson_contrast,
            q.contrast_dn,
            q.noise_dn,
            q.edge_sigma_px,
            q.fit_residual_px,
            q.score,
            if q.saturated {
                format!("{} px: the observation would be rejected", q.saturated_pixels)
            } else {
                "no".into()
            },
        ));
        if let (Some(corners), Some(tag)) = (&d.corners, &d.tag) {
            let list: Vec<String> = corners
                .iter()
                .map(|c| format!("({:.3}, {:.3})", c[0], c[1]))
                .collect();
            out.push_str(&format!(
                "      tag {} ({} cells off), corners {}\n",
                tag.id,
                tag.hamming_bits,
                list.join(" ")
            ));
        }
    }
    out
}

/// Run `epec detect`.
///
/// # Errors
/// As `POST /v1/rovers/{rover}/observations/from-images` with `dry_run`.
pub fn run_detect(a: DetectArgs) -> Result<Output, Problem> {
    let Some(input) = a.images.input()? else {
        return Err(Problem::invalid("give --left and --right"));
    };
    let found = with_service(&a.db, async |s| s.detect_in_images(&a.rover, &input).await)?;
    let response = crate::wire::image_detection_response(&found);
    if a.json {
        serde_json::to_value(&response)
            .map(Output::Json)
            .map_err(|e| crate::service::internal(&e))
    } else {
        Ok(Output::Text(summary(&response)))
    }
}

/// Record an observation from images (`epec observe --left --right`).
///
/// # Errors
/// As `POST /v1/rovers/{rover}/observations/from-images`.
pub fn run_observe_images(
    db: &Path,
    rover: &str,
    input: &ImageObservationInput,
) -> Result<Output, Problem> {
    let _lock = own(
        db,
        &format!("post them to the service (POST /v1/rovers/{rover}/observations/from-images)"),
    )?;
    let (recorded, found) = with_service(db, async |s| {
        let audit = crate::store::AuditContext::cli(
            "observation.create_from_images",
            "/v1/observations/{id}",
        );
        s.record_from_images(rover, input, Some(&audit)).await
    })?;
    let response = crate::wire::ImageObservationResponse {
        observation: crate::wire::observation_response(recorded)?,
        detections: crate::wire::detections(&found),
    };
    serde_json::to_value(&response)
        .map(Output::Json)
        .map_err(|e| crate::service::internal(&e))
}
