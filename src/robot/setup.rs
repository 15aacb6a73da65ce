//! The robot setup file: which URDFs make the robot, where the gripper mounts, the OPW
//! parameters and the names of joints and frames (for example `assets/robots/kr5_ag95.toml`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::opw::OpwParameters;
use crate::error::{InputError, parse_toml, read_text};

/// The contents of a robot setup TOML file. Unknown keys are errors.
///
/// ```toml
/// arm_urdf = "kr5_arc.urdf"
/// gripper_urdf = "ag95_gripper.urdf"
/// arm_joints = ["a1", "a2", "a3", "a4", "a5", "a6"]
/// finger_joints = ["finger_left_joint", "finger_right_joint"]
/// finger_pads = ["left_pad", "right_pad"]
/// [mount]
/// link = "tool0"
/// [opw]
/// a1 = 0.180
/// a2 = -0.120
/// b = 0.0
/// c1 = 0.400
/// c2 = 0.600
/// c3 = 0.620
/// c4 = 0.115
/// offsets = [0.0, -1.5707963267948966, 0.0, 0.0, 0.0, 0.0]
/// sign_corrections = [-1, 1, 1, -1, 1, -1]
/// ```
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSetup {
    /// The arm's URDF, relative to the setup file. Its root link is the robot's base frame.
    pub arm_urdf: PathBuf,
    /// The gripper's URDF, relative to the setup file. Its root link is fixed to the mount.
    pub gripper_urdf: PathBuf,
    /// The six arm joints, base to wrist: the first six entries of every joint vector.
    pub arm_joints: [String; 6],
    /// The gripper's finger joints: the joint vector's entries after the arm's.
    pub finger_joints: Vec<String>,
    /// The fingertip pad of each finger: the name of a `<collision>` element of the finger
    /// joint's child link, in `finger_joints` order (the contact surfaces a grasp is judged by).
    pub finger_pads: Vec<String>,
    /// Where the gripper mounts.
    pub mount: Mount,
    /// The arm's OPW parameters; they solve for the frame named `tool0_frame`.
    pub opw: OpwParameters,
    /// The flange face (default: `"flange"`).
    #[serde(default = "default_flange")]
    pub flange_frame: String,
    /// The frame the OPW parameters solve for, z out of the flange (default: `"tool0"`).
    #[serde(default = "default_tool0")]
    pub tool0_frame: String,
    /// The grasp centre between the fingertips (default: `"tcp"`).
    #[serde(default = "default_tcp")]
    pub tcp_frame: String,
    /// The eye-in-hand camera's optical frame (default: `"camera_color_optical_frame"`).
    #[serde(default = "default_camera")]
    pub camera_frame: String,
}

/// Where and how the gripper's root link is fixed to the arm.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// The arm link the gripper is fixed to (required; the KR5 setup uses `tool0`).
    pub link: String,
    /// Translation of `mount_from_gripper_root`, metres (default: zeros).
    #[serde(default)]
    pub xyz: [f64; 3],
    /// URDF roll-pitch-yaw of `mount_from_gripper_root`, radians (default: zeros).
    #[serde(default)]
    pub rpy: [f64; 3],
}

fn default_flange() -> String {
    "flange".into()
}
fn default_tool0() -> String {
    "tool0".into()
}
fn default_tcp() -> String {
    "tcp".into()
}
fn default_camera() -> String {
    "camera_color_optical_frame".into()
}

impl RobotSetup {
    /// Reads and parses a setup file (without loading the URDFs it names).
    pub fn read(path: &Path) -> Result<RobotSetup, InputError> {
        let setup: RobotSetup = parse_toml(path, &read_text(path)?)?;
        if let Some((field, reason)) = setup.opw.problem() {
            return Err(InputError::new(path, format!("opw.{field}"), reason));
        }
        if !setup.mount.xyz.iter().chain(&setup.mount.rpy).all(|v| v.is_finite()) {
            return Err(InputError::new(path, "mount", "xyz and rpy must be finite"));
        }
        Ok(setup)
    }

    /// A path of the file, resolved against the setup file's folder.
    pub fn resolve(setup_path: &Path, relative: &Path) -> PathBuf {
        setup_path.parent().unwrap_or(Path::new("")).join(relative)
    }
}
