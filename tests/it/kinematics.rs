//! Arm kinematics: FK closed forms, Jacobians, the FK∘IK round trip, branches, limits.

use epec::geometry::kinematics::{
    ArmModel, DhJoint, IkError, IkSettings, IkTarget, ToolFrame, ToolKind, turret_tool,
};
use epec::geometry::se3::so3_log;
use epec::models::builtin::builtin_rover;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

fn mer_b() -> ArmModel {
    builtin_rover("mer-b").expect("built in").arm
}

const TOOLS: [&str; 5] = ["turret", "mi", "rat", "mb", "apxs"];

/// Deterministic uniform numbers in [0, 1) (an LCG; tests must reproduce).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn angle(&mut self) -> f64 {
        (self.next() * 2.0 - 1.0) * std::f64::consts::PI
    }
    fn joints(&mut self) -> [f64; 5] {
        [
            self.angle(),
            self.angle(),
            self.angle(),
            self.angle(),
            self.angle(),
        ]
    }
}

/// The IDD turret origin by vector geometry (α₁ = π/2, α₂ = α₃ = 0, α₄ = −π/2,
/// a₄ = a₅ = 0, d₂ = d₃ = 0), written without DH matrices:
/// the arm plane contains the base z-axis and x₁ = (cos q₁, sin q₁, 0); joints 2–4 turn
/// about n = (sin q₁, −cos q₁, 0); the wrist offset d₄ runs along n and d₅ along the turret
/// axis z₄ = −sin q₄·x₃ + cos q₄·y₃ with x₃ the forearm direction and y₃ = n × x₃.
fn idd_turret_closed_form(
    a: [f64; 3],
    d1: f64,
    d4: f64,
    d5: f64,
    base: Vector3<f64>,
    q: &[f64; 5],
) -> Vector3<f64> {
    let (s1, c1) = q[0].sin_cos();
    let x1 = Vector3::new(c1, s1, 0.0);
    let y1 = Vector3::new(0.0, 0.0, 1.0);
    let n = Vector3::new(s1, -c1, 0.0);
    let o1 = Vector3::new(a[0] * c1, a[0] * s1, d1);
    let t2 = q[1];
    let t23 = q[1] + q[2];
    let o3 =
        o1 + x1 * (a[1] * t2.cos() + a[2] * t23.cos()) + y1 * (a[1] * t2.sin() + a[2] * t23.sin());
    let o4 = o3 + n * d4;
    let x3 = x1 * t23.cos() + y1 * t23.sin();
    let y3 = n.cross(&x3);
    let z4 = -x3 * q[3].sin() + y3 * q[3].cos();
    base + o4 + z4 * d5
}

#[test]
fn fk_of_the_turret_matches_an_independent_closed_form() {
    let arm = mer_b();
    let base = Vector3::new(0.562450, -0.159900, -0.186540);
    // At q = 0 by hand: (a1 + a2 + a3, −d4, d1 + d5) + base.
    let zero = arm.forward("turret", &[0.0; 5]).expect("fk").position_m;
    let by_hand = Vector3::new(
        0.062443 + 0.353552 + 0.330349,
        0.098924,
        0.048494 - 0.077131,
    ) + base;
    assert!((zero - by_hand).norm() < 1e-15, "{zero} vs {by_hand}");
    let mut rng = Lcg(7);
    for _ in 0..500 {
        let q = rng.joints();
        let fk = arm.forward("turret", &q).expect("fk").position_m;
        let cf = idd_turret_closed_form(
            [0.062443, 0.353552, 0.330349],
            0.048494,
            -0.098924,
            -0.077131,
            base,
            &q,
        );
        assert!((fk - cf).norm() < 1e-14, "q {q:?}: {fk} vs {cf}");
    }
}

#[test]
fn instruments_sit_on_their_own_axis_at_their_length_from_the_turret() {
    let arm = mer_b();
    let mut rng = Lcg(11);
    for (tool, length) in [
        ("mi", 0.1306),
        ("rat", 0.1636),
        ("mb", 0.1301),
        ("apxs", 0.1293),
    ] {
        for _ in 0..50 {
            let q = rng.joints();
            let turret = arm.forward("turret", &q).expect("fk");
            let t = arm.forward(tool, &q).expect("fk");
            let axis = t.rotation.column(2).into_owned();
            assert!((t.position_m - turret.position_m - axis * length).norm() < 1e-14);
            // The instrument axis is perpendicular to the turret's rotation axis, joint 5's
            // axis, which is the turret frame's y-axis (α₅ = π/2).
            let joint5_axis = turret.rotation.column(1).into_owned();
            assert!(axis.dot(&joint5_axis).abs() < 1e-12);
            // Azimuth and elevation are MER's definition of the axis direction.
            let expected_el = axis.z.atan2(axis.x.hypot(axis.y));
            assert!((t.elevation_rad - expected_el).abs() < 1e-15);
            assert!((t.azimuth_rad - axis.y.atan2(axis.x)).abs() < 1e-15);
        }
    }
}

#[test]
fn the_geometric_jacobian_matches_finite_differences() {
    let arm = mer_b();
    let mut rng = Lcg(3);
    let h = 1e-6;
    for tool in TOOLS {
        for _ in 0..20 {
            let q = rng.joints();
            let j = arm.jacobian(tool, &q).expect("jacobian");
            let r0 = arm.forward(tool, &q).expect("fk").rotation;
            for i in 0..5 {
                let mut qp = q;
                let mut qm = q;
                qp[i] += h;
                qm[i] -= h;
                let fp = arm.forward(tool, &qp).expect("fk");
                let fm = arm.forward(tool, &qm).expect("fk");
                let dp = (fp.position_m - fm.position_m) / (2.0 * h);
                let dr = Rotation3::from_matrix_unchecked(fp.rotation * fm.rotation.transpose());
                let w = so3_log(&UnitQuaternion::from_rotation_matrix(&dr)) / (2.0 * h);
                for k in 0..3 {
                    assert!((j[(k, i)] - dp[k]).abs() < 1e-8, "{tool} lin {k},{i}");
                    assert!((j[(3 + k, i)] - w[k]).abs() < 1e-8, "{tool} ang {k},{i}");
                }
                let _ = r0;
            }
        }
    }
}

fn target_of(arm: &ArmModel, tool: &str, q: &[f64; 5]) -> IkTarget {
    let p = arm.forward(tool, q).expect("fk");
    IkTarget {
        position_m: p.position_m,
        azimuth_rad: p.azimuth_rad,
        elevation_rad: p.elevation_rad,
    }
}

fn residual_by_fk(arm: &ArmModel, tool: &str, q: &[f64], target: &IkTarget) -> (f64, f64) {
    let p = arm.forward(tool, q).expect("fk");
    let u =
        epec::geometry::kinematics::pointing_direction(target.azimuth_rad, target.elevation_rad);
    let z = p.rotation.column(2).into_owned();
    (
        (p.position_m - target.position_m).norm(),
        z.cross(&u).norm().atan2(z.dot(&u)),
    )
}

#[test]
fn fk_then_ik_round_trips_over_random_joint_vectors() {
    let arm = mer_b();
    let settings = IkSettings::default();
    let mut rng = Lcg(42);
    let (mut solved, mut total) = (0usize, 0usize);
    for tool in TOOLS {
        for _ in 0..1000 {
            let q = rng.joints();
            let target = target_of(&arm, tool, &q);
            total += 1;
            if let Ok(sol) = arm.inverse(tool, &target, None, &settings) {
                // Check by FK, independently of what the solver reports.
                let (pos, point) = residual_by_fk(&arm, tool, &sol.joints_rad, &target);
                assert!(
                    pos <= 1e-9 && point <= 1e-9,
                    "{tool}: residuals {pos} m {point} rad"
                );
                assert!((pos - sol.position_residual_m).abs() < 1e-12);
                solved += 1;
            }
        }
    }
    let rate = solved as f64 / total as f64;
    assert!(rate >= 0.999, "solved {solved} of {total}");
}

#[test]
fn every_listed_solution_reaches_the_target_and_they_are_distinct() {
    let arm = mer_b();
    let mut rng = Lcg(5);
    let mut listed = 0;
    for _ in 0..200 {
        let q = rng.joints();
        let target = target_of(&arm, "apxs", &q);
        let Ok(all) = arm.inverse_all("apxs", &target, &IkSettings::default()) else {
            continue;
        };
        listed += 1;
        assert!(!all.is_empty() && all.len() <= 8);
        // The generating joint vector is among the solutions (mod 2π).
        let wrap = epec::geometry::kinematics::wrap_angle;
        assert!(
            all.iter().any(|s| s
                .joints_rad
                .iter()
                .zip(&q)
                .all(|(a, b)| wrap(a - b).abs() < 1e-6)),
            "q {q:?} not among {:?}",
            all.iter().map(|s| &s.joints_rad).collect::<Vec<_>>()
        );
        for (i, s) in all.iter().enumerate() {
            let (pos, point) = residual_by_fk(&arm, "apxs", &s.joints_rad, &target);
            assert!(pos <= 1e-9 && point <= 1e-9);
            for t in &all[..i] {
                assert!(
                    s.joints_rad
                        .iter()
                        .zip(&t.joints_rad)
                        .any(|(a, b)| wrap(a - b).abs() > 1e-7)
                );
            }
        }
    }
    // Every target is FK of a joint vector, so it is reachable; the solve-rate test above
    // holds IK to ≥ 99.9 % on such targets, 0.2 expected misses in 200. Poisson(0.2) gives
    // more than 2 misses with probability 1.1e-3, so at least 198 lists must be checked.
    assert!(
        listed >= 198,
        "only {listed} of 200 targets listed solutions"
    );
}

#[test]
fn a_seeded_solve_stays_in_the_seeds_branch_and_moves_little() {
    let arm = mer_b();
    let settings = IkSettings::default();
    let mut rng = Lcg(99);
    let (mut checked, mut small) = (0, 0);
    for _ in 0..400 {
        let q0 = rng.joints();
        let seed_branch = arm.branch("mi", &q0).expect("branch");
        if seed_branch.shoulder == 0 || seed_branch.elbow == 0 || seed_branch.wrist == 0 {
            continue;
        }
        let t0 = target_of(&arm, "mi", &q0);
        // The seed's own target returns the seed.
        let same = arm
            .inverse("mi", &t0, Some(&q0), &settings)
            .expect("reachable");
        let change: f64 = same
            .joint_change_rad
            .as_ref()
            .expect("seeded")
            .iter()
            .map(|x| x.abs())
            .fold(0.0, f64::max);
        assert!(
            change < 1e-8,
            "seed's own target moved the joints by {change}"
        );
        // A 5 mm correction keeps the branch and moves the joints a little.
        let dir = Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
        let t1 = IkTarget {
            position_m: t0.position_m + dir * 0.005,
            ..t0
        };
        match arm.inverse("mi", &t1, Some(&q0), &settings) {
            Ok(sol) => {
                assert_eq!(sol.branch, seed_branch);
                let change: f64 = sol
                    .joint_change_rad
                    .expect("seeded")
                    .iter()
                    .map(|x| x.abs())
                    .fold(0.0, f64::max);
                // To first order the joints move by at most |Δp|/σ_min of the 5×5 task
                // Jacobian (position rows and the two pointing rows); near a singularity
                // σ_min is small and a large move is physics, not a branch jump.
                let bound = 0.005 / task_sigma_min(&arm, "mi", &q0, &t0);
                if change <= 2.0 * bound {
                    small += 1;
                }
                checked += 1;
            }
            // Near the edge of the workspace 5 mm can leave the reach; that is reported.
            Err(IkError::Unreachable { .. } | IkError::BranchUnavailable { .. }) => {}
            Err(e) => panic!("unexpected {e}"),
        }
    }
    assert!(checked > 300, "only {checked} seeded solves checked");
    assert!(
        small as f64 >= 0.98 * checked as f64,
        "only {small} of {checked} within twice the first-order bound"
    );
}

/// Smallest singular value of the 5×5 IK task Jacobian: d(position, pointing)/dq.
fn task_sigma_min(arm: &ArmModel, tool: &str, q: &[f64; 5], target: &IkTarget) -> f64 {
    let j = arm.jacobian(tool, q).expect("jacobian");
    let z = arm
        .forward(tool, q)
        .expect("fk")
        .rotation
        .column(2)
        .into_owned();
    let u =
        epec::geometry::kinematics::pointing_direction(target.azimuth_rad, target.elevation_rad);
    let helper = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = u.cross(&helper).normalize();
    let e2 = u.cross(&e1);
    let mut m = nalgebra::Matrix5::zeros();
    for i in 0..5 {
        let w = Vector3::new(j[(3, i)], j[(4, i)], j[(5, i)]);
        let dz = w.cross(&z);
        for k in 0..3 {
            m[(k, i)] = j[(k, i)];
        }
        m[(3, i)] = e1.dot(&dz);
        m[(4, i)] = e2.dot(&dz);
    }
    m.singular_values().min()
}

fn with_limits(arm: &ArmModel, limits: [Option<[f64; 2]>; 5]) -> ArmModel {
    let joints: Vec<DhJoint> = arm
        .joints()
        .iter()
        .zip(limits)
        .map(|(j, l)| DhJoint {
            limits_rad: l,
            ..j.clone()
        })
        .collect();
    ArmModel::new(joints, *arm.rover_from_base(), arm.tools().to_vec()).expect("valid")
}

#[test]
fn joint_limits_are_honoured() {
    let free = mer_b();
    let limited = with_limits(
        &free,
        [
            Some([-1.6, 1.6]),
            Some([-0.5, 2.5]),
            Some([0.0, 3.1]),
            Some([-3.0, 3.0]),
            None,
        ],
    );
    let mut rng = Lcg(17);
    let mut some_limited = 0;
    for _ in 0..300 {
        let q = rng.joints();
        let target = target_of(&free, "mi", &q);
        match limited.inverse_all("mi", &target, &IkSettings::default()) {
            Ok(all) => {
                for s in &all {
                    limited.check_limits(&s.joints_rad).expect("within limits");
                }
                let free_count = free
                    .inverse_all("mi", &target, &IkSettings::default())
                    .map_or(0, |v| v.len());
                if all.len() < free_count {
                    some_limited += 1;
                }
            }
            Err(IkError::OutsideLimits { .. }) => some_limited += 1,
            Err(e) => panic!("unexpected {e}"),
        }
    }
    assert!(
        some_limited > 50,
        "limits removed solutions for only {some_limited} targets"
    );
}

#[test]
fn a_target_whose_every_solution_breaks_a_limit_is_refused() {
    let free = mer_b();
    // Azimuth held near zero, target far to the side.
    let limited = with_limits(&free, [Some([-0.01, 0.01]), None, None, None, None]);
    let target = target_of(&free, "turret", &[1.0, 0.5, 1.0, 0.3, 0.0]);
    match limited.inverse("turret", &target, None, &IkSettings::default()) {
        Err(IkError::OutsideLimits { count, .. }) => assert!(count >= 1),
        other => panic!("expected OutsideLimits, got {other:?}"),
    }
}

#[test]
fn a_seed_whose_branch_has_no_solution_is_refused_not_flipped() {
    let free = mer_b();
    let elbow_positive_only = with_limits(&free, [None, None, Some([0.0, 3.1]), None, None]);
    let q_neg = [0.2, 1.2, -1.0, 0.5, 0.3];
    let target = target_of(&free, "mi", &q_neg);
    match elbow_positive_only.inverse("mi", &target, Some(&q_neg), &IkSettings::default()) {
        Err(IkError::BranchUnavailable {
            seed_branch,
            available,
        }) => {
            assert!(seed_branch.contains("elbow-"));
            assert!(available.iter().all(|b| b.contains("elbow+")));
        }
        other => panic!("expected BranchUnavailable, got {other:?}"),
    }
}

#[test]
fn unreachable_targets_are_rejected_with_their_best_residual() {
    let arm = mer_b();
    let far = IkTarget {
        position_m: Vector3::new(3.0, 0.0, 0.0),
        azimuth_rad: 0.0,
        elevation_rad: 1.0,
    };
    match arm.inverse("mi", &far, None, &IkSettings::default()) {
        Err(IkError::Unreachable {
            position_residual_m,
            ..
        }) => {
            // The arm reaches about 0.9 m from its base at (0.56, −0.16, −0.19).
            assert!(
                position_residual_m > 1.2 && position_residual_m < 2.4,
                "{position_residual_m}"
            );
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    let nan = IkTarget {
        position_m: Vector3::new(f64::NAN, 0.0, 0.0),
        azimuth_rad: 0.0,
        elevation_rad: 0.0,
    };
    assert!(matches!(
        arm.inverse("mi", &nan, None, &IkSettings::default()),
        Err(IkError::Kinematics(_))
    ));
    assert!(matches!(
        arm.inverse("nope", &far, None, &IkSettings::default()),
        Err(IkError::Kinematics(_))
    ));
}

#[test]
fn ik_works_for_a_five_joint_arm_outside_the_idd_family() {
    // Twist the pitch axes and offset the wrist: no closed form applies, the multi-start
    // search must do the work.
    let idd = mer_b();
    let mut joints = idd.joints().to_vec();
    joints[1].alpha_rad = 0.05;
    joints[3].a_m = 0.01;
    joints[4].alpha_rad = 1.4;
    let tools = vec![ToolFrame {
        name: "t".into(),
        kind: ToolKind::Instrument,
        turret_from_tool: turret_tool(0.12, 0.3),
        corners_m: Vec::new(),
        appearance: None,
    }];
    let arm = ArmModel::new(joints, *idd.rover_from_base(), tools).expect("valid");
    let mut rng = Lcg(23);
    let (mut solved, n) = (0, 200);
    for _ in 0..n {
        let q = rng.joints();
        let target = target_of(&arm, "t", &q);
        if let Ok(sol) = arm.inverse("t", &target, None, &IkSettings::default()) {
            let (pos, point) = residual_by_fk(&arm, "t", &sol.joints_rad, &target);
            assert!(pos <= 1e-9 && point <= 1e-9);
            solved += 1;
        }
    }
    assert!(solved as f64 >= 0.99 * n as f64, "solved {solved} of {n}");
}

#[test]
fn a_seed_at_a_wrist_singularity_gets_its_own_neighbour() {
    // q5 = 0 with q1 = 0.05 puts the MI axis along the pitch axis: the wrist is singular
    // and the target has a continuum of solutions; the seed itself is one of them.
    let arm = mer_b();
    let q0 = [0.05, 0.45, 1.05, 0.05, 0.0];
    assert_eq!(arm.branch("mi", &q0).expect("branch").wrist, 0);
    let t = target_of(&arm, "mi", &q0);
    let sol = arm
        .inverse("mi", &t, Some(&q0), &IkSettings::default())
        .expect("solves");
    let change = sol
        .joint_change_rad
        .expect("seeded")
        .iter()
        .map(|x| x.abs())
        .fold(0.0, f64::max);
    assert!(
        change < 1e-8,
        "moved {change} rad from a seed that already solves the target"
    );
}

/// The near-miss search only refines what is reported for a target out of reach: switched
/// off, every reachable target gets the same answer, and a target just beyond the reach
/// is still refused, with a best residual no better than the wider search's.
#[test]
fn switching_off_the_near_miss_search_changes_no_reachable_answer() {
    let arm = mer_b();
    let wide = IkSettings::default();
    let narrow = IkSettings {
        search_near_misses: false,
        ..IkSettings::default()
    };
    let mut rng = Lcg(0x6E65_6172);
    for _ in 0..200 {
        let q = rng.joints();
        let target = target_of(&arm, "mi", &q);
        for seed in [None, Some(&q[..])] {
            let a = arm.inverse("mi", &target, seed, &wide);
            let b = arm.inverse("mi", &target, seed, &narrow);
            assert_eq!(a.is_ok(), b.is_ok(), "{q:?}");
            if let (Ok(a), Ok(b)) = (a, b) {
                assert_eq!(a, b, "{q:?}");
            }
        }
    }
    // Just beyond the reach: push a reachable target away from the arm's base until IK
    // refuses it (bisection to 1 µm), then 0.5 mm further. The miss is then at most
    // 0.5 mm, inside the 1 mm that starts the wider search.
    let q = [0.3, 0.6, -0.4, 0.8, 0.2];
    let start = target_of(&arm, "mi", &q);
    let out = (start.position_m - arm.rover_from_base().translation.vector).normalize();
    let at = |s: f64| IkTarget {
        position_m: start.position_m + out * s,
        ..start
    };
    let (mut inside, mut outside) = (0.0, 1.0);
    assert!(arm.inverse("mi", &at(inside), None, &wide).is_ok());
    assert!(arm.inverse("mi", &at(outside), None, &wide).is_err());
    while outside - inside > 1e-6 {
        let mid = 0.5 * (inside + outside);
        if arm.inverse("mi", &at(mid), None, &wide).is_ok() {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    let beyond = at(outside + 5e-4);
    let residual = |settings: &IkSettings| match arm.inverse("mi", &beyond, None, settings) {
        Err(IkError::Unreachable {
            position_residual_m,
            pointing_residual_rad,
            ..
        }) => position_residual_m + 0.1 * pointing_residual_rad,
        other => panic!("expected Unreachable, got {other:?}"),
    };
    let (r_wide, r_narrow) = (residual(&wide), residual(&narrow));
    assert!(r_wide > 0.0 && r_wide < 1e-3, "{r_wide}");
    assert!(r_narrow >= r_wide, "{r_narrow} < {r_wide}");
}
