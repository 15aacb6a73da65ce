//! A bottle standing upright: a body of revolution with a rounded base, a shoulder narrowing to
//! the neck, and a cap.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, pie_slices, revolved_rings};
use super::shape::{Dims, Generated, lerp_steps};
use crate::error::InputError;

/// Points around the visual mesh (the collision hull takes every other one).
const SEGMENTS: usize = 40;
/// Convex pie slices of the collision shape (see [`pie_slices`]).
const SLICES: usize = 10;
/// Steps of the shoulder curve.
const SHOULDER_STEPS: usize = 8;
/// Steps of each rounded edge.
const FILLET_STEPS: usize = 4;

/// A bottle of revolution about +z.
///
/// The bounding box is exactly `diameter_m` x `diameter_m` x `height_m` (the cap is narrower
/// than the body).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BottleShape {
    /// Body diameter, metres (required).
    pub diameter_m: f64,
    /// Height including the cap, metres (required).
    pub height_m: f64,
    /// Height of the shoulder from the body to the neck, metres (required).
    pub shoulder_height_m: f64,
    /// Diameter of the neck, metres (required).
    pub neck_diameter_m: f64,
    /// Height of the neck between the shoulder and the cap, metres (default: 0.01).
    #[serde(default = "default_neck_height")]
    pub neck_height_m: f64,
    /// Diameter of the cap, metres (required).
    pub cap_diameter_m: f64,
    /// Height of the cap, metres (required).
    pub cap_height_m: f64,
}

fn default_neck_height() -> f64 {
    0.01
}

impl BottleShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("diameter_m", self.diameter_m)?;
        c.positive("height_m", self.height_m)?;
        c.positive("shoulder_height_m", self.shoulder_height_m)?;
        c.positive("neck_diameter_m", self.neck_diameter_m)?;
        c.positive("neck_height_m", self.neck_height_m)?;
        c.positive("cap_diameter_m", self.cap_diameter_m)?;
        c.positive("cap_height_m", self.cap_height_m)?;
        c.below("neck_diameter_m", self.neck_diameter_m, self.cap_diameter_m, "cap_diameter_m")?;
        c.below("cap_diameter_m", self.cap_diameter_m, self.diameter_m, "diameter_m")?;
        let top = self.shoulder_height_m + self.neck_height_m + self.cap_height_m;
        c.below("shoulder_height_m", top, 0.8 * self.height_m, "0.8 x height_m for shoulder, neck and cap")
    }

    fn profile(&self, fillet_steps: usize, shoulder_steps: usize) -> Vec<[f64; 2]> {
        let (r, h) = (0.5 * self.diameter_m, self.height_m);
        let (rn, rc) = (0.5 * self.neck_diameter_m, 0.5 * self.cap_diameter_m);
        let f = (0.25 * r).min(0.004);
        let fc = (0.25 * rc).min(0.0015);
        let z_cap = h - self.cap_height_m;
        let z_shoulder = z_cap - self.neck_height_m - self.shoulder_height_m;
        let mut p = vec![[0.0, 0.0], [r - f, 0.0]];
        for k in 1..=fillet_steps {
            let a = lerp_steps(0.0, FRAC_PI_2, k, fillet_steps);
            p.push([r - f + f * a.sin(), f - f * a.cos()]);
        }
        p.push([r, z_shoulder]);
        for k in 1..=shoulder_steps {
            let s = k as f64 / shoulder_steps as f64;
            p.push([rn + (r - rn) * (FRAC_PI_2 * s).cos(), z_shoulder + s * self.shoulder_height_m]);
        }
        p.push([rn, z_cap]);
        p.push([rc, z_cap]);
        p.push([rc, h - fc]);
        for k in 1..=fillet_steps {
            let a = lerp_steps(0.0, FRAC_PI_2, k, fillet_steps);
            p.push([rc - fc + fc * a.cos(), h - fc + fc * a.sin()]);
        }
        p.push([0.0, h]);
        p
    }

    pub(crate) fn generate(&self) -> Generated {
        let visual = MeshBuilder::revolve(&self.profile(FILLET_STEPS, SHOULDER_STEPS), SEGMENTS);
        let (rings, axis) = revolved_rings(&self.profile(FILLET_STEPS / 2, SHOULDER_STEPS / 2), SEGMENTS / 2);
        Generated { visual, pieces: pie_slices(&rings, &axis, SLICES), centre_xy: true }
    }
}
