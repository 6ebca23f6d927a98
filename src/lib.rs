//! epec: End-Effector Position Error Compensation for planetary rover arms.
//!
//! The crate is layered so that dependencies point one way: `cli` and (later) `api` use
//! `geometry`; `geometry` knows nothing of I/O formats beyond camera-model text.

pub mod cli;
pub mod epec;
pub mod geometry;
pub mod models;
pub mod problem;
pub mod report;
pub mod sim;
pub mod store;

pub mod api;
