//! Analytic inverse kinematics of ortho-parallel arms with a spherical wrist (OPW).
//!
//! Brandstötter, Angerer, Hofbaur, "An analytical solution of the inverse kinematics problem of
//! industrial serial manipulators with an ortho-parallel basis and a spherical wrist", Austrian
//! Robotics Workshop 2014. Seven lengths describe the arm: `c1` the shoulder height, `a1` the
//! shoulder's offset from the a1 axis, `b` a lateral offset, `c2` the upper arm, `a2` and `c3`
//! the forearm's offset and length to the wrist centre, `c4` the wrist centre to the flange
//! face. In the model's own angles `theta`, all zero points the arm straight up; the robot's
//! joint values are `joint = (theta + offset) * sign` (offsets and signs from the setup file).
//!
//! The solution is `base_from_tool0`: the flange-face frame whose z points out of the flange
//! (ROS-Industrial's `tool0`), in the arm's base frame.

use serde::Deserialize;

use crate::math::{DMat3, DPose3, DQuat, DVec3};

/// The six arm joint values (radians), a1 first.
pub type ArmJoints = [f64; 6];

/// Below this `|sin theta5|` the wrist counts as singular (a4 and a6 turn about one axis).
pub const WRIST_SINGULARITY: f64 = 1e-6;

/// OPW parameters of an arm, as in the setup file's `[opw]` table (metres, radians).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpwParameters {
    /// Shoulder offset from the a1 axis, along the arm.
    pub a1: f64,
    /// Forearm offset (elbow to wrist, perpendicular to `c3`).
    pub a2: f64,
    /// Lateral offset of the shoulder.
    pub b: f64,
    /// Shoulder height above the base.
    pub c1: f64,
    /// Upper-arm length.
    pub c2: f64,
    /// Forearm length to the wrist centre.
    pub c3: f64,
    /// Wrist centre to the flange face.
    pub c4: f64,
    /// Joint offsets: `joint = (theta + offset) * sign`.
    pub offsets: [f64; 6],
    /// Joint signs, each +1 or -1.
    pub sign_corrections: [i8; 6],
}

/// Why the position part has no solution: the wrist centre is out of the arm's reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutOfReach {
    /// The wrist centre's distance from the nearer shoulder position, metres.
    pub distance_m: f64,
    /// The shortest such distance the elbow allows, metres.
    pub min_reach_m: f64,
    /// The longest, metres (arm stretched).
    pub reach_m: f64,
}

impl OpwParameters {
    /// The KUKA KR 5 arc values of shared/FACTS.md section 1 (for tests and examples; the
    /// program reads them from the setup file).
    pub fn kr5_arc() -> Self {
        OpwParameters {
            a1: 0.180,
            a2: -0.120,
            b: 0.0,
            c1: 0.400,
            c2: 0.600,
            c3: 0.620,
            c4: 0.115,
            offsets: [0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
            sign_corrections: [-1, 1, 1, -1, 1, -1],
        }
    }

    /// Problems with the values, as (field, reason), or `None` when usable.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        let lengths = [
            ("a1", self.a1),
            ("a2", self.a2),
            ("b", self.b),
            ("c1", self.c1),
            ("c2", self.c2),
            ("c3", self.c3),
            ("c4", self.c4),
        ];
        for (name, v) in lengths {
            if !v.is_finite() {
                return Some((name, format!("must be a finite length in metres, got {v}")));
            }
        }
        if self.c2 <= 0.0 {
            return Some(("c2", format!("the upper arm must have a positive length, got {}", self.c2)));
        }
        if self.forearm_m() <= 0.0 {
            return Some(("c3", "the forearm (a2, c3) must have a positive length".into()));
        }
        if let Some(o) = self.offsets.iter().find(|o| !o.is_finite()) {
            return Some(("offsets", format!("must be finite radians, got {o}")));
        }
        if let Some(s) = self.sign_corrections.iter().find(|s| s.abs() != 1) {
            return Some(("sign_corrections", format!("each must be 1 or -1, got {s}")));
        }
        None
    }

    /// The elbow-to-wrist-centre distance `sqrt(a2^2 + c3^2)`.
    pub fn forearm_m(&self) -> f64 {
        self.a2.hypot(self.c3)
    }

    fn sign(&self, i: usize) -> f64 {
        f64::from(self.sign_corrections[i])
    }

    /// Model angles from joint values.
    pub fn theta_from_joints(&self, q: &ArmJoints) -> [f64; 6] {
        std::array::from_fn(|i| q[i] * self.sign(i) - self.offsets[i])
    }

    /// Joint values from model angles.
    pub fn joints_from_theta(&self, theta: &[f64; 6]) -> ArmJoints {
        std::array::from_fn(|i| (theta[i] + self.offsets[i]) * self.sign(i))
    }

    /// `base_from_tool0` for joint values `q` (closed form; agrees with the URDF's chain when
    /// the parameters match it, which [`Robot::load`](super::Robot::load) checks).
    pub fn forward(&self, q: &ArmJoints) -> DPose3 {
        let t = self.theta_from_joints(q);
        let (psi3, k) = (self.a2.atan2(self.c3), self.forearm_m());
        let (s1, c1) = t[0].sin_cos();
        let cx1 = self.c2 * t[1].sin() + k * (t[1] + t[2] + psi3).sin() + self.a1;
        let cz1 = self.c2 * t[1].cos() + k * (t[1] + t[2] + psi3).cos();
        let centre = DVec3::new(cx1 * c1 - self.b * s1, cx1 * s1 + self.b * c1, cz1 + self.c1);
        let r = arm_rotation(t[0], t[1] + t[2]) * wrist_rotation(t[3], t[4], t[5]);
        DPose3::from_parts(centre + self.c4 * r.z_axis, DQuat::from_mat3(&r).normalize())
    }

    /// The wrist centre of a `base_from_tool0` pose: `c4` back along its z axis.
    pub fn wrist_centre(&self, base_from_tool0: &DPose3) -> DVec3 {
        base_from_tool0.translation - self.c4 * (base_from_tool0.rotation * DVec3::Z)
    }

    /// All solutions (up to 8) for `base_from_tool0`, as joint values wrapped into (-pi, pi],
    /// without joint limits. At a wrist singularity (`|sin theta5| <` [`WRIST_SINGULARITY`])
    /// only a4 + a6 (or their difference) is determined; a4's model angle is then set to
    /// `wrist_hint_theta4` and a6 takes the rest.
    ///
    /// Returns [`OutOfReach`] when the wrist centre is beyond the arm on both shoulder sides.
    pub fn inverse(&self, base_from_tool0: &DPose3, wrist_hint_theta4: f64) -> Result<Vec<ArmJoints>, OutOfReach> {
        let rot = DMat3::from_quat(base_from_tool0.rotation.normalize());
        let c = self.wrist_centre(base_from_tool0);
        let k = self.forearm_m();
        let psi3 = self.a2.atan2(self.c3);
        let rho2 = c.x * c.x + c.y * c.y;
        let lateral = (rho2 - self.b * self.b).max(0.0).sqrt();
        let phi = c.y.atan2(c.x);
        let dz = c.z - self.c1;
        // Shoulder turned towards the wrist centre (x' = +lateral) or away from it (x' = -lateral).
        let branches =
            [(phi - self.b.atan2(lateral), lateral), (phi + self.b.atan2(lateral) - std::f64::consts::PI, -lateral)];
        let mut out = Vec::with_capacity(8);
        for (theta1, x_prime) in branches {
            let h = x_prime - self.a1;
            let s2 = h * h + dz * dz;
            let cos_elbow = (s2 - self.c2 * self.c2 - k * k) / (2.0 * self.c2 * k);
            if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&cos_elbow) {
                continue;
            }
            let elbow = cos_elbow.clamp(-1.0, 1.0).acos();
            for gamma in [elbow, -elbow] {
                // gamma = theta3 + psi3; the planar two-link arm then fixes theta2.
                let theta3 = gamma - psi3;
                let (u, v) = (self.c2 + k * gamma.cos(), k * gamma.sin());
                let theta2 = h.atan2(dz) - v.atan2(u);
                let r_ce = arm_rotation(theta1, theta2 + theta3).transpose() * rot;
                for (theta4, theta5, theta6) in wrist_solutions(&r_ce, wrist_hint_theta4) {
                    let theta = [theta1, theta2, theta3, theta4, theta5, theta6];
                    let q = self.joints_from_theta(&theta).map(wrap_pi);
                    if !out.iter().any(|s: &ArmJoints| max_abs_diff(s, &q) < 1e-9) {
                        out.push(q);
                    }
                }
                if elbow == 0.0 {
                    break; // stretched or folded: one elbow solution
                }
            }
        }
        if out.is_empty() {
            let h = lateral - self.a1;
            return Err(OutOfReach { distance_m: h.hypot(dz), min_reach_m: (self.c2 - k).abs(), reach_m: self.c2 + k });
        }
        Ok(out)
    }
}

/// The rotation of the arm up to the wrist (`R_0c` of the paper) for theta1 and theta2 + theta3.
fn arm_rotation(theta1: f64, theta23: f64) -> DMat3 {
    DMat3::from_rotation_z(theta1) * DMat3::from_rotation_y(theta23)
}

/// The spherical wrist's rotation (`R_ce`): z-y-z Euler angles theta4, theta5, theta6.
fn wrist_rotation(theta4: f64, theta5: f64, theta6: f64) -> DMat3 {
    DMat3::from_rotation_z(theta4) * DMat3::from_rotation_y(theta5) * DMat3::from_rotation_z(theta6)
}

/// The two z-y-z decompositions of `r` (one at a singularity, with theta4 = `hint`).
fn wrist_solutions(r: &DMat3, hint: f64) -> Vec<(f64, f64, f64)> {
    // glam matrices are column-major: r.col(j)[i] is entry (i, j).
    let e = |i: usize, j: usize| r.col(j)[i];
    let sin5 = e(0, 2).hypot(e(1, 2));
    if sin5 < WRIST_SINGULARITY {
        if e(2, 2) > 0.0 {
            // Rz(theta4 + theta6): theta5 = 0.
            let sum = e(1, 0).atan2(e(0, 0));
            vec![(hint, 0.0, sum - hint)]
        } else {
            // Rz(theta4) Ry(pi) Rz(theta6) = Rz(theta4 - theta6) Ry(pi).
            let diff = (-e(1, 0)).atan2(-e(0, 0));
            vec![(hint, std::f64::consts::PI, hint - diff)]
        }
    } else {
        let theta5 = sin5.atan2(e(2, 2));
        let theta4 = e(1, 2).atan2(e(0, 2));
        let theta6 = e(2, 1).atan2(-e(2, 0));
        let pi = std::f64::consts::PI;
        vec![(theta4, theta5, theta6), (theta4 + pi, -theta5, theta6 + pi)]
    }
}

/// `angle` wrapped into (-pi, pi].
pub fn wrap_pi(angle: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let a = angle.rem_euclid(tau);
    if a > std::f64::consts::PI { a - tau } else { a }
}

fn max_abs_diff(a: &ArmJoints, b: &ArmJoints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rotation_angle_between;

    fn close(a: &DPose3, b: &DPose3) -> (f64, f64) {
        ((a.translation - b.translation).length(), rotation_angle_between(a.rotation, b.rotation))
    }

    #[test]
    fn zero_pose_is_the_facts_flange() {
        let p = OpwParameters::kr5_arc().forward(&[0.0; 6]);
        assert!((p.translation - DVec3::new(1.515, 0.0, 0.520)).length() < 1e-12);
        // tool0 z along +x, x down.
        assert!((p.rotation * DVec3::Z - DVec3::X).length() < 1e-12);
        assert!((p.rotation * DVec3::X + DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn every_solution_reproduces_the_pose_and_the_original_is_among_them() {
        let opw = OpwParameters::kr5_arc();
        let q: ArmJoints = [0.3, -1.1, 0.9, 0.4, -0.8, 1.2];
        let pose = opw.forward(&q);
        let sols = opw.inverse(&pose, 0.0).unwrap();
        // Two elbows times two wrists on the near shoulder side; the far side is out of reach.
        assert_eq!(sols.len(), 4);
        for s in &sols {
            let (dp, dr) = close(&opw.forward(s), &pose);
            assert!(dp < 1e-9 && dr < 1e-9, "{s:?}: {dp} m, {dr} rad");
        }
        assert!(sols.iter().any(|s| max_abs_diff(s, &q) < 1e-9));
    }

    #[test]
    fn wrist_centre_near_the_base_has_all_eight_solutions() {
        let opw = OpwParameters::kr5_arc();
        // Upper arm up, forearm folded forward and down: the wrist centre is near the a1 axis,
        // so the arm can also reach it turned round (a1 + 180 deg) over its shoulder.
        let q: ArmJoints = [0.2, -1.4, 1.9, 0.4, 0.8, -0.6];
        let pose = opw.forward(&q);
        let sols = opw.inverse(&pose, 0.0).unwrap();
        assert_eq!(sols.len(), 8, "{sols:?}");
        for s in &sols {
            let (dp, dr) = close(&opw.forward(s), &pose);
            assert!(dp < 1e-9 && dr < 1e-9, "{s:?}: {dp} m, {dr} rad");
        }
    }

    #[test]
    fn singular_wrist_uses_the_hint() {
        let opw = OpwParameters::kr5_arc();
        let q: ArmJoints = [0.2, -0.9, 1.0, 0.5, 0.0, -0.3];
        let pose = opw.forward(&q);
        let hint = opw.theta_from_joints(&q)[3];
        let sols = opw.inverse(&pose, hint).unwrap();
        for s in &sols {
            let (dp, dr) = close(&opw.forward(s), &pose);
            assert!(dp < 1e-9 && dr < 1e-9, "{s:?}: {dp} m, {dr} rad");
        }
        assert!(sols.iter().any(|s| max_abs_diff(s, &q) < 1e-9), "{sols:?}");
    }

    #[test]
    fn too_far_is_out_of_reach_with_numbers() {
        let opw = OpwParameters::kr5_arc();
        let pose = DPose3::from_translation(DVec3::new(2.0, 0.0, 0.5));
        let e = opw.inverse(&pose, 0.0).unwrap_err();
        assert!((e.reach_m - (0.6 + 0.12f64.hypot(0.62))).abs() < 1e-12);
        assert!(e.distance_m > e.reach_m);
    }
}
