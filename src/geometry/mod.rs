//! Pure geometry on nalgebra: camera models, stereo triangulation, SE(3) tools, rigid
//! registration and arm kinematics.
//!
//! Nothing here knows about HTTP, SQL, JSON or the file system beyond parsing text that
//! the caller hands in. Every fallible function returns a typed error that carries what was
//! measured, so the layers above can report it honestly.

pub mod camera;
pub mod camera_file;
pub mod kinematics;
pub mod registration;
pub mod se3;
pub mod spatial;
pub mod stereo;

use nalgebra::Vector3;

/// True when every component of `v` is finite.
pub(crate) fn is_finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}
