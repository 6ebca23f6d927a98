//! Identification (DH-Tune, HIPS-like, both): recovery of known model errors, standard
//! errors against 1/√N, unidentifiable combinations, and the field-shape diagnosis.

use epec::epec::identify::{Group, Identification, Models, PriorSigmas, Scope, Sighting, identify};
use epec::geometry::camera::CameraModel;
use epec::geometry::kinematics::ArmModel;
use epec::sim::{SimModels, target_grid};
use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// An arm with DH deltas `(joint, field, delta)`, field 0..4 = θ offset, d, a, α.
fn arm_with(nominal: &ArmModel, deltas: &[(usize, usize, f64)]) -> ArmModel {
    let mut joints = nominal.joints().to_vec();
    for &(j, f, d) in deltas {
        match f {
            0 => joints[j].theta_offset_rad += d,
            1 => joints[j].d_m += d,
            2 => joints[j].a_m += d,
            _ => joints[j].alpha_rad += d,
        }
    }
    ArmModel::new(joints, *nominal.rover_from_base(), nominal.tools().to_vec()).expect("valid")
}

/// A camera with its image centre moved by `dhc_px` along H (a one-eye horizontal shift,
/// which is a disparity bias in a side-by-side pair).
fn camera_with_hc(nominal: &CameraModel, dhc_px: f64) -> CameraModel {
    let mut v = nominal.vectors();
    v.h += v.a * dhc_px;
    CameraModel::new(nominal.kind(), v, nominal.dimensions_px()).expect("valid")
}

struct Truth {
    arm: ArmModel,
    left: CameraModel,
    right: CameraModel,
}

/// `n` sightings of the MI point spread over the workspace: grid targets in turn, each
/// joint moved by up to ±0.25 rad so that the wrist takes many attitudes, kept when both
/// true cameras see the point 40 px inside the image; one sol each. With `sigma_px > 0`
/// the pixels carry that noise and the recorded joints the encoder noise the arm model
/// states (the arm really stood at the recorded angles plus an error of `encoder_sigma_rad`
/// per joint), the noise the fit's covariances assume; with 0 both are exact and the fit is
/// told 0.3 px, a typical hazcam σ.
fn sightings(
    models: &SimModels,
    truth: &Truth,
    n: usize,
    sigma_px: f64,
    seed: u64,
) -> Vec<Sighting> {
    let grid = target_grid(models);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma_px.max(1e-300)).expect("σ");
    let wiggle = rand_distr::Uniform::new(-0.25, 0.25).expect("range");
    let mut out = Vec::new();
    let mut k = 0usize;
    while out.len() < n {
        let t = &grid.targets[(k * 37) % grid.targets.len()];
        k += 1;
        assert!(k < 100 * n, "too few poses in view");
        let q: Vec<f64> = t
            .joints_rad
            .iter()
            .map(|j| j + wiggle.sample(&mut rng))
            .collect();
        let stood: Vec<f64> = if sigma_px > 0.0 {
            q.iter()
                .zip(models.arm.joints())
                .map(|(qi, j)| {
                    qi + Normal::new(0.0, j.encoder_sigma_rad)
                        .expect("σ")
                        .sample(&mut rng)
                })
                .collect()
        } else {
            q.clone()
        };
        let p = truth.arm.forward("mi", &stood).expect("fk").position_m;
        let (Ok(mut lp), Ok(mut rp)) =
            (truth.left.project_point(&p), truth.right.project_point(&p))
        else {
            continue;
        };
        let inside = |c: &CameraModel, px| c.border_distance_px(px).is_some_and(|d| d >= 40.0);
        if !(inside(&truth.left, &lp) && inside(&truth.right, &rp)) {
            continue;
        }
        if sigma_px > 0.0 {
            lp += Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            rp += Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
        }
        out.push(Sighting {
            sol: 100 + out.len() as i64,
            fiducial: "mi".into(),
            joints_rad: q,
            left_px: lp,
            right_px: rp,
            pixel_sigma_px: if sigma_px > 0.0 { sigma_px } else { 0.3 },
        });
    }
    out
}

fn fit(models: &SimModels, s: &[Sighting], scope: Scope, prior_scale: f64) -> Identification {
    identify(
        Models {
            arm: &models.arm,
            left: &models.left,
            right: &models.right,
        },
        s,
        scope,
        &PriorSigmas::default(),
        prior_scale,
    )
    .expect("fits")
}

fn estimate(id: &Identification, name: &str) -> (f64, f64) {
    let e = id
        .estimates
        .iter()
        .find(|e| e.parameter.name == name)
        .unwrap_or_else(|| panic!("no parameter {name}"));
    (e.delta, e.standard_error)
}

fn nominal_truth(models: &SimModels) -> Truth {
    Truth {
        arm: models.arm.clone(),
        left: models.left.clone(),
        right: models.right.clone(),
    }
}

/// Whether a parameter takes part (|loading| ≥ 0.2) in a combination the fit reports as
/// unidentifiable.
fn is_weak(id: &Identification, name: &str) -> bool {
    id.unidentifiable
        .iter()
        .any(|c| c.parameters.iter().any(|(n, _)| n == name))
}

/// Four DH errors of Table 1's size on the pitch joints: `(name, (joint, field, delta))`
/// with the fields of [`arm_with`].
const FOUR_DH_ERRORS: [(&str, (usize, usize, f64)); 4] = [
    ("joint2.a_m", (1, 2, 0.001)),
    ("joint3.a_m", (2, 2, -0.0008)),
    ("joint3.theta_offset_rad", (2, 0, 0.005)),
    ("joint2.alpha_rad", (1, 3, -0.004)),
];

#[test]
fn noise_free_sightings_recover_known_arm_and_camera_errors_to_1e_6_of_their_size() {
    let models = SimModels::mer_b();
    // DH-Tune: four DH errors of Table 1's size on the pitch joints.
    let deltas = FOUR_DH_ERRORS;
    let mut truth = nominal_truth(&models);
    truth.arm = arm_with(&models.arm, &deltas.map(|(_, d)| d));
    let s = sightings(&models, &truth, 40, 0.0, 1);
    // A weak prior (10⁴ × Table 1): with exact pixels the data decide, and the prior's pull
    // toward nominal, (σ_data/σ_prior)² ≈ (0.5 mm / 10 m)², is far below 1e-6.
    let id = fit(&models, &s, Scope::Arm, 1e4);
    let largest = 0.005;
    for e in &id.estimates {
        let name = e.parameter.name.as_str();
        let truth = deltas
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(0.0, |(_, d)| d.2);
        if truth != 0.0 {
            assert!(!is_weak(&id, name), "{name} should be identifiable");
            assert!(
                (e.delta - truth).abs() <= 1e-6 * truth.abs(),
                "{name}: {} against {truth}",
                e.delta
            );
        } else if !is_weak(&id, name) {
            assert!(e.delta.abs() <= 1e-6 * largest, "{name}: {}", e.delta);
        }
    }
    assert!(
        id.residual_rms_after_m < 1e-9,
        "{}",
        id.residual_rms_after_m
    );

    // HIPS-like: a left-eye centre shift, a right-eye scale error and a left-eye offset.
    let mut truth = nominal_truth(&models);
    let mut v = models.left.vectors();
    v.h += v.a * 2.0;
    v.c.x += 0.002;
    truth.left =
        CameraModel::new(models.left.kind(), v, models.left.dimensions_px()).expect("valid");
    let mut v = models.right.vectors();
    v.h += models.right.internal().h_prime * 5.0;
    truth.right =
        CameraModel::new(models.right.kind(), v, models.right.dimensions_px()).expect("valid");
    let s = sightings(&models, &truth, 40, 0.0, 2);
    let id = fit(&models, &s, Scope::Camera, 1e4);
    for (name, expected) in [
        ("left.hc_px", 2.0),
        ("left.c_m.x", 0.002),
        ("right.hs_px", 5.0),
    ] {
        let (d, _) = estimate(&id, name);
        assert!(!is_weak(&id, name), "{name} should be identifiable");
        assert!(
            (d - expected).abs() <= 1e-6 * expected,
            "{name}: {d} against {expected}"
        );
    }
}

#[test]
fn standard_errors_shrink_as_one_over_root_n_and_match_the_scatter() {
    let models = SimModels::mer_b();
    let truth = nominal_truth(&models);
    // A parameter the data determine (its standard error under a tenth of its prior σ, so
    // the prior holds under 1 % of its information) and that takes part in no
    // unidentifiable combination.
    let name = "joint2.alpha_rad";
    let se_at = |n: usize| {
        let s = sightings(&models, &truth, n, 0.3, 7);
        estimate(&fit(&models, &s, Scope::Arm, 1.0), name).1
    };
    let (se100, se400) = (se_at(100), se_at(400));
    let probe = fit(
        &models,
        &sightings(&models, &truth, 100, 0.3, 7),
        Scope::Arm,
        1.0,
    );
    assert!(!is_weak(&probe, name));
    assert!(
        se100 < 0.1 * PriorSigmas::default().link_angle_rad,
        "{se100}"
    );
    // σ ∝ 1/√(N·I + P): with the prior P negligible against 100 sightings' information the
    // ratio is √4 = 2; different draws of the poses change the information per sighting by
    // a few percent, so 2 ± 10 %.
    let ratio = se100 / se400;
    assert!((1.8..=2.2).contains(&ratio), "{se100} / {se400} = {ratio}");
    // The standard error is the scatter of the estimate: over 40 noise draws of the same
    // 100 poses the RMS of (estimate − truth)/SE is 1 within its own sampling error
    // (√(1/(2·40)) ≈ 0.11; ±3 of those).
    let mut z2 = 0.0;
    for seed in 0..40 {
        let s = sightings(&models, &truth, 100, 0.3, 1000 + seed);
        let (d, se) = estimate(&fit(&models, &s, Scope::Arm, 1.0), name);
        z2 += (d / se).powi(2);
    }
    let rms = (z2 / 40.0).sqrt();
    assert!((0.67..=1.33).contains(&rms), "RMS z {rms}");
}

#[test]
fn a_perturbation_the_data_cannot_see_is_reported_as_unidentifiable_not_estimated() {
    // Move the arm's base and both cameras by the same 3 mm along the rover's x: every
    // sighting is unchanged (kinematics and stereo move together), so the data carry no
    // trace of it.
    let models = SimModels::mer_b();
    let shift = Vector3::new(0.003, 0.0, 0.0);
    let mut truth = nominal_truth(&models);
    let base = nalgebra::Translation3::from(shift) * *models.arm.rover_from_base();
    truth.arm = ArmModel::new(
        models.arm.joints().to_vec(),
        base,
        models.arm.tools().to_vec(),
    )
    .expect("valid");
    for (eye, cam) in [
        (&mut truth.left, &models.left),
        (&mut truth.right, &models.right),
    ] {
        let mut v = cam.vectors();
        v.c += shift;
        *eye = CameraModel::new(cam.kind(), v, cam.dimensions_px()).expect("valid");
    }
    let s = sightings(&models, &truth, 60, 0.0, 3);
    let id = fit(&models, &s, Scope::Both, 1.0);
    let involved = |c: &epec::epec::identify::Combination| {
        let has = |prefix: &str| c.parameters.iter().any(|(n, _)| n.starts_with(prefix));
        has("base.translation_m") && has("left.c_m") && has("right.c_m")
    };
    assert!(
        id.unidentifiable.iter().any(involved),
        "no combination of base and camera centres among {:?}",
        id.unidentifiable
    );
    // Exact sightings carry nothing along the shift, so the fit invents nothing (every
    // correction vector is zero and the estimate stays at the prior's 0), and the standard
    // error, left at the prior's order rather than the data's, admits the unseen 3 mm
    // (within 2 of it). A confident wrong answer would fail one or the other.
    assert!(
        id.residual_rms_before_m < 1e-9,
        "{}",
        id.residual_rms_before_m
    );
    let (d, se) = estimate(&id, "base.translation_m.x");
    assert!(d.abs() <= 1e-9, "{d} ± {se}");
    assert!((d - 0.003).abs() <= 2.0 * se, "{d} ± {se}");
    let (_, se_y) = estimate(&fit(&models, &s, Scope::Arm, 1.0), "base.translation_m.y");
    assert!(se > 3.0 * se_y, "{se} against a seen parameter's {se_y}");
}

#[test]
fn dh_tune_reduces_the_held_out_error_at_least_5x_for_the_arm_sets() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    for (set_index, name) in ["Arm1", "Arm2", "Arm3"].iter().enumerate() {
        let set = epec::sim::error_set(name).expect("a paper set");
        let (mut before, mut after) = (0.0, 0.0);
        let (mut evaluated, mut reached) = (0usize, 0usize);
        for m in 0..4 {
            let member = epec::sim::draw_member(&models, &set, 11, set_index, m).expect("drawn");
            let truth = Truth {
                arm: member.arm.clone(),
                left: models.left.clone(),
                right: models.right.clone(),
            };
            let s = sightings(&models, &truth, 12, 0.1, 20 + m as u64);
            let id = fit(&models, &s, Scope::Arm, 1.0);
            // Held out: every grid target, commanded through IK on the nominal arm and on
            // the tuned arm, and the true arm's tool position compared with the target.
            for t in &grid.targets {
                let ik = |arm: &ArmModel| {
                    let target = epec::geometry::kinematics::IkTarget {
                        position_m: t.position_m,
                        azimuth_rad: t.azimuth_rad,
                        elevation_rad: t.elevation_rad,
                    };
                    arm.inverse("mi", &target, Some(&t.joints_rad), &models.ik)
                        .ok()
                        .map(|s| s.joints_rad)
                };
                let miss = |q: &[f64]| {
                    (member.arm.forward("mi", q).expect("fk").position_m - t.position_m).norm()
                };
                evaluated += 1;
                // A target at the edge of the reach may be just beyond the tuned arm's.
                let (Some(q0), Some(q1)) = (ik(&models.arm), ik(&id.arm)) else {
                    continue;
                };
                reached += 1;
                before += miss(&q0);
                after += miss(&q1);
            }
        }
        assert!(
            reached * 100 >= evaluated * 95,
            "{name}: {reached} of {evaluated} reached"
        );
        let reduction = before / after;
        assert!(
            reduction >= 5.0,
            "{name}: DH-Tune reduced the held-out error {reduction:.1}×"
        );
    }
}

fn top_group(id: &Identification) -> Group {
    id.shares[0].group
}

#[test]
fn the_field_shape_names_a_joint_1_offset_a_base_offset_and_a_ranging_error() {
    // Each error is of Table 1's size and gives a field of a few millimetres; the sightings'
    // noise (0.3 px and 1 mrad per joint) is 2–4 mm per sighting, so a few hundred
    // sightings (a season of sols) make the field's shape stand out: N.
    const N: usize = 200;
    let models = SimModels::mer_b();
    // A pure joint-1 offset of 0.5°.
    let mut truth = nominal_truth(&models);
    truth.arm = arm_with(&models.arm, &[(0, 0, 0.5f64.to_radians())]);
    let id = fit(
        &models,
        &sightings(&models, &truth, N, 0.3, 4),
        Scope::Both,
        1.0,
    );
    assert_eq!(top_group(&id), Group::JointOffset(0), "{}", id.summary());
    // A pure base offset of 4 mm across the cameras' view (along the base frame's y). Along
    // the viewing axis a uniform shift differs from a range bias only by the range's
    // variation over the workspace, and the two are confounded (docs/identification.md).
    let mut truth = nominal_truth(&models);
    let base = *models.arm.rover_from_base() * nalgebra::Translation3::new(0.0, 0.004, 0.0);
    truth.arm = ArmModel::new(
        models.arm.joints().to_vec(),
        base,
        models.arm.tools().to_vec(),
    )
    .expect("valid");
    let id = fit(
        &models,
        &sightings(&models, &truth, N, 0.3, 5),
        Scope::Both,
        1.0,
    );
    assert_eq!(top_group(&id), Group::Base, "{}", id.summary());
    // A pure ranging error: the right eye's image centre 2 px along H, a disparity bias.
    let mut truth = nominal_truth(&models);
    truth.right = camera_with_hc(&models.right, 2.0);
    let id = fit(
        &models,
        &sightings(&models, &truth, N, 0.3, 6),
        Scope::Both,
        1.0,
    );
    assert_eq!(top_group(&id), Group::Intrinsics, "{}", id.summary());
    for s in &id.shares {
        assert!(s.share.is_finite() && s.share_sd.is_finite() && s.share_sd >= 0.0);
    }
}

#[test]
fn an_understated_pixel_sigma_is_seen_in_chi2_and_inflates_the_errors() {
    // 12 sightings with 0.6 px of pixel noise, fitted twice: told the truth (0.6 px) and
    // told 0.3 px. Told 0.3 px, the whitened pixel residuals are twice their size; the
    // refit absorbs part of that (the prior weighs relatively less, so p_eff grows and
    // the fitted directions shrink), but the residuals orthogonal to what the 26
    // parameters of the arm (DH-Tune) can explain grow 4-fold in χ², so χ²/dof must rise
    // clearly above 1 and inflate the standard errors. Dividing by all 36 residuals, as
    // before, ignored the freedom the fit takes from 12 sightings. Checks, over 20 draws:
    // told the truth, the mean χ²/dof is not above 1 by more than 3 of its standard
    // errors (no inflation on average); told half, the mean is above 1 by more than 3 of
    // its standard errors, and the inflation fires in every draw but at most 2.
    let models = SimModels::mer_b();
    let truth = nominal_truth(&models);
    const DRAWS: u64 = 20;
    let (mut told_truth, mut told_less) = (Vec::new(), Vec::new());
    for seed in 0..DRAWS {
        let s = sightings(&models, &truth, 12, 0.6, 500 + seed);
        told_truth.push(fit(&models, &s, Scope::Arm, 1.0).chi2_per_dof);
        let mut under = s.clone();
        for x in &mut under {
            x.pixel_sigma_px = 0.3;
        }
        told_less.push(fit(&models, &under, Scope::Arm, 1.0).chi2_per_dof);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (m_truth, m_less) = (mean(&told_truth), mean(&told_less));
    let se = |v: &[f64], m: f64| {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
            / (v.len() as f64).sqrt()
    };
    let (se_truth, se_less) = (se(&told_truth, m_truth), se(&told_less, m_less));
    let inflated = told_less.iter().filter(|&&x| x > 1.0).count();
    eprintln!(
        "12 sightings at 0.6 px: mean χ²/dof {m_truth:.3} ± {se_truth:.3} told 0.6 px, {m_less:.3} ± {se_less:.3} told 0.3 px; inflated in {inflated} of {DRAWS}"
    );
    assert!(m_truth <= 1.0 + 3.0 * se_truth, "{m_truth} ± {se_truth}");
    assert!(m_less > 1.0 + 3.0 * se_less, "{m_less} ± {se_less}");
    assert!(
        inflated >= DRAWS as usize - 2,
        "inflated in {inflated} of {DRAWS}"
    );
}

#[test]
fn a_prior_a_million_times_looser_still_reports_the_exact_degeneracies_and_converges() {
    // Exact degeneracies of DH-Tune whatever the data: a rotation about the base's z is a
    // joint-1 offset, a shift along it a change of d₁, and the three parallel pitch joints'
    // d move the tool only through their sum (two more). Of the joint fit, the base and
    // both cameras shifting together (three). In exact arithmetic their singular values are
    // 0 at every prior scale; a rank threshold that scales with `prior_scale` lets the
    // difference Jacobian's round-off lift them above 1 at 1e6, and the fit then claims to
    // know them. Two basis-free checks (the SVD mixes the directions of a null space):
    // * at least that many combinations are reported;
    // * along an exact degeneracy d (a unit vector in prior-σ units) the posterior is the
    //   prior's, so d is an eigenvector of the covariance with eigenvalue 1 and every
    //   parameter's standard error is at least |dₖ| of its prior σ. For θ₁ (σ 1°) against
    //   the base's z-rotation (σ 0.5°), d ∝ (1/1°, −1/0.5°): |d| = 0.447 and 0.894; for d₁
    //   (1 mm) against the base's z-shift (5 mm): 0.981 and 0.196; for the base (5 mm) and
    //   the cameras (2.5 mm each) shifting together: 0.333, 0.667, 0.667. Held to 0.9 of
    //   those; data information s along d would scale them by 1/√(1 + s²).
    // The noise-free errors of the first test are also recovered to 1e-6 of their size,
    // which needs the fit to stop at its minimum, not where a step in prior-σ units (a
    // million times smaller at this scale) first looks short.
    let models = SimModels::mer_b();
    let deltas = FOUR_DH_ERRORS;
    let mut truth = nominal_truth(&models);
    truth.arm = arm_with(&models.arm, &deltas.map(|(_, d)| d));
    let s = sightings(&models, &truth, 40, 0.0, 1);
    let at_least = |id: &Identification, scale: f64, name: &str, share: f64| {
        let e = id
            .estimates
            .iter()
            .find(|e| e.parameter.name == name)
            .expect("a parameter");
        assert!(
            e.standard_error >= 0.9 * share * e.parameter.prior_sigma,
            "prior_scale {scale}: {name}'s standard error {:e} claims more than the data hold (prior σ {:e})",
            e.standard_error,
            e.parameter.prior_sigma
        );
    };
    for scale in [1.0, 1e6] {
        let id = fit(&models, &s, Scope::Arm, scale);
        assert!(
            id.unidentifiable.len() >= 4,
            "prior_scale {scale}: {:?}",
            id.unidentifiable
        );
        for (name, share) in [
            ("joint1.theta_offset_rad", 0.447),
            ("base.rotation_rad.z", 0.894),
            ("joint1.d_m", 0.981),
            ("base.translation_m.z", 0.196),
        ] {
            at_least(&id, scale, name, share);
        }
        if scale == 1e6 {
            for (name, (_, _, truth)) in deltas {
                let (d, _) = estimate(&id, name);
                assert!(
                    (d - truth).abs() <= 1e-6 * truth.abs(),
                    "{name}: {d} against {truth}"
                );
            }
        }
    }
    let id = fit(&models, &s, Scope::Both, 1e6);
    assert!(id.unidentifiable.len() >= 7, "{:?}", id.unidentifiable);
    for axis in ["x", "y", "z"] {
        at_least(&id, 1e6, &format!("base.translation_m.{axis}"), 0.333);
        at_least(&id, 1e6, &format!("left.c_m.{axis}"), 0.667);
        at_least(&id, 1e6, &format!("right.c_m.{axis}"), 0.667);
    }
    // With noise (0.3 px and the encoder σ) the gradient along an exact degeneracy is
    // round-off alone; unless it is removed, a prior a million times looser lets it push
    // DH-Tune along the degeneracy without bound (before: d₃ beyond the 10 m limit). It
    // must converge and keep the same checks. (Scope `both` at such a prior, 46
    // parameters with camera rotations of σ 150° and more, does not converge from noisy
    // sightings, before or after; it says so, docs/identification.md.)
    let noisy = sightings(&models, &truth, 40, 0.3, 5);
    let id = fit(&models, &noisy, Scope::Arm, 1e6);
    assert!(id.unidentifiable.len() >= 4, "{:?}", id.unidentifiable);
    for (name, share) in [
        ("joint1.theta_offset_rad", 0.447),
        ("base.rotation_rad.z", 0.894),
        ("joint1.d_m", 0.981),
        ("base.translation_m.z", 0.196),
    ] {
        at_least(&id, 1e6, name, share);
    }
}

#[test]
fn the_leave_one_sol_out_rms_agrees_with_actual_refits_within_5_percent() {
    // 24 noisy sightings on 8 sols (3 each), DH-Tune at Table 1's prior. For each sol the
    // arm is refitted from scratch without it, and the held-out sightings' disagreement
    // FK − Tri is evaluated with the refitted models. The service's figure is one
    // Gauss–Newton step from the full fit, exact for the linearized problem; the arm's
    // nonlinearity over a refit's change (millimetres, milliradians) is second order, so
    // the two agree far inside 5 %.
    let models = SimModels::mer_b();
    let mut truth = nominal_truth(&models);
    truth.arm = arm_with(&models.arm, &[(1, 2, 0.001), (2, 0, 0.004)]);
    let mut s = sightings(&models, &truth, 24, 0.3, 77);
    for (i, x) in s.iter_mut().enumerate() {
        x.sol = 200 + (i / 3) as i64;
    }
    let full = fit(&models, &s, Scope::Arm, 1.0);
    let cv = full.cross_validated_rms_m.expect("eight sols");
    let stereo = epec::geometry::stereo::StereoSettings::default();
    let mut total = 0.0;
    for sol in 200..208 {
        let kept: Vec<Sighting> = s.iter().filter(|x| x.sol != sol).cloned().collect();
        let refit = fit(&models, &kept, Scope::Arm, 1.0);
        for x in s.iter().filter(|x| x.sol == sol) {
            let fk = refit
                .arm
                .forward("mi", &x.joints_rad)
                .expect("fk")
                .position_m;
            let tri = epec::geometry::stereo::triangulate_pixels(
                &refit.left,
                &refit.right,
                &x.left_px,
                &x.right_px,
                &stereo,
            )
            .expect("triangulates")
            .point_m;
            total += (fk - tri).norm_squared();
        }
    }
    let refits = (total / s.len() as f64).sqrt();
    eprintln!("leave-one-sol-out RMS {cv:.6} m against {refits:.6} m from refits");
    assert!(
        (cv - refits).abs() <= 0.05 * refits,
        "{cv} against {refits}"
    );
    assert!(full.cross_validation_failures.is_empty());
}
