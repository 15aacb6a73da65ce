//! The learned 6-DoF grasp detector of the paper's section 3.3 in candle: encoder with
//! attention, segmentation, scale-balanced seeds, multi-scale cylinder grouping, the grasp
//! heads and their losses, training and detection.

pub mod adam;
pub mod collision_targets;
pub mod config;
pub mod cylinder;
pub mod data;
pub mod detector;
pub mod encoder;
pub mod group_reduce;
pub mod knock_out;
pub mod layers;
pub mod loss;
pub mod model;
pub mod point_ops;
pub mod seeds;
pub mod target_cache;
pub mod targets;
pub mod train;

#[cfg(test)]
mod model_tests;
