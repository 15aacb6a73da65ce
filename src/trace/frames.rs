//! The named frames of a trace: the table, every robot link, every object and the camera, with
//! their world poses at a physics step.
//!
//! Frame names are shared by the MCAP trace (Foxglove frame ids), the Rerun recording (entity
//! paths below `world/`) and the MCAP-to-Rerun conversion: `table`, `links/<urdf link>`,
//! `objects/<catalogue name>` and `camera` (the optical frame: x right, y down, z forward).

use crate::execution::ArmDriver;
use crate::math::Pose3;
use crate::scene::Scene;

/// The root frame every other frame is given in.
pub const WORLD_FRAME: &str = "world";
/// The camera's optical frame.
pub const CAMERA_FRAME: &str = "camera";
/// The table's frame (its box's centre).
pub const TABLE_FRAME: &str = "table";

/// The frame name of a robot link.
pub fn link_frame(link_name: &str) -> String {
    format!("links/{link_name}")
}

/// The frame names of a scene, in the order [`SceneFrames::poses_into`] writes their poses:
/// the table, the links in scene order, the objects in scene order (target first), the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFrames {
    /// Every frame's name.
    pub names: Vec<String>,
}

impl SceneFrames {
    /// The frames of a scene. Objects get `objects/<name>`, and `objects/<name>_<k>` when a
    /// name repeats (k its index in the scene), so that every frame name is unique.
    pub fn new(scene: &Scene) -> Self {
        let mut names = vec![TABLE_FRAME.to_string()];
        names.extend(scene.links.iter().map(|l| link_frame(&l.name)));
        for (i, o) in scene.objects.iter().enumerate() {
            names.push(object_frame(scene, i, &o.asset.name));
        }
        names.push(CAMERA_FRAME.to_string());
        Self { names }
    }

    /// The world pose of every frame at the scene's current state, into `out` (cleared first).
    pub fn poses_into(&self, scene: &Scene, driver: &ArmDriver, out: &mut Vec<Pose3>) {
        out.clear();
        out.push(*scene.world.bodies[scene.table.body].position());
        out.extend(scene.links.iter().map(|l| *scene.world.bodies[l.body].position()));
        out.extend(scene.objects.iter().map(|o| *scene.world.bodies[o.body].position()));
        out.push(driver.world_from_camera(&driver.q()));
    }

    /// The frame name of object `index` of the scene.
    pub fn object(&self, index: usize) -> &str {
        &self.names[1 + self.link_count() + index]
    }

    fn link_count(&self) -> usize {
        self.names.iter().filter(|n| n.starts_with("links/")).count()
    }
}

fn object_frame(scene: &Scene, index: usize, name: &str) -> String {
    let repeats = scene.objects.iter().filter(|o| o.asset.name == name).count() > 1;
    if repeats { format!("objects/{name}_{index}") } else { format!("objects/{name}") }
}
