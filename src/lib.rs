//! epec: End-Effector Position Error Compensation for planetary rover arms.
//!
//! The crate is layered so that dependencies point one way. The entry points, `api` (HTTP
//! only: router, authentication, middleware, the OpenAPI document, handlers) and `cli`
//! (the command line), use `wire` (the JSON both speak, split by resource, with its
//! mapping from the service's records and the conversion of requests to validated inputs)
//! and `present` (the review page and the plots, rendered from data a use case
//! assembled). Those call the application layer (`service`), which calls the method
//! (`epec`, `geometry`) and persistence (`store`). `geometry` and `epec` know nothing of
//! storage, transport or async runtimes; `geometry` knows no I/O format beyond camera-model
//! text; `cli` never reaches `api`, whose `serve` the binary runs with a `config`.
//! `tests/it/layering.rs` checks these rules.

pub mod cli;
pub mod config;
pub mod epec;
pub mod formats;
pub mod geometry;
pub mod metrics;
pub mod models;
pub mod problem;
pub mod report;
pub mod sim;
pub mod store;
pub mod vision;

pub mod api;
pub mod present;
pub mod service;
pub mod wire;
