//! The eye-in-hand RGB-D camera: pinhole model, rendering, sensor noise and point clouds.

pub mod bench;
pub mod camera;
pub mod cloud;
pub mod colormap;
pub mod config;
pub mod frame;
pub mod intrinsics;
pub mod lighting;
pub mod noise;
pub mod normals;
mod raster;
pub mod render_mesh;
pub mod render_scene;
pub mod renderer;
mod shading;
mod shadow;
mod texture;
pub mod voxel;
pub mod writers;

pub use camera::Camera;
pub use cloud::{PointCloud, RayGrid};
pub use config::{CameraConfig, FieldError};
pub use frame::Frame;
pub use intrinsics::Intrinsics;
pub use lighting::Lighting;
pub use noise::{NoiseConfig, apply_noise};
pub use normals::{NormalOptions, estimate_normals};
pub use render_mesh::{MeshOptions, RenderMesh};
pub use render_scene::{BACKGROUND_ID, RenderItem, RenderScene};
pub use renderer::{RenderStats, Renderer};
pub use voxel::voxel_downsample;
pub use writers::{CameraJson, write_frame_dir};
