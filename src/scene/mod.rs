//! The Rapier world of one trial: table, robot bodies, objects dropped and settled.

pub mod build;
pub mod contacts;
pub mod object;
#[allow(clippy::module_inception)]
pub mod scene;
pub mod settle;

pub use build::{LinkGroup, LinkSpec, build_scene};
pub use object::{ObjectAsset, SceneObject};
pub use scene::Scene;
pub use settle::{SettleReport, settle};
