//! Waypoint completion by plane crossing (the Ranger/EASE truss-assembly work, University
//! of Maryland Space Systems Laboratory; `docs/sources.md`).
//!
//! A waypoint is reached when the measured tool has crossed the plane through the
//! waypoint normal to the approach `u = waypoint − previous waypoint` (or the start): with
//! `w = waypoint − measurement` the tool is still approaching while `u·w > 0`, and the
//! translation counts as achieved when `u·w ≤ 0` (a measurement exactly on the plane
//! counts) for N consecutive measurements, each also within the waypoint's rotation bound
//! when it has one. Noise across the approach can no longer complete a waypoint early, as a
//! distance threshold would.

use nalgebra::{Rotation3, Vector3};

/// One waypoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    /// Where the tool should get to, metres.
    pub position_m: Vector3<f64>,
    /// The orientation to hold (identity when not given: measurements are then the
    /// orientation error itself).
    pub rotation: Rotation3<f64>,
    /// Largest angle between the measured and the wanted orientation, radians (none: no
    /// rotation bound).
    pub rotation_tolerance_rad: Option<f64>,
}

/// One measured pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Measured tool position, metres.
    pub position_m: Vector3<f64>,
    /// Measured orientation, when measured.
    pub rotation: Option<Rotation3<f64>>,
}

/// What became of one waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaypointOutcome {
    /// Whether it was achieved.
    pub achieved: bool,
    /// The measurement that completed its run of N crossings.
    pub measurement_index: Option<usize>,
}

/// Why a check cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaypointError {
    /// A waypoint coincides with the previous one (or the start): no approach direction.
    #[error("waypoint {index} is where the {from} is: the approach direction u is zero")]
    ZeroApproach {
        /// Waypoint index.
        index: usize,
        /// `start` or `previous waypoint`.
        from: &'static str,
    },
    /// A waypoint with a rotation bound met a measurement without a rotation.
    #[error(
        "waypoint {waypoint} has a rotation bound but measurement {measurement} has no rotation"
    )]
    MissingRotation {
        /// Waypoint index.
        waypoint: usize,
        /// Measurement index.
        measurement: usize,
    },
    /// The plane test overflowed: positions so far apart that `u·w` is not a finite number.
    #[error(
        "waypoint {waypoint} against measurement {measurement}: u·w is not finite (positions too far apart)"
    )]
    NotFinite {
        /// Waypoint index.
        waypoint: usize,
        /// Measurement index.
        measurement: usize,
    },
    /// N must be at least 1.
    #[error("consecutive must be at least 1, got {0}")]
    Consecutive(usize),
}

/// The angle of the rotation taking `a` to `b`, radians, from `atan2` of the axis part and
/// the trace part (exact near zero, where `acos` of the trace is not).
pub fn rotation_angle_rad(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let r = a.inverse() * b;
    let m = r.matrix();
    let s = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
    .norm()
        / 2.0;
    let c = (m.trace() - 1.0) / 2.0;
    s.atan2(c)
}

/// Check `waypoints` in order against `measurements`: the first waypoint's approach runs
/// from `start_m`, each later one's from the previous waypoint, and each waypoint's
/// measurements start after the one that completed the previous waypoint. Once one is not
/// achieved, neither is any after it.
///
/// # Errors
/// [`WaypointError`] for a zero approach, a rotation bound without measured rotations, or
/// `consecutive` of 0.
pub fn check_waypoints(
    start_m: &Vector3<f64>,
    waypoints: &[Waypoint],
    measurements: &[Measurement],
    consecutive: usize,
) -> Result<Vec<WaypointOutcome>, WaypointError> {
    if consecutive == 0 {
        return Err(WaypointError::Consecutive(consecutive));
    }
    // Every approach is checked first, so that bad input is refused whatever was measured.
    let mut from = *start_m;
    for (index, w) in waypoints.iter().enumerate() {
        if w.position_m == from {
            return Err(WaypointError::ZeroApproach {
                index,
                from: if index == 0 {
                    "start"
                } else {
                    "previous waypoint"
                },
            });
        }
        from = w.position_m;
    }
    let mut out = Vec::with_capacity(waypoints.len());
    let mut from = *start_m;
    let mut next = 0usize;
    let mut lost = false;
    for (wi, w) in waypoints.iter().enumerate() {
        let u = w.position_m - from;
        from = w.position_m;
        let mut done = None;
        if !lost {
            let mut run = 0usize;
            for (mi, m) in measurements.iter().enumerate().skip(next) {
                let uw = u.dot(&(w.position_m - m.position_m));
                if !uw.is_finite() {
                    return Err(WaypointError::NotFinite {
                        waypoint: wi,
                        measurement: mi,
                    });
                }
                let crossed = uw <= 0.0;
                let aligned = match (w.rotation_tolerance_rad, &m.rotation) {
                    (None, _) => true,
                    (Some(tol), Some(r)) => rotation_angle_rad(&w.rotation, r) <= tol,
                    (Some(_), None) => {
                        return Err(WaypointError::MissingRotation {
                            waypoint: wi,
                            measurement: mi,
                        });
                    }
                };
                run = if crossed && aligned { run + 1 } else { 0 };
                if run == consecutive {
                    done = Some(mi);
                    break;
                }
            }
        }
        match done {
            Some(mi) => next = mi + 1,
            None => lost = true,
        }
        out.push(WaypointOutcome {
            achieved: done.is_some(),
            measurement_index: done,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(x: f64) -> Waypoint {
        Waypoint {
            position_m: Vector3::new(x, 0.0, 0.0),
            rotation: Rotation3::identity(),
            rotation_tolerance_rad: None,
        }
    }

    fn at(x: f64, y: f64) -> Measurement {
        Measurement {
            position_m: Vector3::new(x, y, 0.0),
            rotation: None,
        }
    }

    #[test]
    fn a_waypoint_needs_n_consecutive_crossings_and_the_plane_itself_counts() {
        // Start at 0, waypoint at 1 m along x: 0.999 is short, 1.0 is on the plane.
        let m = [
            at(0.5, 0.0),
            at(1.0, 0.3),
            at(0.999, 0.0),
            at(1.0, 0.0),
            at(1.2, -0.4),
            at(1.01, 0.0),
        ];
        let r = check_waypoints(&Vector3::zeros(), &[wp(1.0)], &m, 3).expect("check");
        // 1 (crossed), 2 (short: the run restarts), 3, 4, 5 crossed: the third is index 5.
        assert_eq!(
            r,
            [WaypointOutcome {
                achieved: true,
                measurement_index: Some(5)
            }]
        );
        // A large sideways offset on the plane still counts as crossed (index 1 with N=1).
        let r = check_waypoints(&Vector3::zeros(), &[wp(1.0)], &m, 1).expect("check");
        assert_eq!(r[0].measurement_index, Some(1));
    }

    #[test]
    fn later_waypoints_start_after_the_previous_one_completed_and_use_its_approach() {
        // Out along x to 1, then back to 0.5: the second's approach is −x.
        let m = [
            at(1.0, 0.0),
            at(1.1, 0.0),
            at(0.6, 0.0),
            at(0.5, 0.0),
            at(0.4, 0.0),
        ];
        let r = check_waypoints(&Vector3::zeros(), &[wp(1.0), wp(0.5)], &m, 2).expect("check");
        assert_eq!(r[0].measurement_index, Some(1));
        assert_eq!(r[1].measurement_index, Some(4));
        // Not enough readings for the second: it and any after are not achieved.
        let r = check_waypoints(&Vector3::zeros(), &[wp(1.0), wp(0.5), wp(2.0)], &m[..4], 2)
            .expect("check");
        assert_eq!(
            r[1],
            WaypointOutcome {
                achieved: false,
                measurement_index: None
            }
        );
        assert!(!r[2].achieved);
    }

    #[test]
    fn rotation_bounds_hold_the_run_and_a_zero_approach_is_refused() {
        let mut w = wp(1.0);
        w.rotation_tolerance_rad = Some(0.01);
        let turned = |a: f64| Measurement {
            position_m: Vector3::new(1.1, 0.0, 0.0),
            rotation: Some(Rotation3::from_axis_angle(&Vector3::z_axis(), a)),
        };
        let m = [
            turned(0.02),
            turned(0.005),
            turned(-0.009),
            turned(0.02),
            turned(0.0),
        ];
        let r = check_waypoints(&Vector3::zeros(), std::slice::from_ref(&w), &m, 2).expect("check");
        assert_eq!(r[0].measurement_index, Some(2));
        assert!(matches!(
            check_waypoints(&Vector3::zeros(), &[w], &[at(1.0, 0.0)], 1),
            Err(WaypointError::MissingRotation {
                waypoint: 0,
                measurement: 0
            })
        ));
        assert!(matches!(
            check_waypoints(&Vector3::new(1.0, 0.0, 0.0), &[wp(1.0)], &[], 1),
            Err(WaypointError::ZeroApproach { index: 0, .. })
        ));
        assert!(matches!(
            check_waypoints(&Vector3::zeros(), &[wp(1.0), wp(1.0)], &[], 1),
            Err(WaypointError::ZeroApproach { index: 1, .. })
        ));
        assert!(check_waypoints(&Vector3::zeros(), &[wp(1.0)], &[], 0).is_err());
    }

    #[test]
    fn rotation_angles_are_exact_near_zero_and_near_half_a_turn() {
        for a in [1e-9, 1e-4, 0.5, 3.0, std::f64::consts::PI - 1e-6] {
            let r = Rotation3::from_axis_angle(&Vector3::y_axis(), a);
            let got = rotation_angle_rad(&Rotation3::identity(), &r);
            assert!((got - a).abs() <= 1e-12 * a.max(1.0), "{a}: {got}");
        }
    }
}
