//! Reports and plots: the simulation's tables, CSV and SVG figures.

pub mod sim_report;
