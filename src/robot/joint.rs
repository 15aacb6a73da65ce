//! A joint of a robot model: its kind, the parent and child links, origin, axis and limits.

use crate::math::{DPose3, DQuat, DVec3};

/// The kinds of joint graspbench handles (URDF floating, planar and spherical joints are
/// rejected when loading).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about the axis, within limits (radians).
    Revolute,
    /// Rotation about the axis, without position limits.
    Continuous,
    /// Translation along the axis, within limits (metres).
    Prismatic,
    /// No motion.
    Fixed,
}

impl JointKind {
    /// Whether a joint of this kind moves (and so takes a value in a joint vector).
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// Position, effort and velocity limits of a movable joint.
///
/// Units follow the joint kind: radians, N m and rad/s for revolute and continuous joints;
/// metres, N and m/s for prismatic ones. A continuous joint has infinite position limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest effort (torque or force) the actuator gives.
    pub effort: f64,
    /// Largest speed.
    pub velocity: f64,
}

impl JointLimits {
    /// Whether `value` lies within [lower, upper], with `tolerance` on both sides.
    pub fn contains(&self, value: f64, tolerance: f64) -> bool {
        value >= self.lower - tolerance && value <= self.upper + tolerance
    }

    /// `value` clamped into [lower, upper].
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }

    /// The range `upper - lower`.
    pub fn range(&self) -> f64 {
        self.upper - self.lower
    }
}

/// A joint between a parent and a child link.
///
/// The child's frame is `parent_from_child = parent_from_joint * motion(q)`, where the motion
/// is a rotation about, or a translation along, `axis` (a unit vector in the joint frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The joint's unique name.
    pub name: String,
    /// The kind of motion.
    pub kind: JointKind,
    /// The parent link's name.
    pub parent: String,
    /// The child link's name.
    pub child: String,
    /// The joint frame in the parent link's frame (URDF `<origin>`).
    pub parent_from_joint: DPose3,
    /// The unit axis of motion in the joint frame (URDF `<axis>`; +x for fixed joints).
    pub axis: DVec3,
    /// Limits of a movable joint; `None` for a fixed joint.
    pub limits: Option<JointLimits>,
}

impl Joint {
    /// The joint's motion for value `q`: `joint_from_child`.
    pub fn motion(&self, q: f64) -> DPose3 {
        match self.kind {
            JointKind::Revolute | JointKind::Continuous => DPose3::from_rotation(DQuat::from_axis_angle(self.axis, q)),
            JointKind::Prismatic => DPose3::from_translation(self.axis * q),
            JointKind::Fixed => DPose3::IDENTITY,
        }
    }

    /// The child link's frame in the parent link's frame for value `q`.
    pub fn parent_from_child(&self, q: f64) -> DPose3 {
        if self.kind == JointKind::Fixed { self.parent_from_joint } else { self.parent_from_joint * self.motion(q) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(kind: JointKind, axis: DVec3) -> Joint {
        Joint {
            name: "j".into(),
            kind,
            parent: "a".into(),
            child: "b".into(),
            parent_from_joint: DPose3::from_translation(DVec3::new(1.0, 0.0, 0.0)),
            axis,
            limits: None,
        }
    }

    #[test]
    fn revolute_rotates_after_the_origin_and_prismatic_translates() {
        let r = joint(JointKind::Revolute, DVec3::Z);
        let p = r.parent_from_child(std::f64::consts::FRAC_PI_2).transform_point(DVec3::X);
        assert!((p - DVec3::new(1.0, 1.0, 0.0)).length() < 1e-12);
        let s = joint(JointKind::Prismatic, DVec3::NEG_Y);
        let p = s.parent_from_child(0.25).transform_point(DVec3::ZERO);
        assert!((p - DVec3::new(1.0, -0.25, 0.0)).length() < 1e-12);
    }
}
