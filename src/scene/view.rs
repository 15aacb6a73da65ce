//! The scene as the camera sees it: render items for the table, the objects and the robot's
//! link visuals at their current poses, from meshes prepared once.

use std::collections::HashMap;
use std::sync::Arc;

use super::scene::{ID_TABLE, Scene};
use crate::geometry::TriMesh;
use crate::sensor::{Lighting, RenderItem, RenderMesh, RenderScene};

/// Prepared render meshes, keyed by the shared mesh they were made from (the `Arc`'s
/// address): build it once from the meshes every trial reuses, then share it read-only.
#[derive(Default)]
pub struct MeshCache {
    meshes: HashMap<usize, Arc<RenderMesh>>,
}

fn key(mesh: &Arc<TriMesh>) -> usize {
    Arc::as_ptr(mesh) as usize
}

impl MeshCache {
    /// Prepares a mesh (once).
    pub fn add(&mut self, mesh: &Arc<TriMesh>) {
        self.meshes.entry(key(mesh)).or_insert_with(|| Arc::new(RenderMesh::new(mesh)));
    }

    /// The prepared form of a mesh: from the cache, or prepared now when it is not there.
    pub fn get(&self, mesh: &Arc<TriMesh>) -> Arc<RenderMesh> {
        self.meshes.get(&key(mesh)).cloned().unwrap_or_else(|| Arc::new(RenderMesh::new(mesh)))
    }

    /// Prepares every mesh of a scene.
    pub fn add_scene(&mut self, scene: &Scene) {
        self.add(&scene.table.visual);
        for o in &scene.objects {
            self.add(&o.asset.visual);
        }
        for l in &scene.links {
            for (mesh, _, _) in &l.visuals {
                self.add(mesh);
            }
        }
    }
}

/// The render scene of `scene` at its current poses; segmentation ids are the scene's
/// instance ids (table, links, objects).
pub fn render_scene(scene: &Scene, meshes: &MeshCache, lighting: Lighting) -> RenderScene {
    let mut out = RenderScene::new(lighting);
    let table_pose = *scene.world.bodies[scene.table.body].position();
    let mut table = RenderItem::new(meshes.get(&scene.table.visual), table_pose, scene.table.material, ID_TABLE);
    // The table shades nothing above it; skipping it in the shadow map saves time.
    table.casts_shadow = false;
    out.items.push(table);
    for o in &scene.objects {
        let pose = *scene.world.bodies[o.body].position();
        out.items.push(RenderItem::new(meshes.get(&o.asset.visual), pose, o.asset.material, o.instance_id));
    }
    for l in &scene.links {
        let pose = *scene.world.bodies[l.body].position();
        for (mesh, link_from_mesh, material) in &l.visuals {
            out.items.push(RenderItem::new(meshes.get(mesh), pose * *link_from_mesh, *material, l.instance_id));
        }
    }
    out
}
