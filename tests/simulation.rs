//! The paper's simulation: exactness without errors, the at-target reduction, growth with
//! distance, determinism.

use epec::sim::{SimModels, TABLE1, ZERO_SET, error_set, run, run_set, target_grid};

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

#[test]
fn epec_reduces_the_error_at_the_target_by_an_order_of_magnitude() {
    let models = SimModels::mer_b();
    let grid = target_grid(&models);
    let results = run(&models, &grid, &TABLE1, 100, 1, |_| {});
    for r in &results {
        let one = r.before_m.mean / r.after_m.mean;
        let two = r.before_m.mean / r.after_two_m.mean;
        // One iteration gives 10× except where the hazcam geometry turns the largest
        // camera errors into a perception-scale error of several percent (see
        // docs/simulation.md): there one iteration leaves (J − I)·c and a second one
        // completes the order of magnitude.
        let one_needed = if ["All2", "Cam3", "All3"].contains(&r.set.name) {
            5.0
        } else {
            10.0
        };
        assert!(
            one >= one_needed,
            "{}: one iteration reduced {one:.1}×",
            r.set.name
        );
        assert!(
            two >= 10.0,
            "{}: two iterations reduced {two:.1}×",
            r.set.name
        );
        assert!(
            r.before_m.n >= 95,
            "{}: only {} members evaluated",
            r.set.name,
            r.before_m.n
        );
    }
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
}
