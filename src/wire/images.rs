//! Observations from images: what the detector found in each eye.

use super::*;
use crate::service::images::{EyeDetection, ImageDetections};

/// The pixels searched in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetectionWindow {
    /// First `(sample, line)` searched (pixel centres; the first pixel's centre is (0, 0)).
    #[schema(min_items = 2, max_items = 2)]
    pub min_px: [i64; 2],
    /// Last `(sample, line)` searched.
    #[schema(min_items = 2, max_items = 2)]
    pub max_px: [i64; 2],
    /// How far from the predicted pixel the fiducial's centre may be, pixels.
    pub search_radius_px: f64,
    /// How far from its kinematic position the fiducial may be, metres: the a-priori arm
    /// error plus 3σ of the joints' reading.
    pub bound_m: f64,
}

/// How good one detection is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetectionQuality {
    /// The ring's level above its background, DN (negative for a dark ring); for a tag,
    /// its white level above its black.
    pub contrast_dn: f64,
    /// Michelson contrast against the surround, 0 to 1.
    pub michelson_contrast: f64,
    /// The background, DN.
    pub background_dn: f64,
    /// The image's noise in the window, DN.
    pub noise_dn: f64,
    /// Root mean square of what the fit left, DN.
    pub residual_rms_dn: f64,
    /// The fit's residual as an edge displacement, pixels.
    pub fit_residual_px: f64,
    /// The edge's width σ (blur and pixel footprint), pixels: its sharpness.
    pub edge_sigma_px: f64,
    /// Correlation of the fitted image with the pixels, −1 to 1.
    pub score: f64,
    /// Saturated pixels on the fiducial.
    pub saturated_pixels: usize,
    /// Their share of the fiducial's pixels.
    pub saturation_fraction: f64,
    /// True when any pixel on the fiducial is saturated: the observation is rejected
    /// (`saturated`).
    pub saturated: bool,
    /// Iterations of the fit.
    pub iterations: usize,
}

/// The fiducial found in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EyeDetectionResult {
    /// The product (its `PRODUCT_ID`, or the file's name).
    pub product_id: String,
    /// The fiducial's centre pixel `(sample, line)` (the ring's, or the tag's), fitted
    /// through the camera model.
    #[schema(min_items = 2, max_items = 2)]
    pub pixel: [f64; 2],
    /// An AprilTag's four corners `(sample, line)`, the black border's outer corners in
    /// the arm model's corner layout; absent for a ring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<[f64; 2]>>)]
    pub corners: Option<Vec<[f64; 2]>>,
    /// What an AprilTag's data cells read as; absent for a ring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag: Option<TagReading>,
    /// σ of the pixel (of a tag's worst corner) along its worst axis, pixels.
    pub pixel_sigma_px: f64,
    /// Where the arm's pose projects, `(sample, line)`.
    #[schema(min_items = 2, max_items = 2)]
    pub predicted_pixel: [f64; 2],
    /// The window searched.
    pub window: DetectionWindow,
    /// Quality figures.
    pub quality: DetectionQuality,
}

/// What an AprilTag's 36 data cells read as.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TagReading {
    /// The family's id nearest the cells read (the arm model's, or the tag is not
    /// found).
    pub id: usize,
    /// Cells that read differently from that id's code (at most 2 are accepted).
    pub hamming_bits: u32,
}

/// Both eyes' detections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Detections {
    /// Left eye.
    pub left: EyeDetectionResult,
    /// Right eye.
    pub right: EyeDetectionResult,
}

/// What `from-images` found, with `dry_run` (nothing stored) or from `epec detect`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ImageDetectionResponse {
    /// True: nothing was stored.
    pub dry_run: bool,
    /// The fiducial.
    pub fiducial: String,
    /// Sol of the images.
    pub sol: i64,
    /// Joint angles, radians.
    pub joints_rad: Vec<f64>,
    /// The stereo pair.
    pub stereo_pair: String,
    /// The products.
    pub source_products: Vec<String>,
    /// The detections.
    pub detections: Detections,
}

/// An observation made from images: the observation, and what was found in each eye.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ImageObservationResponse {
    /// The stored observation, as `POST /observations` answers it.
    #[serde(flatten)]
    pub observation: ObservationResponse,
    /// The detections.
    pub detections: Detections,
}

fn eye(d: &EyeDetection) -> EyeDetectionResult {
    let q = &d.detection.quality;
    let w = &d.window;
    EyeDetectionResult {
        product_id: d.product_id.clone(),
        pixel: [d.detection.pixel.x, d.detection.pixel.y],
        corners: (!d.detection.corners.is_empty())
            .then(|| d.detection.corners.iter().map(|c| [c.x, c.y]).collect()),
        tag: d.detection.reading.map(|r| TagReading {
            id: r.id,
            hamming_bits: r.hamming_bits,
        }),
        pixel_sigma_px: d.detection.pixel_sigma_px,
        predicted_pixel: [w.predicted_pixel.x, w.predicted_pixel.y],
        window: DetectionWindow {
            min_px: w.rect.min_px,
            max_px: w.rect.max_px,
            search_radius_px: w.search_radius_px,
            bound_m: w.bound_m,
        },
        quality: DetectionQuality {
            contrast_dn: q.contrast_dn,
            michelson_contrast: q.michelson_contrast,
            background_dn: q.background_dn,
            noise_dn: q.noise_dn,
            residual_rms_dn: q.residual_rms_dn,
            fit_residual_px: q.fit_residual_px,
            edge_sigma_px: q.edge_sigma_px,
            score: q.score,
            saturated_pixels: q.saturated_pixels,
            saturation_fraction: q.saturation_fraction,
            saturated: q.saturated_pixels > 0,
            iterations: q.iterations,
        },
    }
}

/// The wire form of both detections.
pub fn detections(found: &ImageDetections) -> Detections {
    Detections {
        left: eye(&found.left),
        right: eye(&found.right),
    }
}

/// The wire form of a detection without storing.
pub fn image_detection_response(found: &ImageDetections) -> ImageDetectionResponse {
    let o = &found.observation;
    ImageDetectionResponse {
        dry_run: true,
        fiducial: o.fiducial.clone(),
        sol: o.sol.get(),
        joints_rad: o.joints.as_slice().to_vec(),
        stereo_pair: o.stereo_pair.clone(),
        source_products: o.source_products.clone(),
        detections: detections(found),
    }
}
