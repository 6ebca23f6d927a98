//! Process metrics in Prometheus' text format: requests by route and status with latency
//! histograms, database write latency, group-commit sizes. One registry per process
//! (`global`), written from the HTTP layer and the store, read by `GET /metrics`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::{Mutex, OnceLock};

/// Latency bucket bounds, seconds (0.5 ms to 10 s).
const LATENCY_BOUNDS_S: &[f64] = &[
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];

/// Group-commit size bounds, plans (the queue's largest group is 64).
const GROUP_BOUNDS: &[f64] = &[1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];

#[derive(Debug, Clone)]
struct Histogram {
    bounds: &'static [f64],
    counts: Vec<u64>,
    sum: f64,
    count: u64,
}

impl Histogram {
    fn new(bounds: &'static [f64]) -> Histogram {
        Histogram {
            bounds,
            counts: vec![0; bounds.len()],
            sum: 0.0,
            count: 0,
        }
    }

    fn observe(&mut self, x: f64) {
        // Cumulative buckets: every bound at or above the value counts it.
        for (b, c) in self.bounds.iter().zip(&mut self.counts) {
            if x <= *b {
                *c += 1;
            }
        }
        self.sum += x;
        self.count += 1;
    }

    fn render(&self, out: &mut String, name: &str, labels: &str) {
        let sep = if labels.is_empty() { "" } else { "," };
        for (b, c) in self.bounds.iter().zip(&self.counts) {
            let _ = writeln!(out, "{name}_bucket{{{labels}{sep}le=\"{b}\"}} {c}");
        }
        let _ = writeln!(
            out,
            "{name}_bucket{{{labels}{sep}le=\"+Inf\"}} {}",
            self.count
        );
        let braces = |s: &str| {
            if s.is_empty() {
                String::new()
            } else {
                format!("{{{s}}}")
            }
        };
        let _ = writeln!(out, "{name}_sum{} {}", braces(labels), self.sum);
        let _ = writeln!(out, "{name}_count{} {}", braces(labels), self.count);
    }
}

/// A route's request histograms, by method and status.
type ByMethodAndStatus = BTreeMap<(&'static str, u16), Histogram>;

/// The registry.
#[derive(Debug)]
pub struct Metrics {
    /// By route, then (method, status): a request of a route already seen allocates
    /// nothing.
    requests: Mutex<BTreeMap<String, ByMethodAndStatus>>,
    db_writes: Mutex<Histogram>,
    groups: Mutex<Histogram>,
}

/// The process's registry.
pub fn global() -> &'static Metrics {
    static REGISTRY: OnceLock<Metrics> = OnceLock::new();
    REGISTRY.get_or_init(|| Metrics {
        requests: Mutex::new(BTreeMap::new()),
        db_writes: Mutex::new(Histogram::new(LATENCY_BOUNDS_S)),
        groups: Mutex::new(Histogram::new(GROUP_BOUNDS)),
    })
}

/// The log writer's count of lines dropped because its buffer was full (`epec serve` logs
/// through a background writer: a request never waits on stderr).
static LOG_DROPS: OnceLock<std::sync::Arc<std::sync::atomic::AtomicU64>> = OnceLock::new();

/// Report `counter`'s dropped log lines as `epec_log_lines_dropped_total` (once per
/// process; a second call is ignored).
pub fn watch_log_drops(counter: std::sync::Arc<std::sync::atomic::AtomicU64>) {
    let _ = LOG_DROPS.set(counter);
}

fn escape(v: &str) -> String {
    v.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

impl Metrics {
    /// One answered request.
    pub fn record_request(&self, route: &str, method: &'static str, status: u16, seconds: f64) {
        let mut m = self.requests.lock().unwrap_or_else(|p| p.into_inner());
        let by_status = match m.get_mut(route) {
            Some(b) => b,
            None => m.entry(route.to_string()).or_default(),
        };
        by_status
            .entry((method, status))
            .or_insert_with(|| Histogram::new(LATENCY_BOUNDS_S))
            .observe(seconds);
    }

    /// One database write transaction (committed or not), seconds.
    pub fn record_db_write(&self, seconds: f64) {
        self.db_writes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .observe(seconds);
    }

    /// One group of plans committed together.
    pub fn record_group(&self, plans: usize) {
        self.groups
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .observe(plans as f64);
    }

    /// The text exposition, with the gauges the caller knows.
    pub fn render(&self, stored_vectors: usize) -> String {
        let mut out = String::new();
        let requests: Vec<((String, &str, u16), Histogram)> = self
            .requests
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .flat_map(|(route, b)| {
                b.iter()
                    .map(|(&(method, status), h)| ((route.clone(), method, status), h.clone()))
            })
            .collect();
        out.push_str("# HELP epec_http_requests_total HTTP requests answered, by route, method and status.\n");
        out.push_str("# TYPE epec_http_requests_total counter\n");
        for ((route, method, status), h) in &requests {
            let _ = writeln!(
                out,
                "epec_http_requests_total{{route=\"{}\",method=\"{}\",status=\"{status}\"}} {}",
                escape(route),
                escape(method),
                h.count
            );
        }
        out.push_str("# HELP epec_http_request_duration_seconds Time to answer, by route, method and status.\n");
        out.push_str("# TYPE epec_http_request_duration_seconds histogram\n");
        for ((route, method, status), h) in &requests {
            let labels = format!(
                "route=\"{}\",method=\"{}\",status=\"{status}\"",
                escape(route),
                escape(method)
            );
            h.render(&mut out, "epec_http_request_duration_seconds", &labels);
        }
        out.push_str(
            "# HELP epec_db_write_duration_seconds Database write transactions, seconds.\n",
        );
        out.push_str("# TYPE epec_db_write_duration_seconds histogram\n");
        self.db_writes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .render(&mut out, "epec_db_write_duration_seconds", "");
        out.push_str(
            "# HELP epec_placement_group_size Plans committed together by the group commit.\n",
        );
        out.push_str("# TYPE epec_placement_group_size histogram\n");
        self.groups
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .render(&mut out, "epec_placement_group_size", "");
        out.push_str("# HELP epec_stored_vectors Correction vectors in the in-memory index.\n");
        out.push_str("# TYPE epec_stored_vectors gauge\n");
        let _ = writeln!(out, "epec_stored_vectors {stored_vectors}");
        out.push_str("# HELP epec_log_lines_dropped_total Log lines dropped because the log writer's buffer was full.\n");
        out.push_str("# TYPE epec_log_lines_dropped_total counter\n");
        let dropped = LOG_DROPS
            .get()
            .map_or(0, |c| c.load(std::sync::atomic::Ordering::Relaxed));
        let _ = writeln!(out, "epec_log_lines_dropped_total {dropped}");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::{GROUP_BOUNDS, Histogram};

    #[test]
    fn histogram_buckets_are_cumulative() {
        let mut h = Histogram::new(GROUP_BOUNDS);
        for x in [1.0, 3.0, 64.0, 100.0] {
            h.observe(x);
        }
        assert_eq!(h.counts, vec![1, 1, 2, 2, 2, 2, 3]);
        assert_eq!(h.count, 4);
        let mut out = String::new();
        h.render(&mut out, "g", "");
        assert!(out.contains("g_bucket{le=\"+Inf\"} 4\n"), "{out}");
        assert!(out.contains("g_sum 168\n"), "{out}");
    }
}
