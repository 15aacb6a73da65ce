//! Contact queries on a stepped scene: who touches whom, how deep, how hard.
//!
//! Penetration is read from the narrow phase's contact manifolds (negative distances), so it
//! measures what the solver left, not a separate geometric test.

use rapier3d::prelude::{ColliderHandle, ContactPair};

use super::scene::Scene;

/// The deepest penetration, metres (>= 0), of a collider into anything it touches.
pub fn max_penetration_m(scene: &Scene, collider: ColliderHandle) -> f32 {
    scene
        .world
        .narrow_phase
        .contact_pairs_with(collider)
        .filter_map(|pair| pair.find_deepest_contact())
        .map(|(_, c)| (-c.dist).max(0.0))
        .fold(0.0, f32::max)
}

/// Surfaces closer than this count as touching, metres. Rapier also reports speculative
/// contacts up to its prediction distance (2 cm here) apart; those are not touches.
pub const TOUCH_DISTANCE_M: f32 = 0.001;

/// Whether a contact pair has a point closer than [`TOUCH_DISTANCE_M`].
pub fn pair_touches(pair: &ContactPair) -> bool {
    pair.manifolds().iter().any(|m| m.points.iter().any(|c| c.dist <= TOUCH_DISTANCE_M))
}

/// Whether two colliders touch.
pub fn touching(scene: &Scene, a: ColliderHandle, b: ColliderHandle) -> bool {
    scene.world.narrow_phase.contact_pair(a, b).is_some_and(pair_touches)
}

/// The colliders an object has active contacts with.
pub fn touching_colliders(scene: &Scene, collider: ColliderHandle) -> Vec<ColliderHandle> {
    scene
        .world
        .narrow_phase
        .contact_pairs_with(collider)
        .filter(|p| pair_touches(p))
        .map(|p| if p.collider1 == collider { p.collider2 } else { p.collider1 })
        .collect()
}

/// The magnitude of the contact force between two colliders during the last step, newtons.
pub fn contact_force_n(scene: &Scene, a: ColliderHandle, b: ColliderHandle) -> f32 {
    let dt = scene.dt_s();
    scene.world.narrow_phase.contact_pair(a, b).map_or(0.0, |p| p.total_impulse_magnitude() / dt)
}
