//! Reports and plots: the simulation's tables, CSV and SVG figures.

pub mod degradation;
pub mod plots;
pub mod sim_report;
