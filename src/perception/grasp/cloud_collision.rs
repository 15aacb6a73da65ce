//! Model-free collision checks of the gripper against an observed cloud: points inside the
//! (inflated) gripper boxes, swept back along the approach, and the box corners against the
//! fitted table plane.
//!
//! The table's own points are left out of the cloud and stood for by its plane: its noisy
//! points would otherwise block every grasp near it, and the plane also covers the table
//! where objects hide it from the camera.

use super::point_grid::PointGrid;
use super::table_plane::TablePlane;
use crate::geometry::Aabb;
use crate::math::{Pose3, Vec3};

/// Grid cell of the collision cloud, metres.
const CELL_M: f32 = 0.02;

/// An observed cloud (without the table) prepared for collision checks.
pub struct CloudCollider {
    points: Vec<Vec3>,
    is_target: Vec<bool>,
    grid: PointGrid,
    plane: Option<TablePlane>,
}

/// What one check tests, in the tcp frame.
pub struct CollisionQuery<'a> {
    /// The gripper's boxes (already grown by the clearance): no point may be inside them,
    /// at the grasp or anywhere back along the approach for `sweep_back_m`.
    pub solid: &'a [Aabb],
    /// Regions only the target may occupy (between the pads): another object's points
    /// there would be squeezed with it.
    pub target_only: &'a [Aabb],
    /// How far back along the approach the solid boxes sweep, metres (the pregrasp distance).
    pub sweep_back_m: f32,
    /// Every corner of the solid boxes must be this far above the table plane, metres.
    pub table_margin_m: f32,
}

impl CloudCollider {
    /// A collider over `points`, of which those flagged in `is_target` belong to the object
    /// being grasped; `plane` is the table.
    pub fn new(points: Vec<Vec3>, is_target: Vec<bool>, plane: Option<TablePlane>) -> Self {
        assert_eq!(points.len(), is_target.len(), "one flag per point");
        let grid = PointGrid::new(&points, CELL_M);
        Self { points, is_target, grid, plane }
    }

    /// The points.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// Whether the gripper at `world_from_tcp` collides, as `query` says.
    pub fn collides(&self, world_from_tcp: &Pose3, query: &CollisionQuery) -> bool {
        let tcp_from_world = world_from_tcp.inverse();
        let swept: Vec<Aabb> = query
            .solid
            .iter()
            .map(|b| Aabb { min: Vec3::new(b.min.x, b.min.y, b.min.z - query.sweep_back_m), max: b.max })
            .collect();
        if let Some(plane) = &self.plane {
            let low = swept.iter().flat_map(corners).map(|c| plane.height(world_from_tcp.transform_point(c)));
            if low.fold(f32::MAX, f32::min) < query.table_margin_m {
                return true;
            }
        }
        let hit = |b: &Aabb, target_allowed: bool| {
            let bounds = world_bounds(world_from_tcp, b);
            self.grid.any_near(&bounds, |i| {
                if target_allowed && self.is_target[i as usize] {
                    return false;
                }
                let q = tcp_from_world.transform_point(self.points[i as usize]);
                q.cmpge(b.min).all() && q.cmple(b.max).all()
            })
        };
        swept.iter().any(|b| hit(b, false)) || query.target_only.iter().any(|b| hit(b, true))
    }
}

/// The eight corners of a box.
fn corners(b: &Aabb) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { b.min.x } else { b.max.x },
            if k & 2 == 0 { b.min.y } else { b.max.y },
            if k & 4 == 0 { b.min.z } else { b.max.z },
        )
    })
}

/// The world-aligned bounds of a tcp-frame box.
fn world_bounds(world_from_tcp: &Pose3, b: &Aabb) -> Aabb {
    let mut out = Aabb { min: Vec3::splat(f32::MAX), max: Vec3::splat(f32::MIN) };
    for c in corners(b) {
        let w = world_from_tcp.transform_point(c);
        out.min = out.min.min(w);
        out.max = out.max.max(w);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_in_a_swept_box_and_low_corners_collide() {
        let plane = TablePlane { normal: Vec3::Z, offset: 0.0 };
        // A point 5 cm above the tcp: inside the box only when it sweeps back (up).
        let collider = CloudCollider::new(vec![Vec3::new(0.0, 0.0, 0.25)], vec![false], Some(plane));
        let solid = [Aabb { min: Vec3::splat(-0.01), max: Vec3::splat(0.01) }];
        // tcp at z = 0.2, approach straight down (tcp z = world -z).
        let pose =
            Pose3::from_parts(Vec3::new(0.0, 0.0, 0.2), crate::math::Quat::from_rotation_x(std::f32::consts::PI));
        let mut q = CollisionQuery { solid: &solid, target_only: &[], sweep_back_m: 0.0, table_margin_m: 0.005 };
        assert!(!collider.collides(&pose, &q));
        q.sweep_back_m = 0.1;
        assert!(collider.collides(&pose, &q));
        q.sweep_back_m = 0.0;
        let low = Pose3::from_parts(Vec3::new(0.0, 0.0, 0.012), pose.rotation);
        assert!(collider.collides(&low, &q), "a corner 2 mm above the table");
    }
}
