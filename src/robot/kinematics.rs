//! Forward kinematics: the base frame from every link for a vector of actuated joint values.

use super::joint::{JointKind, JointLimits};
use super::model::RobotModel;
use crate::error::InputError;
use crate::math::{DPose3, DQuat, DVec3};

/// Forward kinematics of a [`RobotModel`] for a chosen, ordered set of actuated joints.
///
/// A joint vector `q` holds one value per actuated joint, in the order given to
/// [`Kinematics::new`] (for the KR5 setup: `a1..a6`, then `finger_left_joint`,
/// `finger_right_joint`; see [`Robot`](super::Robot)). Movable joints left out of that list stay
/// at 0. Poses are `base_from_link`, where the base is the model's root link.
///
/// The joint data are copied in, so the struct is self-contained and cheap to evaluate: the
/// full tree is one pass over the joints in parent-before-child order, and a [`Chain`] walks
/// only the joints between the root and one link.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Joints in parent-before-child order.
    steps: Vec<Step>,
    link_count: usize,
    root: usize,
    /// Per model joint, its place in `steps`.
    step_of_joint: Vec<usize>,
    names: Vec<String>,
    limits: Vec<JointLimits>,
    kinds: Vec<JointKind>,
}

#[derive(Clone, Debug)]
struct Step {
    parent_link: usize,
    child_link: usize,
    q_index: Option<usize>,
    kind: JointKind,
    parent_from_joint: DPose3,
    axis: DVec3,
}

impl Step {
    fn parent_from_child(&self, q: &[f64]) -> DPose3 {
        // Entries beyond the end of `q` count as 0 (see `Kinematics::pose_partial`).
        let value = self.q_index.and_then(|i| q.get(i).copied()).unwrap_or(0.0);
        match self.kind {
            JointKind::Fixed => self.parent_from_joint,
            JointKind::Revolute | JointKind::Continuous => {
                if value == 0.0 {
                    self.parent_from_joint
                } else {
                    self.parent_from_joint * DPose3::from_rotation(DQuat::from_axis_angle(self.axis, value))
                }
            }
            JointKind::Prismatic => self.parent_from_joint * DPose3::from_translation(self.axis * value),
        }
    }
}

/// The joints between a model's root and one link, for evaluating that link's pose alone.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Chain {
    /// The link at the end of the chain (an index into [`RobotModel::links`]).
    pub link: usize,
    steps: Vec<usize>,
}

impl Kinematics {
    /// Forward kinematics of `model` with the named joints actuated, in that order.
    ///
    /// Errors (naming the model's file and `joint NAME`) when a name is not a joint of the
    /// model, is fixed, or is listed twice.
    pub fn new(model: &RobotModel, actuated: &[&str]) -> Result<Kinematics, InputError> {
        let mut q_index_of_joint = vec![None; model.joints.len()];
        let mut limits = Vec::with_capacity(actuated.len());
        let mut kinds = Vec::with_capacity(actuated.len());
        for (i, name) in actuated.iter().enumerate() {
            let field = format!("joint {name}");
            let Some(j) = model.joint_index(name) else {
                return Err(InputError::new(&model.source, field, format!("no such joint in '{}'", model.name)));
            };
            let joint = &model.joints[j];
            let Some(l) = joint.limits else {
                return Err(InputError::new(&model.source, field, "the joint is fixed and cannot be actuated"));
            };
            if q_index_of_joint[j].replace(i).is_some() {
                return Err(InputError::new(&model.source, field, "the joint is listed twice"));
            }
            limits.push(l);
            kinds.push(joint.kind);
        }
        let root = model.link_index(&model.root).expect("a validated model has its root link");
        // Breadth-first from the root gives parents before children.
        let mut steps = Vec::with_capacity(model.joints.len());
        let mut step_of_joint = vec![usize::MAX; model.joints.len()];
        let mut frontier = vec![root];
        while let Some(link) = frontier.pop() {
            for (j, joint) in model.joints.iter().enumerate() {
                if model.link_index(&joint.parent) == Some(link) {
                    let child = model.link_index(&joint.child).expect("validated");
                    step_of_joint[j] = steps.len();
                    steps.push(Step {
                        parent_link: link,
                        child_link: child,
                        q_index: if joint.kind.is_movable() { q_index_of_joint[j] } else { None },
                        kind: joint.kind,
                        parent_from_joint: joint.parent_from_joint,
                        axis: joint.axis,
                    });
                    frontier.push(child);
                }
            }
        }
        Ok(Kinematics {
            steps,
            link_count: model.links.len(),
            root,
            step_of_joint,
            names: actuated.iter().map(|s| s.to_string()).collect(),
            limits,
            kinds,
        })
    }

    /// The number of actuated joints (the length of a joint vector).
    pub fn dof(&self) -> usize {
        self.names.len()
    }

    /// The actuated joints' names, in joint-vector order.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// The actuated joints' limits, in joint-vector order.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// The actuated joints' kinds, in joint-vector order.
    pub fn kinds(&self) -> &[JointKind] {
        &self.kinds
    }

    /// `base_from_link` for every link, indexed like [`RobotModel::links`].
    ///
    /// # Panics
    /// When `q.len()` is not [`Kinematics::dof`].
    pub fn link_poses(&self, q: &[f64]) -> Vec<DPose3> {
        let mut out = Vec::new();
        self.link_poses_into(q, &mut out);
        out
    }

    /// As [`Kinematics::link_poses`], reusing `out`'s allocation.
    pub fn link_poses_into(&self, q: &[f64], out: &mut Vec<DPose3>) {
        assert_eq!(q.len(), self.dof(), "joint vector length");
        out.clear();
        out.resize(self.link_count, DPose3::IDENTITY);
        out[self.root] = DPose3::IDENTITY;
        for s in &self.steps {
            out[s.child_link] = out[s.parent_link] * s.parent_from_child(q);
        }
    }

    /// The chain from the root to `link` (an index into [`RobotModel::links`]) of `model`, the
    /// model this was built from.
    pub fn chain(&self, model: &RobotModel, link: usize) -> Chain {
        let steps = model.chain_to(link).into_iter().map(|j| self.step_of_joint[j]).collect();
        Chain { link, steps }
    }

    /// `base_from_link` of the chain's link, walking only its joints.
    ///
    /// # Panics
    /// When `q.len()` is not [`Kinematics::dof`].
    pub fn pose(&self, chain: &Chain, q: &[f64]) -> DPose3 {
        assert_eq!(q.len(), self.dof(), "joint vector length");
        self.pose_partial(chain, q)
    }

    /// As [`Kinematics::pose`] for the first `q.len()` joints of the joint vector, the others at
    /// 0: the arm's chain needs only the arm's values.
    pub fn pose_partial(&self, chain: &Chain, q: &[f64]) -> DPose3 {
        chain.steps.iter().fold(DPose3::IDENTITY, |pose, &s| pose * self.steps[s].parent_from_child(q))
    }

    /// `from_to`: the pose of link `to` in link `from`'s frame, when only fixed joints lie
    /// between them (`None` if a movable joint does, or if neither is an ancestor of the other).
    pub fn fixed_transform(&self, model: &RobotModel, from: usize, to: usize) -> Option<DPose3> {
        let from_chain = model.chain_to(from);
        let to_chain = model.chain_to(to);
        let (ancestor, descendant, inverse) = if to_chain.starts_with(&from_chain) {
            (from_chain, to_chain, false)
        } else if from_chain.starts_with(&to_chain) {
            (to_chain, from_chain, true)
        } else {
            return None;
        };
        let mut pose = DPose3::IDENTITY;
        for &j in &descendant[ancestor.len()..] {
            let step = &self.steps[self.step_of_joint[j]];
            if step.kind != JointKind::Fixed {
                return None;
            }
            pose *= step.parent_from_joint;
        }
        Some(if inverse { pose.inverse() } else { pose })
    }
}
