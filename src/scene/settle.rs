//! Settling: stepping a freshly dropped scene until every object is at rest, then checking
//! that each rests on the table, inside the placement region, upright and not interpenetrating.

use serde::{Deserialize, Serialize};

use super::contacts::max_penetration_m;
use super::scene::Scene;
use crate::math::Vec3;
use crate::scenario::spec::Placement;

/// Linear speed below which an object counts as at rest, m/s.
pub const REST_LINEAR_M_S: f32 = 0.005;
/// Angular speed below which an object counts as at rest, rad/s.
pub const REST_ANGULAR_RAD_S: f32 = 0.05;
/// How long every object must stay at rest before the scene is settled, seconds.
pub const REST_HOLD_S: f32 = 0.2;
/// Deepest penetration a settled object may show, metres.
pub const MAX_PENETRATION_M: f32 = 0.002;
/// Largest tilt of an object's up axis from the vertical before it counts as fallen over, degrees.
pub const MAX_TILT_DEG: f32 = 25.0;

/// How one object came to rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectRest {
    /// Catalogue name.
    pub name: String,
    /// Final position of its origin, world metres.
    pub position_m: [f32; 3],
    /// Angle between its up axis and the world's z, degrees.
    pub tilt_deg: f32,
    /// Height of its lowest point above the table top, metres (negative: below it).
    pub lowest_z_m: f32,
    /// Deepest penetration into anything it touches, metres.
    pub penetration_m: f32,
    /// Speed at the end, m/s.
    pub speed_m_s: f32,
    /// What is wrong, if anything: `moving`, `off_table`, `outside_region`, `fallen`,
    /// `interpenetrating`.
    pub problems: Vec<String>,
}

/// The outcome of settling a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleReport {
    /// Whether every object came to rest within the time limit.
    pub at_rest: bool,
    /// Simulated time taken, seconds.
    pub time_s: f32,
    /// Each object, in scene order.
    pub objects: Vec<ObjectRest>,
}

impl SettleReport {
    /// Whether the scene settled and every object passed every check.
    pub fn ok(&self) -> bool {
        self.at_rest && self.objects.iter().all(|o| o.problems.is_empty())
    }

    /// A one-line account of the problems, empty when `ok()`.
    pub fn problems(&self) -> String {
        let mut parts = Vec::new();
        if !self.at_rest {
            parts.push(format!("not at rest after {:.2} s", self.time_s));
        }
        for o in &self.objects {
            if !o.problems.is_empty() {
                parts.push(format!(
                    "{}: {} (z_low {:.4} m, tilt {:.1} deg, penetration {:.4} m, speed {:.4} m/s)",
                    o.name,
                    o.problems.join(", "),
                    o.lowest_z_m,
                    o.tilt_deg,
                    o.penetration_m,
                    o.speed_m_s
                ));
            }
        }
        parts.join("; ")
    }
}

/// Steps the scene until every object is at rest for [`REST_HOLD_S`] (or asleep), at most
/// `max_s` of simulated time, then checks where each object ended.
pub fn settle(scene: &mut Scene, max_s: f32, placement: &Placement) -> SettleReport {
    let dt = scene.dt_s();
    let hold_steps = (REST_HOLD_S / dt).ceil() as u32;
    let max_steps = (max_s / dt).ceil() as u64;
    let mut calm_steps = 0u32;
    let start = scene.steps;
    let mut at_rest = false;
    while scene.steps - start < max_steps {
        scene.step();
        let calm = scene.objects.iter().all(|o| {
            let b = &scene.world.bodies[o.body];
            b.is_sleeping() || (b.linvel().length() < REST_LINEAR_M_S && b.angvel().length() < REST_ANGULAR_RAD_S)
        });
        calm_steps = if calm { calm_steps + 1 } else { 0 };
        if calm_steps >= hold_steps {
            at_rest = true;
            break;
        }
    }
    let time_s = (scene.steps - start) as f32 * dt;
    let objects = (0..scene.objects.len()).map(|k| object_rest(scene, k, placement)).collect();
    SettleReport { at_rest, time_s, objects }
}

fn object_rest(scene: &Scene, k: usize, placement: &Placement) -> ObjectRest {
    let o = &scene.objects[k];
    let body = &scene.world.bodies[o.body];
    let pose = *body.position();
    let collider = &scene.world.colliders[o.collider];
    let aabb = collider.compute_aabb();
    let up = pose.rotation * Vec3::Z;
    let tilt_deg = up.z.clamp(-1.0, 1.0).acos().to_degrees();
    let penetration_m = max_penetration_m(scene, o.collider);
    let speed = body.linvel().length();
    let mut problems = Vec::new();
    if !body.is_sleeping() && (speed >= REST_LINEAR_M_S || body.angvel().length() >= REST_ANGULAR_RAD_S) {
        problems.push("moving".to_string());
    }
    let t = &scene.table;
    let table_pose = *scene.world.bodies[t.body].position();
    let on_table_xy = (pose.translation.x - table_pose.translation.x).abs() <= 0.5 * t.size_m[0]
        && (pose.translation.y - table_pose.translation.y).abs() <= 0.5 * t.size_m[1];
    if !on_table_xy || aabb.mins.z < -MAX_PENETRATION_M || aabb.mins.z > 0.05 {
        problems.push("off_table".to_string());
    }
    let in_region = (pose.translation.x - placement.region_center_m[0]).abs() <= 0.5 * placement.region_size_m[0]
        && (pose.translation.y - placement.region_center_m[1]).abs() <= 0.5 * placement.region_size_m[1];
    if !in_region {
        problems.push("outside_region".to_string());
    }
    if tilt_deg > MAX_TILT_DEG {
        problems.push("fallen".to_string());
    }
    if penetration_m > MAX_PENETRATION_M {
        problems.push("interpenetrating".to_string());
    }
    ObjectRest {
        name: o.asset.name.clone(),
        position_m: pose.translation.to_array(),
        tilt_deg,
        lowest_z_m: aabb.mins.z,
        penetration_m,
        speed_m_s: speed,
        problems,
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::geometry::TriMesh;
    use crate::scenario::ObjectPlacement;
    use crate::scenario::spec::{Physics, Table};
    use crate::scene::{ObjectAsset, build_scene};

    fn asset(name: &str, mesh: TriMesh, mass_kg: f32) -> Arc<ObjectAsset> {
        ObjectAsset::from_convex_mesh(name, mesh, mass_kg, 0.6)
    }

    fn at(name: &str, x: f32, y: f32, yaw: f32) -> ObjectPlacement {
        ObjectPlacement { object: name.into(), position_m: [x, y], yaw_rad: yaw }
    }

    #[test]
    fn peer_like_objects_settle_on_the_table() {
        let objects = vec![
            (asset("ball", TriMesh::sphere(0.037, 24, 12), 0.15), at("ball", -0.1, -0.1, 0.0)),
            (asset("can", TriMesh::cylinder(0.033, 0.122, 24), 0.37), at("can", 0.1, 0.1, 0.5)),
            (asset("box", TriMesh::cuboid(Vec3::new(0.115, 0.06, 0.038)), 0.09), at("box", 0.1, -0.1, 0.5)),
        ];
        let mut scene = build_scene(&Physics::default(), &Table::default(), &objects, 0.005, &[]);
        let report = settle(&mut scene, 3.0, &Placement::default());
        assert!(report.ok(), "{}", report.problems());
        for o in &report.objects {
            assert!(o.lowest_z_m.abs() < 0.002, "{o:?}");
        }
        // The can stands upright with its centre at half its height.
        let can = &report.objects[1];
        assert!((can.position_m[2] - 0.0).abs() < 0.002, "origin at the footprint: {can:?}");
    }

    #[test]
    fn an_object_dropped_beside_the_table_is_reported() {
        let objects = vec![(asset("box", TriMesh::cuboid(Vec3::splat(0.05)), 0.1), at("box", 0.7, 0.0, 0.0))];
        let mut scene = build_scene(&Physics::default(), &Table::default(), &objects, 0.005, &[]);
        let report = settle(&mut scene, 0.5, &Placement::default());
        assert!(!report.ok());
        assert!(report.objects[0].problems.iter().any(|p| p == "off_table"), "{}", report.problems());
    }
}
