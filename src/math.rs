//! Math types of the crate: glam-based poses as Rapier and parry use them, and frame helpers.
//!
//! Geometry, physics and rendering use `f32` ([`Pose3`], [`Vec3`], [`Quat`]) because Rapier
//! and parry do. Robot kinematics (URDF origins, forward and inverse kinematics, trajectories)
//! uses `f64` ([`DPose3`], [`DVec3`], [`DQuat`]): URDF numbers are `f64` and the analytic IK is
//! better conditioned there; poses cross into the scene through [`to_f32`].
//!
//! Naming: a pose that maps points of frame `b` into frame `a` is called `a_from_b`, so that
//! `world_from_camera * camera_from_point` reads left to right.

pub use glamx::{DMat3, DPose3, DQuat, DVec3, Mat3, Pose3, Quat, Vec3};

/// Rotation of URDF roll-pitch-yaw angles (fixed axes X, then Y, then Z): `R = Rz(y) Ry(p) Rx(r)`.
pub fn quat_from_rpy(rpy: [f64; 3]) -> DQuat {
    DQuat::from_rotation_z(rpy[2]) * DQuat::from_rotation_y(rpy[1]) * DQuat::from_rotation_x(rpy[0])
}

/// The pose of a URDF `<origin xyz rpy>`.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> DPose3 {
    DPose3::from_parts(DVec3::from_array(xyz), quat_from_rpy(rpy))
}

/// Converts a kinematics pose to the scene's `f32` pose.
pub fn to_f32(pose: DPose3) -> Pose3 {
    Pose3::from(pose)
}

/// Converts a scene pose to the kinematics' `f64` pose.
pub fn to_f64(pose: Pose3) -> DPose3 {
    DPose3::from(pose)
}

/// A rotation about +z by `yaw_rad`, as a pose at `translation`.
pub fn pose_from_translation_yaw(translation: Vec3, yaw_rad: f32) -> Pose3 {
    Pose3::from_parts(translation, Quat::from_rotation_z(yaw_rad))
}

/// Angle between two rotations, in radians, in [0, pi].
pub fn rotation_angle_between(a: DQuat, b: DQuat) -> f64 {
    let d = (a.inverse() * b).normalize();
    2.0 * d.w.abs().clamp(0.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // rpy (pi/2, 0, 0) turns +y into +z.
        let q = quat_from_rpy([std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        let v = q * DVec3::Y;
        assert!((v - DVec3::Z).length() < 1e-12);
        // rpy (0, 0, pi/2) turns +x into +y; with roll and yaw both set, roll is applied first.
        let q = quat_from_rpy([std::f64::consts::FRAC_PI_2, 0.0, std::f64::consts::FRAC_PI_2]);
        // Rx(90) maps y -> z; Rz(90) leaves z: so y -> z.
        assert!((q * DVec3::Y - DVec3::Z).length() < 1e-12);
        // Rx(90) leaves x; Rz(90) maps x -> y.
        assert!((q * DVec3::X - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn rotation_angle_is_symmetric_and_correct() {
        let a = DQuat::from_rotation_x(0.3);
        let b = DQuat::from_rotation_x(-0.2);
        assert!((rotation_angle_between(a, b) - 0.5).abs() < 1e-12);
        assert!((rotation_angle_between(b, a) - 0.5).abs() < 1e-12);
    }
}
