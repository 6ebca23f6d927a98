//! The paper's simulation: exactness without errors, the at-target reduction, growth with
//! distance, determinism.

use epec::geometry::kinematics::IkSettings;
use epec::geometry::stereo::position_covariance;
use epec::sim::{
    GridTarget, Member, SimModels, TABLE1, ZERO_SET, draw_member, error_set, iterate, perceive,
    run_set, target_grid,
};
use nalgebra::{Matrix3, Vector3};

#[test]
fn with_zero_errors_every_correction_and_final_error_is_zero() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    let r = run_set(&models, &grid, &ZERO_SET, 99, 2, 7);
    assert_eq!(r.failures, 0);
    assert!(
        r.before_m.mean <= 1e-12 && r.after_m.mean <= 1e-12,
        "{:?} {:?}",
        r.before_m,
        r.after_m
    );
    assert!(!r.samples.is_empty());
    assert!(
        r.samples.iter().all(|s| s.error_m <= 1e-12),
        "max {}",
        r.samples.iter().map(|s| s.error_m).fold(0.0, f64::max)
    );
    assert_eq!(r.field.len(), grid.targets.len());
    assert!(r.field.iter().all(|(_, c)| c.norm() <= 1e-12));
}

#[test]
fn the_grid_is_a_5_cm_lattice_of_reachable_visible_targets() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    assert!(grid.targets.len() >= 100, "{} targets", grid.targets.len());
    for t in &grid.targets {
        for k in 0..2 {
            let steps = (t.position_m[k] / 0.05).round();
            assert!((t.position_m[k] - steps * 0.05).abs() < 1e-9);
        }
        let fk = models.arm.forward("mi", &t.joints_rad).expect("fk");
        assert!((fk.position_m - t.position_m).norm() < 1e-9);
        assert!(fk.rotation[(2, 2)] > 1.0 - 1e-9, "tool points down");
        for cam in [&models.left, &models.right] {
            let px = cam.project_point(&t.position_m).expect("visible");
            assert!(cam.border_distance_px(&px).expect("dims") >= 40.0);
        }
    }
    let d = |a: usize, b: usize| (grid.targets[a].position_m - grid.targets[b].position_m).norm();
    assert!(d(grid.workspace_centre, grid.workspace_edge) > 0.3);
}

/// Central-difference Jacobian of the exact perception map `x ↦ P(x)` (command the tool
/// to `x`, look with noise-free cameras), with `P(x)`.
fn perception_jacobian(
    models: &SimModels,
    member: &Member,
    target: &GridTarget,
    at_m: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    let p = |x: &Vector3<f64>| {
        perceive(models, member, target, x, None)
            .expect("the step stays in reach and in view")
            .exact_m
    };
    let mut j = Matrix3::zeros();
    for k in 0..3 {
        let mut h = Vector3::zeros();
        h[k] = FD_STEP_M;
        j.set_column(k, &((p(&(at_m + h)) - p(&(at_m - h))) / (2.0 * FD_STEP_M)));
    }
    (j, p(at_m))
}

/// Step of the central differences, metres. IK converges to `IK_TOLERANCE_M`, so each
/// perceived point carries up to that much error, and a difference quotient up to
/// `2·tol/(2h) = tol/h = 1e-5` per entry (≤ 3e-5 in the Frobenius norm of the 3×3
/// matrix); the truncation error `h²·|P'''|/6` is ~1e-9 relative for a map that varies
/// over the arm's length scale (0.1–1 m).
const FD_STEP_M: f64 = 1e-4;
const IK_TOLERANCE_M: f64 = 1e-9;
const FD_NORM_ERROR: f64 = 3.0 * IK_TOLERANCE_M / FD_STEP_M;

#[test]
fn each_iteration_leaves_the_first_order_residual_of_the_perception_map() {
    // Stage 1 measures c = p_kin − P(t) with p_kin = t (the nominal arm reaches the
    // target, to the IK tolerance). Commanding t + c leaves e₁ = t − P(t + c); with J₀ the
    // Jacobian of P at t, P(t + c) = P(t) + J₀c + R and e₁ = (I − J₀)c − R, where
    // R = ∫₀¹ (J(t + sc) − J₀)c ds. If J varies linearly along the step, |R| is
    // ½‖J₁ − J₀‖·|c| (J₁ at t + c); the bound below allows twice that, plus the
    // finite-difference and IK errors. The second iteration commands t + c + e₁ and leaves
    // e₂ = (I − J₁)e₁ − R' in the same way. This is the physics behind the table: one
    // iteration reduces the error by |c|/|(I − J)c|, at least 1/‖I − J‖, so a set whose
    // camera errors make ‖I − J‖ several percent cannot reach 10× in one iteration
    // (docs/simulation.md), and two iterations square the factor.
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    let t = &grid.targets[grid.workspace_centre];
    let mut checked = 0;
    for (set_index, set) in TABLE1.iter().enumerate() {
        for m in 0..12 {
            let member = draw_member(&models, set, 1, set_index, m).expect("a Table 1 draw");
            let Some(first) = perceive(&models, &member, t, &t.position_m, None) else {
                continue;
            };
            assert!((first.p_kin_m - t.position_m).norm() <= IK_TOLERANCE_M);
            let c = first.p_kin_m - first.seen_m;
            let (j0, p0) = perception_jacobian(&models, &member, t, &t.position_m);
            assert_eq!(p0, first.exact_m);
            let t1 = t.position_m + c;
            let Some(second) = perceive(&models, &member, t, &t1, None) else {
                continue;
            };
            let e1 = t.position_m - second.exact_m;
            let (j1, _) = perception_jacobian(&models, &member, t, &t1);
            let slack = |v: &Vector3<f64>| 2.0 * FD_NORM_ERROR * v.norm() + 3.0 * IK_TOLERANCE_M;
            let bound1 = (j1 - j0).norm() * c.norm() + slack(&c);
            let miss1 = (e1 - (Matrix3::identity() - j0) * c).norm();
            assert!(
                miss1 <= bound1,
                "{} member {m}: |e1 - (I-J)c| = {miss1:e} > {bound1:e}",
                set.name
            );
            let t2 = t1 + e1;
            let Some(third) = perceive(&models, &member, t, &t2, None) else {
                continue;
            };
            let e2 = t.position_m - third.exact_m;
            let (j2, _) = perception_jacobian(&models, &member, t, &t2);
            let bound2 = (j2 - j1).norm() * e1.norm() + slack(&e1);
            let miss2 = (e2 - (Matrix3::identity() - j1) * e1).norm();
            assert!(
                miss2 <= bound2,
                "{} member {m}: |e2 - (I-J)e1| = {miss2:e} > {bound2:e}",
                set.name
            );
            // The simulation's own iteration gives the same errors.
            let errors = iterate(&models, &member, t, &c, 2, None).expect("iterates");
            assert_eq!(errors, vec![e1.norm(), e2.norm()]);
            checked += 1;
        }
    }
    // 12 members × 9 sets; at the workspace centre few Table 1 members leave reach or
    // view, and at least 100 of the 108 must be checked for the test to mean anything.
    assert!(checked >= 100, "only {checked} members checked");
}

#[test]
fn with_image_noise_the_iterations_converge_to_the_stereo_noise_floor() {
    // After two iterations e₂ ≈ (I − J)e₁ + J·n, n the triangulation noise of the last
    // look, n ~ N(0, Σ) with Σ = σ²·G·Gᵀ (G the pixel Jacobian at the target). For Arm1 the
    // cameras are exact and J = I + O(‖∂arm error/∂x‖), a few percent, so
    // E|e₂|² = tr Σ·(1 ± 0.1): a 5 % distortion of J changes |Jn|² by at most ≈ 10 %, and
    // the (I − J)e₁ term adds (≈ 0.05)² of tr Σ. The sample mean of |e₂|² over n members
    // has standard error √(Var|n|²/n) with Var|n|² = 2·tr(Σ²) for a Gaussian; the test
    // allows 3 of those on top of the 10 %.
    let sigma_px = 0.3;
    let models = SimModels::mer_b()
        .with_pixel_sigma(sigma_px)
        .expect("valid σ");
    let grid = target_grid(&models);
    let t = &grid.targets[grid.workspace_centre];
    let set = error_set("Arm1").expect("a paper set");
    let r = run_set(&models, &grid, &set, 0, 400, 5);
    let lp = models.left.project_point(&t.position_m).expect("in view");
    let rp = models.right.project_point(&t.position_m).expect("in view");
    let cov = position_covariance(
        &models.left,
        &models.right,
        &lp,
        &rp,
        sigma_px,
        &models.stereo,
    )
    .expect("covariance");
    let tr = cov.trace();
    let floor = r.noise_floor_rms_m.expect("a floor");
    assert!((floor * floor - tr).abs() <= 1e-12 * tr);
    let n = r.at_target.len() as f64;
    let mean_sq = r.at_target.iter().map(|(_, e)| e[2] * e[2]).sum::<f64>() / n;
    let se = (2.0 * (cov * cov).trace() / n).sqrt();
    assert!(
        (mean_sq - tr).abs() <= 0.1 * tr + 3.0 * se,
        "mean |e2|² {mean_sq:e} against tr Σ {tr:e} (se {se:e})"
    );
    // The noise is its own stream: the same members, so the same error before EPEC as the
    // noise-free run; and without noise the second iteration is far below the floor.
    let exact = run_set(&SimModels::mer_b(), &grid, &set, 0, 400, 5);
    assert_eq!(exact.before_m, r.before_m);
    assert!(exact.after_two_m.mean < 0.1 * r.after_two_m.mean);
}

#[test]
fn every_at_target_figure_carries_a_bootstrap_interval_around_its_mean() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    let r = run_set(&models, &grid, &error_set("Cam2").expect("set"), 4, 40, 9);
    let iv = r.intervals;
    for (s, ci) in [
        (r.before_m, iv.before_m),
        (r.after_m, iv.after_m),
        (r.after_two_m, iv.after_two_m),
    ] {
        let [lo, hi] = ci.expect("an interval");
        // The resampled means are centred on the sample mean, so it lies inside their
        // 2.5–97.5 % quantiles; and the interval is about 2·1.96·sd/√n wide: within a
        // factor 2 of that for a skewed sample of 40.
        assert!(lo < s.mean && s.mean < hi, "{lo} {} {hi}", s.mean);
        let normal = 2.0 * 1.96 * s.sd / (s.n as f64).sqrt();
        assert!(
            (0.5..2.0).contains(&((hi - lo) / normal)),
            "{lo} {hi} {normal}"
        );
    }
    let [lo, hi] = iv.reduction.expect("an interval");
    assert!(lo < r.reduction() && r.reduction() < hi);
}

#[test]
fn the_error_after_reuse_grows_with_distance() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    for name in ["Arm2", "Cam2", "All2"] {
        let set = error_set(name).expect("known set");
        let r = run_set(&models, &grid, &set, 0, 30, 3);
        let slope = r.linear_mm.expect("fit").slope;
        assert!(slope > 0.0, "{name}: slope {slope}");
        let mean_in = |lo: f64, hi: f64| {
            let v: Vec<f64> = r
                .samples
                .iter()
                .filter(|s| s.distance_m >= lo && s.distance_m < hi)
                .map(|s| s.error_m)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let (near, mid, far) = (mean_in(0.0, 0.1), mean_in(0.2, 0.3), mean_in(0.4, 0.6));
        assert!(near < mid && mid < far, "{name}: {near} {mid} {far}");
    }
}

#[test]
fn the_same_seed_gives_the_same_output_whatever_the_thread_count() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    let set = error_set("All2").expect("known set");
    let a = run_set(&models, &grid, &set, 7, 12, 42);
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let b = single.install(|| run_set(&models, &grid, &set, 7, 12, 42));
    assert_eq!(a, b);
    let c = run_set(&models, &grid, &set, 7, 12, 43);
    assert_ne!(a.before_m, c.before_m);
    let noisy = models.with_pixel_sigma(0.3).expect("valid σ");
    let d = run_set(&noisy, &grid, &set, 7, 12, 42);
    let e = single.install(|| run_set(&noisy, &grid, &set, 7, 12, 42));
    assert_eq!(d, e);
    assert_ne!(d.after_m, a.after_m);
}

/// The simulation's IK skips the near-miss search (`sim_ik_settings`); for the IDD-family
/// arm that search can only change the residual reported for a target out of reach, which
/// the simulation discards, so the results equal those with the default IK settings. Cam3
/// is the Table 1 set with the most failed evaluations (9,768 in the default run), the
/// commanded targets IK cannot reach among them.
#[test]
fn the_simulations_ik_settings_change_no_result() {
    let models = SimModels::mer_b();
    assert!(!models.ik.search_near_misses);
    let grid = target_grid(&models);
    let set = error_set("Cam3").expect("known set");
    let fast = run_set(&models, &grid, &set, 5, 8, 1);
    let wide = SimModels {
        ik: IkSettings::default(),
        ..models.clone()
    };
    assert_eq!(run_set(&wide, &target_grid(&wide), &set, 5, 8, 1), fast);
    assert!(
        fast.failures > 0,
        "the set must exercise unreachable targets"
    );
}
