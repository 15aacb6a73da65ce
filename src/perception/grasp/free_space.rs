//! What the camera knows to be free: a point in front of the observed surface at its pixel is
//! seen through, a point behind it is hidden and may be inside something the camera cannot
//! see (the far side of an object, what it occludes).
//!
//! A single view's cloud has only the surfaces facing the camera; checking the gripper
//! against those points alone lets fingers pass through an object's hidden back. Treating
//! hidden space as occupied, as occupancy mapping does, keeps the fingers where the camera
//! saw free space.

use crate::geometry::Aabb;
use crate::math::Vec3;
use crate::sensor::Camera;

/// A depth image and the camera that took it.
#[derive(Clone, Copy)]
pub struct DepthView<'a> {
    /// The camera.
    pub camera: &'a Camera,
    /// Its z-depth image, metres, row-major (0: no depth).
    pub depth_m: &'a [f32],
}

impl DepthView<'_> {
    /// Whether `p` (world) lies more than `margin_m` behind the observed surface at its pixel.
    /// Points outside the image or on pixels without depth are not hidden (nothing is known).
    pub fn hidden(&self, p: Vec3, margin_m: f32) -> bool {
        let Some((u, v, z)) = self.camera.world_to_pixel(p) else { return false };
        let k = &self.camera.intrinsics;
        let (iu, iv) = (u.round(), v.round());
        if iu < 0.0 || iv < 0.0 || iu >= k.width as f32 || iv >= k.height as f32 {
            return false;
        }
        let d = self.depth_m[iv as usize * k.width as usize + iu as usize];
        d > 0.0 && z > d + margin_m
    }
}

/// Points on the faces of a box, about `spacing_m` apart (corners and edges included).
pub fn box_surface_samples(b: &Aabb, spacing_m: f32) -> Vec<Vec3> {
    let e = b.max - b.min;
    let steps = |len: f32| ((len / spacing_m).ceil() as usize).max(1);
    let (nx, ny, nz) = (steps(e.x), steps(e.y), steps(e.z));
    let mut out = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            for k in 0..=nz {
                let on_face = i == 0 || i == nx || j == 0 || j == ny || k == 0 || k == nz;
                if on_face {
                    let t = Vec3::new(i as f32 / nx as f32, j as f32 / ny as f32, k as f32 / nz as f32);
                    out.push(b.min + e * t);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Pose3;
    use crate::sensor::Intrinsics;

    #[test]
    fn points_behind_the_surface_are_hidden() {
        let camera = Camera::new(Intrinsics::new(64, 48, 50.0, 50.0, 31.5, 23.5), Pose3::IDENTITY);
        // A wall 1 m in front of the camera.
        let depth = vec![1.0f32; 64 * 48];
        let view = DepthView { camera: &camera, depth_m: &depth };
        assert!(!view.hidden(Vec3::new(0.0, 0.0, 0.9), 0.01));
        assert!(view.hidden(Vec3::new(0.0, 0.0, 1.2), 0.01));
        assert!(!view.hidden(Vec3::new(0.0, 0.0, -1.0), 0.01), "behind the camera: not in the image");
        let samples = box_surface_samples(&Aabb { min: Vec3::ZERO, max: Vec3::new(0.03, 0.03, 0.06) }, 0.01);
        assert!(samples.iter().all(|p| p.x == 0.0
            || p.x == 0.03
            || p.y == 0.0
            || p.y == 0.03
            || p.z == 0.0
            || p.z == 0.06));
        assert_eq!(samples.len(), 4 * 4 * 7 - 2 * 2 * 5);
    }
}
