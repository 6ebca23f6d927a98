//! Drawing the "real hardware" from a nominal model (EPEC paper §4, Table 1).
//!
//! Arm: every one of the 20 DH parameters (a, d in millimetres; α, θ offset in degrees)
//! gets independent Gaussian noise. Camera (CAHV, one eye): C moves by Gaussian noise per
//! axis; the whole camera turns by a rotation vector with Gaussian components (A, H, V
//! rotate together); the image centre (hc, vc) and the scales (hs, vs) shift by Gaussian
//! pixel noise, applied as `H += Δhc·A + Δhs·H'` and `V += Δvc·A + Δvs·V'`. A CAHVOR or
//! CAHVORE camera keeps its kind: O turns with A, and R, E (and the linearity) are left
//! as they are.
//!
//! Both return `None` when a draw makes the model invalid (possible only with error sets
//! far larger than the paper's, such as a scale error of the order of the focal length);
//! the simulation counts such a member as failed.

use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::ErrorSet;
use crate::geometry::camera::{CameraAdjustment, CameraModel};
use crate::geometry::kinematics::{ArmModel, DhJoint};

fn gauss<R: Rng>(rng: &mut R, sd: f64) -> f64 {
    if sd == 0.0 {
        return 0.0;
    }
    // sd is a finite positive constant from Table 1.
    Normal::new(0.0, sd).map_or(0.0, |n| n.sample(rng))
}

/// A perturbed copy of `nominal` for the error set.
pub fn perturb_arm<R: Rng>(nominal: &ArmModel, set: &ErrorSet, rng: &mut R) -> Option<ArmModel> {
    let len = set.arm_length_mm / 1000.0;
    let ang = set.arm_angle_deg.to_radians();
    let joints: Vec<DhJoint> = nominal
        .joints()
        .iter()
        .map(|j| DhJoint {
            a_m: j.a_m + gauss(rng, len),
            d_m: j.d_m + gauss(rng, len),
            alpha_rad: j.alpha_rad + gauss(rng, ang),
            theta_offset_rad: j.theta_offset_rad + gauss(rng, ang),
            ..j.clone()
        })
        .collect();
    ArmModel::new(joints, *nominal.rover_from_base(), nominal.tools().to_vec()).ok()
}

/// A perturbed copy of a camera for the error set.
pub fn perturb_camera<R: Rng>(
    nominal: &CameraModel,
    set: &ErrorSet,
    rng: &mut R,
) -> Option<CameraModel> {
    let c_sd = set.cam_center_mm / 1000.0;
    let a_sd = set.cam_pointing_deg.to_radians();
    let center_m = Vector3::new(gauss(rng, c_sd), gauss(rng, c_sd), gauss(rng, c_sd));
    let rotation_rad = Vector3::new(gauss(rng, a_sd), gauss(rng, a_sd), gauss(rng, a_sd));
    let (hc_px, vc_px) = (
        gauss(rng, set.cam_image_center_px),
        gauss(rng, set.cam_image_center_px),
    );
    let (hs_px, vs_px) = (gauss(rng, set.cam_scale_px), gauss(rng, set.cam_scale_px));
    nominal
        .adjusted(&CameraAdjustment {
            center_m,
            rotation_rad,
            hc_px,
            vc_px,
            hs_px,
            vs_px,
        })
        .ok()
}
