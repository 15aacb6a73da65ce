//! Perception: grounding the instruction in the image, detecting grasps, selecting one.

pub mod grasp;
pub mod grounding;
