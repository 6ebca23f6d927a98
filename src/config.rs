//! What `epec serve` runs with: the database, the address, the use cases' settings and
//! the request limits, as the command line and the environment give them. Plain data: the
//! command line fills it in and the HTTP layer reads it.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use crate::service::ServiceSettings;

/// Largest request body accepted, bytes.
pub const BODY_LIMIT_BYTES: usize = 1 << 20;

/// Largest body of `POST …/observations/from-images`, bytes: two 1024 × 1024 16-bit MER
/// products are 4.3 MB; 32 MiB admits larger lab images.
pub const IMAGE_BODY_LIMIT_BYTES: usize = 32 << 20;

/// The image route, as matched.
pub const IMAGE_ROUTE: &str = "/v1/rovers/{rover}/observations/from-images";

/// Image requests read and worked on at once; more wait. Each holds its body (up to the
/// image limit) and two decoded images, so this bounds their memory to a few hundred MB.
pub const IMAGE_CONCURRENCY: usize = 4;

/// Limits on requests, all configurable on `serve`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest request body, bytes.
    pub body_limit_bytes: usize,
    /// Largest body of the image route, bytes.
    pub image_body_limit_bytes: usize,
    /// Longest a request may take, including its wait for a concurrency slot.
    pub request_timeout: Duration,
    /// Requests handled at once; more wait for a slot.
    pub concurrency: usize,
    /// Requests a second one token may make, sustained (0: no limit).
    pub rate_per_s: f64,
    /// Requests one token may make at once above the sustained rate.
    pub rate_burst: f64,
    /// Requests a second one peer address may make without a valid token, sustained
    /// (0: no limit); beyond it they are answered 429 without being looked at.
    pub anonymous_rate_per_s: f64,
    /// Requests without a valid token one peer may make at once above that rate.
    pub anonymous_rate_burst: f64,
    /// Refusals without a valid token are audited as one row per peer, route and window
    /// of this many seconds, with a count.
    pub audit_coalesce_s: u64,
}

/// Default sustained requests a second without a valid token, per peer address: a person
/// or script with a wrong token finds out at once; a flood is cut to this.
pub const DEFAULT_ANONYMOUS_RATE_PER_S: f64 = 20.0;

/// Default burst of requests without a valid token, per peer address.
pub const DEFAULT_ANONYMOUS_RATE_BURST: f64 = 40.0;

/// Default coalescing window of refusals without a valid token, seconds.
pub const DEFAULT_AUDIT_COALESCE_S: u64 = 60;

/// Default sustained requests a second per token: several times what an ops script
/// sends (hundreds a second), well below what would starve other users of a 2-core
/// server (about 7,000 plans a second in `benches/load.sh`).
pub const DEFAULT_RATE_PER_S: f64 = 1000.0;

/// Default burst per token: two seconds at the default rate.
pub const DEFAULT_RATE_BURST: f64 = 2000.0;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            body_limit_bytes: BODY_LIMIT_BYTES,
            image_body_limit_bytes: IMAGE_BODY_LIMIT_BYTES,
            request_timeout: Duration::from_secs(30),
            concurrency: 256,
            rate_per_s: DEFAULT_RATE_PER_S,
            rate_burst: DEFAULT_RATE_BURST,
            anonymous_rate_per_s: DEFAULT_ANONYMOUS_RATE_PER_S,
            anonymous_rate_burst: DEFAULT_ANONYMOUS_RATE_BURST,
            audit_coalesce_s: DEFAULT_AUDIT_COALESCE_S,
        }
    }
}

/// Service configuration.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// SQLite file.
    pub db: PathBuf,
    /// Address to listen on.
    pub bind: SocketAddr,
    /// Settings of the use cases.
    pub settings: ServiceSettings,
    /// Request limits.
    pub limits: Limits,
}

impl Limits {
    /// The body limit of `route` (as matched), bytes.
    pub fn body_limit_for(&self, route: &str) -> usize {
        if route == IMAGE_ROUTE {
            self.image_body_limit_bytes
        } else {
            self.body_limit_bytes
        }
    }
}
