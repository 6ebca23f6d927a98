//! What the ring and tag detectors share: each pixel's ray, the image's noise, and a
//! Levenberg–Marquardt fit whose success is checked at the point it returns.

use nalgebra::{DMatrix, DVector, Matrix3x2, SMatrix, SVector, Vector2, Vector3, Vector4};
use std::sync::OnceLock;

use super::window::PixelRect;
use super::{GreyImage, Quality};
use crate::geometry::camera::{CameraError, CameraModel};

/// Where the standard normal CDF is 0 or 1 to within 1e-17: Φ(−8.5) = 9.48e-18, under a
/// tenth of the spacing of doubles next to 1 (1.1e-16), so Φ(x) for x > 8.5 already
/// rounds to 1.0 and the value left out below −8.5 is smaller than that.
const PHI_SATURATES: f64 = 8.5;

/// The spacing of [`phi`]'s table. Cubic Hermite interpolation from values and slopes is
/// within `h⁴/384 · max|Φ⁗|` of Φ, and `Φ⁗(x) = (3x − x³)·φ(x)` peaks at 0.5506 (x ≈ 0.6),
/// so h = 1/128 gives 5.35e-12: a fiducial's model is a pixel's share times at most
/// 4,095 DN, 2.2e-8 DN at worst.
const PHI_STEP: f64 = 1.0 / 128.0;

/// Φ and `PHI_STEP · φ` (its slope over one step) at every [`PHI_STEP`] over
/// ±[`PHI_SATURATES`], Φ from musl's `erfc` (within an ulp).
fn phi_table() -> &'static [[f64; 2]] {
    static TABLE: OnceLock<Vec<[f64; 2]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (2.0 * PHI_SATURATES / PHI_STEP).round() as usize;
        (0..=n)
            .map(|i| {
                let x = -PHI_SATURATES + i as f64 * PHI_STEP;
                let density = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
                [
                    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2),
                    PHI_STEP * density,
                ]
            })
            .collect()
    })
}

/// The standard normal CDF, within 5.35e-12 (see [`PHI_STEP`]) and continuously
/// differentiable, so finite-difference Jacobians see a smooth model. Outside
/// ±[`PHI_SATURATES`] it is the limit it has reached. A table and the density stand in
/// for the error function's rational approximations because the fits evaluate the model
/// at every pixel hundreds of times: the error function was a third of the ring
/// detector's time.
pub(super) fn phi(x: f64) -> f64 {
    if x >= PHI_SATURATES {
        return 1.0;
    }
    if x.is_nan() || x <= -PHI_SATURATES {
        // Below the table, and NaN (which the callers never pass): no share.
        return 0.0;
    }
    let table = phi_table();
    let t = (x + PHI_SATURATES) / PHI_STEP;
    let i = (t as usize).min(table.len() - 2);
    let u = t - i as f64;
    let ([v0, s0], [v1, s1]) = (table[i], table[i + 1]);
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * v0
        + (u3 - 2.0 * u2 + u) * s0
        + (3.0 * u2 - 2.0 * u3) * v1
        + (u3 - u2) * s1
}

/// Each pixel's ray over a rectangle, row-major.
pub(super) struct Rays {
    pub rect: PixelRect,
    pub origin: Vec<Vector3<f64>>,
    pub dir: Vec<Vector3<f64>>,
}

impl Rays {
    pub fn new(camera: &CameraModel, rect: PixelRect) -> Result<Rays, CameraError> {
        let n = (rect.width() * rect.height()) as usize;
        let (mut origin, mut dir) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for l in rect.min_px[1]..=rect.max_px[1] {
            for s in rect.min_px[0]..=rect.max_px[0] {
                let r = camera.unproject(&Vector2::new(s as f64, l as f64))?;
                origin.push(r.origin_m);
                dir.push(r.direction.into_inner());
            }
        }
        Ok(Rays { rect, origin, dir })
    }

    pub fn width(&self) -> usize {
        self.rect.width() as usize
    }

    pub fn height(&self) -> usize {
        self.rect.height() as usize
    }

    /// Where each ray meets the plane through `point` with `normal` (`None` behind the
    /// camera or along the plane).
    pub fn meet_plane(
        &self,
        point: &Vector3<f64>,
        normal: &Vector3<f64>,
    ) -> Vec<Option<Vector3<f64>>> {
        self.origin
            .iter()
            .zip(&self.dir)
            .map(|(o, d)| {
                let den = normal.dot(d);
                if den.abs() < 1e-9 {
                    return None;
                }
                let t = normal.dot(&(point - o)) / den;
                (t > 0.0).then(|| o + d * t)
            })
            .collect()
    }
}

/// The 3-D move per pixel of a projection (columns: sample, then line) and the line of
/// sight's direction.
pub(super) type AcrossSight = (Matrix3x2<f64>, Vector3<f64>);

/// The 3-D move per pixel of a point's projection, along the two directions across the
/// camera's line of sight to it (columns: sample, then line), and that line's direction.
/// `None` when the projection is degenerate there.
pub(super) fn across_sight(
    camera: &CameraModel,
    point_m: &Vector3<f64>,
) -> Result<Option<AcrossSight>, CameraError> {
    let proj = camera.project(point_m)?;
    let view = (point_m - camera.center_m()).normalize();
    let b1 = view
        .cross(&if view.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let basis = Matrix3x2::from_columns(&[b1, view.cross(&b1)]);
    Ok((proj.jacobian_px_per_m * basis)
        .try_inverse()
        .map(|inv| (basis * inv, view)))
}

/// The pixels a fit takes: the square of half-side `m` around `centre` (its rays one
/// pixel wider, for the neighbours), each interior pixel's value, its position from the
/// centre scaled to about ±1, and whether it is saturated.
pub(super) struct Region {
    pub rays: Rays,
    pub data: Vec<f64>,
    pub pos: Vec<(f64, f64)>,
    pub saturated: Vec<bool>,
}

impl Region {
    /// `None` when the square runs off the image.
    pub fn new(
        image: &GreyImage,
        camera: &CameraModel,
        centre: [i64; 2],
        m: i64,
    ) -> Result<Option<Region>, CameraError> {
        let rect = PixelRect {
            min_px: [centre[0] - m - 1, centre[1] - m - 1],
            max_px: [centre[0] + m + 1, centre[1] + m + 1],
        };
        if rect.min_px[0] < 0
            || rect.min_px[1] < 0
            || rect.max_px[0] >= image.width() as i64
            || rect.max_px[1] >= image.height() as i64
        {
            return Ok(None);
        }
        let rays = Rays::new(camera, rect)?;
        let n = (rays.width() - 2) * (rays.height() - 2);
        let half = (m as f64).max(1.0);
        let (mut data, mut pos, mut saturated) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for l in rect.min_px[1] + 1..rect.max_px[1] {
            for s in rect.min_px[0] + 1..rect.max_px[0] {
                data.push(f64::from(image.get(s, l).unwrap_or(0.0)));
                pos.push(((s - centre[0]) as f64 / half, (l - centre[1]) as f64 / half));
                saturated.push(image.is_saturated(s, l));
            }
        }
        Ok(Some(Region {
            rays,
            data,
            pos,
            saturated,
        }))
    }
}

/// A robust estimate of an image's noise over a rectangle: the median absolute deviation
/// of horizontal neighbour differences, scaled to a σ (`1.4826/√2`). Edges and gradients
/// touch few differences and move the median little.
pub fn noise_dn(image: &GreyImage, rect: &PixelRect) -> f64 {
    let mut d = Vec::with_capacity((rect.width() * rect.height()) as usize);
    for l in rect.min_px[1]..=rect.max_px[1] {
        for s in rect.min_px[0]..rect.max_px[0] {
            if let (Some(a), Some(b)) = (image.get(s, l), image.get(s + 1, l)) {
                d.push(f64::from(b) - f64::from(a));
            }
        }
    }
    if d.is_empty() {
        return 0.0;
    }
    let med = median(&mut d);
    let mut dev: Vec<f64> = d.iter().map(|x| (x - med).abs()).collect();
    median(&mut dev) * 1.4826 / std::f64::consts::SQRT_2
}

pub(super) fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    v.sort_by(f64::total_cmp);
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Pearson correlation of two series (0 when either is constant).
pub(super) fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    if n < 2.0 {
        return 0.0;
    }
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// The best-scoring whole-pixel shift within `reach` of `score` (`None` where a shift is
/// not scored): every `step`-th shift, then, when `step` > 1, every shift around the best.
pub(super) fn best_shift(
    reach: i64,
    step: usize,
    score: &dyn Fn(i64, i64) -> Option<f64>,
) -> Option<(f64, i64, i64)> {
    let consider = |ds: i64, dl: i64, best: &mut Option<(f64, i64, i64)>| {
        if let Some(c) = score(ds, dl)
            && best.is_none_or(|(b, _, _)| c > b)
        {
            *best = Some((c, ds, dl));
        }
    };
    let mut best = None;
    for dl in (-reach..=reach).step_by(step) {
        for ds in (-reach..=reach).step_by(step) {
            consider(ds, dl, &mut best);
        }
    }
    if step > 1
        && let Some((_, bs, bl)) = best
    {
        for dl in bl - 1..=bl + 1 {
            for ds in bs - 1..=bs + 1 {
                consider(ds, dl, &mut best);
            }
        }
    }
    best
}

/// One evaluation of a least-squares problem.
pub(super) trait Evaluation {
    /// The residuals (an empty list when the point cannot be evaluated).
    fn residuals(&self) -> &[f64];
    /// Half the sum of squares (infinite when the point cannot be evaluated).
    fn cost(&self) -> f64;
}

/// The forward-difference Jacobian of the residuals at `p`.
pub(super) fn jacobian<E: Evaluation>(
    eval: &dyn Fn(&[f64]) -> E,
    p: &[f64],
    at: &E,
    steps: &[f64],
) -> DMatrix<f64> {
    let m = at.residuals().len();
    let mut j = DMatrix::zeros(m, p.len());
    for c in 0..p.len() {
        let mut q = p.to_vec();
        q[c] += steps[c];
        let e = eval(&q);
        if e.residuals().len() != m {
            continue;
        }
        for r in 0..m {
            j[(r, c)] = (e.residuals()[r] - at.residuals()[r]) / steps[c];
        }
    }
    j
}

/// Levenberg–Marquardt with Marquardt's diagonal scaling, from `start`, each parameter
/// held at or above its `lower` bound (`f64::NEG_INFINITY` for none). A parameter at its
/// bound whose gradient points beyond it is held there for the iteration (an active
/// set), so the model's predicted gain counts only what the bounds allow. Converged only
/// when that gain is at most 1e-10 of the cost (or of `1e-14·Σdata²`, the scale of a
/// perfect fit, where a pixel's shift of 1e-7 px gains more), checked at the point
/// returned (1e-6 when no step lowers the cost any more).
///
/// # Errors
/// Why it did not converge.
pub(super) fn levenberg_marquardt<E: Evaluation>(
    eval: &dyn Fn(&[f64]) -> E,
    start: &[f64],
    bounds: &Bounds,
    max_iterations: usize,
) -> Result<(Vec<f64>, usize), String> {
    let n = start.len();
    let mut p = start.to_vec();
    let mut at = eval(&p);
    if !at.cost().is_finite() {
        return Err("the model covers no usable pixel at the start".into());
    }
    let floor = 1e-14 * bounds.data_energy + 1e-12;
    let mut mu = 1e-3;
    for it in 0..max_iterations {
        let j = jacobian(eval, &p, &at, bounds.steps);
        let r = DVector::from_column_slice(at.residuals());
        let mut g = j.transpose() * &r;
        let mut h = j.transpose() * &j;
        for k in 0..n {
            if p[k] <= bounds.lower[k] && g[k] > 0.0 {
                g[k] = 0.0;
                for c in 0..n {
                    h[(k, c)] = 0.0;
                    h[(c, k)] = 0.0;
                }
                h[(k, k)] = 1.0;
            }
        }
        let predicted = match h.clone().cholesky() {
            Some(c) => 0.5 * g.dot(&c.solve(&g)),
            None => f64::INFINITY,
        };
        if predicted <= 1e-10 * at.cost() + floor {
            return Ok((p, it));
        }
        let mut improved = false;
        while mu < 1e12 {
            let mut damped = h.clone();
            for k in 0..n {
                damped[(k, k)] += mu * h[(k, k)].max(1e-12);
            }
            let Some(c) = damped.cholesky() else {
                mu *= 4.0;
                continue;
            };
            let step = c.solve(&(-&g));
            let q: Vec<f64> = p
                .iter()
                .zip(step.iter())
                .zip(bounds.lower)
                .map(|((a, b), lo)| (a + b).max(*lo))
                .collect();
            let trial = eval(&q);
            if trial.cost() < at.cost() {
                p = q;
                at = trial;
                mu = (mu / 3.0).max(1e-9);
                improved = true;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            // No step lowers the cost: converged only if the model agrees.
            return if predicted <= 1e-6 * at.cost() + floor {
                Ok((p, it))
            } else {
                Err(format!(
                    "the fit stalled with {predicted:.3e} of its cost {:.3e} still predicted",
                    at.cost()
                ))
            };
        }
    }
    Err(format!(
        "the fit did not converge in {max_iterations} iterations"
    ))
}

/// A fit's finite-difference steps, lower bounds and data scale.
pub(super) struct Bounds<'a> {
    /// Forward-difference step per parameter.
    pub steps: &'a [f64],
    /// Lower bound per parameter.
    pub lower: &'a [f64],
    /// Σ data² over the pixels fitted.
    pub data_energy: f64,
}

/// σ along the worst axis of a pixel that depends on the parameters through `pixel_of`:
/// `s²·D(JᵀJ)⁻¹Dᵀ` with D the pixel's derivative (infinite when JᵀJ is singular).
pub(super) fn pixel_sigma(
    j: &DMatrix<f64>,
    s2: f64,
    p: &[f64],
    pixel_of: &dyn Fn(&[f64]) -> Option<Vector2<f64>>,
) -> f64 {
    let Some(at) = pixel_of(p) else {
        return f64::INFINITY;
    };
    let Some(inv) = (j.transpose() * j).try_inverse() else {
        return f64::INFINITY;
    };
    let mut dp = DMatrix::<f64>::zeros(2, p.len());
    for c in 0..p.len() {
        let mut q = p.to_vec();
        let h = 1e-4;
        q[c] += h;
        if let Some(px) = pixel_of(&q) {
            let d = (px - at) / h;
            dp[(0, c)] = d.x;
            dp[(1, c)] = d.y;
        }
    }
    let cov = &dp * inv * dp.transpose() * s2;
    let sym = nalgebra::Matrix2::new(
        cov[(0, 0)],
        0.5 * (cov[(0, 1)] + cov[(1, 0)]),
        0.5 * (cov[(0, 1)] + cov[(1, 0)]),
        cov[(1, 1)],
    );
    sym.symmetric_eigenvalues().max().max(0.0).sqrt()
}

/// The background plane and the fiducial's contrast that best explain the usable pixels
/// for a coverage, `data ≈ c₀ + c₁·u + c₂·v + c₃·coverage` (solved in closed form at
/// every step: variable projection), and the residuals of the usable pixels.
pub(super) fn linear_fit(
    coverage: &[f64],
    usable: &[bool],
    pos: &[(f64, f64)],
    data: &[f64],
) -> Option<(Vector4<f64>, Vec<f64>)> {
    let rows = |k: usize| {
        let (u, v) = pos[k];
        Vector4::new(1.0, u, v, coverage[k])
    };
    least_squares(coverage.len(), usable, data, &rows)
}

/// The linear least-squares fit of `data` to `row(k)·c` over the usable pixels, and the
/// residuals of the usable pixels (`None` when the columns are dependent).
pub(super) fn least_squares<const N: usize>(
    n: usize,
    usable: &[bool],
    data: &[f64],
    row: &dyn Fn(usize) -> SVector<f64, N>,
) -> Option<(SVector<f64, N>, Vec<f64>)> {
    let mut ata = SMatrix::<f64, N, N>::zeros();
    let mut atb = SVector::<f64, N>::zeros();
    for k in (0..n).filter(|k| usable[*k]) {
        let r = row(k);
        ata += r * r.transpose();
        atb += r * data[k];
    }
    let c = ata.cholesky()?.solve(&atb);
    let residuals = (0..n)
        .filter(|k| usable[*k])
        .map(|k| row(k).dot(&c) - data[k])
        .collect();
    Some((c, residuals))
}

/// What a converged fit left, for its quality figures.
pub(super) struct Summary<'a> {
    /// The usable pixels' residuals, DN.
    pub residuals: &'a [f64],
    /// Background, its two slopes, contrast.
    pub linear: Vector4<f64>,
    /// Every fitted pixel's value, DN.
    pub data: &'a [f64],
    /// Pixels fitted (not saturated).
    pub usable: &'a [bool],
    /// Pixels on the fiducial.
    pub on_fiducial: &'a [bool],
    /// Saturated pixels.
    pub saturated: &'a [bool],
    /// The image's noise, DN.
    pub noise: f64,
    /// The edge's width σ, pixels.
    pub sigma: f64,
    /// Iterations of the fit.
    pub iterations: usize,
}

/// The quality figures of a fit.
pub(super) fn quality(s: &Summary) -> Quality {
    let n = s.residuals.len().max(1) as f64;
    let rms = (s.residuals.iter().map(|r| r * r).sum::<f64>() / n).sqrt();
    let (background, contrast) = (s.linear[0], s.linear[3]);
    let michelson = if (2.0 * background + contrast).abs() > 0.0 {
        (contrast / (2.0 * background + contrast)).abs().min(1.0)
    } else {
        0.0
    };
    // Correlation of the fitted image with the data over the pixels used.
    let used: Vec<f64> = s
        .data
        .iter()
        .zip(s.usable)
        .filter(|(_, u)| **u)
        .map(|(d, _)| *d)
        .collect();
    let model: Vec<f64> = s.residuals.iter().zip(&used).map(|(r, d)| r + d).collect();
    let on = s.on_fiducial.iter().filter(|o| **o).count();
    let saturated_pixels = s
        .on_fiducial
        .iter()
        .zip(s.saturated)
        .filter(|(o, sat)| **o && **sat)
        .count();
    let edge_slope = contrast.abs() / ((2.0 * std::f64::consts::PI).sqrt() * s.sigma);
    Quality {
        contrast_dn: contrast,
        michelson_contrast: michelson,
        background_dn: background,
        noise_dn: s.noise,
        residual_rms_dn: rms,
        fit_residual_px: if edge_slope > 0.0 {
            rms / edge_slope
        } else {
            f64::INFINITY
        },
        edge_sigma_px: s.sigma,
        score: correlation(&model, &used),
        saturated_pixels,
        saturation_fraction: if on == 0 {
            0.0
        } else {
            saturated_pixels as f64 / on as f64
        },
        iterations: s.iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact(x: f64) -> f64 {
        0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
    }

    #[test]
    fn phi_matches_the_normal_table_and_the_error_function() {
        // Φ at 0, ±1, ±3 (Abramowitz and Stegun, table 26.1, to 15 digits); the
        // interpolation's bound is 5.35e-12 (see PHI_STEP), the table's digits 1e-15.
        for (x, want) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_543),
            (-1.0, 0.158_655_253_931_457),
            (3.0, 0.998_650_101_968_370),
            (-3.0, 0.001_349_898_031_630),
        ] {
            assert!((phi(x) - want).abs() < 6e-12, "Φ({x}) = {}", phi(x));
        }
        // Everywhere, between the nodes too (steps of 1/1000 never land on a node of the
        // 1/128 grid but at 0, ±0.125, …): within 5.35e-12 inside the table, and within
        // Φ(−8.5) = 9.48e-18 beyond it; never falling beyond rounding; its slope is the
        // density.
        let mut checked = [0, 0];
        let mut last = 0.0;
        for k in -12_000..=12_000 {
            let x = f64::from(k) * 1e-3;
            let p = phi(x);
            if x.abs() < PHI_SATURATES {
                assert!((p - exact(x)).abs() <= 5.35e-12 + 1e-15, "Φ({x}) = {p}");
                // Central difference over 2e-6: the value's bound twice over 2e-6 is
                // 5.35e-6, the difference's own truncation δ²/6·max|φ″| is 1e-13.
                let d = 1e-6;
                let slope = (phi(x + d) - phi(x - d)) / (2.0 * d);
                let density = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
                assert!((slope - density).abs() <= 5.4e-6, "Φ′({x}) = {slope}");
                checked[0] += 1;
            } else {
                assert!((p - exact(x)).abs() <= 9.5e-18, "Φ({x}) = {p}");
                checked[1] += 1;
            }
            // Beyond x ≈ 7.5, Φ rises by less than an ulp of 1 (1.1e-16) per step of
            // 1e-3 (φ(7.5)·1e-3 = 2.4e-16 and falling), and the interpolation sums four
            // rounded terms: two ulps of 1 is rounding, not a fall.
            assert!(p >= last - 2.3e-16, "Φ decreases at {x}");
            last = p;
        }
        assert_eq!(checked, [16_999, 7_002]);
        assert_eq!(phi(f64::NEG_INFINITY), 0.0);
        assert_eq!(phi(f64::INFINITY), 1.0);
    }
}
