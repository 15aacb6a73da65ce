//! The point cloud a trace shows: the observed depth back-projected into the world and
//! coloured from the RGB image, keeping every `stride`-th pixel of every `stride`-th row.
//!
//! Why a pixel grid and not a voxel grid: at the observation distance (about 0.6 m) a stride
//! of 4 puts the points about 4 mm apart, as dense as 4-5 mm voxels, for about 1 ms instead of
//! about 10 ms for voxel-downsampling the full frame (measured here; a trial takes about
//! 170 ms).

use crate::sensor::{Camera, Frame, PointCloud, RayGrid};

/// The cloud of a frame in the world, every `stride`-th pixel of every `stride`-th row
/// (`stride` 1 keeps them all).
pub fn trace_cloud(frame: &Frame, camera: &Camera, stride: usize) -> PointCloud {
    let stride = stride.max(1);
    let w = (frame.width as usize).max(1);
    let thinned: Vec<f32> = frame
        .depth_m
        .iter()
        .enumerate()
        .map(|(i, &z)| if (i % w).is_multiple_of(stride) && (i / w).is_multiple_of(stride) { z } else { 0.0 })
        .collect();
    let rays = RayGrid::new(&camera.intrinsics);
    let mut cloud = PointCloud::from_depth(&rays, &thinned, &camera.world_from_camera);
    cloud.attach_colors(&frame.rgb);
    cloud
}
