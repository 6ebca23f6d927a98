//! The store against a real SQLite file: versions, atomicity, the nearest search, the
//! placement state machine.

use epec::store::{
    CorrectionQuery, NewObservation, NewPlacement, PoseCorrectionRecord, Store, StoreError,
    Transition, cell_key,
};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

async fn store() -> (tempfile::TempDir, Store, i64, i64, i64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = Store::open(&dir.path().join("t.db")).await.expect("open");
    let r = s
        .create_rover(
            "r1",
            "Rover one",
            "",
            "{}",
            &[("pair", "L", "R", "", 0.3)],
            None,
        )
        .await
        .expect("rover");
    let arm = s.current_arm_model(r.id).await.expect("arm").id;
    let pair = s.current_stereo_pair(r.id, "pair").await.expect("pair").id;
    (dir, s, r.id, arm, pair)
}

fn obs(
    rover_id: i64,
    arm: i64,
    pair: i64,
    sol: i64,
    at: [f64; 3],
    c: [f64; 3],
    accepted: bool,
) -> NewObservation {
    NewObservation {
        rover_id,
        sol,
        purpose: "observation",
        fiducial: "turret".into(),
        joints_json: "[0,0,0,0,0]".into(),
        arm_model_id: arm,
        stereo_pair_id: pair,
        left_px: [1.0, 2.0],
        right_px: [3.0, 4.0],
        kinematic_m: [at[0] + c[0], at[1] + c[1], at[2] + c[2]],
        stereo_m: at,
        ray_gap_m: 0.0,
        convergence_angle_rad: 0.2,
        range_m: [0.6, 0.6],
        reprojection_px: [0.0, 0.0],
        predicted_sigma_m: 0.001,
        flags_json: "[]".into(),
        accepted,
        source_products_json: None,
        gravity_rover: None,
        temperatures_c_json: None,
        pose_json: None,
        pose_correction: None,
        covariance_m2: None,
        detector_json: None,
        crops: Vec::new(),
    }
}

#[tokio::test]
async fn model_versions_count_up_and_refuse_a_stale_expected_version() {
    let (_d, s, rover, _, _) = store().await;
    assert!(matches!(
        s.create_rover("r1", "", "", "{}", &[], None).await,
        Err(StoreError::Conflict(_))
    ));
    let v2 = s
        .add_arm_model(rover, "{\"v\":2}", Some(1), None)
        .await
        .expect("v2");
    assert_eq!(v2.version, 2);
    assert!(matches!(
        s.add_arm_model(rover, "{}", Some(1), None).await,
        Err(StoreError::Conflict(_))
    ));
    assert_eq!(
        s.current_arm_model(rover).await.expect("current").version,
        2
    );
    let p2 = s
        .add_stereo_pair(rover, ("pair", "L2", "R2", "", 0.3), None, None)
        .await
        .expect("pair v2");
    assert_eq!(p2.version, 2);
    let new = s
        .add_stereo_pair(rover, ("other", "L", "R", "", 0.3), Some(0), None)
        .await
        .expect("new pair");
    assert_eq!(new.version, 1);
    let current = s.current_stereo_pairs(rover).await.expect("pairs");
    assert_eq!(
        current
            .iter()
            .map(|p| (p.name.as_str(), p.version))
            .collect::<Vec<_>>(),
        [("other", 1), ("pair", 2)]
    );
    assert!(matches!(
        s.rover("nope").await,
        Err(StoreError::NotFound(_))
    ));
}

#[tokio::test]
async fn a_batch_of_observations_is_stored_all_or_nothing() {
    let (_d, s, rover, arm, pair) = store().await;
    let good = obs(
        rover,
        arm,
        pair,
        1,
        [1.0, 0.0, 0.3],
        [0.001, 0.0, 0.0],
        true,
    );
    let mut bad = good.clone();
    bad.stereo_pair_id = 9999; // violates the foreign key
    assert!(
        s.insert_observations(&[good.clone(), bad], None)
            .await
            .is_err()
    );
    let q = CorrectionQuery {
        rover_id: rover,
        limit: 10,
        ..CorrectionQuery::default()
    };
    assert!(s.corrections(&q).await.expect("query").0.is_empty());
    let ids = s.insert_observations(&[good], None).await.expect("stored");
    let rec = s.observation(ids[0].0).await.expect("read back");
    assert_eq!(rec.correction_id, ids[0].1);
    let c = s.correction(ids[0].1).await.expect("correction");
    assert!((c.correction_m[0] - 0.001).abs() < 1e-15 && (c.norm_m - 0.001).abs() < 1e-15);
    assert_eq!(c.cell_key, cell_key(&[1.0, 0.0, 0.3]));
    assert_eq!(c.arm_model_version, 1);
}

#[tokio::test]
async fn the_nearest_search_matches_brute_force() {
    let (_d, s, rover, arm, pair) = store().await;
    let mut rng = Lcg(9);
    let mut items = Vec::new();
    for i in 0..400 {
        let at = [
            0.8 + 0.4 * rng.next(),
            -0.3 + 0.6 * rng.next(),
            0.1 + 0.3 * rng.next(),
        ];
        items.push(obs(
            rover,
            arm,
            pair,
            i % 7,
            at,
            [0.001, 0.0, 0.0],
            i % 5 != 0,
        ));
    }
    s.insert_observations(&items, None).await.expect("stored");
    let (all, _) = s
        .corrections(&CorrectionQuery {
            rover_id: rover,
            limit: 1000,
            ..CorrectionQuery::default()
        })
        .await
        .expect("all");
    for _ in 0..50 {
        let p = [
            0.8 + 0.4 * rng.next(),
            -0.3 + 0.6 * rng.next(),
            0.1 + 0.3 * rng.next(),
        ];
        for (radius, k) in [(0.1, 1), (0.1, 4), (0.02, 3)] {
            let got = s
                .nearest_corrections(rover, arm, &p, radius, k)
                .await
                .expect("nearest");
            let mut brute: Vec<(f64, i64, i64)> = all
                .iter()
                .filter(|c| c.accepted)
                .map(|c| {
                    let d = ((c.location_m[0] - p[0]).powi(2)
                        + (c.location_m[1] - p[1]).powi(2)
                        + (c.location_m[2] - p[2]).powi(2))
                    .sqrt();
                    (d, c.sol, c.id)
                })
                .filter(|(d, _, _)| *d <= radius)
                .collect();
            brute.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)).then(b.2.cmp(&a.2)));
            brute.truncate(k);
            let got_ids: Vec<i64> = got.iter().map(|(c, _)| c.id).collect();
            let want: Vec<i64> = brute.iter().map(|b| b.2).collect();
            assert_eq!(got_ids, want, "radius {radius} k {k}");
        }
    }
    // Wrong arm model: nothing.
    assert!(
        s.nearest_corrections(rover, arm + 1, &[1.0, 0.0, 0.25], 1.0, 3)
            .await
            .expect("query")
            .is_empty()
    );
}

/// A first plan on sol 10 for the MI, proposed by alice.
fn proposal(rover_id: i64, arm_model_id: i64, plan_json: &str) -> NewPlacement {
    NewPlacement {
        rover_id,
        sol: 10,
        tool: "mi".into(),
        arm_model_id,
        stereo_pair_id: None,
        iteration: 1,
        previous_placement_id: None,
        plan_json: plan_json.into(),
        actor: "alice".into(),
        comment: "plan".into(),
        audit: None,
    }
}

#[tokio::test]
async fn the_placement_state_machine_refuses_illegal_transitions_and_logs_every_change() {
    let (_d, s, rover, arm, _) = store().await;
    let p = proposal(rover, arm, "{}");
    let id = s.create_placement(&p, None).await.expect("created").id;
    let t = |from: &'static [&'static str], to: &'static str| Transition {
        from,
        to,
        actor: "bob",
        sol: 10,
        comment: "c",
    };
    assert!(matches!(
        s.transition(id, &t(&["approved"], "uplinked"), None, None, None)
            .await,
        Err(StoreError::Conflict(_))
    ));
    s.transition(id, &t(&["proposed"], "approved"), None, None, None)
        .await
        .expect("approve");
    let second = s
        .create_placement(&p, Some((id, "approved")))
        .await
        .expect("supersedes")
        .id;
    assert_eq!(s.placement(id).await.expect("old").status, "superseded");
    assert!(
        matches!(
            s.create_placement(&p, Some((id, "approved"))).await,
            Err(StoreError::Conflict(_))
        ),
        "a superseded plan cannot be superseded again"
    );
    let events = s.placement_events(id).await.expect("events");
    let steps: Vec<(Option<String>, String)> = events
        .iter()
        .map(|e| (e.from_status.clone(), e.to_status.clone()))
        .collect();
    assert_eq!(
        steps,
        [
            (None, "proposed".into()),
            (Some("proposed".into()), "approved".into()),
            (Some("approved".into()), "superseded".into())
        ]
    );
    assert_eq!(events[1].actor, "bob");
    assert!(matches!(
        s.transition(9999, &t(&["proposed"], "approved"), None, None, None)
            .await,
        Err(StoreError::NotFound(_))
    ));
    assert_eq!(s.placement(second).await.expect("new").status, "proposed");
    assert!(
        s.locality_history(rover, false)
            .await
            .expect("history")
            .is_empty()
    );
}

#[tokio::test]
async fn stored_coordinates_come_back_bit_for_bit() {
    let (_d, s, rover, arm, pair) = store().await;
    let mut rng = Lcg(77);
    let mut items = Vec::new();
    for i in 0..300 {
        // Values with every kind of mantissa, around the workspace and at odd scales.
        let at = [
            1.0 + (rng.next() - 0.5) * 1e-3,
            -0.1 + rng.next() * 1e-9,
            0.3 + rng.next() / 3.0,
        ];
        let c = [
            (rng.next() - 0.5) * 10f64.powi(-(i % 9)),
            f64::EPSILON * rng.next(),
            -1.0 / 3.0,
        ];
        let mut o = obs(rover, arm, pair, i64::from(i), at, c, true);
        // Every other vector carries an attitude (any finite values: the store does not
        // judge them), the rest none, so that a null reads back as null and not as 0.
        if i % 3 == 0 {
            // A tool name may hold any character, the packed rows' separators included.
            o.fiducial = "tur\u{1f}ret \u{1e}✓".into();
        }
        if i % 2 == 0 {
            o.gravity_rover = Some([rng.next() - 0.5, -rng.next() * 1e-7, 1.0 / 3.0]);
            o.temperatures_c_json = Some(format!("{{\"JOINT 1\":{}}}", -40.0 - f64::from(i)));
        }
        // Every fifth a full-pose vector: its rotation and pointing read back exactly.
        if i % 5 == 0 {
            let mut r = [[0.0; 3]; 3];
            for row in &mut r {
                for x in row.iter_mut() {
                    *x = (rng.next() - 0.5) * 10f64.powi(-(i % 7));
                }
            }
            o.pose_correction = Some(PoseCorrectionRecord {
                rotation: r,
                pointing_correction_rad: [rng.next() * 1e-5, -rng.next() / 3.0],
            });
            o.pose_json = Some(format!("{{\"sighting\":{i}}}"));
        }
        // Every fourth a covariance, the rest none (a null reads back as null).
        if i % 4 == 0 {
            o.covariance_m2 = Some([0; 6].map(|_| rng.next() * 10f64.powi(-(i % 11))));
        }
        items.push(o);
    }
    let ids = s.insert_observations(&items, None).await.expect("stored");
    let (back, _) = s
        .corrections(&CorrectionQuery {
            rover_id: rover,
            limit: 1000,
            ..CorrectionQuery::default()
        })
        .await
        .expect("read");
    assert_eq!(back.len(), items.len());
    for (b, o) in back.iter().zip(&items) {
        assert_eq!(b.location_m.map(f64::to_bits), o.stereo_m.map(f64::to_bits));
        let c = [
            o.kinematic_m[0] - o.stereo_m[0],
            o.kinematic_m[1] - o.stereo_m[1],
            o.kinematic_m[2] - o.stereo_m[2],
        ];
        assert_eq!(b.correction_m.map(f64::to_bits), c.map(f64::to_bits));
        assert_eq!(
            b.gravity_rover.map(|g| g.map(f64::to_bits)),
            o.gravity_rover.map(|g| g.map(f64::to_bits))
        );
        assert_eq!(b.fiducial, o.fiducial);
        let bits = |p: &PoseCorrectionRecord| {
            (
                p.rotation.map(|row| row.map(f64::to_bits)),
                p.pointing_correction_rad.map(f64::to_bits),
            )
        };
        assert_eq!(
            b.pose_correction.as_ref().map(bits),
            o.pose_correction.as_ref().map(bits)
        );
        assert_eq!(
            b.covariance_m2.map(|c| c.map(f64::to_bits)),
            o.covariance_m2.map(|c| c.map(f64::to_bits))
        );
        let one = s.correction(b.id).await.expect("by id");
        assert_eq!(&one, b);
    }
    for ((id, _, _), o) in ids.iter().zip(&items).step_by(37) {
        let rec = s.observation(*id).await.expect("observation");
        assert_eq!(&rec.data, o);
    }
    let near = s
        .nearest_corrections(rover, arm, &items[5].stereo_m, 0.01, 3)
        .await
        .expect("nearest");
    assert_eq!(
        near[0].0.location_m.map(f64::to_bits),
        items[5].stereo_m.map(f64::to_bits)
    );
    assert_eq!(near[0].1, 0.0);
}

#[tokio::test]
async fn the_wal_stays_bounded_under_a_stream_of_placements() {
    // SQLite checkpoints its WAL automatically after about 1,000 pages (4 MiB). Each of
    // these placements writes several pages, so without working checkpoints the WAL would
    // pass 30 MiB; with them it is reset and stays near the 4 MiB mark.
    let (dir, s, rover, arm, _) = store().await;
    let p = proposal(rover, arm, &format!("{{\"pad\":\"{}\"}}", "x".repeat(3000)));
    for _ in 0..2000 {
        s.create_placement(&p, None).await.expect("created");
    }
    let wal = std::fs::metadata(dir.path().join("t.db-wal"))
        .expect("WAL file")
        .len();
    assert!(
        wal < 8 * 1024 * 1024,
        "WAL is {wal} bytes after 2,000 placements"
    );
}

/// Size of the database's main file (not its WAL), bytes.
fn main_file_bytes(dir: &tempfile::TempDir) -> u64 {
    std::fs::metadata(dir.path().join("t.db"))
        .expect("database file")
        .len()
}

#[tokio::test]
async fn the_background_checkpoint_copies_the_wal_into_the_database_between_commits() {
    // 100 placements with 3,000-byte plans write some 400 WAL pages, under the 1,000 at
    // which the writer checkpoints inside a commit: only the background checkpoint can put
    // their 300,000 bytes into the main file. A store without it is the control.
    let pad = format!("{{\"pad\":\"{}\"}}", "x".repeat(3000));
    let (with_dir, with, rover, arm, _) = store().await;
    let (without_dir, without, rover2, arm2, _) = store().await;
    with.start_checkpointer();
    for _ in 0..100 {
        with.create_placement(&proposal(rover, arm, &pad), None)
            .await
            .expect("created");
        without
            .create_placement(&proposal(rover2, arm2, &pad), None)
            .await
            .expect("created");
    }
    // The checkpoint runs at least every 100 ms (its idle interval); 50 of those leave
    // room for a loaded machine.
    let deadline = std::time::Instant::now() + 50 * epec::store::CHECKPOINT_IDLE_INTERVAL;
    while main_file_bytes(&with_dir) < 300_000 && std::time::Instant::now() < deadline {
        tokio::time::sleep(epec::store::CHECKPOINT_INTERVAL).await;
    }
    assert!(
        main_file_bytes(&with_dir) >= 300_000,
        "main file {} bytes with the background checkpoint",
        main_file_bytes(&with_dir)
    );
    assert!(
        main_file_bytes(&without_dir) < 300_000,
        "main file {} bytes without it: the writer checkpointed, so this test shows nothing",
        main_file_bytes(&without_dir)
    );
    with.close().await;
    without.close().await;
}

#[tokio::test]
async fn the_placement_queue_answers_every_caller_with_its_own_plan_and_isolates_a_bad_one() {
    let (dir, s, rover, arm, _) = store().await;
    let queue = epec::store::PlacementQueue::start(s.clone());
    // On this single-threaded test runtime every caller enqueues before the committing
    // task runs, so all of them land in one group (at most MAX_GROUP per group).
    let mut calls = Vec::new();
    for i in 0..100 {
        let mut p = proposal(rover, arm, &format!("{{\"n\":{i}}}"));
        p.actor = format!("op{i}");
        if i == 37 {
            p.arm_model_id = 999_999; // no such arm model: a foreign-key failure
        }
        let q = queue.clone();
        calls.push(tokio::spawn(async move { q.insert(p).await }));
    }
    let mut ids = std::collections::HashSet::new();
    for (i, call) in calls.into_iter().enumerate() {
        let result = call.await.expect("task");
        if i == 37 {
            assert!(result.is_err(), "the bad plan fails");
            continue;
        }
        let rec = result.expect("a good plan is stored");
        assert_eq!(rec.plan_json, format!("{{\"n\":{i}}}"), "caller {i}");
        assert_eq!(rec.status, "proposed");
        assert!(ids.insert(rec.id));
        let events = s.placement_events(rec.id).await.expect("events");
        assert_eq!(events.len(), 1);
        assert_eq!(events[0].actor, format!("op{i}"));
    }
    assert_eq!(ids.len(), 99);
    assert_eq!(
        row_counts(
            &dir.path().join("t.db"),
            &["placements", "placement_events"]
        )
        .await,
        vec![99, 99],
        "the good plans and their creation events, nothing of the bad one"
    );
}

/// While plans stream in faster than they commit, the queue keeps the writer connection
/// from one group to the next, but for at most `HOLD_GROUPS` groups: another writer (a
/// token here) waits its turn and is not starved. The groups committed on a kept
/// connection give their plans ids the queue computed; each plan's audit row must still
/// name its own plan.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_writer_gets_the_connection_while_plans_stream_in() {
    use epec::store::{HOLD_GROUPS, MAX_GROUP};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let (dir, s, rover, arm, _) = store().await;
    let queue = epec::store::PlacementQueue::start(s.clone());
    // More callers than a group holds, each sending its next plan as soon as the last is
    // stored: plans are always waiting when a group ends, so the queue would hold the
    // connection for ever without its bound. CAP bounds the work if it did.
    const CALLERS: usize = 3 * MAX_GROUP;
    const CAP: usize = 20_000;
    let stored = Arc::new(AtomicUsize::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let mut callers = Vec::new();
    for i in 0..CALLERS {
        let (q, stored, done) = (queue.clone(), stored.clone(), done.clone());
        callers.push(tokio::spawn(async move {
            // (placement id, the request id its audit row must carry)
            let mut mine = Vec::new();
            while !done.load(Ordering::Acquire) && stored.load(Ordering::Acquire) < CAP {
                let request = format!("caller-{i}-{}", mine.len());
                let mut p = proposal(rover, arm, &format!("{{\"request\":\"{request}\"}}"));
                p.audit = Some(epec::store::AuditContext::http(
                    "alice",
                    "planner",
                    "placement.create",
                    "POST",
                    "/v1/rovers/r1/placements",
                    "placements/{id}",
                    &request,
                    201,
                ));
                let rec = q.insert(p).await.expect("a plan is stored");
                stored.fetch_add(1, Ordering::AcqRel);
                mine.push((rec.id, request));
            }
            mine
        }));
    }
    while stored.load(Ordering::Acquire) < 4 * MAX_GROUP {
        tokio::time::sleep(std::time::Duration::from_millis(1)).await;
    }
    let before = stored.load(Ordering::Acquire);
    s.create_token("late-writer", "planner", &[7u8; 32], None)
        .await
        .expect("the token is stored");
    let during = stored.load(Ordering::Acquire) - before;
    done.store(true, Ordering::Release);
    let mut answered = std::collections::HashMap::new();
    for c in callers {
        for (id, request) in c.await.expect("caller") {
            assert!(
                answered
                    .insert(format!("placements/{id}"), request)
                    .is_none()
            );
        }
    }
    let total = answered.len();
    // The token asks for the connection while a group is committing. The queue then
    // commits at most HOLD_GROUPS groups on that hold (the current one included) before
    // handing it back, and the pool serves waiters in order, so the token comes next. One
    // more group may commit between reading `before` and the token's request. The count
    // lags the commits by at most one plan a caller (each caller counts its stored plan
    // before it sends the next), so plans stored before `before` add at most CALLERS.
    // Without the bound the count runs to CAP (20,000).
    let bound = (HOLD_GROUPS as usize + 1) * MAX_GROUP + CALLERS;
    assert!(
        during <= bound,
        "{during} plans were stored while the token waited (bound {bound}; {total} in all)"
    );
    assert!(
        total < CAP,
        "the callers stopped when the token was stored, not at the cap"
    );
    let pool =
        sqlx::SqlitePool::connect(&format!("sqlite://{}", dir.path().join("t.db").display()))
            .await
            .expect("second connection");
    let audited: Vec<(String, String)> = sqlx::query_as(
        "SELECT resource, request_id FROM audit_log WHERE action = 'placement.create'",
    )
    .fetch_all(&pool)
    .await
    .expect("audit rows");
    assert_eq!(audited.len(), total, "one audit row per stored plan");
    let wrong: Vec<&(String, String)> = audited
        .iter()
        .filter(|(resource, request)| answered.get(resource) != Some(request))
        .collect();
    assert!(
        wrong.is_empty(),
        "{} of {total} audit rows name another plan than their request's, e.g. {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(3)]
    );
}

/// Row counts of `tables`, read over a connection of the test's own.
async fn row_counts(db: &std::path::Path, tables: &[&str]) -> Vec<i64> {
    let pool = sqlx::SqlitePool::connect(&format!("sqlite://{}", db.display()))
        .await
        .expect("second connection");
    let mut out = Vec::new();
    for table in tables {
        let n: i64 = sqlx::query_scalar(&format!("SELECT count(*) FROM {table}"))
            .fetch_one(&pool)
            .await
            .expect("count");
        out.push(n);
    }
    out
}

#[tokio::test]
async fn expired_idempotency_keys_are_pruned_in_batches_through_their_time_index() {
    use sqlx::Connection;
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.db");
    let s = Store::open(&path).await.expect("open");
    for i in 0..7 {
        s.claim_idempotent(&format!("k{i}"), "POST", "/v1/x", "h")
            .await
            .expect("claim");
    }
    let url = format!("sqlite://{}", path.display());
    let mut c = sqlx::SqliteConnection::connect(&url).await.expect("open");
    // Five keys older than the time they are kept.
    sqlx::query("UPDATE idempotency_keys SET created_unix = created_unix - ? WHERE key IN ('k0','k1','k2','k3','k4')")
        .bind(epec::store::IDEMPOTENCY_TTL_S + 10)
        .execute(&mut c)
        .await
        .expect("age");
    assert_eq!(s.prune_idempotency(3).await.expect("prune"), 3);
    assert_eq!(s.prune_idempotency(3).await.expect("prune"), 2);
    assert_eq!(s.prune_idempotency(3).await.expect("prune"), 0);
    let left: i64 = sqlx::query_scalar("SELECT count(*) FROM idempotency_keys")
        .fetch_one(&mut c)
        .await
        .expect("count");
    assert_eq!(left, 2, "the fresh keys stay");
    // The prune's search is the index on the keys' time, not a scan of the table.
    let plan: Vec<(i64, i64, i64, String)> = sqlx::query_as(
        "EXPLAIN QUERY PLAN SELECT rowid FROM idempotency_keys WHERE created_unix < 5 LIMIT 3",
    )
    .fetch_all(&mut c)
    .await
    .expect("plan");
    assert!(
        plan.iter()
            .any(|r| r.3.contains("idempotency_keys_created")),
        "{plan:?}"
    );
}
