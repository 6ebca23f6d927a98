//! JPL camera models: CAHV, CAHVOR and CAHVORE.
//!
//! Sources: Yakimovsky & Cunningham (1978) for CAHV; Gennery, "Least-squares camera
//! calibration including lens distortion and automatic editing of calibration points"
//! (2001) for CAHVOR; Gennery, "Generalized camera calibration including fish-eye lenses"
//! (IJCV 2006) for CAHVORE. The equations implemented are written out in
//! `docs/cameras.md`.
//!
//! Conventions: vectors are in the rover frame; pixels are `(sample, line)` with the
//! centre of the top-left pixel at `(0, 0)`.
//!
//! One implementation serves all three kinds: CAHV is CAHVOR with `O = A` and `R = 0`,
//! and CAHVOR is CAHVORE with linearity 1 and `E = 0`. Each kind still gets its own code
//! path because the simpler models are exact in closed form and much cheaper.
//!
//! `A` and `O` are used exactly as the file gives them, as JPL's `cmod` does: every formula
//! below is written for vectors of any length and none is renormalized. Files carry about
//! six significant digits, so the MER models' axes are unit to about 1e-6; a published
//! model may be further off (InSight's IDC CAHVOR has |A| = 0.99957), and such a model is
//! used as given, with a warning ([`CameraModel::unit_warnings`]) when |A| or |O| differs
//! from 1 by more than [`UNIT_LENGTH_TOLERANCE`].

use std::f64::consts::PI;

use nalgebra::{Matrix2x3, Matrix3, Unit, Vector2, Vector3};
use thiserror::Error;

use super::is_finite3;

/// How far `|A|` and `|O|` may be from 1 before a model is reported with a warning (it is
/// still used as given).
pub const UNIT_LENGTH_TOLERANCE: f64 = 1e-4;

/// Where a CAHVORE ray is made exact for a non-unit `O` (see [`CameraModel::unproject`]),
/// metres along the ray: the distance from the MER hazcams to the arm's workspace.
pub const REFINE_AT_M: f64 = 1.0;

/// The shortest `A` or `O` accepted: below it the axis has no direction.
const MIN_AXIS_LENGTH: f64 = 1e-6;

/// The smallest `|A×H| / |H|` (sine of the angle between A and H, likewise V) accepted.
const MIN_AXIS_SINE: f64 = 1e-6;

/// Iteration cap for every Newton solve in this module.
pub const MAX_NEWTON_ITERATIONS: usize = 20;

/// The CAHVORE model type, as in the `Model = CAHVORE<type>` line of a JPL file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CahvoreType {
    /// Type 1: perspective lens, linearity 1.
    Perspective,
    /// Type 2: fisheye lens, linearity 0.
    Fisheye,
    /// Type 3: general lens, with its own linearity.
    General,
}

impl CahvoreType {
    /// The numeric type written in JPL files.
    pub fn code(self) -> u8 {
        match self {
            CahvoreType::Perspective => 1,
            CahvoreType::Fisheye => 2,
            CahvoreType::General => 3,
        }
    }
}

/// The kind of a camera model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraKind {
    /// Linear pinhole.
    Cahv,
    /// Pinhole with radial distortion about the axis O.
    Cahvor,
    /// CAHVOR plus a moving entrance pupil, with a linearity `L`.
    Cahvore {
        /// The JPL model type.
        model_type: CahvoreType,
        /// The linearity `L` (1 for perspective, 0 for fisheye).
        linearity: f64,
    },
}

impl CameraKind {
    /// A short lowercase name for reports: `cahv`, `cahvor` or `cahvore`.
    pub fn name(&self) -> &'static str {
        match self {
            CameraKind::Cahv => "cahv",
            CameraKind::Cahvor => "cahvor",
            CameraKind::Cahvore { .. } => "cahvore",
        }
    }
}

/// Why a camera-model operation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CameraError {
    /// The point is at or behind the plane through C perpendicular to A (or O).
    #[error("point is at or behind the camera (range along the axis {range_m} m)")]
    BehindCamera {
        /// The signed distance of the point along the axis, metres.
        range_m: f64,
    },
    /// The ray angle is beyond what the model can represent: past `π/(2|L|)` for CAHVORE,
    /// or past the turning point of the radial distortion polynomial.
    #[error("ray angle {theta_rad} rad is outside the model's valid field (linearity {linearity})")]
    ThetaOutOfBounds {
        /// The incidence angle reached, radians.
        theta_rad: f64,
        /// The model's linearity.
        linearity: f64,
    },
    /// An iterative solve did not converge.
    #[error("{what} did not converge after {iterations} iterations (last step {last_step})")]
    NoConvergence {
        /// Which solve.
        what: &'static str,
        /// Iterations used.
        iterations: usize,
        /// The size of the last Newton step.
        last_step: f64,
    },
    /// The model itself is unusable.
    #[error("degenerate camera model: {0}")]
    Degenerate(String),
    /// An input was NaN or infinite.
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
}

/// Errors of a camera model, for [`CameraModel::adjusted`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraAdjustment {
    /// Shift of C, metres.
    pub center_m: Vector3<f64>,
    /// Rotation vector of the whole camera about C, radians.
    pub rotation_rad: Vector3<f64>,
    /// Image-centre shifts, pixels.
    pub hc_px: f64,
    /// Image-centre shifts, pixels.
    pub vc_px: f64,
    /// Scale changes, pixels.
    pub hs_px: f64,
    /// Scale changes, pixels.
    pub vs_px: f64,
}

/// A ray in the rover frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where the ray starts, metres.
    pub origin_m: Vector3<f64>,
    /// Its unit direction.
    pub direction: Unit<Vector3<f64>>,
}

impl Ray {
    /// The point at distance `t_m` along the ray.
    pub fn at(&self, t_m: f64) -> Vector3<f64> {
        self.origin_m + self.direction.into_inner() * t_m
    }
}

/// A projected point with its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// `(sample, line)` in pixels.
    pub pixel: Vector2<f64>,
    /// Signed distance of the point along A from C, metres (negative only for a CAHVORE
    /// point more than 90° off axis).
    pub range_m: f64,
    /// d(pixel)/d(point), pixels per metre.
    pub jacobian_px_per_m: Matrix2x3<f64>,
}

/// The internal (intrinsic) parameters derived from C, A, H, V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalParameters {
    /// Horizontal focal length, pixels (`|A×H|`).
    pub hs_px: f64,
    /// Horizontal image centre, pixels (`A·H`).
    pub hc_px: f64,
    /// Vertical focal length, pixels (`|A×V|`).
    pub vs_px: f64,
    /// Vertical image centre, pixels (`A·V`).
    pub vc_px: f64,
    /// Unit horizontal image axis H'.
    pub h_prime: Vector3<f64>,
    /// Unit vertical image axis V'.
    pub v_prime: Vector3<f64>,
    /// The angle between H' and V', radians (π/2 for square pixels).
    pub theta_rad: f64,
}

/// A CAHV, CAHVOR or CAHVORE camera model in the rover frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    kind: CameraKind,
    c: Vector3<f64>,
    a: Vector3<f64>,
    h: Vector3<f64>,
    v: Vector3<f64>,
    o: Vector3<f64>,
    r: Vector3<f64>,
    e: Vector3<f64>,
    dimensions_px: Option<[u32; 2]>,
}

/// The vectors of a model, as read from a file or a request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraVectors {
    /// Centre of projection, metres.
    pub c: Vector3<f64>,
    /// Unit optical axis.
    pub a: Vector3<f64>,
    /// Horizontal vector, pixels.
    pub h: Vector3<f64>,
    /// Vertical vector, pixels.
    pub v: Vector3<f64>,
    /// Unit distortion axis (ignored for CAHV).
    pub o: Vector3<f64>,
    /// Radial distortion terms (ignored for CAHV).
    pub r: Vector3<f64>,
    /// Entrance-pupil terms (CAHVORE only).
    pub e: Vector3<f64>,
}

impl CameraModel {
    /// Build and validate a model. For CAHV, `O` is set to `A` and `R`, `E` to zero; for
    /// CAHVOR, `E` is set to zero.
    ///
    /// # Errors
    /// [`CameraError::NonFinite`] for NaN or infinite components or linearity;
    /// [`CameraError::Degenerate`] when `A` or `O` is not unit length (to
    /// [`UNIT_LENGTH_TOLERANCE`]), when `H` or `V` is (nearly) parallel to `A`, when the
    /// image axes are parallel, or when a dimension is zero.
    pub fn new(
        kind: CameraKind,
        vectors: CameraVectors,
        dimensions_px: Option<[u32; 2]>,
    ) -> Result<Self, CameraError> {
        let CameraVectors {
            c,
            a,
            h,
            v,
            mut o,
            mut r,
            mut e,
        } = vectors;
        match kind {
            CameraKind::Cahv => {
                o = a;
                r = Vector3::zeros();
                e = Vector3::zeros();
            }
            CameraKind::Cahvor => e = Vector3::zeros(),
            CameraKind::Cahvore { linearity, .. } => {
                if !linearity.is_finite() {
                    return Err(CameraError::NonFinite("linearity"));
                }
            }
        }
        for (name, x) in [
            ("C", &c),
            ("A", &a),
            ("H", &h),
            ("V", &v),
            ("O", &o),
            ("R", &r),
            ("E", &e),
        ] {
            if !is_finite3(x) {
                return Err(CameraError::Degenerate(format!(
                    "{name} has a non-finite component"
                )));
            }
        }
        for (name, x) in [("A", &a), ("O", &o)] {
            let n = x.norm();
            if n < MIN_AXIS_LENGTH {
                return Err(CameraError::Degenerate(format!(
                    "{name} has (nearly) zero length ({n}), so it gives no direction"
                )));
            }
        }
        for (name, x) in [("H", &h), ("V", &v)] {
            let n = x.norm();
            if n == 0.0 || a.cross(x).norm() / n < MIN_AXIS_SINE {
                return Err(CameraError::Degenerate(format!(
                    "{name} is zero or parallel to A"
                )));
            }
        }
        if let Some([w, ht]) = dimensions_px
            && (w == 0 || ht == 0)
        {
            return Err(CameraError::Degenerate(
                "image dimensions must be positive".into(),
            ));
        }
        let model = CameraModel {
            kind,
            c,
            a,
            h,
            v,
            o,
            r,
            e,
            dimensions_px,
        };
        let ip = model.internal();
        if ip.theta_rad.sin().abs() < MIN_AXIS_SINE {
            return Err(CameraError::Degenerate(
                "H' and V' are parallel".to_string(),
            ));
        }
        if model.a.dot(&model.v.cross(&model.h)).abs() < f64::MIN_POSITIVE {
            return Err(CameraError::Degenerate("A, H and V are coplanar".into()));
        }
        Ok(model)
    }

    /// The model kind.
    pub fn kind(&self) -> CameraKind {
        self.kind
    }

    /// Warnings about the model as given: an `A` or `O` whose length differs from 1 by
    /// more than [`UNIT_LENGTH_TOLERANCE`] (it is used as given, as `cmod` does).
    pub fn unit_warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let axes: &[(&str, &Vector3<f64>)] = match self.kind {
            CameraKind::Cahv => &[("A", &self.a)],
            _ => &[("A", &self.a), ("O", &self.o)],
        };
        for (name, x) in axes {
            let n = x.norm();
            if (n - 1.0).abs() > UNIT_LENGTH_TOLERANCE {
                out.push(format!(
                    "|{name}| = {n:.6} differs from 1 by more than {UNIT_LENGTH_TOLERANCE}; it is used as given, as JPL's cmod does"
                ));
            }
        }
        out
    }

    /// What `range_m` of a projection means for this model's kind.
    pub fn range_meaning(&self) -> &'static str {
        match self.kind {
            CameraKind::Cahv => {
                "(P − C)·A: distance along the optical axis (times |A|); the point is visible only when it is positive"
            }
            CameraKind::Cahvor => {
                "(P − C)·A: distance along the optical axis (times |A|); the point is visible only when it and (P − C)·O are positive"
            }
            CameraKind::Cahvore { .. } => {
                "(P − C)·A: distance along the optical axis (times |A|); a CAHVORE lens sees beyond 90°, so it may be zero or negative for a visible point, whose bound is on the incidence angle instead"
            }
        }
    }

    /// The model vectors, as given.
    pub fn vectors(&self) -> CameraVectors {
        CameraVectors {
            c: self.c,
            a: self.a,
            h: self.h,
            v: self.v,
            o: self.o,
            r: self.r,
            e: self.e,
        }
    }

    /// Image size `[width, height]` in pixels, when known.
    pub fn dimensions_px(&self) -> Option<[u32; 2]> {
        self.dimensions_px
    }

    /// Centre of projection, metres.
    pub fn center_m(&self) -> Vector3<f64> {
        self.c
    }

    /// The internal parameters hs, hc, vs, vc, H', V' and the angle between H' and V'.
    pub fn internal(&self) -> InternalParameters {
        let hc = self.a.dot(&self.h);
        let vc = self.a.dot(&self.v);
        let hs = self.a.cross(&self.h).norm();
        let vs = self.a.cross(&self.v).norm();
        let h_prime = (self.h - self.a * hc) / hs;
        let v_prime = (self.v - self.a * vc) / vs;
        let theta_rad = h_prime.dot(&v_prime).clamp(-1.0, 1.0).acos();
        InternalParameters {
            hs_px: hs,
            hc_px: hc,
            vs_px: vs,
            vc_px: vc,
            h_prime,
            v_prime,
            theta_rad,
        }
    }

    /// The same model with C moved by `distance_m` along H' (used to make a stand-in eye of
    /// a stereo pair from a single calibrated eye).
    pub fn moved_along_h_prime(&self, distance_m: f64) -> CameraModel {
        let mut moved = self.clone();
        moved.c += self.internal().h_prime * distance_m;
        moved
    }

    /// The same model with the errors of `a` (the simulation's camera error model and the
    /// identification's camera parameters): the image centre and scale first, as
    /// `H += Δhc·A + Δhs·H'` and `V += Δvc·A + Δvs·V'` (H' and V' of this model), then a
    /// rotation of the whole camera about C by the rotation vector `rotation_rad` (A, H, V
    /// and O turn together), then C moved by `center_m`. R, E and the linearity are kept.
    ///
    /// # Errors
    /// The errors of [`CameraModel::new`] when the adjusted vectors are degenerate (only
    /// for errors of the order of the model's own scale).
    pub fn adjusted(&self, a: &CameraAdjustment) -> Result<CameraModel, CameraError> {
        let mut v = self.vectors();
        let ip = self.internal();
        v.h += v.a * a.hc_px + ip.h_prime * a.hs_px;
        v.v += v.a * a.vc_px + ip.v_prime * a.vs_px;
        let r = super::se3::so3_exp(&a.rotation_rad);
        v.a = r * v.a;
        v.h = r * v.h;
        v.v = r * v.v;
        v.o = r * v.o;
        v.c += a.center_m;
        CameraModel::new(self.kind, v, self.dimensions_px)
    }

    /// True when `pixel` lies on the image, `[-0.5, width - 0.5]` by `[-0.5, height - 0.5]`.
    /// Always true when the dimensions are unknown.
    pub fn contains(&self, pixel: &Vector2<f64>) -> bool {
        match self.dimensions_px {
            None => pixel.iter().all(|x| x.is_finite()),
            Some([w, h]) => {
                (-0.5..=f64::from(w) - 0.5).contains(&pixel.x)
                    && (-0.5..=f64::from(h) - 0.5).contains(&pixel.y)
            }
        }
    }

    /// Distance in pixels from `pixel` to the nearest image border (negative outside).
    /// `None` when the dimensions are unknown.
    pub fn border_distance_px(&self, pixel: &Vector2<f64>) -> Option<f64> {
        let [w, h] = self.dimensions_px?;
        let dx = (pixel.x + 0.5).min(f64::from(w) - 0.5 - pixel.x);
        let dy = (pixel.y + 0.5).min(f64::from(h) - 0.5 - pixel.y);
        Some(dx.min(dy))
    }

    /// Project a rover-frame point to a pixel, without the Jacobian.
    ///
    /// # Errors
    /// As [`CameraModel::project`].
    pub fn project_point(&self, point_m: &Vector3<f64>) -> Result<Vector2<f64>, CameraError> {
        if !is_finite3(point_m) {
            return Err(CameraError::NonFinite("point"));
        }
        let p = point_m - self.c;
        let range = p.dot(&self.a);
        self.check_in_front(&p, range)?;
        let pp = match self.kind {
            CameraKind::Cahv => p,
            CameraKind::Cahvor => self.cahvor_distort(&p)?,
            CameraKind::Cahvore { linearity, .. } => self.cahvore_distort(&p, linearity)?.0,
        };
        cahv_pixel(&pp, &self.a, &self.h, &self.v)
    }

    /// Project a rover-frame point to a pixel, with its range along A and the 2×3
    /// Jacobian d(pixel)/d(point).
    ///
    /// # Errors
    /// [`CameraError::NonFinite`] for a non-finite point; [`CameraError::BehindCamera`] for
    /// a point at or behind the plane of C (for CAHVOR also of O; for CAHVORE, which can see
    /// beyond 90°, only a point at C or straight behind it);
    /// [`CameraError::ThetaOutOfBounds`] and [`CameraError::NoConvergence`] from the
    /// CAHVORE angle solve.
    pub fn project(&self, point_m: &Vector3<f64>) -> Result<Projection, CameraError> {
        if !is_finite3(point_m) {
            return Err(CameraError::NonFinite("point"));
        }
        let p = point_m - self.c;
        let range = p.dot(&self.a);
        self.check_in_front(&p, range)?;
        let (pp, dpp_dp) = match self.kind {
            CameraKind::Cahv => (p, Matrix3::identity()),
            CameraKind::Cahvor => self.cahvor_distort_with_jacobian(&p)?,
            CameraKind::Cahvore { linearity, .. } => self.cahvore_distort(&p, linearity)?,
        };
        let pixel = cahv_pixel(&pp, &self.a, &self.h, &self.v)?;
        let range_pp = pp.dot(&self.a);
        let row_x = (self.h - self.a * pixel.x).transpose() / range_pp;
        let row_y = (self.v - self.a * pixel.y).transpose() / range_pp;
        let d_pix_d_pp = Matrix2x3::from_rows(&[row_x, row_y]);
        Ok(Projection {
            pixel,
            range_m: range,
            jacobian_px_per_m: d_pix_d_pp * dpp_dp,
        })
    }

    /// Unproject a pixel to a ray in the rover frame. For CAHV and CAHVOR the ray starts
    /// at C; for CAHVORE its origin moves along O with the incidence angle.
    ///
    /// # Errors
    /// [`CameraError::NonFinite`] for a non-finite pixel; [`CameraError::NoConvergence`]
    /// when the distortion inverse does not converge; [`CameraError::ThetaOutOfBounds`]
    /// for a pixel beyond what a negative linearity can represent;
    /// [`CameraError::BehindCamera`] when the pixel's ray does not point in front of O.
    pub fn unproject(&self, pixel: &Vector2<f64>) -> Result<Ray, CameraError> {
        if !pixel.iter().all(|x| x.is_finite()) {
            return Err(CameraError::NonFinite("pixel"));
        }
        let rp = cahv_ray_direction(pixel, &self.a, &self.h, &self.v);
        let ray = match self.kind {
            CameraKind::Cahv => {
                return Ok(Ray {
                    origin_m: self.c,
                    direction: Unit::new_unchecked(rp),
                });
            }
            CameraKind::Cahvor => self.cahvor_undistort(&rp)?,
            CameraKind::Cahvore { linearity, .. } => self.cahvore_undistort(&rp, linearity)?,
        };
        if (self.o.norm_squared() - 1.0).abs() <= f64::EPSILON {
            return Ok(ray);
        }
        self.polish(ray, pixel)
    }

    /// The closed-form inverses (cmod's) are exact for a unit `O`. For an `O` as given,
    /// the closed form's ray misses the points that project to the pixel. For CAHVOR those
    /// points lie on a ray from C and only its direction is off, so correcting the
    /// direction makes the inverse exact. For CAHVORE they lie on a curve, not a line: the
    /// direction is corrected at [`REFINE_AT_M`] (the arm's working range from the
    /// hazcams), where the round trip is then exact; elsewhere the curve departs from the
    /// line as 1/distance (for the MER hazcam, |O| − 1 ≈ −4e-7, up to 1.6e-4 px at 5 cm in
    /// the image corner, measured, `docs/cameras.md`). The correction is Gauss–Newton on
    /// the point at that distance, and the tolerance is re-checked on the answer.
    fn polish(&self, ray: Ray, pixel: &Vector2<f64>) -> Result<Ray, CameraError> {
        // Three orders above the closed forms' own round-trip error (about 1e-12 px).
        const TOLERANCE_PX: f64 = 1e-9;
        let mut p = ray.origin_m + ray.direction.into_inner() * REFINE_AT_M;
        for _ in 0..MAX_NEWTON_ITERATIONS {
            let proj = self.project(&p)?;
            let r = proj.pixel - pixel;
            if r.norm() <= TOLERANCE_PX * 0.1 {
                break;
            }
            // The smallest move of the point that removes the residual to first order.
            let j = proj.jacobian_px_per_m;
            let Some(inv) = (j * j.transpose()).try_inverse() else {
                break;
            };
            p -= j.transpose() * (inv * r);
        }
        let fixed = Ray {
            origin_m: ray.origin_m,
            direction: Unit::new_normalize(p - ray.origin_m),
        };
        let miss = (self.project_point(&fixed.at(REFINE_AT_M))? - pixel).norm();
        if miss.is_finite() && miss <= TOLERANCE_PX {
            Ok(fixed)
        } else {
            Err(CameraError::NoConvergence {
                what: "ray refinement for a non-unit O",
                iterations: MAX_NEWTON_ITERATIONS,
                last_step: miss,
            })
        }
    }

    /// The pinhole models see only points in front of the plane of C. A CAHVORE lens
    /// (a fisheye such as the MER hazcams, 124° across) also sees points beyond 90° from
    /// its axis: there the bound is on the incidence angle, checked in the angle solve.
    fn check_in_front(&self, p: &Vector3<f64>, range_m: f64) -> Result<(), CameraError> {
        let visible = match self.kind {
            CameraKind::Cahv | CameraKind::Cahvor => range_m > 0.0,
            CameraKind::Cahvore { .. } => p.norm() > 0.0,
        };
        if visible {
            Ok(())
        } else {
            Err(CameraError::BehindCamera { range_m })
        }
    }

    /// CAHVOR distortion of `p = P − C`: `p' = p + μλ`.
    fn cahvor_distort(&self, p: &Vector3<f64>) -> Result<Vector3<f64>, CameraError> {
        let zeta = p.dot(&self.o);
        if zeta <= 0.0 {
            return Err(CameraError::BehindCamera { range_m: zeta });
        }
        let lambda = p - self.o * zeta;
        let tau = lambda.norm_squared() / (zeta * zeta);
        self.check_radial_monotonic(tau, tau.sqrt().atan(), 1.0)?;
        let mu = self.r[0] + self.r[1] * tau + self.r[2] * tau * tau;
        Ok(p + lambda * mu)
    }

    /// The radial distortion maps the undistorted radius `χ` (tan of the angle for CAHVOR)
    /// to `(1 + r0)χ + r1χ³ + r2χ⁵`. Past the first turning point of that polynomial the
    /// model folds back and would put a point far off axis (even behind the rover, for the
    /// MER hazcams) inside the image. Calibrations are valid only on the increasing part,
    /// which is also where the inverse is unique, so points beyond it are refused.
    fn check_radial_monotonic(
        &self,
        chi2: f64,
        theta_rad: f64,
        linearity: f64,
    ) -> Result<(), CameraError> {
        let slope = (1.0 + self.r[0]) + 3.0 * self.r[1] * chi2 + 5.0 * self.r[2] * chi2 * chi2;
        if slope > 0.0 {
            Ok(())
        } else {
            Err(CameraError::ThetaOutOfBounds {
                theta_rad,
                linearity,
            })
        }
    }

    fn cahvor_distort_with_jacobian(
        &self,
        p: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), CameraError> {
        let o = &self.o;
        let zeta = p.dot(o);
        if zeta <= 0.0 {
            return Err(CameraError::BehindCamera { range_m: zeta });
        }
        let lambda = p - o * zeta;
        let tau = lambda.norm_squared() / (zeta * zeta);
        self.check_radial_monotonic(tau, tau.sqrt().atan(), 1.0)?;
        let mu = self.r[0] + self.r[1] * tau + self.r[2] * tau * tau;
        // λ = (I − OOᵀ)p, so dλ/dp = I − OOᵀ and d(λ·λ)/dp = 2λᵀ(I − OOᵀ) (which is 2λᵀ
        // only for a unit O).
        let perp = Matrix3::identity() - o * o.transpose();
        let dtau = (lambda.transpose() * perp) * (2.0 / (zeta * zeta))
            - o.transpose() * (2.0 * tau / zeta);
        let dmu = dtau * (self.r[1] + 2.0 * self.r[2] * tau);
        let jac = Matrix3::identity() + perp * mu + lambda * dmu;
        Ok((p + lambda * mu, jac))
    }

    /// CAHVOR inverse: from the CAHV ray `r'` find the undistorted ray.
    fn cahvor_undistort(&self, rp: &Vector3<f64>) -> Result<Ray, CameraError> {
        let o = &self.o;
        let zeta = rp.dot(o);
        if zeta <= 0.0 {
            return Err(CameraError::BehindCamera { range_m: zeta });
        }
        let lambda = rp - o * zeta;
        let tau = lambda.norm_squared() / (zeta * zeta);
        let [r0, r1, r2] = [self.r[0], self.r[1], self.r[2]];
        // Solve (1 + r0)·u + r1·τ'·u³ + r2·τ'²·u⁵ = 1 for u, from u = 1.
        let mut u = 1.0;
        let mut converged = false;
        let mut step = f64::INFINITY;
        for _ in 0..MAX_NEWTON_ITERATIONS {
            let u2 = u * u;
            let g = (1.0 + r0) * u + r1 * tau * u * u2 + r2 * tau * tau * u2 * u2 * u - 1.0;
            let dg = (1.0 + r0) + 3.0 * r1 * tau * u2 + 5.0 * r2 * tau * tau * u2 * u2;
            if dg == 0.0 || !dg.is_finite() {
                break;
            }
            step = g / dg;
            u -= step;
            if step.abs() < 1e-12 {
                converged = true;
                break;
            }
        }
        if !converged || !u.is_finite() {
            return Err(CameraError::NoConvergence {
                what: "CAHVOR radial-distortion inverse",
                iterations: MAX_NEWTON_ITERATIONS,
                last_step: step,
            });
        }
        let dir = rp - lambda * (1.0 - u);
        Ok(Ray {
            origin_m: self.c,
            direction: Unit::new_normalize(dir),
        })
    }

    /// CAHVORE distortion of `p = P − C`, with its Jacobian dp'/dp.
    fn cahvore_distort(
        &self,
        p: &Vector3<f64>,
        linearity: f64,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), CameraError> {
        let o = &self.o;
        let zeta = p.dot(o);
        let lambda = p - o * zeta;
        let l = lambda.norm();
        if l <= 1e-12 * p.norm() {
            // On the distortion axis the ray angle is zero and nothing moves.
            if zeta <= 0.0 {
                return Err(CameraError::BehindCamera { range_m: zeta });
            }
            return Ok((*p, Matrix3::identity()));
        }
        let [e0, e1, e2] = [self.e[0], self.e[1], self.e[2]];
        let mut theta = l.atan2(zeta);
        let mut converged = false;
        let mut step = f64::INFINITY;
        let mut fprime = 1.0;
        // Newton on f(θ) = ζ sinθ − l cosθ − (θ − sinθ)(e0 + e1θ² + e2θ⁴). Up to five
        // times the usual cap: a fisheye far off axis starts further from the root.
        for _ in 0..5 * MAX_NEWTON_ITERATIONS {
            let (s, c) = theta.sin_cos();
            let t2 = theta * theta;
            let poly = e0 + e1 * t2 + e2 * t2 * t2;
            let dpoly = 2.0 * e1 * theta + 4.0 * e2 * t2 * theta;
            let f = zeta * s - l * c - (theta - s) * poly;
            fprime = zeta * c + l * s - (1.0 - c) * poly - (theta - s) * dpoly;
            if fprime == 0.0 || !fprime.is_finite() {
                break;
            }
            step = f / fprime;
            theta -= step;
            if step.abs() < 1e-12 {
                converged = true;
                break;
            }
        }
        if !converged || !theta.is_finite() {
            return Err(CameraError::NoConvergence {
                what: "CAHVORE incidence angle",
                iterations: 5 * MAX_NEWTON_ITERATIONS,
                last_step: step,
            });
        }
        if theta * linearity.abs() >= std::f64::consts::FRAC_PI_2 || theta <= 0.0 || theta >= PI {
            return Err(CameraError::ThetaOutOfBounds {
                theta_rad: theta,
                linearity,
            });
        }
        let lt = linearity * theta;
        let (chi, dchi_dtheta) = if linearity > 0.0 {
            let c = lt.cos();
            (lt.tan() / linearity, 1.0 / (c * c))
        } else if linearity < 0.0 {
            (lt.sin() / linearity, lt.cos())
        } else {
            (theta, 1.0)
        };
        let chi2 = chi * chi;
        self.check_radial_monotonic(chi2, theta, linearity)?;
        let mu = self.r[0] + self.r[1] * chi2 + self.r[2] * chi2 * chi2;
        let dmu_dchi = 2.0 * self.r[1] * chi + 4.0 * self.r[2] * chi2 * chi;
        let pp = o * (l / chi) + lambda * (1.0 + mu);

        // Implicit differentiation of f(θ; ζ, l) = 0: ∂f/∂ζ = sinθ, ∂f/∂l = −cosθ, with
        // dζ/dp = Oᵀ and dl/dp = λ̂ᵀ(I − OOᵀ) (λ̂ᵀ for a unit O).
        let lambda_hat = lambda / l;
        let perp = Matrix3::identity() - o * o.transpose();
        let dl = lambda_hat.transpose() * perp;
        let (s, c) = theta.sin_cos();
        let dtheta = (dl * c - o.transpose() * s) / fprime;
        let dchi = dtheta * dchi_dtheta;
        let d_l_over_chi = dl / chi - dchi * (l / chi2);
        let jac = o * d_l_over_chi + lambda * (dchi * dmu_dchi) + perp * (1.0 + mu);
        Ok((pp, jac))
    }

    /// CAHVORE inverse: from the CAHV ray `r'` find the ray's origin and direction.
    fn cahvore_undistort(&self, rp: &Vector3<f64>, linearity: f64) -> Result<Ray, CameraError> {
        let o = &self.o;
        let zeta = rp.dot(o);
        if zeta <= 0.0 {
            return Err(CameraError::BehindCamera { range_m: zeta });
        }
        let lambda = rp - o * zeta;
        let lnorm = lambda.norm();
        let chi_p = lnorm / zeta;
        let [r0, r1, r2] = [self.r[0], self.r[1], self.r[2]];
        // Solve (1 + r0)χ + r1χ³ + r2χ⁵ = χ' from χ = χ'.
        let mut chi = chi_p;
        let mut converged = false;
        let mut step = f64::INFINITY;
        for _ in 0..MAX_NEWTON_ITERATIONS {
            let c2 = chi * chi;
            let g = (1.0 + r0) * chi + r1 * c2 * chi + r2 * c2 * c2 * chi - chi_p;
            let dg = (1.0 + r0) + 3.0 * r1 * c2 + 5.0 * r2 * c2 * c2;
            if dg == 0.0 || !dg.is_finite() {
                break;
            }
            step = g / dg;
            chi -= step;
            if step.abs() < 1e-12 * (1.0 + chi.abs()) {
                converged = true;
                break;
            }
        }
        if !converged || !chi.is_finite() {
            return Err(CameraError::NoConvergence {
                what: "CAHVORE radial-distortion inverse",
                iterations: MAX_NEWTON_ITERATIONS,
                last_step: step,
            });
        }
        let theta = if linearity > 0.0 {
            (linearity * chi).atan() / linearity
        } else if linearity < 0.0 {
            let s = linearity * chi;
            if s.abs() > 1.0 {
                return Err(CameraError::ThetaOutOfBounds {
                    theta_rad: f64::NAN,
                    linearity,
                });
            }
            s.asin() / linearity
        } else {
            chi
        };
        let t2 = theta * theta;
        let poly = self.e[0] + self.e[1] * t2 + self.e[2] * t2 * t2;
        // θ/sinθ − 1 loses all its digits near 0; use its series there.
        let ratio = if theta.abs() < 1e-4 {
            t2 / 6.0 + 7.0 * t2 * t2 / 360.0
        } else {
            theta / theta.sin() - 1.0
        };
        let shift = ratio * poly;
        let (s, c) = theta.sin_cos();
        let dir = if lnorm > 0.0 {
            lambda * (s / lnorm) + o * c
        } else {
            *o
        };
        Ok(Ray {
            origin_m: self.c + o * shift,
            direction: Unit::new_normalize(dir),
        })
    }
}

/// CAHV projection of `p = P − C` (already distorted where the model has distortion).
fn cahv_pixel(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    h: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Result<Vector2<f64>, CameraError> {
    let range = p.dot(a);
    if range <= 0.0 {
        return Err(CameraError::BehindCamera { range_m: range });
    }
    Ok(Vector2::new(p.dot(h) / range, p.dot(v) / range))
}

/// The unit CAHV ray direction of a pixel: `(V − yA) × (H − xA)`, pointing along +A.
fn cahv_ray_direction(
    pixel: &Vector2<f64>,
    a: &Vector3<f64>,
    h: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Vector3<f64> {
    let d = (v - a * pixel.y).cross(&(h - a * pixel.x));
    let d = if d.dot(a) < 0.0 { -d } else { d };
    d.normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn simple_cahv() -> CameraModel {
        // Camera at the origin looking along +x; image x along +y, image y along +z.
        let a = Vector3::new(1.0, 0.0, 0.0);
        let h = Vector3::new(500.0, 1000.0, 0.0);
        let v = Vector3::new(400.0, 0.0, 1000.0);
        CameraModel::new(
            CameraKind::Cahv,
            CameraVectors {
                c: Vector3::zeros(),
                a,
                h,
                v,
                o: a,
                r: Vector3::zeros(),
                e: Vector3::zeros(),
            },
            Some([1000, 800]),
        )
        .expect("valid model")
    }

    #[test]
    fn cahv_projects_a_point_by_the_pinhole_closed_form() {
        let cam = simple_cahv();
        // Focal length 1000 px, centre (500, 400): x = 500 + 1000·y/x, y = 400 + 1000·z/x.
        let px = cam
            .project_point(&Vector3::new(2.0, 0.1, -0.05))
            .expect("in front");
        assert!((px.x - 550.0).abs() < 1e-12);
        assert!((px.y - 375.0).abs() < 1e-12);
        let ip = cam.internal();
        assert!((ip.hs_px - 1000.0).abs() < 1e-12 && (ip.hc_px - 500.0).abs() < 1e-12);
        assert!((ip.vs_px - 1000.0).abs() < 1e-12 && (ip.vc_px - 400.0).abs() < 1e-12);
        assert!((ip.theta_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn project_rejects_points_behind_the_camera() {
        let cam = simple_cahv();
        let err = cam.project(&Vector3::new(-1.0, 0.0, 0.0)).unwrap_err();
        assert!(matches!(err, CameraError::BehindCamera { range_m } if range_m == -1.0));
        let err = cam.project(&Vector3::new(0.0, 1.0, 0.0)).unwrap_err();
        assert!(matches!(err, CameraError::BehindCamera { .. }));
    }

    #[test]
    fn non_finite_inputs_are_rejected() {
        let cam = simple_cahv();
        assert!(matches!(
            cam.project(&Vector3::new(f64::NAN, 0.0, 0.0)),
            Err(CameraError::NonFinite(_))
        ));
        assert!(matches!(
            cam.unproject(&Vector2::new(f64::INFINITY, 0.0)),
            Err(CameraError::NonFinite(_))
        ));
    }

    #[test]
    fn degenerate_models_are_rejected() {
        // A zero axis has no direction; H along A gives no image axis.
        let mut vectors = simple_cahv().vectors();
        vectors.a = Vector3::zeros();
        assert!(matches!(
            CameraModel::new(CameraKind::Cahv, vectors, None),
            Err(CameraError::Degenerate(_))
        ));
        let mut vectors = simple_cahv().vectors();
        vectors.h = Vector3::new(7.0, 0.0, 0.0);
        assert!(matches!(
            CameraModel::new(CameraKind::Cahv, vectors, None),
            Err(CameraError::Degenerate(_))
        ));
        // A non-unit A is used as given, with a warning.
        let mut vectors = simple_cahv().vectors();
        vectors.a = Vector3::new(2.0, 0.0, 0.0);
        let m = CameraModel::new(CameraKind::Cahv, vectors, None).expect("used as given");
        assert_eq!(m.unit_warnings().len(), 1);
    }

    #[test]
    fn cahvore_with_unit_linearity_and_no_pupil_matches_cahvor() {
        // docs/cameras.md: CAHVOR is CAHVORE with L = 1 and E = 0, up to the definition of
        // the radial variable (tan²θ in both once E = 0 and L = 1).
        let mut vectors = simple_cahv().vectors();
        vectors.o = Vector3::new(0.99, 0.1, 0.05).normalize();
        vectors.r = Vector3::new(0.001, -0.02, 0.004);
        let cahvor = CameraModel::new(CameraKind::Cahvor, vectors, None).expect("valid");
        let cahvore = CameraModel::new(
            CameraKind::Cahvore {
                model_type: CahvoreType::Perspective,
                linearity: 1.0,
            },
            vectors,
            None,
        )
        .expect("valid");
        for p in [
            Vector3::new(1.0, 0.3, -0.2),
            Vector3::new(2.0, -0.5, 0.7),
            Vector3::new(0.5, 0.01, 0.02),
        ] {
            let a = cahvor.project_point(&p).expect("visible");
            let b = cahvore.project_point(&p).expect("visible");
            assert!((a - b).norm() < 1e-9, "{a} vs {b}");
        }
    }
}
