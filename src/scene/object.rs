//! What the scene needs of an object, and an object once it is in the world.

use std::sync::Arc;

use rapier3d::prelude::{ColliderHandle, RigidBodyHandle};

use crate::geometry::{Material, TriMesh};

/// An object as the scene builds it: plain data taken from the catalogue.
#[derive(Clone, Debug)]
pub struct ObjectAsset {
    /// Catalogue name.
    pub name: String,
    /// Convex collision pieces in the object's frame (Rapier takes the hull of each).
    pub collision_parts: Vec<TriMesh>,
    /// The visual mesh in the object's frame, for rendering.
    pub visual: Arc<TriMesh>,
    /// Surface appearance.
    pub material: Material,
    /// Mass in kilograms.
    pub mass_kg: f32,
    /// Friction coefficient (combined with the other surface's by taking the smaller).
    pub friction: f32,
    /// Restitution coefficient.
    pub restitution: f32,
}

impl ObjectAsset {
    /// An object of one convex mesh, moved so that its lowest point is at z = 0 (the
    /// catalogue's convention), plain grey: for scenes built from primitives (peer scenes,
    /// tests).
    pub fn from_convex_mesh(name: &str, mesh: TriMesh, mass_kg: f32, friction: f32) -> Arc<ObjectAsset> {
        let z0 = mesh.aabb().min.z;
        let mesh = mesh.transformed(&crate::math::Pose3::from_translation(crate::math::Vec3::new(0.0, 0.0, -z0)));
        Arc::new(ObjectAsset {
            name: name.into(),
            collision_parts: vec![mesh.clone()],
            visual: Arc::new(mesh),
            material: Material::plain([0.5, 0.5, 0.5]),
            mass_kg,
            friction,
            restitution: 0.0,
        })
    }
}

/// An object in the world.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// The asset it was built from.
    pub asset: Arc<ObjectAsset>,
    /// Its rigid body.
    pub body: RigidBodyHandle,
    /// Its collider (a compound of the convex pieces).
    pub collider: ColliderHandle,
    /// Its instance id in segmentation images.
    pub instance_id: u16,
}
