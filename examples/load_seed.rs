//! Seeds a running epec service with synthetic, mutually consistent fiducial observations
//! for the load test, and writes placement targets for it.
//!
//! `cargo run --release --example load_seed -- BASE_URL COUNT TARGETS_FILE`
//!
//! Joint vectors are drawn over a front work volume of Opportunity's IDD; the fiducial
//! (turret origin) is really at `p_kin − c(p)` with a smooth error field `c` of a few
//! millimetres, so every vector passes the quality and outlier checks like real ones.
//! Pixels come from the built-in hazcam models. Observations go in batches of 1000.

use epec::models::builtin::{builtin_pair, builtin_rover};
use nalgebra::Vector3;
use serde_json::{Value, json};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn error_field(p: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        -0.005 + 0.004 * (p.y * 3.0).sin(),
        -0.004 + 0.003 * (p.x - 1.0),
        -0.001 + 0.002 * (p.z * 2.0).cos(),
    )
}

fn joints(rng: &mut Lcg) -> [f64; 5] {
    [
        rng.range(-0.45, 0.45),
        rng.range(0.2, 0.8),
        rng.range(0.7, 1.5),
        rng.range(-0.5, 0.5),
        rng.range(0.3, 1.2),
    ]
}

#[tokio::main]
async fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, base, count, targets_file] = args.as_slice() else {
        return Err("usage: load_seed BASE_URL COUNT TARGETS_FILE".into());
    };
    let count: usize = count.parse()?;
    let arm = builtin_rover("mer-b").ok_or("mer-b")?.arm;
    let (l, r) = builtin_pair("mer-b", "front_hazcam").ok_or("hazcam")?;
    let client = reqwest::Client::new();
    // A planner token (benches/load.sh makes one with `epec token create`).
    let token = std::env::var("EPEC_LOAD_TOKEN").map_err(|_| "EPEC_LOAD_TOKEN is not set")?;
    let mut rng = Lcg(2026);
    let mut batch: Vec<Value> = Vec::with_capacity(1000);
    let (mut sent, mut batches) = (0usize, 0i64);
    let start = std::time::Instant::now();
    while sent < count {
        let q = joints(&mut rng);
        let p_kin = arm.forward("turret", &q)?.position_m;
        let truth = p_kin - error_field(&p_kin);
        let (Ok(lp), Ok(rp)) = (l.project_point(&truth), r.project_point(&truth)) else {
            continue;
        };
        let inside = |cam: &epec::geometry::camera::CameraModel, px| {
            cam.border_distance_px(px).is_some_and(|d| d > 25.0)
        };
        if !(inside(&l, &lp) && inside(&r, &rp)) {
            continue;
        }
        batch.push(json!({"sol": 1000 + batches, "fiducial": "turret", "joints_rad": q, "stereo_pair": "front_hazcam",
                          "left_pixel": [lp.x, lp.y], "right_pixel": [rp.x, rp.y]}));
        sent += 1;
        if batch.len() == 1000 || sent == count {
            let resp = client
                .post(format!("{base}/v1/rovers/mer-b/observations/batch"))
                .bearer_auth(&token)
                .json(&json!({"observations": batch}))
                .send()
                .await?;
            if !resp.status().is_success() {
                return Err(format!(
                    "batch {batches} failed: {} {}",
                    resp.status(),
                    resp.text().await?
                )
                .into());
            }
            let body: Value = resp.json().await?;
            let rejected = body["items"]
                .as_array()
                .map_or(0, |a| a.iter().filter(|i| i["accepted"] != true).count());
            if rejected > 0 {
                eprintln!("batch {batches}: {rejected} observations were not accepted");
            }
            batch.clear();
            batches += 1;
        }
    }
    eprintln!(
        "seeded {sent} observations in {batches} batches, {:.1} s",
        start.elapsed().as_secs_f64()
    );
    // Placement targets: turret poses drawn the same way, so each is reachable and near
    // stored vectors.
    let mut lines = String::new();
    for _ in 0..2000 {
        let q = joints(&mut rng);
        let t = arm.forward("turret", &q)?;
        lines.push_str(&format!(
            "{} {} {} {} {}\n",
            t.position_m.x, t.position_m.y, t.position_m.z, t.azimuth_rad, t.elevation_rad
        ));
    }
    std::fs::write(targets_file, lines)?;
    Ok(())
}
