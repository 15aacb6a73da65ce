//! A rigid link of a robot model: its collision shapes, visuals and mass properties.

use super::geometry::Geometry;
use crate::math::{DMat3, DPose3};

/// One link of a [`RobotModel`](super::RobotModel), as plain data in the link's own frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// The link's unique name.
    pub name: String,
    /// Collision shapes (URDF `<collision>`), in file order.
    pub collisions: Vec<Shape>,
    /// Visual shapes (URDF `<visual>`), in file order.
    pub visuals: Vec<Visual>,
    /// Mass properties; a massless frame (such as `tool0`) has mass 0.
    pub inertial: Inertial,
}

/// A collision shape placed in its link.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// The element's `name` attribute, if any (the gripper names its pads `left_pad`, `right_pad`).
    pub name: Option<String>,
    /// The shape's pose in the link frame (URDF `<origin>`).
    pub link_from_shape: DPose3,
    /// The shape.
    pub geometry: Geometry,
}

/// A visual shape placed in its link, with its colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// The element's `name` attribute, if any.
    pub name: Option<String>,
    /// The shape's pose in the link frame (URDF `<origin>`).
    pub link_from_shape: DPose3,
    /// The shape.
    pub geometry: Geometry,
    /// Linear RGBA colour in [0, 1] from the material (inline or named at the top of the URDF);
    /// `None` when the visual has no coloured material.
    pub rgba: Option<[f64; 4]>,
}

/// Mass, centre of mass and inertia of a link (URDF `<inertial>`).
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// Mass in kilograms (0 for a massless frame).
    pub mass_kg: f64,
    /// The centre of mass and the inertia's axes in the link frame.
    pub link_from_inertial: DPose3,
    /// The inertia tensor about the centre of mass, in the inertial frame, kg m^2.
    pub inertia: Inertia,
}

impl Default for Inertial {
    /// A massless inertial at the link origin.
    fn default() -> Self {
        Self { mass_kg: 0.0, link_from_inertial: DPose3::IDENTITY, inertia: Inertia::default() }
    }
}

/// A symmetric inertia tensor as URDF writes it (kg m^2): the six independent matrix entries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Entry (x, x).
    pub ixx: f64,
    /// Entry (x, y).
    pub ixy: f64,
    /// Entry (x, z).
    pub ixz: f64,
    /// Entry (y, y).
    pub iyy: f64,
    /// Entry (y, z).
    pub iyz: f64,
    /// Entry (z, z).
    pub izz: f64,
}

impl Inertia {
    /// The tensor as a 3x3 matrix.
    pub fn to_mat3(&self) -> DMat3 {
        DMat3::from_cols_array(&[
            self.ixx, self.ixy, self.ixz, //
            self.ixy, self.iyy, self.iyz, //
            self.ixz, self.iyz, self.izz,
        ])
    }

    /// Whether the tensor is physically possible: finite, non-negative principal moments that
    /// satisfy the triangle inequality (checked on the diagonal, with a small tolerance).
    pub fn is_plausible(&self) -> bool {
        let d = [self.ixx, self.iyy, self.izz];
        let all = [self.ixx, self.ixy, self.ixz, self.iyy, self.iyz, self.izz];
        let tol = 1e-9 * (d[0] + d[1] + d[2]).abs().max(1e-12);
        all.iter().all(|v| v.is_finite())
            && d.iter().all(|&v| v >= 0.0)
            && d[0] + d[1] + tol >= d[2]
            && d[1] + d[2] + tol >= d[0]
            && d[0] + d[2] + tol >= d[1]
    }
}

impl Link {
    /// The named collision shape, if the link has one of that name.
    pub fn collision(&self, name: &str) -> Option<&Shape> {
        self.collisions.iter().find(|s| s.name.as_deref() == Some(name))
    }
}
