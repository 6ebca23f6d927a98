//! Reports and plots: the simulation's tables, CSV and SVG figures.

pub mod degradation;
pub mod kendall;
pub mod plots;
pub mod sim_report;
