//! Where two flat parallel pads touch an object: the support points of its surface along the
//! closing axis, inside the pads' rectangle.
//!
//! Point-finger antipodal sampling picks two surface points, but flat pads touch a curved
//! object wherever its surface is extreme along the closing axis. A grasp is centred on those
//! extremes (so both pads touch at once) and is force closure when the surface normals there
//! lie inside the friction cones about the closing axis.

use super::gripper_model::GripperModel;
use crate::math::Vec3;

/// The pads' contact with an object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadContact {
    /// The point midway between the two contacts, on the original pinch line, metres.
    pub center: Vec3,
    /// Distance between the two contacts along the closing axis, metres.
    pub width_m: f32,
    /// Largest angle between a contact's surface normal and its pad's normal, radians.
    pub cone_angle_rad: f32,
}

/// Surface points closer than this to an extreme count towards its contact patch, metres.
const PATCH_M: f32 = 0.001;

/// The contact of pads closing along `closing` (unit), approaching along `approach` (unit,
/// perpendicular), with the tcp at `center`, on a mesh given by its vertices and vertex
/// normals. `None` when no surface lies between the pads.
pub fn pad_contact(
    positions: &[Vec3],
    normals: &[Vec3],
    center: Vec3,
    approach: Vec3,
    closing: Vec3,
    gripper: &GripperModel,
) -> Option<PadContact> {
    let side = closing.cross(approach);
    let half_width = 0.5 * gripper.pad_width_m;
    let (a_min, a_max) = (gripper.tcp_to_fingertip_m - gripper.pad_length_m, gripper.tcp_to_fingertip_m);
    let mut s_min = f32::MAX;
    let mut s_max = f32::MIN;
    let inside = |v: Vec3| {
        let r = v - center;
        let a = r.dot(approach);
        a >= a_min && a <= a_max && r.dot(side).abs() <= half_width
    };
    for &v in positions {
        if inside(v) {
            let s = (v - center).dot(closing);
            s_min = s_min.min(s);
            s_max = s_max.max(s);
        }
    }
    if s_min > s_max {
        return None;
    }
    let mut n_min = Vec3::ZERO;
    let mut n_max = Vec3::ZERO;
    for (&v, &n) in positions.iter().zip(normals) {
        if !inside(v) {
            continue;
        }
        let s = (v - center).dot(closing);
        if s <= s_min + PATCH_M {
            n_min += n;
        }
        if s >= s_max - PATCH_M {
            n_max += n;
        }
    }
    let angle = |n: Vec3, pad_normal: Vec3| n.normalize_or_zero().dot(pad_normal).clamp(-1.0, 1.0).acos();
    let cone_angle_rad = angle(n_max, closing).max(angle(n_min, -closing));
    Some(PadContact { center: center + closing * (0.5 * (s_min + s_max)), width_m: s_max - s_min, cone_angle_rad })
}
