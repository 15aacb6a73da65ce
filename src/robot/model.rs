//! A robot model as plain data: a tree of links joined by joints, loaded from URDF.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::joint::{Joint, JointKind};
use super::link::Link;
use crate::error::InputError;
use crate::math::DPose3;

/// A robot as a tree of [`Link`]s joined by [`Joint`]s, validated when built.
///
/// Made by [`load_urdf`](super::load_urdf) or [`parse_urdf`](super::parse_urdf); an arm and its
/// gripper become one tree with [`RobotModel::attach`]. The data are plain: kinematics borrows
/// them through [`Kinematics`](super::Kinematics).
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// The URDF `<robot name>`.
    pub name: String,
    /// The file it came from (the arm's file for an attached tree).
    pub source: PathBuf,
    /// All links.
    pub links: Vec<Link>,
    /// All joints.
    pub joints: Vec<Joint>,
    /// The root link's name: the one link that is no joint's child.
    pub root: String,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
    parent_joint: Vec<Option<usize>>,
}

impl RobotModel {
    /// Builds and validates a model: unique names, joints between defined links, exactly one
    /// root, every link reachable from it (a tree). Errors name `file` and the offending field.
    pub fn new(
        name: impl Into<String>,
        file: &Path,
        links: Vec<Link>,
        joints: Vec<Joint>,
    ) -> Result<RobotModel, InputError> {
        if links.is_empty() {
            return Err(InputError::new(file, "robot", "the robot has no <link>"));
        }
        let mut link_index = HashMap::new();
        for (i, link) in links.iter().enumerate() {
            if link.name.is_empty() {
                return Err(InputError::new(file, format!("link {}", i + 1), "the link has no name"));
            }
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(InputError::new(file, format!("link {}", link.name), "the link name is defined twice"));
            }
        }
        let mut joint_index = HashMap::new();
        let mut parent_joint = vec![None; links.len()];
        for (j, joint) in joints.iter().enumerate() {
            let field = |what: &str| format!("joint {}: {what}", joint.name);
            if joint.name.is_empty() {
                return Err(InputError::new(file, format!("joint {}", j + 1), "the joint has no name"));
            }
            if joint_index.insert(joint.name.clone(), j).is_some() {
                return Err(InputError::new(file, format!("joint {}", joint.name), "the joint name is defined twice"));
            }
            let Some(&parent) = link_index.get(&joint.parent) else {
                return Err(InputError::new(
                    file,
                    field("parent"),
                    format!("link '{}' is not defined in this file", joint.parent),
                ));
            };
            let Some(&child) = link_index.get(&joint.child) else {
                return Err(InputError::new(
                    file,
                    field("child"),
                    format!("link '{}' is not defined in this file", joint.child),
                ));
            };
            if parent == child {
                return Err(InputError::new(file, field("child"), "a joint cannot join a link to itself"));
            }
            if let Some(other) = parent_joint[child] {
                let other: &Joint = &joints[other];
                return Err(InputError::new(
                    file,
                    field("child"),
                    format!("link '{}' is already the child of joint '{}'", joint.child, other.name),
                ));
            }
            parent_joint[child] = Some(j);
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&i| parent_joint[i].is_none()).collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&i| links[i].name.as_str()).collect();
            return Err(InputError::new(
                file,
                "robot",
                format!("expected exactly one root link (a link that is no joint's child), found {names:?}"),
            ));
        }
        // With one root and one parent per link, a link is unreachable only inside a cycle.
        for start in 0..links.len() {
            let (mut link, mut steps) = (start, 0);
            while let Some(j) = parent_joint[link] {
                link = link_index[&joints[j].parent];
                steps += 1;
                if steps > links.len() {
                    return Err(InputError::new(
                        file,
                        format!("link {}", links[start].name),
                        "the joints form a cycle: the link never reaches the root",
                    ));
                }
            }
        }
        let root = links[roots[0]].name.clone();
        Ok(RobotModel {
            name: name.into(),
            source: file.to_path_buf(),
            links,
            joints,
            root,
            link_index,
            joint_index,
            parent_joint,
        })
    }

    /// The index of the named link in [`RobotModel::links`].
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// The index of the named joint in [`RobotModel::joints`].
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// The named link.
    pub fn link(&self, name: &str) -> Option<&Link> {
        self.link_index(name).map(|i| &self.links[i])
    }

    /// The named joint.
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joint_index(name).map(|i| &self.joints[i])
    }

    /// The index of the joint whose child is link `link` (`None` for the root).
    pub fn parent_joint_of(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }

    /// Joint indices from the root down to `link` (empty for the root).
    pub fn chain_to(&self, link: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut at = link;
        while let Some(j) = self.parent_joint[at] {
            chain.push(j);
            at = self.link_index[&self.joints[j].parent];
        }
        chain.reverse();
        chain
    }

    /// The names of the movable joints, in file order.
    pub fn movable_joint_names(&self) -> Vec<&str> {
        self.joints.iter().filter(|j| j.kind.is_movable()).map(|j| j.name.as_str()).collect()
    }

    /// The sum of the link masses in kilograms.
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.inertial.mass_kg).sum()
    }

    /// One tree made of this model and `child`, whose root is fixed to `parent_link` of this
    /// model at `parent_from_child_root`, through a new fixed joint named `joint_name`.
    ///
    /// Errors when `parent_link` is missing or a link or joint name is in both models.
    pub fn attach(
        &self,
        child: &RobotModel,
        parent_link: &str,
        parent_from_child_root: DPose3,
        joint_name: &str,
    ) -> Result<RobotModel, InputError> {
        if self.link_index(parent_link).is_none() {
            return Err(InputError::new(
                &self.source,
                "link",
                format!("cannot attach '{}': link '{parent_link}' is not in '{}'", child.name, self.name),
            ));
        }
        for link in &child.links {
            if self.link_index(&link.name).is_some() {
                return Err(InputError::new(
                    &child.source,
                    format!("link {}", link.name),
                    format!("the link name is also used by '{}' ({})", self.name, self.source.display()),
                ));
            }
        }
        for joint in &child.joints {
            if self.joint_index(&joint.name).is_some() {
                return Err(InputError::new(
                    &child.source,
                    format!("joint {}", joint.name),
                    format!("the joint name is also used by '{}' ({})", self.name, self.source.display()),
                ));
            }
        }
        let mut links = self.links.clone();
        links.extend(child.links.iter().cloned());
        let mut joints = self.joints.clone();
        joints.extend(child.joints.iter().cloned());
        joints.push(Joint {
            name: joint_name.to_string(),
            kind: JointKind::Fixed,
            parent: parent_link.to_string(),
            child: child.root.clone(),
            parent_from_joint: parent_from_child_root,
            axis: crate::math::DVec3::X,
            limits: None,
        });
        RobotModel::new(self.name.clone(), &self.source, links, joints)
    }
}
