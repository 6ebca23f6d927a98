//! epec: End-Effector Position Error Compensation for planetary rover arms.
//!
//! The crate is layered so that dependencies point one way: the entry points (`api` for
//! HTTP, `cli` for the command line) call the application layer (`service`), which calls
//! the method (`epec`, `geometry`) and persistence (`store`). `geometry` and `epec` know
//! nothing of storage, transport or async runtimes; `geometry` knows no I/O format beyond
//! camera-model text. `tests/layering.rs` checks these rules.

pub mod cli;
pub mod epec;
pub mod formats;
pub mod geometry;
pub mod metrics;
pub mod models;
pub mod problem;
pub mod report;
pub mod sim;
pub mod store;

pub mod api;
pub mod service;
