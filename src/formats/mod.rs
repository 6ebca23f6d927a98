//! Data products read as they come down: PDS3 labels (`odl`) and what a MER image label
//! says about its image, the camera and the arm (`mer_label`). Pure: no I/O, no HTTP.

pub mod mer_label;
pub mod odl;

/// Whether text is a PDS3 label rather than a JPL camera-model file.
pub fn looks_like_label(text: &str) -> bool {
    let first = text.trim_start();
    first.starts_with("PDS_VERSION_ID") || first.starts_with("ODL_VERSION_ID")
}
