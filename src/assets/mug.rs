//! A mug standing upright: a hollow body of revolution, open at the top, with a handle swept as
//! an elliptical tube along a half ellipse; collision as wall sectors, a bottom slab and a chain
//! of handle segments.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, Section, pie_slices, unit_angle};
use super::shape::{Dims, Generated, lerp_steps};
use crate::error::InputError;
use crate::math::DVec3;

/// Points around the visual body.
const SEGMENTS: usize = 48;
/// Steps of each rounded edge of the body's profile.
const FILLET_STEPS: usize = 4;
/// Steps of the rounded lip.
const LIP_STEPS: usize = 6;
/// Sections along the visual handle (the collision chain takes every third).
const HANDLE_STEPS: usize = 24;
/// Points around the visual handle's cross-section (the collision chain takes every other one).
const HANDLE_SEGMENTS: usize = 16;
/// Convex wall sectors of the collision shape.
const WALL_SECTORS: usize = 16;

/// A mug of revolution about +z with a handle on +x; the origin is on the body's axis.
///
/// The bounding box is `handle_span_m` along x (from -radius to the handle's outer edge),
/// `diameter_m` along y and `height_m` along z. The handle's ends sit inside the wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MugShape {
    /// Outer diameter of the body, metres (required).
    pub diameter_m: f64,
    /// Height of the body, metres (required).
    pub height_m: f64,
    /// Wall thickness, metres (required).
    pub wall_m: f64,
    /// Thickness of the bottom, metres (default: `wall_m`).
    #[serde(default)]
    pub bottom_m: Option<f64>,
    /// Width across the body and the handle, metres (required).
    pub handle_span_m: f64,
    /// Height of the handle from its lowest to its highest point, metres (required).
    pub handle_height_m: f64,
    /// Height of the handle's centre above the resting plane, metres (default: 0.55 x
    /// `height_m`).
    #[serde(default)]
    pub handle_centre_height_m: Option<f64>,
    /// Thickness of the handle's tube in the handle's plane, metres (default: 0.009).
    #[serde(default = "default_handle_thickness")]
    pub handle_thickness_m: f64,
    /// Width of the handle's tube across the handle's plane (along y), metres (default: 0.013).
    #[serde(default = "default_handle_width")]
    pub handle_width_m: f64,
}

fn default_handle_thickness() -> f64 {
    0.009
}

fn default_handle_width() -> f64 {
    0.013
}

impl MugShape {
    fn bottom(&self) -> f64 {
        self.bottom_m.unwrap_or(self.wall_m)
    }

    fn handle_centre(&self) -> f64 {
        self.handle_centre_height_m.unwrap_or(0.55 * self.height_m)
    }

    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("diameter_m", self.diameter_m)?;
        c.positive("height_m", self.height_m)?;
        c.positive("wall_m", self.wall_m)?;
        c.below("wall_m", self.wall_m, 0.25 * self.diameter_m, "a quarter of diameter_m")?;
        c.positive("bottom_m", self.bottom())?;
        c.below("bottom_m", self.bottom(), 0.5 * self.height_m, "half of height_m")?;
        c.positive("handle_thickness_m", self.handle_thickness_m)?;
        c.positive("handle_width_m", self.handle_width_m)?;
        c.positive("handle_height_m", self.handle_height_m)?;
        c.positive("handle_centre_height_m", self.handle_centre())?;
        c.positive("handle_span_m", self.handle_span_m)?;
        let r = 0.5 * self.diameter_m;
        c.below("handle_width_m", self.handle_width_m, r, "the body's radius")?;
        // The handle's loop must leave a gap between the body and its inner edge.
        let gap = self.handle_span_m - self.diameter_m - 2.0 * self.handle_thickness_m;
        c.require("handle_span_m", gap > 0.0, || {
            "must exceed diameter_m + 2 x handle_thickness_m, leaving a gap inside the handle".into()
        })?;
        c.below("handle_thickness_m", self.handle_thickness_m, self.handle_height_m, "handle_height_m")?;
        let half = 0.5 * self.handle_height_m;
        c.require("handle_height_m", self.handle_centre() + half < self.height_m, || {
            "the handle must end below the body's top (handle_centre_height_m + handle_height_m / 2 < height_m)".into()
        })?;
        c.require("handle_height_m", self.handle_centre() - half > 0.0, || {
            "the handle must stay above the resting plane (handle_centre_height_m > handle_height_m / 2)".into()
        })?;
        // The handle's ends must sit inside the wall at the tube's full width.
        let end_x = r - 0.5 * self.wall_m;
        let outer_at_edge = (r * r - 0.25 * self.handle_width_m * self.handle_width_m).sqrt();
        c.require("handle_width_m", end_x < outer_at_edge, || {
            "too wide for the handle's ends to stay inside the wall".into()
        })
    }

    /// The body's profile: out along the bottom, up the outside, over the lip, down the inside
    /// and in along the inner bottom.
    fn body_profile(&self) -> Vec<[f64; 2]> {
        let (r, h, w, b) = (0.5 * self.diameter_m, self.height_m, self.wall_m, self.bottom());
        let ri = r - w;
        let fo = (0.6 * w).min(0.003);
        let fi = (0.8 * w).min(0.004);
        let mut p = vec![[0.0, 0.0], [r - fo, 0.0]];
        for k in 1..=FILLET_STEPS {
            let a = lerp_steps(0.0, 0.5 * PI, k, FILLET_STEPS);
            p.push([r - fo + fo * a.sin(), fo - fo * a.cos()]);
        }
        let lip_c = [r - 0.5 * w, h - 0.5 * w];
        p.push([r, lip_c[1]]);
        for k in 1..=LIP_STEPS {
            let a = lerp_steps(0.0, PI, k, LIP_STEPS);
            let (s, c) = if k == LIP_STEPS { (0.0, -1.0) } else { a.sin_cos() };
            p.push([lip_c[0] + 0.5 * w * c, lip_c[1] + 0.5 * w * s]);
        }
        p.push([ri, b + fi]);
        for k in 1..=FILLET_STEPS {
            let a = lerp_steps(0.0, 0.5 * PI, k, FILLET_STEPS);
            p.push([ri - fi + fi * a.cos(), b + fi - fi * a.sin()]);
        }
        p.push([0.0, b]);
        p
    }

    /// The handle's cross-sections from its top end to its bottom end, in the xz plane.
    fn handle_sections(&self) -> Vec<Section> {
        let r = 0.5 * self.diameter_m;
        let t = 0.5 * self.handle_thickness_m;
        let x0 = r - 0.5 * self.wall_m;
        let a = self.handle_span_m - r - t - x0;
        let b = 0.5 * self.handle_height_m - t;
        let zc = self.handle_centre();
        (0..=HANDLE_STEPS)
            .map(|i| {
                let theta = lerp_steps(0.0, PI, i, HANDLE_STEPS);
                let (s, c) = match i {
                    0 => (0.0, 1.0),
                    _ if i == HANDLE_STEPS => (0.0, -1.0),
                    _ if 2 * i == HANDLE_STEPS => (1.0, 0.0),
                    _ => theta.sin_cos(),
                };
                let centre = DVec3::new(x0 + a * s, 0.0, zc + b * c);
                let tangent = DVec3::new(a * c, 0.0, -b * s).normalize();
                // In the handle's plane, across the tangent.
                let u = DVec3::Y.cross(tangent);
                Section { centre, u, v: DVec3::Y, radius_u: t, radius_v: 0.5 * self.handle_width_m, staggered: false }
            })
            .collect()
    }

    pub(crate) fn generate(&self) -> Generated {
        let mut visual = MeshBuilder::revolve(&self.body_profile(), SEGMENTS);
        let sections = self.handle_sections();
        visual.append(&MeshBuilder::sweep(&sections, HANDLE_SEGMENTS));

        let (r, h, b) = (0.5 * self.diameter_m, self.height_m, self.bottom());
        let mut pieces = Vec::new();
        // The inner faces of the sectors are chords; placing their corners on the circle
        // circumscribing the bore keeps every chord outside the bore, so the opening stays
        // as wide as the visual one.
        let n = WALL_SECTORS;
        let ri = (r - self.wall_m) / (PI / n as f64).cos();
        for j in 0..n {
            let mut points = Vec::new();
            for z in [0.0, h] {
                for k in [2 * j, 2 * j + 1, 2 * j + 2] {
                    let (s, c) = unit_angle(k, 2 * n);
                    points.push(DVec3::new(r * c, r * s, z));
                }
                for k in [j, j + 1] {
                    let (s, c) = unit_angle(k, n);
                    points.push(DVec3::new(ri * c, ri * s, z));
                }
            }
            pieces.push((format!("wall_{j:02}"), points));
        }
        // The bottom as pie slices under the wall sectors (see `pie_slices` for why not one
        // disc).
        let rim = |z: f64| -> Vec<DVec3> {
            (0..2 * n)
                .map(|k| {
                    let (s, c) = unit_angle(k, 2 * n);
                    DVec3::new(r * c, r * s, z)
                })
                .collect()
        };
        let axis = [DVec3::ZERO, DVec3::new(0.0, 0.0, b)];
        for (name, points) in pie_slices(&[rim(0.0), rim(b)], &axis, n) {
            pieces.push((name.replace("slice", "bottom"), points));
        }
        let step = 3;
        for (i, pair) in sections.iter().step_by(step).collect::<Vec<_>>().windows(2).enumerate() {
            let mut points = pair[0].ring(HANDLE_SEGMENTS / 2);
            points.extend(pair[1].ring(HANDLE_SEGMENTS / 2));
            pieces.push((format!("handle_{i:02}"), points));
        }
        Generated { visual, pieces, centre_xy: false }
    }
}
