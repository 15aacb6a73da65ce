//! An object's meshes: the visual mesh (also its true shape) and its convex collision parts.

use crate::geometry::TriMesh;

/// The meshes of one object in the catalogue frame (+z up, lowest point at z = 0, footprint
/// centred on the origin), as generated or as read from the OBJ files.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectMeshes {
    /// The visual mesh: closed shells wound outward (a mug's handle is its own shell, its ends
    /// sunk into the wall).
    pub visual: TriMesh,
    /// Convex collision parts; Rapier takes the convex hull of each.
    pub collision_parts: Vec<TriMesh>,
    /// The OBJ object name of each collision part (`hull`, `wall_00`, `handle_03`, ...).
    pub collision_names: Vec<String>,
}

impl ObjectMeshes {
    /// The object's true shape for exact evaluation (grasp oracles, ground-truth masks): the
    /// visual mesh, which the renderer also draws, so that what is judged is what is seen.
    pub fn true_shape(&self) -> &TriMesh {
        &self.visual
    }
}
