//! The simulation's target grid.
//!
//! Tool (MI) points on a horizontal plane 0.20 m below the rover-frame origin (z is down),
//! x from 0.70 to 1.30 m and y from −0.55 to 0.45 m at 5 cm spacing, the tool pointing
//! straight down (elevation π/2, azimuth 0). A point is kept when the nominal IDD reaches
//! it (the solution nearest the zero joint vector becomes the target's IK seed) and both
//! nominal hazcams see it at least 40 px inside the image. The paper's own grid is not
//! published; its lab used 100 targets on a 5 cm grid, and this plane gives a comparable
//! count: 227 of the plane's 13 × 21 = 273 points are kept (docs/simulation.md).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Vector3;

use super::SimModels;
use crate::geometry::kinematics::IkTarget;

/// Grid spacing, metres.
pub const GRID_SPACING_M: f64 = 0.05;
/// Height of the target plane (rover frame, z down), metres.
pub const GRID_Z_M: f64 = 0.20;
/// x range of the grid, metres.
pub const GRID_X_M: [f64; 2] = [0.70, 1.30];
/// y range of the grid, metres.
pub const GRID_Y_M: [f64; 2] = [-0.55, 0.45];
/// How far inside each image a target must project, pixels.
pub const IMAGE_MARGIN_PX: f64 = 40.0;

/// One grid target.
#[derive(Debug, Clone, PartialEq)]
pub struct GridTarget {
    /// Tool point, metres.
    pub position_m: Vector3<f64>,
    /// Tool azimuth, radians.
    pub azimuth_rad: f64,
    /// Tool elevation, radians.
    pub elevation_rad: f64,
    /// Nominal IK solution, the seed of every solve near this target.
    pub joints_rad: Vec<f64>,
}

/// The grid and its reuse anchors.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The targets.
    pub targets: Vec<GridTarget>,
    /// Index of the target nearest the grid's centroid.
    pub workspace_centre: usize,
    /// Index of the target nearest the stereo pair's mean optical axis.
    pub fov_centre: usize,
    /// Index of the target farthest from the workspace centre.
    pub workspace_edge: usize,
}

/// Where the targets lie: a horizontal plane (rover frame) sampled on a square lattice,
/// the tool held at one azimuth and elevation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// x range, metres (inclusive).
    pub x_m: [f64; 2],
    /// y range, metres (inclusive).
    pub y_m: [f64; 2],
    /// Height of the plane, metres (z is down).
    pub z_m: f64,
    /// Lattice spacing, metres.
    pub spacing_m: f64,
    /// Tool azimuth, radians.
    pub azimuth_rad: f64,
    /// Tool elevation, radians (π/2: pointing straight down).
    pub elevation_rad: f64,
    /// How far inside each image a target must project, pixels.
    pub margin_px: f64,
}

/// Most lattice points a grid may have (the default has 273): each target costs three
/// locality evaluations per member.
pub const MAX_GRID_POINTS: usize = 10_000;

impl Default for GridSpec {
    fn default() -> Self {
        GridSpec {
            x_m: GRID_X_M,
            y_m: GRID_Y_M,
            z_m: GRID_Z_M,
            spacing_m: GRID_SPACING_M,
            azimuth_rad: 0.0,
            elevation_rad: FRAC_PI_2,
            margin_px: IMAGE_MARGIN_PX,
        }
    }
}

impl GridSpec {
    /// Check a grid from a file: finite values, ordered ranges, a spacing of 1 mm to 1 m,
    /// at most [`MAX_GRID_POINTS`] points, an elevation within ±π/2 and a margin ≥ 0.
    ///
    /// # Errors
    /// A sentence naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            self.x_m[0],
            self.x_m[1],
            self.y_m[0],
            self.y_m[1],
            self.z_m,
            self.spacing_m,
            self.azimuth_rad,
            self.elevation_rad,
            self.margin_px,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("every grid value must be finite".into());
        }
        if self.x_m[0] > self.x_m[1] || self.y_m[0] > self.y_m[1] {
            return Err("x_m and y_m must be [min, max] with min ≤ max".into());
        }
        if !(0.001..=1.0).contains(&self.spacing_m) {
            return Err(format!(
                "spacing_m must be between 0.001 and 1 m, got {}",
                self.spacing_m
            ));
        }
        if self.elevation_rad.abs() > FRAC_PI_2 || self.azimuth_rad.abs() > 2.0 * PI {
            return Err("elevation_rad must be within ±π/2 and azimuth_rad within ±2π".into());
        }
        if self.margin_px < 0.0 {
            return Err("margin_px must be ≥ 0".into());
        }
        let (nx, ny) = self.steps();
        if (nx + 1).saturating_mul(ny + 1) > MAX_GRID_POINTS {
            return Err(format!(
                "the grid has {} points; at most {MAX_GRID_POINTS} are allowed",
                (nx + 1).saturating_mul(ny + 1)
            ));
        }
        Ok(())
    }

    fn steps(&self) -> (usize, usize) {
        let n = |r: [f64; 2]| ((r[1] - r[0]) / self.spacing_m + 1e-9).floor() as usize;
        (n(self.x_m), n(self.y_m))
    }
}

/// Build the default grid for the models (the plane described above). Returns an empty
/// grid when nothing qualifies.
pub fn target_grid(models: &SimModels) -> Grid {
    target_grid_with(models, &GridSpec::default())
}

/// Build the grid of `spec` for the models (call [`GridSpec::validate`] first for a spec
/// from a file). Returns an empty grid when nothing qualifies.
pub fn target_grid_with(models: &SimModels, spec: &GridSpec) -> Grid {
    let mut targets = Vec::new();
    let (nx, ny) = spec.steps();
    for ix in 0..=nx {
        for iy in 0..=ny {
            let p = Vector3::new(
                spec.x_m[0] + ix as f64 * spec.spacing_m,
                spec.y_m[0] + iy as f64 * spec.spacing_m,
                spec.z_m,
            );
            let visible = [&models.left, &models.right].iter().all(|cam| {
                cam.project_point(&p)
                    .ok()
                    .and_then(|px| cam.border_distance_px(&px))
                    .is_some_and(|d| d >= spec.margin_px)
            });
            if !visible {
                continue;
            }
            let target = IkTarget {
                position_m: p,
                azimuth_rad: spec.azimuth_rad,
                elevation_rad: spec.elevation_rad,
            };
            if let Ok(sol) = models.arm.inverse(&models.tool, &target, None, &models.ik) {
                targets.push(GridTarget {
                    position_m: p,
                    azimuth_rad: spec.azimuth_rad,
                    elevation_rad: spec.elevation_rad,
                    joints_rad: sol.joints_rad,
                });
            }
        }
    }
    if targets.is_empty() {
        return Grid {
            targets,
            workspace_centre: 0,
            fov_centre: 0,
            workspace_edge: 0,
        };
    }
    let centroid = targets
        .iter()
        .fold(Vector3::zeros(), |a, t| a + t.position_m)
        / targets.len() as f64;
    let argmin = |f: &dyn Fn(&GridTarget) -> f64| {
        targets
            .iter()
            .enumerate()
            .min_by(|a, b| f(a.1).total_cmp(&f(b.1)))
            .map_or(0, |(i, _)| i)
    };
    let workspace_centre = argmin(&|t| (t.position_m - centroid).norm());
    let c = (models.left.center_m() + models.right.center_m()) * 0.5;
    let axis = (models.left.vectors().a + models.right.vectors().a).normalize();
    let fov_centre = argmin(&|t| {
        let v = t.position_m - c;
        (v - axis * v.dot(&axis)).norm()
    });
    let wc = targets[workspace_centre].position_m;
    let workspace_edge = argmin(&|t| -(t.position_m - wc).norm());
    Grid {
        targets,
        workspace_centre,
        fov_centre,
        workspace_edge,
    }
}
