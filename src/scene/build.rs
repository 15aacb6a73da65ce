//! Building the Rapier world of a trial: the table, the objects at their drop poses and the
//! robot's links.

use std::sync::Arc;

use rapier3d::prelude::*;

use super::object::{ObjectAsset, SceneObject};
use super::scene::{ID_OBJECT_FIRST, ID_ROBOT_FIRST, Scene, SceneLink, SceneTable};
use crate::geometry::{Material, TriMesh};
use crate::math::{Pose3, Quat, Vec3};
use crate::scenario::ObjectPlacement;
use crate::scenario::spec::{Physics, Table};

/// Collision group of the table.
pub const GROUP_TABLE: Group = Group::GROUP_1;
/// Collision group of objects.
pub const GROUP_OBJECT: Group = Group::GROUP_2;
/// Collision group of the arm's links.
pub const GROUP_ARM: Group = Group::GROUP_3;
/// Collision group of the gripper's links (body and fingers).
pub const GROUP_GRIPPER: Group = Group::GROUP_4;

/// How surfaces combine friction: the smaller coefficient of the two wins, so no contact is
/// grippier than its slipperier surface.
pub const FRICTION_COMBINE: CoefficientCombineRule = CoefficientCombineRule::Min;

/// Which part of the robot a link belongs to (for collision filtering).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkGroup {
    /// An arm link: moved kinematically, collides with the table and objects.
    Arm,
    /// A gripper link: collides with the table and objects.
    Gripper,
}

/// A robot link to put in the world.
#[derive(Clone)]
pub struct LinkSpec {
    /// The URDF link name.
    pub name: String,
    /// Its pose in the world.
    pub world_from_link: Pose3,
    /// Convex collision shapes in the link's frame.
    pub shapes: Vec<(Pose3, SharedShape)>,
    /// Visual meshes in the link's frame.
    pub visuals: Vec<(Arc<TriMesh>, Pose3, Material)>,
    /// Which part of the robot it is.
    pub group: LinkGroup,
    /// Friction coefficient of its surfaces.
    pub friction: f32,
}

/// Integration parameters from the scenario's physics settings.
pub fn integration_parameters(physics: &Physics) -> IntegrationParameters {
    let mut p = IntegrationParameters {
        dt: physics.dt_s,
        num_solver_iterations: physics.solver_iterations,
        ..Default::default()
    };
    p.contact_softness.natural_frequency = physics.contact_natural_frequency_hz;
    // Rapier holds contacts against fixed bodies twice as stiff as between moving ones.
    p.static_contact_softness.natural_frequency = 2.0 * physics.contact_natural_frequency_hz;
    p.normalized_allowed_linear_error = physics.allowed_penetration_m;
    p
}

/// Builds the world: the table, each object at its drop pose (`drop_height_m` between its
/// lowest point and the table), and the robot's links.
pub fn build_scene(
    physics: &Physics,
    table: &Table,
    objects: &[(Arc<ObjectAsset>, ObjectPlacement)],
    drop_height_m: f32,
    links: Vec<LinkSpec>,
) -> Scene {
    let mut world = PhysicsWorld::new();
    world.gravity = Vec3::new(0.0, 0.0, -physics.gravity_m_s2);
    world.integration_parameters = integration_parameters(physics);

    let half = Vec3::from_array(table.size_m) * 0.5;
    let table_body = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vec3::new(
        table.center_m[0],
        table.center_m[1],
        -half.z,
    )));
    let table_collider = world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(half.x, half.y, half.z)
            .friction(table.friction)
            .friction_combine_rule(FRICTION_COMBINE)
            .collision_groups(InteractionGroups::new(
                GROUP_TABLE,
                GROUP_OBJECT | GROUP_ARM | GROUP_GRIPPER,
                Default::default(),
            )),
        table_body,
        &mut world.bodies,
    );
    let scene_table = SceneTable {
        body: table_body,
        collider: table_collider,
        size_m: table.size_m,
        visual: Arc::new(TriMesh::cuboid(Vec3::from_array(table.size_m))),
        material: table.material,
    };

    let mut scene_objects = Vec::with_capacity(objects.len());
    for (k, (asset, placement)) in objects.iter().enumerate() {
        let pose = Pose3::from_parts(
            Vec3::new(placement.position_m[0], placement.position_m[1], drop_height_m),
            Quat::from_rotation_z(placement.yaw_rad),
        );
        let body = world.bodies.insert(RigidBodyBuilder::dynamic().pose(pose));
        let collider = world.colliders.insert_with_parent(object_collider(asset), body, &mut world.bodies);
        scene_objects.push(SceneObject {
            asset: asset.clone(),
            body,
            collider,
            instance_id: ID_OBJECT_FIRST + k as u16,
        });
    }

    let mut scene_links = Vec::with_capacity(links.len());
    for (k, link) in links.into_iter().enumerate() {
        let body = world.bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(link.world_from_link));
        let member = match link.group {
            LinkGroup::Arm => GROUP_ARM,
            LinkGroup::Gripper => GROUP_GRIPPER,
        };
        let groups = InteractionGroups::new(member, GROUP_TABLE | GROUP_OBJECT, Default::default());
        let colliders = link
            .shapes
            .iter()
            .map(|(link_from_shape, shape)| {
                world.colliders.insert_with_parent(
                    ColliderBuilder::new(shape.clone())
                        .position(*link_from_shape)
                        .friction(link.friction)
                        .friction_combine_rule(FRICTION_COMBINE)
                        .collision_groups(groups)
                        .active_collision_types(
                            ActiveCollisionTypes::default() | ActiveCollisionTypes::KINEMATIC_FIXED,
                        ),
                    body,
                    &mut world.bodies,
                )
            })
            .collect();
        scene_links.push(SceneLink {
            name: link.name,
            body,
            colliders,
            visuals: link.visuals,
            instance_id: ID_ROBOT_FIRST + k as u16,
        });
    }

    Scene { world, table: scene_table, objects: scene_objects, links: scene_links, time_s: 0.0, steps: 0 }
}

/// The collider of an object: a compound of the convex hulls of its pieces, with the object's
/// mass (Rapier derives the inertia from the shape at uniform density).
fn object_collider(asset: &ObjectAsset) -> ColliderBuilder {
    let parts: Vec<(Pose3, SharedShape)> = asset
        .collision_parts
        .iter()
        .filter_map(|part| SharedShape::convex_hull(&part.positions))
        .map(|shape| (Pose3::IDENTITY, shape))
        .collect();
    let builder = if parts.len() == 1 {
        ColliderBuilder::new(parts.into_iter().next().expect("one part").1)
    } else {
        ColliderBuilder::compound(parts)
    };
    builder
        .mass(asset.mass_kg)
        .friction(asset.friction)
        .friction_combine_rule(FRICTION_COMBINE)
        .restitution(asset.restitution)
        .collision_groups(InteractionGroups::new(GROUP_OBJECT, Group::ALL, Default::default()))
}
