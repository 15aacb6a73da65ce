//! A banana lying flat: an elliptical section, tapered at the blossom end and narrowing to a
//! stalk, swept along a circular arc; collision as convex slices along the arc.
//!
//! A real banana is curved much less than its YCB bounding box (0.178 x 0.109) suggests for an
//! arc laid along x: the YCB mesh lies turned in its frame. The generator therefore bends a
//! banana of natural proportions (`bend_deg`) and turns it about z until its bounding box has
//! the catalogue's ratio, then scales it onto the box exactly.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, Section, bounds};
use super::shape::{Dims, Generated, lerp_steps};
use crate::error::InputError;
use crate::math::{DQuat, DVec3};

/// Sections along the visual mesh (the collision slices span four steps each).
const STEPS: usize = 48;
/// Points around each section, half a step off its axes (see [`Section::staggered`]).
const SEGMENTS: usize = 24;
/// Convex slices of the collision shape.
const SLICES: usize = 12;

/// A banana lying flat, curved in the xy plane.
///
/// The bounding box is exactly `length_m` x `width_m` x `thickness_m` when a turn about z can
/// give the bent banana that box's ratio; otherwise the banana is not turned and is stretched
/// onto the box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BananaShape {
    /// Bounding box along x, metres (required).
    pub length_m: f64,
    /// Bounding box along y, metres (required).
    pub width_m: f64,
    /// Bounding box along z (the thickest section's height), metres (required).
    pub thickness_m: f64,
    /// Angle the centre line turns through from end to end, degrees, 10..=200 (default: 100).
    #[serde(default = "default_bend")]
    pub bend_deg: f64,
    /// Width of the section in the plane of the arc over its height (default: 1.1).
    #[serde(default = "default_aspect")]
    pub section_aspect: f64,
    /// Length of the stalk along the arc, metres (default: 0.02).
    #[serde(default = "default_stalk_length")]
    pub stalk_length_m: f64,
    /// Diameter of the stalk, metres (default: 0.011).
    #[serde(default = "default_stalk_diameter")]
    pub stalk_diameter_m: f64,
    /// Diameter of the blunt blossom end, metres (default: 0.007).
    #[serde(default = "default_tip_diameter")]
    pub tip_diameter_m: f64,
}

fn default_bend() -> f64 {
    100.0
}

fn default_aspect() -> f64 {
    1.1
}

fn default_stalk_length() -> f64 {
    0.02
}

fn default_stalk_diameter() -> f64 {
    0.011
}

fn default_tip_diameter() -> f64 {
    0.007
}

/// Exponent of the body's taper: higher keeps it thick over more of its length.
const TAPER_EXPONENT: f64 = 2.5;

impl BananaShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("length_m", self.length_m)?;
        c.positive("width_m", self.width_m)?;
        c.positive("thickness_m", self.thickness_m)?;
        c.within("bend_deg", self.bend_deg, 10.0, 200.0)?;
        c.within("section_aspect", self.section_aspect, 0.5, 2.0)?;
        c.positive("stalk_length_m", self.stalk_length_m)?;
        c.below("stalk_length_m", self.stalk_length_m, 0.3 * self.length_m, "0.3 x length_m")?;
        c.positive("stalk_diameter_m", self.stalk_diameter_m)?;
        c.below("stalk_diameter_m", self.stalk_diameter_m, self.thickness_m, "thickness_m")?;
        c.positive("tip_diameter_m", self.tip_diameter_m)?;
        c.below("tip_diameter_m", self.tip_diameter_m, self.thickness_m, "thickness_m")?;
        c.below("thickness_m", self.thickness_m, self.width_m, "width_m")
    }

    /// The sections of a banana whose centre line is `arc_m` long, turned by `yaw` about z.
    fn sections(&self, arc_m: f64, yaw: f64) -> Vec<Section> {
        let bend = self.bend_deg.to_radians();
        let rho = arc_m / bend;
        let stalk = (self.stalk_length_m / arc_m).min(0.5);
        let turn = DQuat::from_rotation_z(yaw);
        // The rings are staggered so that each section rests on a flat facet (a face-to-face
        // contact per collision slice); the facets' height is the thickness.
        let facet = (PI / SEGMENTS as f64).cos();
        let half_t = 0.5 * self.thickness_m / facet;
        (0..=STEPS)
            .map(|i| {
                let t = lerp_steps(0.0, 1.0, i, STEPS);
                // Half height of the section: the body tapers to the blossom tip at t = 0
                // and into the stalk, which runs on to t = 1.
                let body = t / (1.0 - stalk);
                let (b, a) = if body >= 1.0 {
                    (0.5 * self.stalk_diameter_m, 0.5 * self.stalk_diameter_m)
                } else {
                    let u = (2.0 * body - 1.0).abs();
                    let taper = (1.0 - u.powf(TAPER_EXPONENT)).powf(1.0 / TAPER_EXPONENT);
                    let floor = if body < 0.5 { self.tip_diameter_m } else { self.stalk_diameter_m };
                    let b = (taper * half_t).max(0.5 * floor);
                    (b, (self.section_aspect * b).max(0.5 * floor))
                };
                let psi = bend * (t - 0.5);
                let (s, c) = psi.sin_cos();
                let centre = turn * DVec3::new(rho * s, rho * c, b * facet);
                let radial = turn * DVec3::new(s, c, 0.0);
                Section { centre, u: radial, v: DVec3::Z, radius_u: a, radius_v: b, staggered: true }
            })
            .collect()
    }

    /// The bounding box of the sections' rings along x and y.
    fn extent(sections: &[Section]) -> (f64, f64) {
        let points: Vec<DVec3> = sections.iter().flat_map(|s| s.ring(SEGMENTS)).collect();
        let (lo, hi) = bounds(&points);
        (hi.x - lo.x, hi.y - lo.y)
    }

    /// The turn about z, in [0, pi/4], whose bounding box has the ratio length / width, found
    /// by bisection (the ratio falls as the banana turns); 0 when even the unturned banana
    /// is too stubby.
    fn yaw_for_ratio(&self, arc_m: f64) -> f64 {
        let target = self.length_m / self.width_m;
        let ratio = |yaw: f64| {
            let (x, y) = Self::extent(&self.sections(arc_m, yaw));
            x / y
        };
        if ratio(0.0) <= target {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, 0.25 * PI);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if ratio(mid) > target { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    }

    /// The centre line's length and the turn about z that give the bounding box's ratio at
    /// its length (a fixed-point iteration on the length).
    fn fit(&self) -> (f64, f64) {
        let mut arc = 1.1 * self.length_m;
        let mut yaw = 0.0;
        for _ in 0..8 {
            yaw = self.yaw_for_ratio(arc);
            let (x, _) = Self::extent(&self.sections(arc, yaw));
            arc *= self.length_m / x;
        }
        (arc, yaw)
    }

    /// The final sections: the fitted banana, the remainder taken up by a scaling in x and y.
    fn fitted_sections(&self) -> Vec<Section> {
        let (arc, yaw) = self.fit();
        let mut sections = self.sections(arc, yaw);
        let (x, y) = Self::extent(&sections);
        let scale = DVec3::new(self.length_m / x, self.width_m / y, 1.0);
        for s in &mut sections {
            // u lies in the xy plane and v is +z, so the scaled ring is again an ellipse on
            // the scaled axes: exactly the rings' points scaled.
            let u = s.u * scale;
            s.centre *= scale;
            s.radius_u *= u.length();
            s.u = u.normalize();
        }
        sections
    }

    pub(crate) fn generate(&self) -> Generated {
        let sections = self.fitted_sections();
        let visual = MeshBuilder::sweep(&sections, SEGMENTS);
        let per = STEPS / SLICES;
        let pieces = (0..SLICES)
            .map(|k| {
                let mut points = sections[k * per].ring(SEGMENTS);
                points.extend(sections[(k + 1) * per].ring(SEGMENTS));
                (format!("slice_{k:02}"), points)
            })
            .collect();
        Generated { visual, pieces, centre_xy: true }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ycb() -> BananaShape {
        BananaShape {
            length_m: 0.178,
            width_m: 0.109,
            thickness_m: 0.037,
            bend_deg: default_bend(),
            section_aspect: default_aspect(),
            stalk_length_m: default_stalk_length(),
            stalk_diameter_m: default_stalk_diameter(),
            tip_diameter_m: default_tip_diameter(),
        }
    }

    #[test]
    fn a_natural_banana_fits_the_ycb_box_by_a_modest_turn() {
        let b = ycb();
        let (arc, yaw) = b.fit();
        // A banana about 0.2 m along its centre line, turned by well under 45 degrees.
        println!("centre line {arc:.4} m, turned {:.2} deg", yaw.to_degrees());
        assert!((0.17..0.24).contains(&arc), "centre line {arc} m");
        assert!((0.05..0.6).contains(&yaw), "turn {} deg", yaw.to_degrees());
        // Little is left for the final scaling.
        let (x, y) = BananaShape::extent(&b.sections(arc, yaw));
        assert!((x / b.length_m - 1.0).abs() < 0.01 && (y / b.width_m - 1.0).abs() < 0.01, "{x} x {y}");
    }
}
