//! Model files: the JSON arm-model schema and the built-in rover models.
//!
//! This module owns the file formats of arm models (camera-model text lives in
//! `geometry::camera_file`, since ops people hand those files around as they are) and the
//! built-in MER models embedded in the binary from `models/`. It converts explicitly
//! between the serde types and the geometry types, so the math never sees JSON.

pub mod arm_json;
pub mod builtin;

pub use arm_json::{ArmModelDoc, ArmModelError, PoseDoc, parse_arm_model};
pub use builtin::{BuiltinRover, builtin_rover, builtin_rovers};
