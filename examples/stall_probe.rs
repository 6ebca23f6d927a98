//! Measures how long this machine stops running us: sleeps 1 ms at a time for a given
//! number of seconds and reports every wake-up that came more than 10 ms late.
//!
//! `cargo run --release --example stall_probe -- SECONDS`
//!
//! A sleeping thread costs almost no CPU and the kernel wakes it ahead of busy threads, so
//! a late wake-up means the whole virtual machine was not running (or the kernel was
//! badly overloaded). `benches/load.sh` runs it beside each load so that a latency tail
//! can be read against the machine's own. Prints one JSON line.

use std::time::{Duration, Instant};

/// A wake-up later than this counts as a stall.
const STALL_THRESHOLD: Duration = Duration::from_millis(10);

fn main() {
    let seconds: f64 = match std::env::args().nth(1).map(|s| s.parse::<f64>()) {
        Some(Ok(s)) if s.is_finite() && s > 0.0 && s <= 3600.0 => s,
        _ => {
            eprintln!(r#"{{"title":"usage: stall_probe SECONDS (0 < SECONDS <= 3600)"}}"#);
            std::process::exit(2);
        }
    };
    let tick = Duration::from_millis(1);
    let start = Instant::now();
    let run = Duration::from_secs_f64(seconds);
    let (mut stalls, mut stalled, mut worst) = (0u32, Duration::ZERO, Duration::ZERO);
    let mut last = start;
    while last - start < run {
        std::thread::sleep(tick);
        let now = Instant::now();
        let late = (now - last).saturating_sub(tick);
        if late > STALL_THRESHOLD {
            stalls += 1;
            stalled += late;
        }
        worst = worst.max(late);
        last = now;
    }
    let wall = last - start;
    println!(
        r#"{{"seconds":{:.1},"stalls_over_10ms":{stalls},"stalled_s":{:.3},"stalled_fraction":{:.4},"worst_stall_ms":{:.1}}}"#,
        wall.as_secs_f64(),
        stalled.as_secs_f64(),
        stalled.as_secs_f64() / wall.as_secs_f64(),
        worst.as_secs_f64() * 1e3
    );
}
