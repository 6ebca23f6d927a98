//! Observations from the images themselves: two image products in, the fiducial found in
//! each where the arm says it is, and the observation made from the found pixels.
//!
//! A product is a MER PDS3 `.IMG` with its label attached, an image file with a detached
//! PDS3 label beside it, or a plain PNG or TIFF. With labels, the sol, the joints and the
//! stereo pair come from them (checked as `from-labels` checks them); without, the caller
//! gives them. The fiducial must carry an `appearance` in the arm model.

use std::sync::Arc;

use super::Service;
use super::input::{JointAngles, ObservationInput, Pixel, Sighting, Sol, Temperatures};
use super::observations::RecordedObservation;
use super::records::Detector;
use crate::formats::mer_label::MerLabel;
use crate::formats::{pds_image, raster};
use crate::geometry::camera::CameraModel;
use crate::geometry::kinematics::Appearance;
use crate::problem::{Category, Problem};
use crate::store::NewCrop;
use crate::vision::ring::{Ring, RingPrior, detect_ring};
use crate::vision::tag::{Tag, TagPrior, detect_tag};
use crate::vision::window::{DEFAULT_ARM_ERROR_M, SearchWindow, WindowError, search_window};
use crate::vision::{DetectError, Detection, GreyImage};

/// Largest side of a stored crop, pixels.
pub const MAX_CROP_SIDE_PX: usize = 128;

/// One image product as sent.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageProduct {
    /// Its file name (used in errors, and as its id when it has no label).
    pub name: String,
    /// The bytes.
    pub bytes: Vec<u8>,
    /// A detached PDS3 label for it, when sent beside it.
    pub detached_label: Option<String>,
}

/// An observation to make from two image products.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageObservationInput {
    /// The left eye's product.
    pub left: ImageProduct,
    /// The right eye's product.
    pub right: ImageProduct,
    /// The fiducial's tool-frame name.
    pub fiducial: String,
    /// Sol, for images without labels.
    pub sol: Option<i64>,
    /// Joint angles, radians, for images without labels.
    pub joints_rad: Option<Vec<f64>>,
    /// Stereo pair, for images without labels.
    pub stereo_pair: Option<String>,
    /// The a-priori arm error, metres (default: the arm model's `a_priori_error_m`, else
    /// [`DEFAULT_ARM_ERROR_M`]).
    pub arm_error_m: Option<f64>,
}

/// A product decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// The image.
    pub image: GreyImage,
    /// Its MER label, when it has one.
    pub label: Option<MerLabel>,
    /// `PRODUCT_ID`, or the file name.
    pub product_id: String,
}

/// A small piece of an image around the fiducial.
#[derive(Debug, Clone, PartialEq)]
pub struct Crop {
    /// The image pixel of the crop's first pixel.
    pub origin_px: [i64; 2],
    /// The pixels.
    pub image: GreyImage,
}

/// A stored crop, for display.
#[derive(Debug, Clone, PartialEq)]
pub struct CropView {
    /// The pixels.
    pub image: GreyImage,
    /// Where the fiducial was found, crop pixels.
    pub found_px: [f64; 2],
    /// Where the arm predicted it, crop pixels (may lie outside the crop).
    pub predicted_px: [f64; 2],
    /// A tag's corners found, crop pixels, in the layout's order (empty for a ring).
    pub corners_px: Vec<[f64; 2]>,
}

/// The fiducial found in one eye.
#[derive(Debug, Clone, PartialEq)]
pub struct EyeDetection {
    /// The product.
    pub product_id: String,
    /// Where it was searched for.
    pub window: SearchWindow,
    /// What was found.
    pub detection: Detection,
    /// The image around it.
    pub crop: Crop,
}

/// Both eyes' detections and the observation they make.
#[derive(Debug, Clone)]
pub struct ImageDetections {
    /// Left eye.
    pub left: EyeDetection,
    /// Right eye.
    pub right: EyeDetection,
    /// The observation, ready to compute.
    pub observation: ObservationInput,
    /// The rover and arm-model version the fiducial was predicted with.
    pub models: super::RoverModels,
    /// The stereo-pair row whose cameras the windows and fits used.
    pub stereo_pair_id: i64,
}

fn product_problem(detail: String) -> Problem {
    Problem::new(
        Category::InvalidInput,
        "invalid-image",
        "Image product cannot be read",
        detail,
    )
}

/// A stored crop for display, its marks in the crop's pixels.
///
/// # Errors
/// Internal when the stored PNG does not decode.
pub fn crop_view(crop: &NewCrop) -> Result<CropView, Problem> {
    let image = raster::read(&crop.png, "stored crop").map_err(|e| super::internal(&e))?;
    let rel = |p: [f64; 2]| {
        [
            p[0] - crop.origin_px[0] as f64,
            p[1] - crop.origin_px[1] as f64,
        ]
    };
    Ok(CropView {
        image,
        found_px: rel(crop.found_px),
        predicted_px: rel(crop.predicted_px),
        corners_px: crop.corners_px.iter().map(|c| rel(*c)).collect(),
    })
}

/// Decode one product (`eye` names it in errors).
///
/// # Errors
/// Invalid input (`invalid-image`) naming the eye, the product and the field.
pub fn decode(p: &ImageProduct, eye: &str) -> Result<Decoded, Problem> {
    let pds = |r: Result<pds_image::PdsImage, pds_image::ProductError>| {
        r.map_err(|e| product_problem(format!("the {eye} image: {e}")).with("eye", eye.into()))
    };
    let labelled = match &p.detached_label {
        Some(label) => Some(pds(pds_image::read_detached(label, &p.bytes, &p.name))?),
        None if crate::formats::looks_like_label(&String::from_utf8_lossy(
            &p.bytes[..p.bytes.len().min(64)],
        )) =>
        {
            Some(pds(pds_image::read_attached(&p.bytes, &p.name))?)
        }
        None => None,
    };
    match labelled {
        Some(product) => {
            let label = MerLabel::parse(&product.label_text).map_err(|e| {
                product_problem(format!("the {eye} image {}: label: {e}", p.name))
                    .with("eye", eye.into())
            })?;
            Ok(Decoded {
                image: product.image,
                product_id: label.product_id.clone(),
                label: Some(label),
            })
        }
        None => {
            let image = raster::read(&p.bytes, &p.name).map_err(|e| {
                product_problem(format!("the {eye} image: {e}")).with("eye", eye.into())
            })?;
            Ok(Decoded {
                image,
                label: None,
                product_id: p.name.clone(),
            })
        }
    }
}

/// The crop of at most [`MAX_CROP_SIDE_PX`] square centred on `pixel`.
pub fn crop_around(image: &GreyImage, pixel: &nalgebra::Vector2<f64>) -> Option<Crop> {
    let half = (MAX_CROP_SIDE_PX / 2) as i64;
    let (s0, l0) = (pixel.x.round() as i64 - half, pixel.y.round() as i64 - half);
    image
        .crop(s0, l0, MAX_CROP_SIDE_PX, MAX_CROP_SIDE_PX)
        .map(|(image, origin_px)| Crop { origin_px, image })
}

fn not_found(eye: &str, window: &SearchWindow, why: &str) -> Problem {
    let r = window.rect;
    Problem::new(
        Category::Impossible,
        "fiducial-not-found",
        "Fiducial not found",
        format!(
            "the fiducial was not found in the {eye} image's window, samples {} to {} by lines {} to {} around the predicted pixel ({:.1}, {:.1}): {why}",
            r.min_px[0], r.max_px[0], r.min_px[1], r.max_px[1], window.predicted_pixel.x, window.predicted_pixel.y
        ),
    )
    .with("eye", eye.into())
    .with(
        "window_px",
        serde_json::json!({"min": r.min_px, "max": r.max_px}),
    )
    .with(
        "predicted_pixel",
        serde_json::json!([window.predicted_pixel.x, window.predicted_pixel.y]),
    )
}

/// What to look for, where the arm says it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sought {
    /// A ring.
    Ring(Ring, RingPrior),
    /// An AprilTag.
    Tag(Tag, TagPrior),
}

impl Sought {
    /// The fiducial as the arm model describes it, at the tool pose the arm gives.
    ///
    /// # Errors
    /// Invalid input when the fiducial has no appearance.
    pub fn new(
        name: &str,
        tool: &crate::geometry::kinematics::ToolFrame,
        pose: &crate::geometry::kinematics::ToolPose,
    ) -> Result<Sought, Problem> {
        match tool.appearance {
            Some(Appearance::Ring {
                inner_radius_m,
                outer_radius_m,
                polarity,
            }) => Ok(Sought::Ring(
                Ring {
                    inner_radius_m,
                    outer_radius_m,
                    polarity,
                },
                RingPrior {
                    centre_m: pose.position_m,
                    normal: nalgebra::Unit::new_normalize(pose.rotation.column(2).into_owned()),
                },
            )),
            Some(Appearance::AprilTag { id, .. }) => {
                // The arm model holds the square layout (checked when it is registered):
                // corner 1 is (s/2, −s/2).
                let side_m = 2.0 * tool.corners_m.get(1).map_or(0.0, |c| c.x);
                Ok(Sought::Tag(
                    Tag {
                        side_m,
                        id: id as usize,
                    },
                    TagPrior {
                        centre_m: pose.position_m,
                        rotation: nalgebra::Rotation3::from_matrix(&pose.rotation),
                    },
                ))
            }
            None => Err(Problem::invalid(format!(
                "fiducial {name:?} has no appearance in the arm model: the detector does not know what to look for"
            ))),
        }
    }

    fn centre_m(&self) -> nalgebra::Vector3<f64> {
        match self {
            Sought::Ring(_, p) => p.centre_m,
            Sought::Tag(_, p) => p.centre_m,
        }
    }

    /// The radius of a circle around the centre that holds the fiducial, metres.
    fn radius_m(&self) -> f64 {
        match self {
            Sought::Ring(r, _) => r.outer_radius_m,
            // The white border's corner: 5 of the 8 cells of the side, from the centre.
            Sought::Tag(t, _) => t.side_m * 5.0 / 8.0 * std::f64::consts::SQRT_2,
        }
    }
}

/// Find the fiducial in one eye.
///
/// # Errors
/// Invalid input for an image whose size is not the camera's, a window that cannot be
/// made; `fiducial-not-found` when nothing in the window passes.
pub fn detect_eye(
    eye: &str,
    decoded: &Decoded,
    camera: &CameraModel,
    sought: &Sought,
    bound: (f64, Option<&nalgebra::Matrix3<f64>>),
) -> Result<EyeDetection, Problem> {
    let img = &decoded.image;
    if let Some([w, h]) = camera.dimensions_px()
        && (w as usize, h as usize) != (img.width(), img.height())
    {
        return Err(Problem::new(
            Category::InvalidInput,
            "image-size-mismatch",
            "Image is not the camera's size",
            format!(
                "the {eye} image {} is {} × {} pixels; its camera model is {w} × {h}",
                decoded.product_id,
                img.width(),
                img.height()
            ),
        )
        .with("eye", eye.into()));
    }
    let window = search_window(
        camera,
        &sought.centre_m(),
        sought.radius_m(),
        bound.0,
        bound.1,
    )
    .map_err(|e| match e {
        WindowError::Invalid(m) => Problem::invalid(m),
        other => Problem::new(
            Category::Impossible,
            "fiducial-not-found",
            "Fiducial not found",
            format!("the {eye} image: {other}"),
        )
        .with("eye", eye.into()),
    })?;
    let found = match sought {
        Sought::Ring(ring, prior) => {
            detect_ring(img, camera, ring, prior, &window).map(Detection::from)
        }
        Sought::Tag(tag, prior) => {
            detect_tag(img, camera, tag, prior, &window).map(Detection::from)
        }
    };
    let detection = found.map_err(|e| match e {
        DetectError::NotFound(why) => not_found(eye, &window, &why),
        DetectError::Camera(c) => not_found(eye, &window, &c.to_string()),
    })?;
    let crop = crop_around(img, &detection.pixel)
        .ok_or_else(|| super::internal(&"the crop around a found fiducial is empty"))?;
    Ok(EyeDetection {
        product_id: decoded.product_id.clone(),
        window,
        detection,
        crop,
    })
}

impl Service {
    /// Find the fiducial in both images and make the observation (not yet computed or
    /// stored).
    ///
    /// # Errors
    /// Invalid input for unreadable products, labels that do not fit, missing or
    /// contradicting sol, joints or stereo pair, a fiducial without an appearance;
    /// `fiducial-not-found` naming the eye and the window.
    pub async fn detect_in_images(
        &self,
        rover: &str,
        input: &ImageObservationInput,
    ) -> Result<ImageDetections, Problem> {
        let left = decode(&input.left, "left")?;
        let right = decode(&input.right, "right")?;
        let base = match (&left.label, &right.label) {
            (Some(l), Some(r)) => {
                for (given, name) in [
                    (input.sol.is_some(), "sol"),
                    (input.joints_rad.is_some(), "joints_rad"),
                    (input.stereo_pair.is_some(), "stereo_pair"),
                ] {
                    if given {
                        return Err(Problem::invalid(format!(
                            "{name} is given by the images' labels; leave it out"
                        )));
                    }
                }
                self.label_pair(rover, l, r).await?
            }
            (None, None) => {
                let missing = |name: &str| {
                    Problem::invalid(format!(
                        "{name} is required for images without PDS labels (PNG, TIFF)"
                    ))
                };
                super::labels::LabelPair {
                    sol: Sol::new(input.sol.ok_or_else(|| missing("sol"))?)?,
                    joints: JointAngles::new(
                        input
                            .joints_rad
                            .as_deref()
                            .ok_or_else(|| missing("joints_rad"))?,
                        "joints_rad",
                    )?,
                    stereo_pair: input
                        .stereo_pair
                        .clone()
                        .ok_or_else(|| missing("stereo_pair"))?,
                    gravity_rover: None,
                    temperatures_c: Temperatures::default(),
                    source_products: vec![left.product_id.clone(), right.product_id.clone()],
                }
            }
            _ => {
                return Err(Problem::invalid(
                    "one image has a PDS label and the other has none: send a stereo pair's two products"
                        .to_string(),
                ));
            }
        };
        let models = self.current_models(rover).await?;
        let tool = models
            .arm
            .tool(&input.fiducial)
            .map_err(|e| Problem::invalid(e.to_string()))?;
        let q = base.joints.as_slice().to_vec();
        let pose = models
            .arm
            .forward(&input.fiducial, &q)
            .map_err(|e| Problem::invalid(e.to_string()))?;
        let covariance = models
            .arm
            .position_covariance(&input.fiducial, &q)
            .map_err(|e| Problem::invalid(e.to_string()))?;
        let sought = Sought::new(&input.fiducial, tool, &pose)?;
        let (pair, cams) = self.pair_models(models.rover.id, &base.stereo_pair).await?;
        // The request's arm error, else the rover's arm model's, else the default.
        let arm_error = input
            .arm_error_m
            .or(models.arm.a_priori_error_m())
            .unwrap_or(DEFAULT_ARM_ERROR_M);
        let task = {
            let cams = Arc::clone(&cams);
            move || -> Result<(EyeDetection, EyeDetection), Problem> {
                let bound = (arm_error, Some(&covariance));
                // The two eyes are independent: each on its own core.
                std::thread::scope(|scope| {
                    let l = scope.spawn(|| detect_eye("left", &left, &cams.0, &sought, bound));
                    let r = detect_eye("right", &right, &cams.1, &sought, bound);
                    let l = l
                        .join()
                        .map_err(|_| super::internal(&"the left eye's detection panicked"))?;
                    Ok((l?, r?))
                })
            }
        };
        let (l, r) = tokio::task::spawn_blocking(task)
            .await
            .map_err(|e| super::internal(&e))??;
        let detector = Detector {
            saturation_fraction: Some(
                l.detection
                    .quality
                    .saturation_fraction
                    .max(r.detection.quality.saturation_fraction),
            ),
            contrast: Some(
                l.detection
                    .quality
                    .michelson_contrast
                    .min(r.detection.quality.michelson_contrast),
            ),
            score: Some(l.detection.quality.score.min(r.detection.quality.score)),
            edge_sigma_px: Some(
                l.detection
                    .quality
                    .edge_sigma_px
                    .max(r.detection.quality.edge_sigma_px),
            ),
            fit_residual_px: Some(
                l.detection
                    .quality
                    .fit_residual_px
                    .max(r.detection.quality.fit_residual_px)
                    .min(100.0),
            ),
        };
        let pixel =
            |d: &EyeDetection, name| Pixel::new(&[d.detection.pixel.x, d.detection.pixel.y], name);
        let sighting = if l.detection.corners.is_empty() {
            Sighting::Point {
                left: pixel(&l, "the left detection")?,
                right: pixel(&r, "the right detection")?,
            }
        } else {
            let corner = |c: &nalgebra::Vector2<f64>, name| Pixel::new(&[c.x, c.y], name);
            let corners = l
                .detection
                .corners
                .iter()
                .zip(&r.detection.corners)
                .map(|(a, b)| Ok([corner(a, "a left corner")?, corner(b, "a right corner")?]))
                .collect::<Result<Vec<_>, Problem>>()?;
            Sighting::Corners(corners)
        };
        let observation = base.observation(input.fiducial.clone(), sighting, Some(detector));
        Ok(ImageDetections {
            left: l,
            right: r,
            observation,
            models,
            stereo_pair_id: pair.id,
        })
    }

    /// Find the fiducial in both images and record the observation, keeping each eye's
    /// crop.
    ///
    /// # Errors
    /// As [`Service::detect_in_images`] and [`Service::record_observation`].
    pub async fn record_from_images(
        &self,
        rover: &str,
        input: &ImageObservationInput,
        audit: Option<&crate::store::AuditContext>,
    ) -> Result<(RecordedObservation, ImageDetections), Problem> {
        let found = self.detect_in_images(rover, input).await?;
        // The observation is computed with the models the fiducial was found with: a
        // stereo pair registered meanwhile would triangulate pixels its cameras did not
        // predict, so that is refused and the caller repeats the request.
        let models = &found.models;
        let mut computed = self
            .compute(models, &found.observation, "observation", &[])
            .await?;
        if computed.pair.id != found.stereo_pair_id {
            return Err(Problem::new(
                Category::Conflict,
                "models-changed",
                "Models changed during the request",
                format!(
                    "stereo pair {} got a new version while the fiducial was being found; repeat the request",
                    found.observation.stereo_pair
                ),
            ));
        }
        for (eye, d) in [("left", &found.left), ("right", &found.right)] {
            computed.new.crops.push(NewCrop {
                eye,
                png: raster::write_png(&d.crop.image, raster::Depth::Sixteen)
                    .map_err(|e| super::internal(&e))?,
                origin_px: d.crop.origin_px,
                found_px: [d.detection.pixel.x, d.detection.pixel.y],
                predicted_px: [d.window.predicted_pixel.x, d.window.predicted_pixel.y],
                corners_px: d.detection.corners.iter().map(|c| [c.x, c.y]).collect(),
            });
        }
        let recorded = self
            .store_computed(models, vec![computed], audit)
            .await?
            .pop()
            .ok_or_else(|| super::internal(&"no observation stored"))?;
        Ok((recorded, found))
    }

    /// One eye's crop of an observation made from images, with where the fiducial was
    /// found and where the arm predicted it, in the crop's pixels.
    ///
    /// # Errors
    /// Not found when the observation has no crop for the eye.
    pub async fn observation_crop(&self, id: i64, eye: &str) -> Result<CropView, Problem> {
        if eye != "left" && eye != "right" {
            return Err(Problem::new(
                Category::NotFound,
                "not-found",
                "Not found",
                format!("no crop {eye:?}: the crops are left.png and right.png"),
            ));
        }
        crop_view(&self.store.observation_crop(id, eye).await?)
    }
}
