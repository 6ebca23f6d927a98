//! The simulation's target grid.
//!
//! Tool (MI) points on a horizontal plane 0.20 m below the rover-frame origin (z is down),
//! x from 0.70 to 1.30 m and y from −0.55 to 0.45 m at 5 cm spacing, the tool pointing
//! straight down (elevation π/2, azimuth 0). A point is kept when the nominal IDD reaches
//! it (the solution nearest the zero joint vector becomes the target's IK seed) and both
//! nominal hazcams see it at least 40 px inside the image. The paper's own grid is not
//! published; its lab used 100 targets on a 5 cm grid, and this plane gives a comparable
//! count: 227 of the plane's 13 × 21 = 273 points are kept (docs/simulation.md).

use std::f64::consts::FRAC_PI_2;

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

/// Build the grid for the models. Returns an empty grid when nothing qualifies.
pub fn target_grid(models: &SimModels) -> Grid {
    let mut targets = Vec::new();
    let nx = ((GRID_X_M[1] - GRID_X_M[0]) / GRID_SPACING_M).round() as usize;
    let ny = ((GRID_Y_M[1] - GRID_Y_M[0]) / GRID_SPACING_M).round() as usize;
    for ix in 0..=nx {
        for iy in 0..=ny {
            let p = Vector3::new(
                GRID_X_M[0] + ix as f64 * GRID_SPACING_M,
                GRID_Y_M[0] + iy as f64 * GRID_SPACING_M,
                GRID_Z_M,
            );
            let visible = [&models.left, &models.right].iter().all(|cam| {
                cam.project_point(&p)
                    .ok()
                    .and_then(|px| cam.border_distance_px(&px))
                    .is_some_and(|d| d >= IMAGE_MARGIN_PX)
            });
            if !visible {
                continue;
            }
            let target = IkTarget {
                position_m: p,
                azimuth_rad: 0.0,
                elevation_rad: FRAC_PI_2,
            };
            if let Ok(sol) = models.arm.inverse(&models.tool, &target, None, &models.ik) {
                targets.push(GridTarget {
                    position_m: p,
                    azimuth_rad: 0.0,
                    elevation_rad: FRAC_PI_2,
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
