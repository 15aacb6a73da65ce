//! Reports: trial records, summaries, statistics.

pub mod stats;
