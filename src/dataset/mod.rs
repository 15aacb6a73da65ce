//! Rendered data sets for training and evaluating the learned perception.

pub mod grounding;
