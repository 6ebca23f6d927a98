//! The integration tests, one binary: a module per area, all linked once against the crate.
//!
//! Each module was a test crate of its own; together they link once instead of thirty
//! times. `common` starts real `epec serve` processes on loopback ports. The review
//! page's browser test is a binary of its own (`tests/review_page.rs`, `test = false`),
//! run by name, because it needs Chromium.

#[path = "../common/mod.rs"]
mod common;

mod api;
mod auth;
mod build;
mod camera;
mod cli;
mod covariance;
mod degradation;
mod detection;
mod durability;
mod engine;
mod from_images;
mod full_pose;
mod idempotency;
mod identifications;
mod identify;
mod images;
mod integrity;
mod kinematics;
mod labels;
mod layering;
mod openapi;
mod operations;
mod outlier;
mod pose;
mod prediction;
mod readme;
mod registration;
mod reports;
mod se3;
mod self_contained;
mod simulation;
mod stereo;
mod store;
mod tag_detection;
mod waypoints;
