//! The observation pose: the arm configuration that puts the eye-in-hand camera where the
//! scenario says, looking at the scene.

use std::f64::consts::FRAC_PI_2;

use crate::math::{DPose3, Mat3, Pose3, Quat, Vec3, to_f64};
use crate::robot::{ArmJoints, IkError, Robot};

/// A comfortable starting configuration to pick IK solutions near: elbow up, wrist down.
pub const HOME_RAD: ArmJoints = [0.0, -FRAC_PI_2, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0];

/// The world pose of a camera at `position` whose optical axis (z) points at `look_at`, with
/// the image's down direction (y) as close to `image_down` (a world direction) as it can be.
pub fn camera_look_at(position: Vec3, look_at: Vec3, image_down: Vec3) -> Pose3 {
    let z = (look_at - position).normalize();
    let mut y = image_down - z * image_down.dot(z);
    if y.length_squared() < 1e-8 {
        y = z.any_orthonormal_vector();
    }
    let y = y.normalize();
    let x = y.cross(z);
    Pose3::from_parts(position, Quat::from_mat3(&Mat3::from_cols(x, y, z)))
}

/// The arm configuration whose camera frame is `world_from_camera`, nearest [`HOME_RAD`].
pub fn observation_configuration(
    robot: &Robot,
    world_from_base: Pose3,
    world_from_camera: Pose3,
) -> Result<ArmJoints, IkError> {
    let base_from_camera = to_f64(world_from_base).inverse() * to_f64(world_from_camera);
    let base_from_tool0: DPose3 = base_from_camera * robot.tool0_from_camera().inverse();
    robot.solve_ik_nearest(&base_from_tool0, &HOME_RAD)
}
