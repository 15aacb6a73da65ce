//! Grasps: the GraspNet-convention grasp type, antipodal sampling, and the detectors.

pub mod antipodal;
#[allow(clippy::module_inception)]
pub mod grasp;

pub use grasp::Grasp;
