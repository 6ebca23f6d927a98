//! Data products read as they come down: PDS3 labels (`odl`) and what a MER image label
//! says about its image, the camera and the arm (`mer_label`), PDS3 image products
//! (`pds_image`) and PNG and TIFF images (`raster`). Pure: no I/O, no HTTP.

pub mod mer_label;
pub mod odl;
pub mod pds_image;
pub mod raster;

/// Whether text is a PDS3 label rather than a JPL camera-model file.
pub fn looks_like_label(text: &str) -> bool {
    let first = text.trim_start();
    first.starts_with("PDS_VERSION_ID") || first.starts_with("ODL_VERSION_ID")
}

/// A camera-model text that is either a JPL model file or a PDS image label.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraTextError {
    /// A model file that does not parse.
    #[error(transparent)]
    File(#[from] crate::geometry::camera_file::ModelFileError),
    /// A label that does not parse.
    #[error(transparent)]
    Label(#[from] mer_label::LabelError),
}

/// Read a camera model from a JPL model file or from a PDS image label (its
/// `GEOMETRIC_CAMERA_MODEL`, with a comment naming the product).
///
/// # Errors
/// [`CameraTextError`] naming the line.
pub fn camera_from_text(
    text: &str,
) -> Result<crate::geometry::camera_file::ModelFile, CameraTextError> {
    if !looks_like_label(text) {
        return Ok(crate::geometry::camera_file::parse_model_file(text)?);
    }
    let label = mer_label::MerLabel::parse(text)?;
    let source = format!(
        "From the PDS label of {} ({}, sol {}, calibration {}).",
        label.product_id,
        label.instrument_id,
        label.sol,
        label
            .camera
            .calibration_source_id
            .as_deref()
            .unwrap_or("not given")
    );
    Ok(crate::geometry::camera_file::ModelFile {
        model: label.camera.model,
        comments: vec![source],
    })
}
