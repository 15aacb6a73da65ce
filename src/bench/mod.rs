//! Benchmarks behind `graspbench bench`: medians over repeated runs, with the peers' figures
//! measured on this kind of machine beside them.

pub mod grasp;
pub mod physics;
pub mod render;
pub mod row;

pub use row::{BenchRow, markdown_table, time_runs, time_with_setup};
