//! Observations from the images' own PDS labels: joints, sol and cameras come from the
//! two labels, the fiducial's pixels from the operator.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::Service;
use super::input::{Gravity, JointAngles, ObservationInput, Pixel, Sighting, Sol, Temperatures};
use super::observations::RecordedObservation;
use crate::formats::mer_label::{MerLabel, rover_of_host};
use crate::geometry::camera::CameraModel;
use crate::problem::{Category, Problem};

/// How close a label's camera vector must be to the stored model's, relative to the
/// vector's length: labels print six significant digits, so a faithful copy differs by
/// at most half a unit in the sixth digit (5e-6 relative); 1e-5 allows for that rounding
/// on both sides.
pub const CAMERA_MATCH_RELATIVE: f64 = 1e-5;

/// Joints of two labels of one stereo pair are read from one telemetry sample: they are
/// printed alike, so any difference beyond print rounding (1e-6 rad at six digits) means
/// the labels are not a pair.
pub const JOINT_MATCH_RAD: f64 = 1e-6;

/// The gravity vectors of two labels of one stereo pair come from one attitude sample
/// too; components print with six significant digits (at most 5e-7 of rounding for a
/// component below 1), so 1e-5 is print rounding with a wide margin.
pub const GRAVITY_MATCH: f64 = 1e-5;

/// A label observation: the two labels, the fiducial and its pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelObservationInput {
    /// The left image's label.
    pub left: MerLabel,
    /// The right image's label.
    pub right: MerLabel,
    /// The tool frame that is the fiducial.
    pub fiducial: String,
    /// The fiducial in the left image.
    pub left_pixel: Pixel,
    /// The fiducial in the right image.
    pub right_pixel: Pixel,
}

fn label_problem(slug: &'static str, detail: String) -> Problem {
    Problem::new(Category::InvalidInput, slug, "Labels do not fit", detail)
}

/// The first vector of `label` that differs from `stored`'s beyond the tolerance, with
/// the difference, relative to the vector's length.
fn first_difference(label: &CameraModel, stored: &CameraModel) -> Option<(&'static str, f64)> {
    if label.kind() != stored.kind() {
        return Some(("kind", f64::INFINITY));
    }
    let (a, b) = (label.vectors(), stored.vectors());
    let pairs: [(&'static str, Vector3<f64>, Vector3<f64>); 7] = [
        ("C", a.c, b.c),
        ("A", a.a, b.a),
        ("H", a.h, b.h),
        ("V", a.v, b.v),
        ("O", a.o, b.o),
        ("R", a.r, b.r),
        ("E", a.e, b.e),
    ];
    pairs.into_iter().find_map(|(name, x, y)| {
        let d = (x - y).norm();
        // A vector of (nearly) zero length (R, E of a simpler model) is compared in its
        // own units.
        let scale = y.norm().max(1.0);
        (d > CAMERA_MATCH_RELATIVE * scale).then_some((name, d / scale))
    })
}

impl Service {
    /// Record an observation from two image labels: the rover, sol and joints must agree
    /// between the labels and with the rover, and the labels' cameras must be one of the
    /// rover's current stereo pairs (each vector within [`CAMERA_MATCH_RELATIVE`] of its
    /// length). The stored observation keeps the two product ids.
    ///
    /// # Errors
    /// Invalid input naming what does not fit; otherwise as
    /// [`Service::record_observation`].
    pub async fn record_from_labels(
        &self,
        rover: &str,
        input: &LabelObservationInput,
        audit: Option<&crate::store::AuditContext>,
    ) -> Result<RecordedObservation, Problem> {
        let observation = self
            .label_pair(rover, &input.left, &input.right)
            .await?
            .observation(
                input.fiducial.clone(),
                Sighting::Point {
                    left: input.left_pixel,
                    right: input.right_pixel,
                },
                None,
            );
        self.record_observation(rover, &observation, audit).await
    }

    /// What two labels of one stereo pair say about an observation, checked as
    /// [`Service::record_from_labels`] describes.
    ///
    /// # Errors
    /// Invalid input naming what does not fit.
    pub async fn label_pair(
        &self,
        rover: &str,
        l: &MerLabel,
        r: &MerLabel,
    ) -> Result<LabelPair, Problem> {
        for (eye, label) in [("left", l), ("right", r)] {
            let named = rover_of_host(&label.host_id).map(|x| x.0);
            if named != Some(rover) {
                return Err(label_problem(
                    "label-rover-mismatch",
                    format!(
                        "the {eye} label ({}) is from {} ({}), not rover {rover}",
                        label.product_id,
                        label.host_id,
                        named.unwrap_or("an unknown rover")
                    ),
                ));
            }
            let expected = if eye == "left" { "LEFT" } else { "RIGHT" };
            if let Some(f) = &label.frame
                && f != expected
            {
                return Err(label_problem(
                    "label-eye-mismatch",
                    format!("the {eye} label ({}) is a {f} image", label.product_id),
                ));
            }
        }
        if l.sol != r.sol {
            return Err(label_problem(
                "label-sol-mismatch",
                format!("the labels are from sols {} and {}", l.sol, r.sol),
            ));
        }
        let (Some(li), Some(ri)) = (&l.idd, &r.idd) else {
            return Err(label_problem(
                "label-no-arm-state",
                "a label has no IDD_ARTICULATION_STATE: the joints are unknown".into(),
            ));
        };
        for (j, (a, b)) in li.encoders_rad.iter().zip(&ri.encoders_rad).enumerate() {
            if (a - b).abs() > JOINT_MATCH_RAD {
                return Err(label_problem(
                    "label-joints-mismatch",
                    format!(
                        "joint {} is {a} rad in the left label and {b} rad in the right",
                        j + 1
                    ),
                ));
            }
        }
        let view = self.rover_detail(rover).await?;
        let mut closest: Option<(String, &'static str, &'static str, f64)> = None;
        let mut matched = None;
        for pair in &view.pairs {
            let (rec, cams) = self.pair_models(view.rover.id, &pair.name).await?;
            let left = first_difference(&l.camera.model, &cams.0);
            let right = first_difference(&r.camera.model, &cams.1);
            match (left, right) {
                (None, None) => {
                    matched = Some(rec.name.clone());
                    break;
                }
                (Some((c, d)), _) => {
                    if closest.as_ref().is_none_or(|x| d < x.3) {
                        closest = Some((rec.name.clone(), "left", c, d));
                    }
                }
                (None, Some((c, d))) => {
                    if closest.as_ref().is_none_or(|x| d < x.3) {
                        closest = Some((rec.name.clone(), "right", c, d));
                    }
                }
            }
        }
        let Some(stereo_pair) = matched else {
            let detail = match closest {
                Some((pair, eye, c, d)) => format!(
                    "the labels' cameras are none of rover {rover}'s current stereo pairs; nearest is {pair}, whose {eye} {c} differs by {d:.3e} of its length (tolerance {CAMERA_MATCH_RELATIVE:e})"
                ),
                None => format!("rover {rover} has no stereo pairs"),
            };
            return Err(label_problem("label-camera-mismatch", detail));
        };
        let gravity_rover = match (li.gravity_rover, ri.gravity_rover) {
            (Some(a), Some(b)) => {
                if let Some(k) = (0..3).find(|&k| (a[k] - b[k]).abs() > GRAVITY_MATCH) {
                    return Err(label_problem(
                        "label-gravity-mismatch",
                        format!(
                            "gravity component {k} is {} in the left label and {} in the right",
                            a[k], b[k]
                        ),
                    ));
                }
                Some(Gravity::new(&a, "the left label's gravity vector")?)
            }
            (a, b) => a
                .or(b)
                .map(|g| Gravity::new(&g, "the labels' gravity vector"))
                .transpose()?,
        };
        let readings: BTreeMap<String, f64> = li
            .temperatures_c
            .iter()
            .filter_map(|(name, t)| t.map(|t| (name.clone(), t)))
            .collect();
        Ok(LabelPair {
            gravity_rover,
            temperatures_c: Temperatures::new(&readings, "the left label's joint temperatures")?,
            sol: Sol::new(l.sol)?,
            joints: JointAngles::new(&li.encoders_rad, "the labels' joint encoders")?,
            stereo_pair,
            source_products: vec![l.product_id.clone(), r.product_id.clone()],
        })
    }
}

/// What a pair of labels gives an observation: everything but the fiducial and its
/// pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelPair {
    /// Sol of the images.
    pub sol: Sol,
    /// Joint angles from the encoders.
    pub joints: JointAngles,
    /// The rover's stereo pair whose current cameras the labels' are.
    pub stereo_pair: String,
    /// Gravity in the rover frame, when given.
    pub gravity_rover: Option<Gravity>,
    /// Joint temperatures.
    pub temperatures_c: Temperatures,
    /// The two product ids.
    pub source_products: Vec<String>,
}

impl LabelPair {
    /// The observation of `fiducial` seen as `sighting`.
    pub fn observation(
        self,
        fiducial: String,
        sighting: Sighting,
        detector: Option<super::records::Detector>,
    ) -> ObservationInput {
        ObservationInput {
            gravity_rover: self.gravity_rover,
            temperatures_c: self.temperatures_c,
            sol: self.sol,
            fiducial,
            joints: self.joints,
            stereo_pair: self.stereo_pair,
            detector,
            sighting,
            source_products: self.source_products,
        }
    }
}
