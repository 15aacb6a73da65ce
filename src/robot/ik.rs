//! Inverse kinematics of the arm within its joint limits: all solutions, or the nearest one.

use super::joint::JointLimits;
use super::opw::{ArmJoints, OpwParameters};
use crate::math::DPose3;

/// Slack on joint limits when filtering solutions, radians (rounding of the analytic solution).
pub const LIMIT_TOLERANCE_RAD: f64 = 1e-9;

/// Why the inverse kinematics found no configuration, with the numbers a judge reports.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The wrist centre lies beyond (or inside) what the arm can reach, whatever the limits.
    #[error(
        "unreachable: the wrist centre is {distance_m:.3} m from the shoulder, the arm reaches {min_reach_m:.3} to {reach_m:.3} m"
    )]
    Unreachable {
        /// The wrist centre's distance from the shoulder (a2 axis, on the side facing it), m.
        distance_m: f64,
        /// The nearest the wrist centre can come to the shoulder, m.
        min_reach_m: f64,
        /// The farthest it can go, m.
        reach_m: f64,
    },
    /// Solutions exist, but each has a joint outside its limits; the numbers are those of the
    /// candidate that violates its limits least (its worst joint).
    #[error(
        "outside joint limits: best of {solutions} solutions needs {joint} = {value_rad:.4} rad, limits {lower_rad:.4} to {upper_rad:.4}"
    )]
    OutsideLimits {
        /// The joint's name.
        joint: String,
        /// The value it would need, rad.
        value_rad: f64,
        /// Its lower limit, rad.
        lower_rad: f64,
        /// Its upper limit, rad.
        upper_rad: f64,
        /// How many solutions ignoring limits there were.
        solutions: usize,
    },
    /// The pose holds NaN or infinite numbers.
    #[error("the target pose is not finite")]
    NonFinite,
}

/// The arm's analytic inverse kinematics with its joint limits.
///
/// Takes `base_from_tool0` (the arm's base frame to the `tool0` flange frame, z out of the
/// flange); [`Robot::tool0_for_tcp`](super::Robot::tool0_for_tcp) converts a grasp's
/// `base_from_tcp`. For joints whose range exceeds a full turn (a4 and a6 at ±350 deg),
/// `value ± 2 pi` is a distinct configuration and is returned too when within limits.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmIk {
    /// The OPW parameters.
    pub opw: OpwParameters,
    /// The six arm joints' names, a1 first.
    pub joint_names: [String; 6],
    /// Their limits (radians, rad/s).
    pub limits: [JointLimits; 6],
}

impl ArmIk {
    /// Every configuration within limits that puts tool0 at `base_from_tool0`, in no particular
    /// order (at most 8 times the wrap-around variants of a4 and a6).
    pub fn solve_all(&self, base_from_tool0: &DPose3) -> Result<Vec<ArmJoints>, IkError> {
        let raw = self.raw(base_from_tool0, 0.0)?;
        let mut out = Vec::new();
        for q in &raw {
            self.push_variants(q, &mut out);
        }
        if out.is_empty() {
            return Err(self.outside_limits(&raw));
        }
        Ok(out)
    }

    /// The configuration within limits nearest `current` (by [`ArmIk::motion_time_s`], ties
    /// broken by the Euclidean joint distance) that puts tool0 at `base_from_tool0`.
    ///
    /// At a wrist singularity a4 keeps its current value and a6 takes the rest.
    pub fn solve_nearest(&self, base_from_tool0: &DPose3, current: &ArmJoints) -> Result<ArmJoints, IkError> {
        let hint = self.opw.theta_from_joints(current)[3];
        let raw = self.raw(base_from_tool0, hint)?;
        let mut best: Option<(f64, ArmJoints)> = None;
        let mut variants = Vec::new();
        for q in &raw {
            variants.clear();
            self.push_variants(q, &mut variants);
            for v in &variants {
                let cost = self.cost(current, v);
                if best.is_none_or(|(c, _)| cost < c) {
                    best = Some((cost, *v));
                }
            }
        }
        best.map(|(_, q)| q).ok_or_else(|| self.outside_limits(&raw))
    }

    /// Whether every joint of `q` is within its limits (with [`LIMIT_TOLERANCE_RAD`]).
    pub fn within_limits(&self, q: &ArmJoints) -> bool {
        q.iter().zip(&self.limits).all(|(v, l)| l.contains(*v, LIMIT_TOLERANCE_RAD))
    }

    /// The time a synchronous joint move from `a` to `b` takes at full joint speed: the largest
    /// `|b_i - a_i| / velocity_i`, seconds. The nearest-solution measure.
    pub fn motion_time_s(&self, a: &ArmJoints, b: &ArmJoints) -> f64 {
        (0..6).map(|i| (b[i] - a[i]).abs() / self.limits[i].velocity).fold(0.0, f64::max)
    }

    fn cost(&self, a: &ArmJoints, b: &ArmJoints) -> f64 {
        let euclid: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
        self.motion_time_s(a, b) + 1e-6 * euclid
    }

    fn raw(&self, base_from_tool0: &DPose3, hint: f64) -> Result<Vec<ArmJoints>, IkError> {
        if !base_from_tool0.is_finite() {
            return Err(IkError::NonFinite);
        }
        self.opw.inverse(base_from_tool0, hint).map_err(|e| IkError::Unreachable {
            distance_m: e.distance_m,
            min_reach_m: e.min_reach_m,
            reach_m: e.reach_m,
        })
    }

    /// The values `v + 2 pi k` of each joint that lie within its limits.
    fn joint_variants(&self, i: usize, v: f64) -> Vec<f64> {
        let l = &self.limits[i];
        let tau = std::f64::consts::TAU;
        (-2..=2).map(|k| v + tau * f64::from(k)).filter(|x| l.contains(*x, LIMIT_TOLERANCE_RAD)).collect()
    }

    fn push_variants(&self, q: &ArmJoints, out: &mut Vec<ArmJoints>) {
        let per_joint: Vec<Vec<f64>> = (0..6).map(|i| self.joint_variants(i, q[i])).collect();
        if per_joint.iter().any(Vec::is_empty) {
            return;
        }
        let mut idx = [0usize; 6];
        loop {
            // Values within the tolerance of a limit are put on it, so that callers see limits kept.
            out.push(std::array::from_fn(|i| self.limits[i].clamp(per_joint[i][idx[i]])));
            // Odometer over the per-joint choices.
            let mut i = 0;
            while i < 6 {
                idx[i] += 1;
                if idx[i] < per_joint[i].len() {
                    break;
                }
                idx[i] = 0;
                i += 1;
            }
            if i == 6 {
                break;
            }
        }
    }

    /// The error for solutions that all break limits: the candidate with the least total
    /// violation (each joint moved by 2 pi k as far as that helps), reported at its worst joint.
    fn outside_limits(&self, raw: &[ArmJoints]) -> IkError {
        let tau = std::f64::consts::TAU;
        let violation = |l: &JointLimits, x: f64| (l.lower - x).max(x - l.upper).max(0.0);
        let mut best: Option<(f64, usize, f64)> = None;
        for q in raw {
            let mut total = 0.0;
            let mut worst = (0usize, 0.0f64, -1.0f64);
            for (i, l) in self.limits.iter().enumerate() {
                let x = (-2..=2)
                    .map(|k| q[i] + tau * f64::from(k))
                    .min_by(|a, b| violation(l, *a).total_cmp(&violation(l, *b)).then(a.abs().total_cmp(&b.abs())))
                    .expect("five candidates");
                let v = violation(l, x);
                total += v;
                if v > worst.2 {
                    worst = (i, x, v);
                }
            }
            if best.is_none_or(|(t, _, _)| total < t) {
                best = Some((total, worst.0, worst.1));
            }
        }
        let (_, joint, value_rad) = best.expect("raw solutions are never empty here");
        let l = &self.limits[joint];
        IkError::OutsideLimits {
            joint: self.joint_names[joint].clone(),
            value_rad,
            lower_rad: l.lower,
            upper_rad: l.upper,
            solutions: raw.len(),
        }
    }
}
