//! Round fruit standing on a flattened bottom (apple, orange, tomato, peach): a superellipse
//! profile revolved about +z, with an optional dimple around the stalk.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, pie_slices, revolved_rings};
use super::shape::{Dims, Generated, lerp_steps, signed_pow};
use crate::error::InputError;

/// Points around the visual mesh (the collision hull takes every other one).
const SEGMENTS: usize = 40;
/// Convex pie slices of the collision shape (see [`pie_slices`]).
const SLICES: usize = 10;
/// Profile steps from the bottom to the top pole of the visual mesh (the hull takes every other).
const PROFILE_STEPS: usize = 32;

/// A round fruit: a surface of revolution about +z, widest at `widest_at` of its height.
///
/// The bounding box is exactly `diameter_m` x `diameter_m` x `height_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FruitShape {
    /// Widest diameter, metres (required).
    pub diameter_m: f64,
    /// Height from the resting plane to the highest point, metres (required).
    pub height_m: f64,
    /// Diameter of the flat patch it rests on, metres (default: 0, a rounded bottom; must be
    /// less than `diameter_m`).
    #[serde(default)]
    pub flat_bottom_diameter_m: f64,
    /// Depth of the dimple around the stalk, metres, before scaling to `height_m` (default: 0,
    /// none).
    #[serde(default)]
    pub top_dimple_depth_m: f64,
    /// Diameter of the dimple around the stalk, metres (default: 0.35 x `diameter_m`).
    #[serde(default)]
    pub top_dimple_diameter_m: Option<f64>,
    /// Height of the widest circle as a fraction of the height, 0.2..=0.8 (default: 0.5).
    #[serde(default = "default_widest_at")]
    pub widest_at: f64,
    /// Superellipse exponent of the profile, 1.5..=6: 2 gives an ellipse, larger a squarer
    /// fruit (default: 2).
    #[serde(default = "default_exponent")]
    pub exponent: f64,
}

fn default_widest_at() -> f64 {
    0.5
}

fn default_exponent() -> f64 {
    2.0
}

impl FruitShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("diameter_m", self.diameter_m)?;
        c.positive("height_m", self.height_m)?;
        c.non_negative("flat_bottom_diameter_m", self.flat_bottom_diameter_m)?;
        c.below("flat_bottom_diameter_m", self.flat_bottom_diameter_m, self.diameter_m, "diameter_m")?;
        c.non_negative("top_dimple_depth_m", self.top_dimple_depth_m)?;
        c.below("top_dimple_depth_m", self.top_dimple_depth_m, 0.25 * self.height_m, "a quarter of height_m")?;
        if let Some(d) = self.top_dimple_diameter_m {
            c.positive("top_dimple_diameter_m", d)?;
            c.below("top_dimple_diameter_m", d, self.diameter_m, "diameter_m")?;
        }
        c.within("widest_at", self.widest_at, 0.2, 0.8)?;
        c.within("exponent", self.exponent, 1.5, 6.0)
    }

    /// The profile as `[radius, z]` from the bottom to the top pole (`steps` steps of the polar
    /// angle, after the centre of the flat patch if there is one), scaled to the exact bounding
    /// box.
    fn profile(&self, steps: usize) -> Vec<[f64; 2]> {
        let e = self.exponent;
        let w = self.widest_at;
        // Normalised units: radius 1 at the widest, height 0..1 before the cut and the dimple.
        let flat = self.flat_bottom_diameter_m / self.diameter_m;
        let theta_cut = flat.powf(0.5 * e).asin();
        let dimple_r = self.top_dimple_diameter_m.unwrap_or(0.35 * self.diameter_m) / self.diameter_m;
        let dimple_d = self.top_dimple_depth_m / self.height_m;
        let mut profile = Vec::with_capacity(steps + 2);
        if flat > 0.0 {
            // The centre of the flat patch.
            profile.push([0.0, w * (1.0 - theta_cut.cos().powf(2.0 / e))]);
        }
        for i in 0..=steps {
            let theta = lerp_steps(theta_cut, PI, i, steps);
            let (s, c) = theta.sin_cos();
            let r = if i == steps || (i == 0 && flat == 0.0) { 0.0 } else { s.abs().powf(2.0 / e) };
            let zr = if i == steps {
                1.0
            } else if i == 0 && flat == 0.0 {
                -1.0
            } else {
                -signed_pow(c, 2.0 / e)
            };
            let mut z = if zr < 0.0 { w * (1.0 + zr) } else { w + (1.0 - w) * zr };
            if theta > FRAC_PI_2 && r < dimple_r {
                let u = r / dimple_r;
                z -= dimple_d * (1.0 - u * u).powi(2);
            }
            profile.push([r, z]);
        }
        let r_max = profile.iter().map(|p| p[0]).fold(0.0, f64::max);
        let z_min = profile.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let z_max = profile.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let (sr, sz) = (0.5 * self.diameter_m / r_max, self.height_m / (z_max - z_min));
        profile.iter().map(|&[r, z]| [r * sr, (z - z_min) * sz]).collect()
    }

    pub(crate) fn generate(&self) -> Generated {
        let profile = self.profile(PROFILE_STEPS);
        // The slices' points are a subset of the visual vertices, so the slices lie inside.
        let first = usize::from(self.flat_bottom_diameter_m > 0.0);
        let coarse: Vec<[f64; 2]> =
            profile[..first].iter().chain(profile[first..].iter().step_by(2)).copied().collect();
        let visual = MeshBuilder::revolve(&profile, SEGMENTS);
        let (rings, axis) = revolved_rings(&coarse, SEGMENTS / 2);
        Generated { visual, pieces: pie_slices(&rings, &axis, SLICES), centre_xy: true }
    }
}
