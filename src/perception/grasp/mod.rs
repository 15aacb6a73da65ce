//! Grasps: the GraspNet-convention grasp type, antipodal sampling, and the detectors.

pub mod antipodal;
pub mod collision;
#[allow(clippy::module_inception)]
pub mod grasp;
pub mod gripper_model;
pub mod oracle;
pub mod pads;

pub use grasp::Grasp;
