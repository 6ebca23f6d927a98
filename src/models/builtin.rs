//! The built-in rover models, embedded from `models/` at build time.
//!
//! Opportunity (`mer-b`) has its real front-hazcam and navcam left eyes; both right eyes
//! are stand-ins (the left model moved along H' by the baseline) and say so in their
//! comments. Spirit (`mer-a`) has its real arm parameters; no public Spirit camera model
//! was found, so its front-hazcam pair reuses Opportunity's models (the rovers are built
//! alike), which [`BuiltinRover::notes`] states.

use crate::geometry::camera::CameraModel;
use crate::geometry::camera_file::{ModelFile, parse_model_file};
use crate::geometry::kinematics::ArmModel;

use super::arm_json::{ArmModelDoc, parse_arm_model};

/// Arm model text of Opportunity.
pub const MER_B_ARM: &str = include_str!("../../models/mer-b/arm.json");
/// Arm model text of Spirit.
pub const MER_A_ARM: &str = include_str!("../../models/mer-a/arm.json");
/// Opportunity front hazcam, left eye (real).
pub const MER_B_HAZCAM_LEFT: &str = include_str!("../../models/mer-b/front_hazcam_left.cahvore");
/// Opportunity front hazcam, right eye (stand-in).
pub const MER_B_HAZCAM_RIGHT: &str = include_str!("../../models/mer-b/front_hazcam_right.cahvore");
/// Opportunity navcam, left eye (real).
pub const MER_B_NAVCAM_LEFT: &str = include_str!("../../models/mer-b/navcam_left.cahvor");
/// Opportunity navcam, right eye (stand-in).
pub const MER_B_NAVCAM_RIGHT: &str = include_str!("../../models/mer-b/navcam_right.cahvor");

/// A stereo pair as built in.
#[derive(Debug, Clone)]
pub struct BuiltinPair {
    /// Pair name, e.g. `front_hazcam`.
    pub name: &'static str,
    /// Left-eye file text.
    pub left_text: &'static str,
    /// Right-eye file text.
    pub right_text: &'static str,
    /// Parsed left eye.
    pub left: ModelFile,
    /// Parsed right eye.
    pub right: ModelFile,
}

/// A built-in rover.
#[derive(Debug, Clone)]
pub struct BuiltinRover {
    /// `mer-a` or `mer-b`.
    pub id: &'static str,
    /// Human name.
    pub name: &'static str,
    /// The arm-model JSON text.
    pub arm_text: &'static str,
    /// The parsed arm document.
    pub arm_doc: ArmModelDoc,
    /// The arm model.
    pub arm: ArmModel,
    /// Stereo pairs.
    pub pairs: Vec<BuiltinPair>,
    /// Provenance caveats to show with the models.
    pub notes: &'static str,
}

fn pair(name: &'static str, left_text: &'static str, right_text: &'static str) -> BuiltinPair {
    // The embedded files are checked by the tests in this module; failing here means the
    // binary itself was built from broken data.
    let parse = |t: &str| {
        parse_model_file(t).unwrap_or_else(|e| panic!("built-in camera model {name}: {e}"))
    };
    BuiltinPair {
        name,
        left_text,
        right_text,
        left: parse(left_text),
        right: parse(right_text),
    }
}

fn arm(text: &'static str) -> (ArmModelDoc, ArmModel) {
    parse_arm_model(text).unwrap_or_else(|e| panic!("built-in arm model: {e}"))
}

/// The ids of the built-in rovers.
pub const BUILTIN_ROVER_IDS: [&str; 2] = ["mer-a", "mer-b"];

/// A built-in rover by id.
pub fn builtin_rover(id: &str) -> Option<BuiltinRover> {
    match id {
        "mer-b" => {
            let (arm_doc, arm) = arm(MER_B_ARM);
            Some(BuiltinRover {
                id: "mer-b",
                name: "Opportunity",
                arm_text: MER_B_ARM,
                arm_doc,
                arm,
                pairs: vec![
                    pair("front_hazcam", MER_B_HAZCAM_LEFT, MER_B_HAZCAM_RIGHT),
                    pair("navcam", MER_B_NAVCAM_LEFT, MER_B_NAVCAM_RIGHT),
                ],
                notes: "Left eyes are real (hazcam S/N 120, navcam S/N 102); both right eyes are stand-ins: the left model moved along H' by the baseline (0.10 m hazcam, 0.20 m navcam).",
            })
        }
        "mer-a" => {
            let (arm_doc, arm) = arm(MER_A_ARM);
            Some(BuiltinRover {
                id: "mer-a",
                name: "Spirit",
                arm_text: MER_A_ARM,
                arm_doc,
                arm,
                pairs: vec![pair("front_hazcam", MER_B_HAZCAM_LEFT, MER_B_HAZCAM_RIGHT)],
                notes: "Arm parameters are Spirit's own. No public Spirit camera model was found: its front_hazcam pair is STAND-IN data, Opportunity's left hazcam and its stand-in right eye.",
            })
        }
        _ => None,
    }
}

/// All built-in rovers.
pub fn builtin_rovers() -> Vec<BuiltinRover> {
    BUILTIN_ROVER_IDS
        .iter()
        .filter_map(|id| builtin_rover(id))
        .collect()
}

/// Convenience: the left and right camera of a built-in pair.
pub fn builtin_pair(rover: &str, pair: &str) -> Option<(CameraModel, CameraModel)> {
    let r = builtin_rover(rover)?;
    let p = r.pairs.into_iter().find(|p| p.name == pair)?;
    Some((p.left.model, p.right.model))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn every_builtin_rover_parses() {
        let rovers = builtin_rovers();
        assert_eq!(rovers.len(), 2);
        for r in &rovers {
            for tool in ["turret", "mi", "rat", "mb", "apxs"] {
                assert!(r.arm.tool(tool).is_ok(), "{} lacks {tool}", r.id);
            }
        }
    }

    #[test]
    fn stand_in_right_eyes_are_the_left_moved_along_h_prime_and_say_so() {
        for (pair, baseline) in [("front_hazcam", 0.10), ("navcam", 0.20)] {
            let rover = builtin_rover("mer-b").expect("built in");
            let p = rover.pairs.iter().find(|p| p.name == pair).expect("pair");
            let (l, r) = (&p.left.model, &p.right.model);
            // H' computed here from the file's A and H, independently of CameraModel.
            let v = l.vectors();
            let hc = v.a.dot(&v.h);
            let hp = (v.h - v.a * hc) / v.a.cross(&v.h).norm();
            let moved: Vector3<f64> = r.center_m() - l.center_m();
            assert!(
                (moved - hp * baseline).norm() < 1e-12,
                "{pair}: moved {moved}"
            );
            assert_eq!(r.vectors().a, v.a);
            assert!(p.right.comments.iter().any(|c| c.contains("STAND-IN")));
            assert!(!p.left.comments.iter().any(|c| c.contains("STAND-IN")));
        }
    }
}
