//! What one frame draws: posed, coloured, labelled meshes and the lights (plain data, no Rapier).

use std::sync::Arc;

use crate::geometry::{Aabb, Material};
use crate::math::{Pose3, Vec3};

use super::{Lighting, RenderMesh};

/// Instance id of pixels where nothing is seen.
pub const BACKGROUND_ID: u16 = 0;

/// One drawn mesh.
///
/// The mesh is shared and prepared once; a caller that animates the scene rebuilds (or edits)
/// only `world_from_mesh` each frame.
#[derive(Clone, Debug)]
pub struct RenderItem {
    /// The prepared mesh, in its own frame.
    pub mesh: Arc<RenderMesh>,
    /// Where the mesh is: mesh frame to world.
    pub world_from_mesh: Pose3,
    /// How it looks; procedural textures are evaluated in the mesh frame, so they move with it.
    pub material: Material,
    /// The id written to the segmentation image (0 is reserved for the background; the caller
    /// assigns the others, e.g. 1 the table, then robot links, then objects).
    pub instance_id: u16,
    /// Whether the item casts shadows (default: true).
    pub casts_shadow: bool,
}

impl RenderItem {
    /// An item that casts shadows.
    pub fn new(mesh: Arc<RenderMesh>, world_from_mesh: Pose3, material: Material, instance_id: u16) -> Self {
        Self { mesh, world_from_mesh, material, instance_id, casts_shadow: true }
    }

    /// The world-frame bounding box (of the mesh-frame box's corners).
    pub fn world_aabb(&self) -> Aabb {
        let b = self.mesh.aabb();
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let w = self.world_from_mesh.transform_point(c);
            min = min.min(w);
            max = max.max(w);
        }
        Aabb { min, max }
    }
}

/// A scene to render: items and lights.
///
/// ```
/// use std::sync::Arc;
/// use graspbench::geometry::{Material, TriMesh};
/// use graspbench::math::{Pose3, Vec3};
/// use graspbench::sensor::{Camera, Frame, Intrinsics, Lighting, RenderItem, RenderMesh, RenderScene, Renderer};
///
/// let table = Arc::new(RenderMesh::new(&TriMesh::cuboid(Vec3::new(1.0, 0.8, 0.05))));
/// let ball = Arc::new(RenderMesh::new(&TriMesh::sphere(0.037, 48, 24)));
/// let mut scene = RenderScene::new(Lighting::default());
/// scene.items.push(RenderItem::new(table, Pose3::from_translation(Vec3::new(0.0, 0.0, -0.025)),
///     Material::plain([0.45, 0.3, 0.18]), 1));
/// scene.items.push(RenderItem::new(ball, Pose3::from_translation(Vec3::new(0.0, 0.0, 0.037)),
///     Material::plain([0.75, 0.08, 0.08]), 2));
/// let pose = Camera::optical_look_at(Vec3::new(0.0, 0.0, 0.6), Vec3::ZERO, Vec3::Y);
/// let camera = Camera::new(Intrinsics::default().scaled_to(160, 120), pose);
/// let mut renderer = Renderer::new();
/// let mut frame = Frame::new(160, 120);
/// renderer.render_into(&scene, &camera, &mut frame);
/// let centre = frame.index(80, 60);
/// assert_eq!(frame.seg[centre], 2);
/// assert!((frame.depth_m[centre] - (0.6 - 0.074)).abs() < 2e-3);
/// ```
#[derive(Clone, Debug, Default)]
pub struct RenderScene {
    /// The drawn meshes, in draw order (ties in depth go to the earlier item).
    pub items: Vec<RenderItem>,
    /// The lights.
    pub lighting: Lighting,
}

impl RenderScene {
    /// An empty scene with the given lights.
    pub fn new(lighting: Lighting) -> Self {
        Self { items: Vec::new(), lighting }
    }

    /// Total triangles of all items.
    pub fn triangle_count(&self) -> usize {
        self.items.iter().map(|i| i.mesh.triangle_count()).sum()
    }

    /// The world bounding box of all items (`None` when empty).
    pub fn world_aabb(&self) -> Option<Aabb> {
        self.items
            .iter()
            .map(RenderItem::world_aabb)
            .reduce(|a, b| Aabb { min: a.min.min(b.min), max: a.max.max(b.max) })
    }
}
