//! Driving the arm: the kinematic links follow the joint trajectory, as a stiff
//! position-controlled industrial arm does.
//!
//! Why kinematic links and not a motorised multibody: DESIGN.md's probes put an 8-link
//! motorised multibody at about 27 ms per 480 steps (default solver), against about 2 ms for
//! the objects alone; the KR5 is a position-controlled arm whose controller tracks the planned
//! path to about 1 mm, which kinematic bodies reproduce exactly. Its contacts with other
//! bodies are detected (and judged as collisions before closing); the fingers stay dynamic.

use crate::math::{DPose3, Pose3, to_f32};
use crate::robot::{ArmJoints, Robot};
use crate::scene::Scene;

/// Moves the robot's kinematic links to an arm configuration, step by step.
pub struct ArmDriver<'r> {
    robot: &'r Robot,
    world_from_base: Pose3,
    /// (scene link, model link) of every kinematic link.
    kinematic: Vec<(usize, usize)>,
    /// The configuration the links were last sent to.
    q: ArmJoints,
    poses: Vec<DPose3>,
}

impl<'r> ArmDriver<'r> {
    /// A driver for the robot in `scene`, currently at `q`.
    pub fn new(robot: &'r Robot, scene: &Scene, world_from_base: Pose3, q: ArmJoints) -> Self {
        let kinematic = scene
            .links
            .iter()
            .enumerate()
            .filter(|(_, l)| l.joint.is_none())
            .map(|(i, l)| (i, l.model_index))
            .collect();
        Self { robot, world_from_base, kinematic, q, poses: Vec::new() }
    }

    /// The configuration last commanded.
    pub fn q(&self) -> ArmJoints {
        self.q
    }

    /// The robot.
    pub fn robot(&self) -> &'r Robot {
        self.robot
    }

    /// The pose of the arm's base in the world.
    pub fn world_from_base(&self) -> Pose3 {
        self.world_from_base
    }

    /// Sends the kinematic links to configuration `q` for the next step (Rapier derives their
    /// velocities from the motion, so pushes and contacts see a moving arm).
    pub fn command(&mut self, scene: &mut Scene, q: ArmJoints) {
        self.q = q;
        let fingers = vec![0.0; self.robot.setup.finger_joints.len()];
        let full = self.robot.joint_vector(&q, &fingers);
        self.robot.kinematics.link_poses_into(&full, &mut self.poses);
        for &(scene_link, model_link) in &self.kinematic {
            let body = scene.links[scene_link].body;
            let pose = self.world_from_base * to_f32(self.poses[model_link]);
            scene.world.bodies[body].set_next_kinematic_position(pose);
        }
    }

    /// The world pose of the tcp at configuration `q`.
    pub fn world_from_tcp(&self, q: &ArmJoints) -> Pose3 {
        self.world_from_base * to_f32(self.robot.frames(q).base_from_tcp)
    }

    /// The world pose of the camera's optical frame at configuration `q`.
    pub fn world_from_camera(&self, q: &ArmJoints) -> Pose3 {
        self.world_from_base * to_f32(self.robot.frames(q).base_from_camera)
    }
}
