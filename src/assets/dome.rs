//! A smooth rounded dome over a flat superellipse footprint (a computer mouse): the top half of
//! a superellipsoid, highest towards the back, closed by a flat bottom.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, pie_slices, unit_angle};
use super::shape::{Dims, Generated, lerp_steps, signed_pow};
use crate::error::InputError;
use crate::math::DVec3;

/// Points around the visual mesh (the collision slices take every other one).
const SEGMENTS: usize = 48;
/// Convex pie slices of the collision shape, about the highest point (see [`pie_slices`]).
const SLICES: usize = 12;
/// Rings from the footprint to the top of the visual mesh (the slices take every other one).
const RINGS: usize = 16;

/// A dome over a footprint of `length_m` (x, front at +x) by `width_m` (y), `height_m` high.
///
/// The bounding box is exactly `length_m` x `width_m` x `height_m`. The solid is convex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomeShape {
    /// Footprint length along x, metres (required).
    pub length_m: f64,
    /// Footprint width along y, metres (required).
    pub width_m: f64,
    /// Height, metres (required).
    pub height_m: f64,
    /// Superellipse exponent of the footprint, 2..=8: 2 an ellipse, larger boxier
    /// (default: 2.5).
    #[serde(default = "default_exponent")]
    pub footprint_exponent: f64,
    /// Superellipse exponent of the vertical profile, 2..=8: larger gives steeper sides and a
    /// flatter top (default: 2.5).
    #[serde(default = "default_exponent")]
    pub profile_exponent: f64,
    /// Where the top is highest, as a fraction of the length from the back (-x), 0.2..=0.8
    /// (default: 0.4: a palm rest behind the middle).
    #[serde(default = "default_peak_at")]
    pub peak_at: f64,
}

fn default_exponent() -> f64 {
    2.5
}

fn default_peak_at() -> f64 {
    0.4
}

impl DomeShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("length_m", self.length_m)?;
        c.positive("width_m", self.width_m)?;
        c.positive("height_m", self.height_m)?;
        c.within("footprint_exponent", self.footprint_exponent, 2.0, 8.0)?;
        c.within("profile_exponent", self.profile_exponent, 2.0, 8.0)?;
        c.within("peak_at", self.peak_at, 0.2, 0.8)
    }

    /// Ring `j` of `rings` (0 on the resting plane) with `segments` points.
    fn ring(&self, j: usize, rings: usize, segments: usize) -> Vec<DVec3> {
        let (e, q) = (self.footprint_exponent, self.profile_exponent);
        let (back, front) = (self.peak_at * self.length_m, (1.0 - self.peak_at) * self.length_m);
        let half_w = 0.5 * self.width_m;
        let eta = lerp_steps(0.0, FRAC_PI_2, j, rings);
        let (scale, z) =
            if j == 0 { (1.0, 0.0) } else { (eta.cos().powf(2.0 / q), self.height_m * eta.sin().powf(2.0 / q)) };
        (0..segments)
            .map(|k| {
                let (s, c) = unit_angle(k, segments);
                let a = if c >= 0.0 { front } else { back };
                DVec3::new(scale * a * signed_pow(c, 2.0 / e), scale * half_w * signed_pow(s, 2.0 / e), z)
            })
            .collect()
    }

    fn rings(&self, rings: usize, segments: usize) -> Vec<Vec<DVec3>> {
        (0..rings).map(|j| self.ring(j, rings, segments)).collect()
    }

    pub(crate) fn generate(&self) -> Generated {
        let poles = [DVec3::ZERO, DVec3::new(0.0, 0.0, self.height_m)];
        let visual = MeshBuilder::stack(poles[0], &self.rings(RINGS, SEGMENTS), poles[1]);
        let pieces = pie_slices(&self.rings(RINGS / 2, SEGMENTS / 2), &poles, SLICES);
        Generated { visual, pieces, centre_xy: true }
    }
}
