//! Straight-line tool motion (approach, lift): a Cartesian path, solved into arm waypoints and
//! timed within the tool's and the joints' speed limits.

use super::ik::{ArmIk, IkError};
use super::opw::ArmJoints;
use super::trajectory::Profile;
use crate::math::{DPose3, rotation_angle_between};

/// A straight line of a tool frame from `start` to `goal`: the position moves on the segment,
/// the orientation turns about one axis (slerp), both in proportion to the path fraction `s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianPath {
    /// `base_from_tool` at `s = 0`.
    pub start: DPose3,
    /// `base_from_tool` at `s = 1`.
    pub goal: DPose3,
}

impl CartesianPath {
    /// The path from `start` to `goal`.
    pub fn new(start: DPose3, goal: DPose3) -> Self {
        CartesianPath { start, goal }
    }

    /// The tool pose at path fraction `s` (clamped to [0, 1]).
    pub fn pose_at(&self, s: f64) -> DPose3 {
        let s = s.clamp(0.0, 1.0);
        DPose3::from_parts(
            self.start.translation.lerp(self.goal.translation, s),
            self.start.rotation.slerp(self.goal.rotation, s).normalize(),
        )
    }

    /// The distance the tool travels, metres.
    pub fn length_m(&self) -> f64 {
        (self.goal.translation - self.start.translation).length()
    }

    /// The angle the tool turns, radians.
    pub fn angle_rad(&self) -> f64 {
        rotation_angle_between(self.start.rotation, self.goal.rotation)
    }

    /// The number of equal steps so that none is longer than `max_step_m` or turns more than
    /// `max_step_rad` (at least 1).
    pub fn steps(&self, max_step_m: f64, max_step_rad: f64) -> usize {
        let n = (self.length_m() / max_step_m).max(self.angle_rad() / max_step_rad).ceil();
        if n.is_finite() { (n as usize).max(1) } else { 1 }
    }
}

/// Options of [`CartesianMotion::plan`]; see each field for its default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianOptions {
    /// Longest step between IK waypoints, metres (default: 0.005).
    pub max_step_m: f64,
    /// Largest turn between IK waypoints, radians (default: 0.02).
    pub max_step_rad: f64,
    /// Top tool speed, m/s (default: 0.10, the VGN approach speed of FACTS section 6).
    pub max_speed_m_s: f64,
    /// Top tool turning speed, rad/s (default: 0.5).
    pub max_angular_speed_rad_s: f64,
    /// Fraction of each joint's velocity limit the motion may use (default: 0.5).
    pub joint_speed_scale: f64,
    /// Largest joint change between neighbouring waypoints before the motion counts as a jump
    /// to another IK branch, radians (default: 0.2).
    pub max_joint_step_rad: f64,
    /// Time scaling along the path (default: [`Profile::default`]).
    pub profile: Profile,
}

impl Default for CartesianOptions {
    fn default() -> Self {
        CartesianOptions {
            max_step_m: 0.005,
            max_step_rad: 0.02,
            max_speed_m_s: 0.10,
            max_angular_speed_rad_s: 0.5,
            joint_speed_scale: 0.5,
            max_joint_step_rad: 0.2,
            profile: Profile::default(),
        }
    }
}

/// Why a straight-line motion cannot be followed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CartesianError {
    /// A pose on the line has no IK solution within limits.
    #[error("no IK solution at {s:.3} of the straight line: {error}")]
    Ik {
        /// The path fraction.
        s: f64,
        /// The IK's reason.
        error: IkError,
    },
    /// Following the line would need a joint to jump (a singularity or a branch change).
    #[error("joint {joint} would jump {jump_rad:.3} rad at {s:.3} of the straight line")]
    JointJump {
        /// The path fraction.
        s: f64,
        /// The joint's name.
        joint: String,
        /// The jump, radians.
        jump_rad: f64,
    },
}

/// A straight-line tool motion solved into arm configurations at equal path steps, and timed.
#[derive(Clone, Debug, PartialEq)]
pub struct CartesianMotion {
    /// The tool's path.
    pub path: CartesianPath,
    /// Arm configurations at `s = k / (len - 1)`, the first nearest the start configuration.
    pub waypoints: Vec<ArmJoints>,
    /// The duration, seconds: the slowest of the tool speed, turning speed and joint limits.
    pub duration_s: f64,
    /// The time scaling along the path.
    pub profile: Profile,
}

impl CartesianMotion {
    /// Solves `path` (poses of a tool fixed at `tool0_from_tool`) into waypoints, each the IK
    /// solution nearest the previous one, starting from `start`, and times it.
    pub fn plan(
        ik: &ArmIk,
        path: &CartesianPath,
        tool0_from_tool: &DPose3,
        start: &ArmJoints,
        options: &CartesianOptions,
    ) -> Result<CartesianMotion, CartesianError> {
        let n = path.steps(options.max_step_m, options.max_step_rad);
        let tool_from_tool0 = tool0_from_tool.inverse();
        let mut waypoints = Vec::with_capacity(n + 1);
        let mut previous = *start;
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let base_from_tool0 = path.pose_at(s) * tool_from_tool0;
            let q = ik.solve_nearest(&base_from_tool0, &previous).map_err(|error| CartesianError::Ik { s, error })?;
            if k > 0 {
                for i in 0..6 {
                    let jump_rad = (q[i] - previous[i]).abs();
                    if jump_rad > options.max_joint_step_rad {
                        return Err(CartesianError::JointJump { s, joint: ik.joint_names[i].clone(), jump_rad });
                    }
                }
            }
            waypoints.push(q);
            previous = q;
        }
        // Duration: the tool's speed limits at the profile's peak, then each joint's on the
        // steepest waypoint step (joint speed = dq/ds * ds/dt, ds/dt at most peak / T).
        let peak = options.profile.peak_velocity();
        let mut duration_s =
            (path.length_m() / options.max_speed_m_s).max(path.angle_rad() / options.max_angular_speed_rad_s) * peak;
        for w in waypoints.windows(2) {
            for ((a, b), limit) in w[0].iter().zip(&w[1]).zip(&ik.limits) {
                let dq_ds = (b - a).abs() * n as f64;
                duration_s = duration_s.max(dq_ds * peak / (limit.velocity * options.joint_speed_scale));
            }
        }
        Ok(CartesianMotion { path: *path, waypoints, duration_s, profile: options.profile })
    }

    /// The path fraction at time `t_s`.
    pub fn s_at(&self, t_s: f64) -> f64 {
        if self.duration_s > 0.0 { self.profile.position(t_s / self.duration_s) } else { 1.0 }
    }

    /// The arm configuration at time `t_s`: the waypoints interpolated linearly in `s`.
    pub fn arm_at(&self, t_s: f64) -> ArmJoints {
        let n = self.waypoints.len() - 1;
        if n == 0 {
            return self.waypoints[0];
        }
        let x = self.s_at(t_s) * n as f64;
        let k = (x.floor() as usize).min(n - 1);
        let f = x - k as f64;
        let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
        std::array::from_fn(|i| a[i] + (b[i] - a[i]) * f)
    }

    /// The tool pose the path prescribes at time `t_s`.
    pub fn tool_at(&self, t_s: f64) -> DPose3 {
        self.path.pose_at(self.s_at(t_s))
    }
}
