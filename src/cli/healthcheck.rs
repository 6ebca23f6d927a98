//! `epec healthcheck`: ask a running service whether it is healthy, for container health
//! checks and scripts on a machine without curl.
//!
//! A plain HTTP/1.0 `GET` over a loopback TCP connection (the service speaks HTTP/1.1 and
//! answers a 1.0 request with the body and a closed connection); healthy is status 200.
//! Exit 0 when healthy, 1 when the service is unreachable or unhealthy (Docker's
//! `HEALTHCHECK` reads exactly these two), 2 for a URL this command cannot use.

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use clap::Args;
use serde_json::json;

use super::Output;
use crate::problem::{Category, Problem};

/// Arguments of `epec healthcheck`.
#[derive(Debug, Args)]
pub struct HealthcheckArgs {
    /// The health endpoint, `http://HOST[:PORT]/PATH`.
    #[arg(long, default_value = "http://127.0.0.1:8080/healthz")]
    pub url: String,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 5.0)]
    pub timeout_s: f64,
}

/// Host with port, and path, of an `http://` URL.
fn split_url(url: &str) -> Result<(String, String), Problem> {
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| Problem::invalid(format!("--url {url:?}: only http:// URLs are checked")))?;
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    if authority.is_empty() || authority.contains('@') {
        return Err(Problem::invalid(format!("--url {url:?}: no host")));
    }
    let host_port = if authority
        .rsplit_once(':')
        .is_some_and(|(_, p)| !p.contains(']'))
    {
        authority.to_string()
    } else {
        format!("{authority}:80")
    };
    Ok((host_port, path.to_string()))
}

fn unhealthy(detail: String) -> Problem {
    Problem::new(Category::Internal, "unhealthy", "Service unhealthy", detail)
}

/// Run the check.
///
/// # Errors
/// Invalid input for a bad URL or timeout; an `unhealthy` problem (exit 1) otherwise.
pub fn run(args: &HealthcheckArgs) -> Result<Output, Problem> {
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0 && args.timeout_s <= 600.0) {
        return Err(Problem::invalid(format!(
            "--timeout-s must be in (0, 600], got {}",
            args.timeout_s
        )));
    }
    let timeout = Duration::from_secs_f64(args.timeout_s);
    let (host_port, path) = split_url(&args.url)?;
    let addr = host_port
        .to_socket_addrs()
        .map_err(|e| Problem::invalid(format!("--url {:?}: {e}", args.url)))?
        .next()
        .ok_or_else(|| Problem::invalid(format!("--url {:?}: no address", args.url)))?;
    let mut stream = TcpStream::connect_timeout(&addr, timeout)
        .map_err(|e| unhealthy(format!("cannot connect to {addr}: {e}")))?;
    let io = |e: std::io::Error| unhealthy(format!("{addr}: {e}"));
    stream.set_read_timeout(Some(timeout)).map_err(io)?;
    stream.set_write_timeout(Some(timeout)).map_err(io)?;
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {host_port}\r\n\r\n").map_err(io)?;
    let mut response = Vec::new();
    stream
        .take(64 * 1024)
        .read_to_end(&mut response)
        .map_err(io)?;
    let text = String::from_utf8_lossy(&response);
    let status: Option<u16> = text
        .lines()
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|s| s.parse().ok());
    let body = text.split_once("\r\n\r\n").map_or("", |(_, b)| b);
    match status {
        Some(200) => Ok(Output::Json(json!({
            "url": args.url,
            "status": 200,
            "body": serde_json::from_str::<serde_json::Value>(body).unwrap_or(json!(body)),
        }))),
        Some(code) => {
            Err(unhealthy(format!("{} answered {code}: {body}", args.url))
                .with("status", json!(code)))
        }
        None => Err(unhealthy(format!("{} did not answer HTTP", args.url))),
    }
}

#[cfg(test)]
mod tests {
    use super::split_url;

    #[test]
    fn urls_split_into_authority_and_path() {
        assert_eq!(
            split_url("http://127.0.0.1:8080/healthz").expect("ok"),
            ("127.0.0.1:8080".into(), "/healthz".into())
        );
        assert_eq!(
            split_url("http://localhost").expect("ok"),
            ("localhost:80".into(), "/".into())
        );
        assert_eq!(
            split_url("http://[::1]/readyz").expect("ok"),
            ("[::1]:80".into(), "/readyz".into())
        );
        assert!(split_url("https://example.org/").is_err());
        assert!(split_url("http:///x").is_err());
    }
}
