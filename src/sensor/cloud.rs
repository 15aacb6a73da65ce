//! Depth images to point clouds: precomputed pixel rays, a compact cloud that keeps each point's
//! pixel, colours, frames and the workspace crop.

use crate::geometry::Aabb;
use crate::math::{Pose3, Vec3};

use super::Intrinsics;
use super::raster::Affine;

/// The rays of every pixel of one camera, precomputed once: the camera-frame point of pixel
/// `(u, v)` at z-depth `z` is `(x_factor[u] * z, y_factor[v] * z, z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct RayGrid {
    width: u32,
    height: u32,
    x_factor: Vec<f32>,
    y_factor: Vec<f32>,
}

impl RayGrid {
    /// The rays of a camera.
    pub fn new(intrinsics: &Intrinsics) -> Self {
        let k = intrinsics;
        Self {
            width: k.width,
            height: k.height,
            x_factor: (0..k.width).map(|u| (u as f32 - k.cx) / k.fx).collect(),
            y_factor: (0..k.height).map(|v| (v as f32 - k.cy) / k.fy).collect(),
        }
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// One camera-frame point per pixel, row-major, written into `out` (resized to the pixel
    /// count); pixels without depth give the origin.
    pub fn backproject_dense(&self, depth_m: &[f32], out: &mut Vec<Vec3>) {
        let w = self.width as usize;
        assert_eq!(depth_m.len(), w * self.height as usize, "depth image size does not match the rays");
        out.resize(depth_m.len(), Vec3::ZERO);
        for ((row_out, row_z), &yf) in out.chunks_mut(w).zip(depth_m.chunks(w)).zip(&self.y_factor) {
            for ((p, &z), &xf) in row_out.iter_mut().zip(row_z).zip(&self.x_factor) {
                *p = Vec3::new(xf * z, yf * z, z);
            }
        }
    }

    /// The points of the pixels with depth, mapped by `target_from_camera` (identity: the camera
    /// frame; `world_from_camera`: the world), into `cloud` (its buffers are reused; colours and
    /// normals are cleared). Each point keeps its row-major pixel index.
    pub fn backproject_into(&self, depth_m: &[f32], target_from_camera: &Pose3, cloud: &mut PointCloud) {
        let w = self.width as usize;
        let n = depth_m.len();
        assert_eq!(n, w * self.height as usize, "depth image size does not match the rays");
        cloud.colors.clear();
        cloud.normals.clear();
        cloud.points.resize(n, Vec3::ZERO);
        cloud.pixels.resize(n, 0);
        let identity = *target_from_camera == Pose3::IDENTITY;
        let map = Affine::from_pose(target_from_camera);
        // Branch-free compaction: every pixel writes at the cursor, which moves on only for
        // pixels with depth.
        // In the target frame a pixel's point is z * (xf * m.x + yf * m.y + m.z) + t, whose
        // last two terms are fixed along a row.
        let mut k = 0usize;
        let (points, pixels) = (&mut cloud.points[..], &mut cloud.pixels[..]);
        for (row, (row_z, &yf)) in depth_m.chunks(w).zip(&self.y_factor).enumerate() {
            let base = row * w;
            let row_ray = map.m.y_axis * yf + map.m.z_axis;
            for (col, (&z, &xf)) in row_z.iter().zip(&self.x_factor).enumerate() {
                points[k] =
                    if identity { Vec3::new(xf * z, yf * z, z) } else { (map.m.x_axis * xf + row_ray) * z + map.t };
                pixels[k] = (base + col) as u32;
                k += (z > 0.0) as usize;
            }
        }
        cloud.points.truncate(k);
        cloud.pixels.truncate(k);
    }
}

/// A point cloud whose points remember the pixel they came from.
///
/// `colors` and `normals` are either empty or as long as `points`. The frame (camera or world)
/// is the one the cloud was made in: see [`RayGrid::backproject_into`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// Points in metres.
    pub points: Vec<Vec3>,
    /// The row-major pixel index of each point (a downsampled point keeps the pixel of the
    /// source point nearest to it).
    pub pixels: Vec<u32>,
    /// sRGB colour of each point, or empty.
    pub colors: Vec<[u8; 3]>,
    /// Unit normal of each point (zero where it could not be estimated), or empty.
    pub normals: Vec<Vec3>,
}

impl PointCloud {
    /// An empty cloud.
    pub fn new() -> Self {
        Self::default()
    }

    /// The cloud of a depth image (see [`RayGrid::backproject_into`]).
    pub fn from_depth(rays: &RayGrid, depth_m: &[f32], target_from_camera: &Pose3) -> Self {
        let mut cloud = Self::new();
        rays.backproject_into(depth_m, target_from_camera, &mut cloud);
        cloud
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Colours each point from an RGB image (3 bytes a pixel) by its pixel index.
    pub fn attach_colors(&mut self, rgb: &[u8]) {
        self.colors.clear();
        self.colors.extend(self.pixels.iter().map(|&i| {
            let i = 3 * i as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        }));
    }

    /// Maps points (and normals) by a pose: `target_from_cloud`.
    pub fn transform(&mut self, target_from_cloud: &Pose3) {
        let map = Affine::from_pose(target_from_cloud);
        for p in &mut self.points {
            *p = map.apply(*p);
        }
        for n in &mut self.normals {
            *n = map.m * *n;
        }
    }

    /// Keeps the points for which `keep(index)` is true, in order, with their attributes.
    pub fn retain_indices(&mut self, keep: impl FnMut(usize) -> bool) {
        let flags: Vec<bool> = (0..self.len()).map(keep).collect();
        fn retain<T>(v: &mut Vec<T>, flags: &[bool]) {
            if v.len() == flags.len() {
                let mut it = flags.iter();
                v.retain(|_| *it.next().unwrap_or(&false));
            }
        }
        retain(&mut self.points, &flags);
        retain(&mut self.pixels, &flags);
        retain(&mut self.colors, &flags);
        retain(&mut self.normals, &flags);
    }

    /// Keeps the points inside an axis-aligned box of the cloud's frame (the workspace crop:
    /// make the cloud in the world frame, then crop to the box above the table).
    pub fn crop_box(&mut self, bounds: &Aabb) {
        let inside: Vec<bool> =
            self.points.iter().map(|p| p.cmpge(bounds.min).all() && p.cmple(bounds.max).all()).collect();
        self.retain_indices(|i| inside[i]);
    }

    /// Keeps the points whose pixel is set in a row-major mask (e.g. a grounding mask).
    pub fn select_mask(&mut self, mask: &[bool]) {
        let inside: Vec<bool> = self.pixels.iter().map(|&p| mask.get(p as usize).copied().unwrap_or(false)).collect();
        self.retain_indices(|i| inside[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_cloud_keeps_valid_pixels_in_order() {
        let k = Intrinsics::new(4, 3, 2.0, 2.0, 1.5, 1.0);
        let rays = RayGrid::new(&k);
        let mut depth = vec![1.0f32; 12];
        depth[0] = 0.0;
        depth[7] = 0.0;
        let cloud = PointCloud::from_depth(&rays, &depth, &Pose3::IDENTITY);
        assert_eq!(cloud.len(), 10);
        assert_eq!(cloud.pixels[0], 1);
        assert_eq!(cloud.pixels[6], 8);
        let p = cloud.points[6];
        assert!((p - k.unproject(0.0, 2.0, 1.0)).length() < 1e-6);
        let moved = PointCloud::from_depth(&rays, &depth, &Pose3::from_translation(Vec3::Z));
        assert!((moved.points[6] - p - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn crop_and_mask_keep_attributes_aligned() {
        let mut c = PointCloud {
            points: vec![Vec3::ZERO, Vec3::splat(2.0), Vec3::splat(0.5)],
            pixels: vec![4, 5, 6],
            colors: vec![[1, 1, 1], [2, 2, 2], [3, 3, 3]],
            normals: Vec::new(),
        };
        c.crop_box(&Aabb { min: Vec3::splat(-1.0), max: Vec3::ONE });
        assert_eq!(c.pixels, vec![4, 6]);
        assert_eq!(c.colors, vec![[1, 1, 1], [3, 3, 3]]);
        assert_eq!(c.points.len(), 2);
        let mut mask = vec![false; 8];
        mask[6] = true;
        c.select_mask(&mask);
        assert_eq!(c.pixels, vec![6]);
        assert_eq!(c.points, vec![Vec3::splat(0.5)]);
    }
}
