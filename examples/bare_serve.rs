//! The bare router for `benches/load.sh`: the service's own `/healthz` handler over its own
//! state, with no request layers (or with the outermost LAYERS of them, 0–4, to take their
//! cost apart one at a time; see `epec::api::bare_router`), served the way `epec serve`
//! serves (TCP_NODELAY, the same runtime, the same log set-up). What `/healthz` through
//! `epec serve` costs beyond this is the layers and the routing.
//!
//! `cargo run --release --example bare_serve -- DB ADDR [LAYERS]`

use std::net::SocketAddr;
use std::path::PathBuf;

fn usage() -> ! {
    eprintln!(
        r#"{{"title":"usage: bare_serve DB ADDR [LAYERS] (e.g. /tmp/bare.db 127.0.0.1:18767 0; LAYERS 0-4)"}}"#
    );
    std::process::exit(2);
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(db), Some(addr)) = (args.next(), args.next()) else {
        usage()
    };
    let Ok(addr) = addr.parse::<SocketAddr>() else {
        usage()
    };
    let layers = match args.next().map(|s| s.parse::<usize>()) {
        None => 0,
        Some(Ok(n)) if n <= 4 => n,
        Some(_) => usage(),
    };
    // The log set-up of `epec serve`, so that layer 1's log line costs here what it costs
    // there.
    let _log = epec::cli::serve_logging(false);
    let db = PathBuf::from(db);
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(r) => r,
        Err(e) => {
            eprintln!(r#"{{"title":"no runtime","detail":"{e}"}}"#);
            std::process::exit(1);
        }
    };
    let result: Result<(), String> = runtime.block_on(async move {
        let state = epec::api::open_state(&db)
            .await
            .map_err(|e| format!("cannot open {}: {e}", db.display()))?;
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
            let _ = tcp.set_nodelay(true);
        });
        eprintln!("bare router listening on http://{addr}");
        let limits = epec::config::Limits {
            rate_per_s: 0.0,
            ..epec::config::Limits::default()
        };
        let app = epec::api::bare_router(state, limits, layers)
            .into_make_service_with_connect_info::<SocketAddr>();
        axum::serve(listener, app).await.map_err(|e| e.to_string())
    });
    if let Err(detail) = result {
        eprintln!(
            "{}",
            serde_json::json!({"title": "bare_serve failed", "detail": detail})
        );
        std::process::exit(1);
    }
}
