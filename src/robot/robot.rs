//! The assembled robot: arm and gripper as one tree, with its kinematics, named frames and IK.

use std::path::{Path, PathBuf};

use super::ik::{ArmIk, IkError};
use super::joint::{JointKind, JointLimits};
use super::kinematics::{Chain, Kinematics};
use super::model::RobotModel;
use super::opw::ArmJoints;
use super::setup::RobotSetup;
use super::urdf::load_urdf;
use crate::error::InputError;
use crate::math::{DPose3, pose_from_xyz_rpy, rotation_angle_between};

/// The number of arm joints (the OPW arm), the first entries of every joint vector.
pub const ARM_DOF: usize = 6;

/// The arm with its gripper, loaded from a setup file ([`RobotSetup`]) and its two URDFs.
///
/// Joint vectors (`q: &[f64]`) hold the setup's `arm_joints` then its `finger_joints`; for
/// the KR5 setup `[a1, a2, a3, a4, a5, a6, finger_left_joint, finger_right_joint]` (radians,
/// then metres of opening per finger, 0 = closed). Poses are in the arm's base frame (its URDF
/// root, `base_link`), named `base_from_<frame>`.
///
/// ```
/// use graspbench::robot::Robot;
/// let robot = Robot::load(std::path::Path::new("assets/robots/kr5_ag95.toml")).unwrap();
/// let frames = robot.frames(&[0.0; 6]);
/// assert!((frames.base_from_flange.translation.x - 1.515).abs() < 1e-9);
/// let q = [0.1, -0.5, 0.8, 0.2, 0.6, 0.3];
/// let target = robot.frames(&q).base_from_tcp;
/// let solved = robot.solve_tcp_nearest(&target, &[0.0, -0.4, 0.7, 0.0, 0.5, 0.0]).unwrap();
/// assert!(solved.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9));
/// ```
#[derive(Clone, Debug)]
pub struct Robot {
    /// The setup file as read.
    pub setup: RobotSetup,
    /// Where the setup file is.
    pub setup_path: PathBuf,
    /// Arm and gripper as one tree (the gripper's root fixed to the mount link).
    pub model: RobotModel,
    /// Forward kinematics over the joint vector.
    pub kinematics: Kinematics,
    /// The arm's inverse kinematics, for `base_from_tool0`.
    pub ik: ArmIk,
    tool0_chain: Chain,
    pads: Vec<Pad>,
    gripper_links: Vec<bool>,
    tool0_from_flange: DPose3,
    tool0_from_tcp: DPose3,
    tool0_from_camera: DPose3,
}

/// A finger's fingertip pad: one collision shape of the finger's link.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pad {
    /// The finger joint's name.
    pub finger_joint: String,
    /// The finger link (an index into the model's links).
    pub link: usize,
    /// The pad (an index into that link's collisions).
    pub collision: usize,
}

/// The named frames of the tool, for one arm configuration, in the arm's base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolFrames {
    /// The flange face (x out of the flange).
    pub base_from_flange: DPose3,
    /// tool0 (z out of the flange): the frame IK solves for and the gripper mounts on.
    pub base_from_tool0: DPose3,
    /// The grasp centre between the fingertips.
    pub base_from_tcp: DPose3,
    /// The camera's optical frame (z forward, x right, y down).
    pub base_from_camera: DPose3,
}

impl Robot {
    /// Loads a setup file and the URDFs it names, joins them and checks that the OPW
    /// parameters reproduce the arm URDF's kinematics (to 1 micrometre and 1 microradian).
    ///
    /// Errors name the file and field at fault: the setup (`mount.link`, `arm_joints[2]`,
    /// `tcp_frame`, `opw`, ...) or a URDF (`joint a3: limit`, ...).
    pub fn load(setup_path: &Path) -> Result<Robot, InputError> {
        let setup = RobotSetup::read(setup_path)?;
        let arm = load_urdf(&RobotSetup::resolve(setup_path, &setup.arm_urdf))?;
        let gripper = load_urdf(&RobotSetup::resolve(setup_path, &setup.gripper_urdf))?;
        let err = |field: String, reason: String| InputError::new(setup_path, field, reason);

        if arm.link_index(&setup.mount.link).is_none() {
            return Err(err(
                "mount.link".into(),
                format!("link '{}' is not in the arm URDF {}", setup.mount.link, arm.source.display()),
            ));
        }
        let mount = pose_from_xyz_rpy(setup.mount.xyz, setup.mount.rpy);
        let joint_name = format!("{}-{}", setup.mount.link, gripper.root);
        let model = arm.attach(&gripper, &setup.mount.link, mount, &joint_name)?;

        for (i, name) in setup.arm_joints.iter().enumerate() {
            let field = format!("arm_joints[{i}]");
            match arm.joint(name) {
                None => return Err(err(field, format!("joint '{name}' is not in the arm URDF"))),
                Some(j) if j.kind != JointKind::Revolute && j.kind != JointKind::Continuous => {
                    return Err(err(field, format!("joint '{name}' is {:?}; arm joints must be revolute", j.kind)));
                }
                Some(_) => {}
            }
        }
        for (i, name) in setup.finger_joints.iter().enumerate() {
            let field = format!("finger_joints[{i}]");
            match gripper.joint(name) {
                None => return Err(err(field, format!("joint '{name}' is not in the gripper URDF"))),
                Some(j) if !j.kind.is_movable() => return Err(err(field, format!("joint '{name}' is fixed"))),
                Some(_) => {}
            }
        }
        let names: Vec<&str> = setup.arm_joints.iter().chain(setup.finger_joints.iter()).map(String::as_str).collect();
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                let field =
                    if i < ARM_DOF { format!("arm_joints[{i}]") } else { format!("finger_joints[{}]", i - ARM_DOF) };
                return Err(err(field, format!("joint '{name}' is listed twice")));
            }
        }
        let kinematics = Kinematics::new(&model, &names)?;

        if setup.finger_pads.len() != setup.finger_joints.len() {
            return Err(err(
                "finger_pads".into(),
                format!(
                    "expected one pad per finger joint ({}), got {}",
                    setup.finger_joints.len(),
                    setup.finger_pads.len()
                ),
            ));
        }
        let mut pads = Vec::with_capacity(setup.finger_pads.len());
        for (i, (pad, joint)) in setup.finger_pads.iter().zip(&setup.finger_joints).enumerate() {
            let child = &gripper.joint(joint).expect("checked above").child;
            let link = model.link_index(child).expect("validated model");
            let collision = model.links[link].collisions.iter().position(|c| c.name.as_deref() == Some(pad.as_str()));
            let Some(collision) = collision else {
                return Err(err(
                    format!("finger_pads[{i}]"),
                    format!("link '{child}' has no <collision name=\"{pad}\">"),
                ));
            };
            pads.push(Pad { finger_joint: joint.clone(), link, collision });
        }
        let gripper_links = model.links.iter().map(|l| gripper.link_index(&l.name).is_some()).collect();

        let link = |field: &str, name: &str, in_arm: bool| -> Result<usize, InputError> {
            let found = if in_arm { arm.link_index(name).and(model.link_index(name)) } else { model.link_index(name) };
            found.ok_or_else(|| {
                let where_ = if in_arm { "the arm URDF" } else { "the arm or gripper URDF" };
                err(field.into(), format!("link '{name}' is not in {where_}"))
            })
        };
        let tool0 = link("tool0_frame", &setup.tool0_frame, true)?;
        let flange = link("flange_frame", &setup.flange_frame, true)?;
        let tcp = link("tcp_frame", &setup.tcp_frame, false)?;
        let camera = link("camera_frame", &setup.camera_frame, false)?;
        let rigid = |field: &str, to: usize| {
            kinematics.fixed_transform(&model, tool0, to).ok_or_else(|| {
                err(
                    field.into(),
                    format!("must be rigidly attached to '{}' (only fixed joints between)", setup.tool0_frame),
                )
            })
        };
        let tool0_from_flange = rigid("flange_frame", flange)?;
        let tool0_from_tcp = rigid("tcp_frame", tcp)?;
        let tool0_from_camera = rigid("camera_frame", camera)?;

        let limits: [JointLimits; ARM_DOF] = std::array::from_fn(|i| kinematics.limits()[i]);
        let ik = ArmIk { opw: setup.opw, joint_names: setup.arm_joints.clone(), limits };
        let tool0_chain = kinematics.chain(&model, tool0);
        let robot = Robot {
            setup_path: setup_path.to_path_buf(),
            model,
            kinematics,
            ik,
            tool0_chain,
            pads,
            gripper_links,
            tool0_from_flange,
            tool0_from_tcp,
            tool0_from_camera,
            setup,
        };
        robot.check_opw_matches_urdf()?;
        Ok(robot)
    }

    /// The OPW closed form must give the URDF chain's tool0, or the IK would aim elsewhere.
    fn check_opw_matches_urdf(&self) -> Result<(), InputError> {
        let probes: [ArmJoints; 4] = [
            [0.0; 6],
            [0.3, -1.2, 0.8, 0.5, -0.7, 1.1],
            [-1.0, -0.5, 1.5, -2.0, 1.0, -0.4],
            [2.0, -2.5, 0.2, 3.0, 0.3, 2.5],
        ];
        for q in probes {
            let urdf = self.base_from_tool0(&q);
            let opw = self.ik.opw.forward(&q);
            let dp = (urdf.translation - opw.translation).length();
            let dr = rotation_angle_between(urdf.rotation, opw.rotation);
            if dp > 1e-6 || dr > 1e-6 {
                return Err(InputError::new(
                    &self.setup_path,
                    "opw",
                    format!(
                        "the OPW parameters do not reproduce {} of the arm URDF: at q = {q:?} rad they differ by {:.3} mm and {:.4} deg",
                        self.setup.tool0_frame,
                        dp * 1e3,
                        dr.to_degrees()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The fingertip pads, one per finger joint, in joint-vector order.
    pub fn pads(&self) -> &[Pad] {
        &self.pads
    }

    /// Whether link `link` (an index into `self.model.links`) belongs to the gripper (and not
    /// the arm): the gripper's links collide with objects as hands do, the arm's as obstacles.
    pub fn is_gripper_link(&self, link: usize) -> bool {
        self.gripper_links[link]
    }

    /// The length of a joint vector: arm joints plus finger joints.
    pub fn dof(&self) -> usize {
        self.kinematics.dof()
    }

    /// The joint names in joint-vector order.
    pub fn joint_names(&self) -> &[String] {
        self.kinematics.joint_names()
    }

    /// The joint limits in joint-vector order.
    pub fn joint_limits(&self) -> &[JointLimits] {
        self.kinematics.limits()
    }

    /// The finger joints' limits (metres, N, m/s), in joint-vector order.
    pub fn finger_limits(&self) -> &[JointLimits] {
        &self.kinematics.limits()[ARM_DOF..]
    }

    /// The gripper's total stroke: the sum of the finger joints' ranges, metres.
    pub fn gripper_stroke_m(&self) -> f64 {
        self.finger_limits().iter().map(JointLimits::range).sum()
    }

    /// A joint vector from arm values and one opening per finger (metres, 0 = closed).
    ///
    /// # Panics
    /// When `fingers_m` does not have one value per finger joint.
    pub fn joint_vector(&self, arm: &ArmJoints, fingers_m: &[f64]) -> Vec<f64> {
        assert_eq!(fingers_m.len(), self.dof() - ARM_DOF, "one value per finger joint");
        arm.iter().chain(fingers_m).copied().collect()
    }

    /// `base_from_link` of every link, indexed like `self.model.links`.
    pub fn link_poses(&self, q: &[f64]) -> Vec<DPose3> {
        self.kinematics.link_poses(q)
    }

    /// `base_from_link` of the named link (`None` if there is no such link).
    pub fn base_from_link(&self, name: &str, q: &[f64]) -> Option<DPose3> {
        let link = self.model.link_index(name)?;
        Some(self.kinematics.pose(&self.kinematics.chain(&self.model, link), q))
    }

    /// `base_from_tool0` for the arm joints (the fast path: the six arm joints only).
    pub fn base_from_tool0(&self, arm: &ArmJoints) -> DPose3 {
        self.kinematics.pose_partial(&self.tool0_chain, arm)
    }

    /// The flange, tool0, tcp and camera frames for the arm joints (they do not depend on the
    /// fingers).
    pub fn frames(&self, arm: &ArmJoints) -> ToolFrames {
        let base_from_tool0 = self.base_from_tool0(arm);
        ToolFrames {
            base_from_flange: base_from_tool0 * self.tool0_from_flange,
            base_from_tool0,
            base_from_tcp: base_from_tool0 * self.tool0_from_tcp,
            base_from_camera: base_from_tool0 * self.tool0_from_camera,
        }
    }

    /// The flange frame in tool0's frame.
    pub fn tool0_from_flange(&self) -> DPose3 {
        self.tool0_from_flange
    }

    /// The tcp frame in tool0's frame (the mount offset plus the gripper's tcp).
    pub fn tool0_from_tcp(&self) -> DPose3 {
        self.tool0_from_tcp
    }

    /// The camera's optical frame in tool0's frame.
    pub fn tool0_from_camera(&self) -> DPose3 {
        self.tool0_from_camera
    }

    /// The `base_from_tool0` that puts the tcp at `base_from_tcp`: what IK needs for a grasp.
    pub fn tool0_for_tcp(&self, base_from_tcp: &DPose3) -> DPose3 {
        *base_from_tcp * self.tool0_from_tcp.inverse()
    }

    /// All arm configurations within limits for `base_from_tool0` (see [`ArmIk::solve_all`]).
    pub fn solve_ik_all(&self, base_from_tool0: &DPose3) -> Result<Vec<ArmJoints>, IkError> {
        self.ik.solve_all(base_from_tool0)
    }

    /// The arm configuration within limits nearest `current` for `base_from_tool0` (see
    /// [`ArmIk::solve_nearest`]).
    pub fn solve_ik_nearest(&self, base_from_tool0: &DPose3, current: &ArmJoints) -> Result<ArmJoints, IkError> {
        self.ik.solve_nearest(base_from_tool0, current)
    }

    /// The arm configuration within limits nearest `current` that puts the tcp at
    /// `base_from_tcp`.
    pub fn solve_tcp_nearest(&self, base_from_tcp: &DPose3, current: &ArmJoints) -> Result<ArmJoints, IkError> {
        self.ik.solve_nearest(&self.tool0_for_tcp(base_from_tcp), current)
    }
}
