//! Loading URDF files (through urdf-rs) into a validated [`RobotModel`].
//!
//! urdf-rs parses the XML; this module checks what urdf-rs lets through for URDF 1.0 files
//! (position limits the wrong way round, zero axes, negative masses, non-positive sizes, links
//! that do not exist) and reports each as an [`InputError`] naming the file and the field, such
//! as `joint a3: limit`. Mimic joints are rejected rather than ignored: a gripper that needs
//! them should list each finger as its own joint.

use std::path::{Path, PathBuf};

use super::geometry::Geometry;
use super::joint::{Joint, JointKind, JointLimits};
use super::link::{Inertia, Inertial, Link, Shape, Visual};
use super::model::RobotModel;
use crate::error::{InputError, read_text};
use crate::math::{DPose3, DVec3, pose_from_xyz_rpy};

/// Reads and validates a URDF file.
///
/// ```
/// let model = graspbench::robot::load_urdf(std::path::Path::new("assets/robots/kr5_arc.urdf")).unwrap();
/// assert_eq!(model.root, "base_link");
/// assert_eq!(model.movable_joint_names(), ["a1", "a2", "a3", "a4", "a5", "a6"]);
/// ```
pub fn load_urdf(path: &Path) -> Result<RobotModel, InputError> {
    parse_urdf(path, &read_text(path)?)
}

/// Parses and validates URDF text; `path` names the file in errors and is the folder that
/// relative mesh file names are resolved against.
pub fn parse_urdf(path: &Path, text: &str) -> Result<RobotModel, InputError> {
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| InputError::new(path, "xml", format!("not a valid URDF document: {e}")))?;
    let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let links =
        robot.links.iter().map(|l| convert_link(path, &folder, l, &robot.materials)).collect::<Result<_, _>>()?;
    let joints = robot.joints.iter().map(|j| convert_joint(path, j)).collect::<Result<_, _>>()?;
    RobotModel::new(robot.name, path, links, joints)
}

fn pose(file: &Path, field: &str, origin: &urdf_rs::Pose) -> Result<DPose3, InputError> {
    let (xyz, rpy) = (origin.xyz.0, origin.rpy.0);
    if xyz.iter().chain(rpy.iter()).all(|v| v.is_finite()) {
        Ok(pose_from_xyz_rpy(xyz, rpy))
    } else {
        Err(InputError::new(file, field, format!("origin xyz {xyz:?} rpy {rpy:?} must be finite")))
    }
}

fn convert_geometry(
    file: &Path,
    folder: &Path,
    field: &str,
    geometry: &urdf_rs::Geometry,
) -> Result<Geometry, InputError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(InputError::new(file, field, format!("{name} must be a positive length in metres, got {v}")))
        }
    };
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => {
            let s = size.0;
            for v in s {
                positive("box size", v)?;
            }
            Geometry::Box { size_m: DVec3::from_array(s) }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius_m: positive("cylinder radius", *radius)?,
            length_m: positive("cylinder length", *length)?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius_m: positive("capsule radius", *radius)?,
            length_m: positive("capsule length", *length)?,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius_m: positive("sphere radius", *radius)? },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            for v in scale {
                positive("mesh scale", v)?;
            }
            Geometry::Mesh { path: resolve_mesh(file, folder, field, filename)?, scale: DVec3::from_array(scale) }
        }
    })
}

/// A mesh file name as a path: relative names against the URDF's folder; `package://` URLs
/// need a ROS workspace, which graspbench does not have.
fn resolve_mesh(file: &Path, folder: &Path, field: &str, filename: &str) -> Result<PathBuf, InputError> {
    if filename.starts_with("package://") {
        return Err(InputError::new(
            file,
            field,
            format!("mesh '{filename}': package:// names are not supported; give a path relative to the URDF"),
        ));
    }
    let name = filename.strip_prefix("file://").unwrap_or(filename);
    let path = Path::new(name);
    let path = if path.is_absolute() { path.to_path_buf() } else { folder.join(path) };
    if !path.is_file() {
        return Err(InputError::new(file, field, format!("mesh file '{}' does not exist", path.display())));
    }
    Ok(path)
}

fn material_rgba(material: &urdf_rs::Material, named: &[urdf_rs::Material]) -> Option<[f64; 4]> {
    if let Some(color) = &material.color {
        return Some(color.rgba.0);
    }
    named.iter().find(|m| m.name == material.name).and_then(|m| m.color.as_ref()).map(|c| c.rgba.0)
}

fn convert_link(
    file: &Path,
    folder: &Path,
    link: &urdf_rs::Link,
    materials: &[urdf_rs::Material],
) -> Result<Link, InputError> {
    let name = &link.name;
    let mut collisions = Vec::with_capacity(link.collision.len());
    for (i, c) in link.collision.iter().enumerate() {
        let field = format!("link {name}: collision {}", element_label(i, c.name.as_deref()));
        collisions.push(Shape {
            name: c.name.clone(),
            link_from_shape: pose(file, &field, &c.origin)?,
            geometry: convert_geometry(file, folder, &field, &c.geometry)?,
        });
    }
    let mut visuals = Vec::with_capacity(link.visual.len());
    for (i, v) in link.visual.iter().enumerate() {
        let field = format!("link {name}: visual {}", element_label(i, v.name.as_deref()));
        let rgba = v.material.as_ref().and_then(|m| material_rgba(m, materials));
        if let Some(rgba) = rgba
            && !rgba.iter().all(|c| (0.0..=1.0).contains(c))
        {
            return Err(InputError::new(file, field, format!("material rgba {rgba:?} must lie in [0, 1]")));
        }
        visuals.push(Visual {
            name: v.name.clone(),
            link_from_shape: pose(file, &field, &v.origin)?,
            geometry: convert_geometry(file, folder, &field, &v.geometry)?,
            rgba,
        });
    }
    let field = format!("link {name}: inertial");
    let i = &link.inertial;
    let mass_kg = i.mass.value;
    if !(mass_kg.is_finite() && mass_kg >= 0.0) {
        return Err(InputError::new(
            file,
            format!("{field} mass"),
            format!("mass must be 0 or more kg, got {mass_kg}"),
        ));
    }
    let t = &i.inertia;
    let inertia = Inertia { ixx: t.ixx, ixy: t.ixy, ixz: t.ixz, iyy: t.iyy, iyz: t.iyz, izz: t.izz };
    if !inertia.is_plausible() {
        return Err(InputError::new(
            file,
            format!("{field} inertia"),
            format!("{inertia:?} is not a physical inertia (finite, moments >= 0, triangle inequality)"),
        ));
    }
    let inertial = Inertial { mass_kg, link_from_inertial: pose(file, &field, &i.origin)?, inertia };
    Ok(Link { name: name.clone(), collisions, visuals, inertial })
}

fn element_label(index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("'{n}'"),
        None => format!("{}", index + 1),
    }
}

fn convert_joint(file: &Path, joint: &urdf_rs::Joint) -> Result<Joint, InputError> {
    let name = &joint.name;
    let field = |what: &str| format!("joint {name}: {what}");
    let kind = match joint.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        ref other => {
            return Err(InputError::new(
                file,
                field("type"),
                format!("{other:?} joints are not supported (revolute, continuous, prismatic or fixed)"),
            ));
        }
    };
    if joint.mimic.is_some() {
        return Err(InputError::new(
            file,
            field("mimic"),
            "mimic joints are not supported: make each finger its own joint and drive both",
        ));
    }
    let parent_from_joint = pose(file, &field("origin"), &joint.origin)?;
    let (axis, limits) = if kind.is_movable() {
        let a = DVec3::from_array(joint.axis.xyz.0);
        let length = a.length();
        if !(length.is_finite() && length > 1e-9) {
            return Err(InputError::new(
                file,
                field("axis"),
                format!("axis {:?} must be a non-zero vector", a.to_array()),
            ));
        }
        (a / length, Some(convert_limits(file, &field("limit"), kind, &joint.limit)?))
    } else {
        (DVec3::X, None)
    };
    Ok(Joint {
        name: name.clone(),
        kind,
        parent: joint.parent.link.clone(),
        child: joint.child.link.clone(),
        parent_from_joint,
        axis,
        limits,
    })
}

fn convert_limits(
    file: &Path,
    field: &str,
    kind: JointKind,
    limit: &urdf_rs::JointLimit,
) -> Result<JointLimits, InputError> {
    let err = |reason: String| Err(InputError::new(file, field, reason));
    let (lower, upper) =
        if kind == JointKind::Continuous { (f64::NEG_INFINITY, f64::INFINITY) } else { (limit.lower, limit.upper) };
    if kind != JointKind::Continuous {
        if !(lower.is_finite() && upper.is_finite()) {
            return err(format!("lower ({lower}) and upper ({upper}) must be finite"));
        }
        if lower > upper {
            return err(format!("lower ({lower}) is greater than upper ({upper})"));
        }
    }
    if limit.effort.is_nan() || limit.effort < 0.0 {
        return err(format!("effort ({}) must be 0 or more", limit.effort));
    }
    // URDF requires a velocity limit on revolute and prismatic joints; a continuous joint
    // without one (0) may turn at any speed.
    let velocity = if kind == JointKind::Continuous && limit.velocity == 0.0 { f64::INFINITY } else { limit.velocity };
    if velocity.is_nan() || velocity <= 0.0 {
        return err(format!("velocity ({velocity}) must be positive (a <limit velocity=...> is required)"));
    }
    Ok(JointLimits { lower, upper, effort: limit.effort, velocity })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINKS: &str = r#"<robot name="t">
      <link name="a"><inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="b"/>
      <joint name="j" type="revolute">
        <origin xyz="0 0 1" rpy="0 0 0"/>
        <parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
        <limit lower="-1" upper="1" effort="10" velocity="2"/>
      </joint>
    </robot>"#;

    fn parse(text: &str) -> Result<RobotModel, InputError> {
        parse_urdf(Path::new("test.urdf"), text)
    }

    #[test]
    fn parses_a_valid_file_and_normalises_the_axis() {
        let m = parse(TWO_LINKS).unwrap();
        assert_eq!(m.root, "a");
        assert_eq!(m.joint("j").unwrap().axis, DVec3::Z);
        assert_eq!(m.total_mass_kg(), 2.0);
        assert_eq!(m.chain_to(m.link_index("b").unwrap()), vec![0]);
    }

    #[test]
    fn each_bad_input_names_its_field() {
        let cases = [
            (TWO_LINKS.replace("lower=\"-1\"", "lower=\"3\""), "joint j: limit", "greater than upper"),
            (TWO_LINKS.replace("<child link=\"b\"/>", "<child link=\"c\"/>"), "joint j: child", "'c'"),
            (TWO_LINKS.replace("<parent link=\"a\"/>", "<parent link=\"x\"/>"), "joint j: parent", "'x'"),
            (TWO_LINKS.replace("axis xyz=\"0 0 2\"", "axis xyz=\"0 0 0\""), "joint j: axis", "non-zero"),
            (TWO_LINKS.replace("mass value=\"2\"", "mass value=\"-2\""), "link a: inertial mass", "-2"),
            (TWO_LINKS.replace("ixx=\"1\"", "ixx=\"-1\""), "link a: inertial inertia", "physical"),
            (TWO_LINKS.replace(" velocity=\"2\"", " velocity=\"0\""), "joint j: limit", "velocity"),
            (TWO_LINKS.replace("type=\"revolute\"", "type=\"floating\""), "joint j: type", "not supported"),
            (TWO_LINKS.replace("<link name=\"b\"/>", "<link name=\"b\"/><link name=\"c\"/>"), "robot", "one root"),
            (TWO_LINKS.replace("<link name=\"b\"/>", "<link name=\"a\"/>"), "link a", "twice"),
            (
                TWO_LINKS
                    .replace("</link>", "<collision><geometry><box size=\"1 0 1\"/></geometry></collision></link>"),
                "link a: collision 1",
                "positive",
            ),
            (TWO_LINKS.replace("<robot name", "<robot oops name").replace("</joint>", "</joint"), "xml", "URDF"),
        ];
        for (text, field, reason) in cases {
            let err = parse(&text).unwrap_err();
            assert_eq!(err.file, Path::new("test.urdf"), "{err}");
            assert_eq!(err.field, field, "{err}");
            assert!(err.reason.contains(reason), "{err}");
        }
    }
}
