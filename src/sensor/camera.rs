//! A posed pinhole camera: intrinsics, `world_from_camera` (optical frame) and clip distances.

use crate::math::{Mat3, Pose3, Quat, Vec3};

use super::Intrinsics;

/// A pinhole camera placed in the world.
///
/// `world_from_camera` maps optical-frame points (x right, y down, z forward) to the world.
/// `near_m` and `far_m` only clip rendering; the sensor's working range (the D435i sees nothing
/// nearer than about 0.28 m) is part of the noise model ([`super::NoiseConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera's pose: optical frame to world.
    pub world_from_camera: Pose3,
    /// Near clip plane in metres (default: 0.01, so that gripper fingers in front of an
    /// eye-in-hand camera still appear in RGB).
    pub near_m: f32,
    /// Far clip plane in metres (default: 10).
    pub far_m: f32,
}

/// Default near clip plane, metres.
pub const DEFAULT_NEAR_M: f32 = 0.01;
/// Default far clip plane, metres.
pub const DEFAULT_FAR_M: f32 = 10.0;

impl Camera {
    /// A camera with the default clip planes.
    pub fn new(intrinsics: Intrinsics, world_from_camera: Pose3) -> Self {
        Self { intrinsics, world_from_camera, near_m: DEFAULT_NEAR_M, far_m: DEFAULT_FAR_M }
    }

    /// The optical-frame pose of a camera at `eye` looking at `target`, with image "up" (-y)
    /// as close to `up_world` as the view allows.
    ///
    /// ```
    /// use graspbench::math::Vec3;
    /// use graspbench::sensor::Camera;
    /// // 0.6 m above the table looking down, image up = world +y (the peer benchmark camera).
    /// let pose = Camera::optical_look_at(Vec3::new(0.0, 0.0, 0.6), Vec3::ZERO, Vec3::Y);
    /// assert!((pose.rotation * Vec3::Z - Vec3::NEG_Z).length() < 1e-6); // z forward = down
    /// assert!((pose.rotation * Vec3::X - Vec3::X).length() < 1e-6); // x right = world +x
    /// ```
    pub fn optical_look_at(eye: Vec3, target: Vec3, up_world: Vec3) -> Pose3 {
        let z = (target - eye).normalize();
        // Image down is -up projected onto the image plane; fall back to any perpendicular axis
        // when looking along `up_world`.
        let mut x = z.cross(up_world);
        if x.length_squared() < 1e-12 {
            x = z.any_orthonormal_vector();
        }
        let x = x.normalize();
        let y = z.cross(x);
        Pose3::from_parts(eye, Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize())
    }

    /// The camera centre in the world.
    pub fn position(&self) -> Vec3 {
        self.world_from_camera.translation
    }

    /// The world-to-camera pose.
    pub fn camera_from_world(&self) -> Pose3 {
        self.world_from_camera.inverse()
    }

    /// The ray through pixel `(u, v)` in the world: origin (the camera centre) and unit direction.
    pub fn pixel_ray_world(&self, u: f32, v: f32) -> (Vec3, Vec3) {
        let dir = self.world_from_camera.rotation * self.intrinsics.ray(u, v);
        (self.position(), dir.normalize())
    }

    /// The world point seen at pixel `(u, v)` with z-depth `depth_m`.
    pub fn pixel_to_world(&self, u: f32, v: f32, depth_m: f32) -> Vec3 {
        self.world_from_camera.transform_point(self.intrinsics.unproject(u, v, depth_m))
    }

    /// The pixel `(u, v)` and z-depth of a world point, or `None` behind the camera.
    pub fn world_to_pixel(&self, p_world: Vec3) -> Option<(f32, f32, f32)> {
        let p = self.world_from_camera.inverse_transform_point(p_world);
        self.intrinsics.project(p).map(|[u, v]| (u, v, p.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_is_a_right_handed_optical_frame() {
        let pose = Camera::optical_look_at(Vec3::new(1.0, -0.5, 0.8), Vec3::new(0.1, 0.2, 0.0), Vec3::Z);
        let r = Mat3::from_quat(pose.rotation);
        assert!((r.x_axis.cross(r.y_axis) - r.z_axis).length() < 1e-5);
        // Image down points roughly toward world -z when the camera looks down at a slant.
        assert!(r.y_axis.z < 0.0);
        // x right is horizontal.
        assert!(r.x_axis.z.abs() < 1e-5);
        // Straight down with up = z falls back to a valid frame.
        let down = Camera::optical_look_at(Vec3::Z, Vec3::ZERO, Vec3::Z);
        assert!((down.rotation * Vec3::Z - Vec3::NEG_Z).length() < 1e-5);
    }

    #[test]
    fn world_pixel_round_trip() {
        let pose = Camera::optical_look_at(Vec3::new(0.3, 0.2, 0.7), Vec3::ZERO, Vec3::Z);
        let cam = Camera::new(Intrinsics::default(), pose);
        let p = cam.pixel_to_world(12.0, 470.0, 0.9);
        let (u, v, d) = cam.world_to_pixel(p).unwrap();
        assert!((u - 12.0).abs() < 1e-2 && (v - 470.0).abs() < 1e-2 && (d - 0.9).abs() < 1e-5);
    }
}
