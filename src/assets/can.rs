//! Metal cans standing upright: a beverage can's tapered neck and base, or a food can's
//! straight body between two seams; a recessed lid and a domed or recessed bottom.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, pie_slices, revolved_rings};
use super::shape::{Dims, Generated};
use crate::error::InputError;

/// Points around the visual mesh (the collision hull takes every other one).
const SEGMENTS: usize = 40;
/// Convex pie slices of the collision shape (see [`pie_slices`]).
const SLICES: usize = 10;
/// Steps of each taper curve (neck, base).
const TAPER_STEPS: usize = 6;
/// Steps of the bottom dome.
const DOME_STEPS: usize = 4;

/// A can of revolution about +z.
///
/// A beverage can has tapers (`top_taper_height_m`, `bottom_taper_height_m` > 0) from the body
/// to a narrower lid seam and standing ring; a food can has none and seams as wide as or
/// wider than the body. The widest of body and seams sets the bounding box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanShape {
    /// Body diameter, metres (required).
    pub diameter_m: f64,
    /// Total height, metres (required).
    pub height_m: f64,
    /// Outer diameter of the top seam around the lid, metres (default: `diameter_m`).
    #[serde(default)]
    pub top_diameter_m: Option<f64>,
    /// Height of the neck from the body to the top seam, metres (default: 0, no neck).
    #[serde(default)]
    pub top_taper_height_m: f64,
    /// Outer diameter of the ring the can stands on, metres (default: `diameter_m`).
    #[serde(default)]
    pub bottom_diameter_m: Option<f64>,
    /// Height of the taper from the standing ring to the body, metres (default: 0, none).
    #[serde(default)]
    pub bottom_taper_height_m: f64,
    /// Height of each seam, metres (default: 0.003).
    #[serde(default = "default_rim_height")]
    pub rim_height_m: f64,
    /// Depth of the lid below the top seam, metres (default: 0.003).
    #[serde(default = "default_recess")]
    pub lid_recess_m: f64,
    /// Height of the bottom's dome (or recess) above the standing ring, metres (default: 0.003).
    #[serde(default = "default_recess")]
    pub bottom_recess_m: f64,
}

fn default_rim_height() -> f64 {
    0.003
}

fn default_recess() -> f64 {
    0.003
}

impl CanShape {
    fn top_d(&self) -> f64 {
        self.top_diameter_m.unwrap_or(self.diameter_m)
    }

    fn bottom_d(&self) -> f64 {
        self.bottom_diameter_m.unwrap_or(self.diameter_m)
    }

    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("diameter_m", self.diameter_m)?;
        c.positive("height_m", self.height_m)?;
        c.positive("top_diameter_m", self.top_d())?;
        c.positive("bottom_diameter_m", self.bottom_d())?;
        let wide = 1.1 * self.diameter_m;
        c.below("top_diameter_m", self.top_d(), wide, "1.1 x diameter_m")?;
        c.below("bottom_diameter_m", self.bottom_d(), wide, "1.1 x diameter_m")?;
        c.non_negative("top_taper_height_m", self.top_taper_height_m)?;
        c.non_negative("bottom_taper_height_m", self.bottom_taper_height_m)?;
        c.positive("rim_height_m", self.rim_height_m)?;
        c.non_negative("lid_recess_m", self.lid_recess_m)?;
        c.non_negative("bottom_recess_m", self.bottom_recess_m)?;
        let ends = self.top_taper_height_m + self.bottom_taper_height_m + 2.0 * self.rim_height_m;
        c.below("top_taper_height_m", ends, 0.8 * self.height_m, "0.8 x height_m for both tapers and seams")?;
        let recesses = self.lid_recess_m + self.bottom_recess_m;
        c.below("lid_recess_m", recesses, 0.5 * self.height_m, "0.5 x height_m for lid and bottom recesses")
    }

    /// The outer silhouette as `[radius, z]`, from the standing ring up to the top seam's edge.
    fn silhouette(&self, taper_steps: usize) -> Vec<[f64; 2]> {
        let (r, h) = (0.5 * self.diameter_m, self.height_m);
        let (rt, rb) = (0.5 * self.top_d(), 0.5 * self.bottom_d());
        let (tt, tb, rim) = (self.top_taper_height_m, self.bottom_taper_height_m, self.rim_height_m);
        let mut p = vec![[rb, 0.0]];
        if tb > 0.0 {
            // A rounded taper from the ring out and up to the body.
            for k in 1..=taper_steps {
                let a = FRAC_PI_2 * k as f64 / taper_steps as f64;
                p.push([rb + (r - rb) * a.sin(), tb * (1.0 - a.cos())]);
            }
        } else if rb > r {
            p.push([rb, rim]);
            p.push([r, rim]);
        } else if rb < r {
            p.push([r, 0.0]);
        }
        if tt > 0.0 {
            // The neck: an S curve from the body in to the seam.
            let z0 = h - rim - tt;
            p.push([r, z0]);
            for k in 1..=taper_steps {
                let s = k as f64 / taper_steps as f64;
                p.push([r + (rt - r) * 0.5 * (1.0 - (PI * s).cos()), z0 + s * tt]);
            }
            p.push([rt, h]);
        } else if rt > r {
            p.push([r, h - rim]);
            p.push([rt, h - rim]);
            p.push([rt, h]);
        } else {
            // A seam no wider than the body: the body's top edge.
            p.push([r, h]);
        }
        p
    }

    /// The profile as `[radius, z]`: up from the bottom's centre, out to the standing ring, up
    /// the side and in over the lid to its centre.
    fn profile(&self, taper_steps: usize) -> Vec<[f64; 2]> {
        let h = self.height_m;
        let (rt, rb) = ((0.5 * self.top_d()).min(0.5 * self.diameter_m), 0.5 * self.bottom_d());
        // Width of the flat top of each seam.
        let lip_t = (0.15 * rt).min(0.0015);
        let lip_b = (0.15 * rb).min(0.0015);
        let mut p = vec![[0.0, self.bottom_recess_m]];
        // The bottom dome, highest at the centre, down to the inside of the standing ring.
        for k in 1..=DOME_STEPS {
            let s = k as f64 / DOME_STEPS as f64;
            p.push([s * (rb - lip_b), self.bottom_recess_m * (1.0 - s * s)]);
        }
        p.extend(self.silhouette(taper_steps));
        p.push([rt - lip_t, h]);
        if self.lid_recess_m > 0.0 {
            p.push([rt - 2.0 * lip_t, h - self.lid_recess_m]);
            p.push([0.0, h - self.lid_recess_m]);
        } else {
            p.push([0.0, h]);
        }
        p
    }

    pub(crate) fn generate(&self) -> Generated {
        let visual = MeshBuilder::revolve(&self.profile(TAPER_STEPS), SEGMENTS);
        // The collision shape fills the recessed lid and bottom (as their hull would), so that
        // each slice's base is the centre and three rim points.
        let mut profile = vec![[0.0, 0.0]];
        profile.extend(self.silhouette(TAPER_STEPS / 2));
        profile.push([0.0, self.height_m]);
        let (rings, axis) = revolved_rings(&profile, SEGMENTS / 2);
        Generated { visual, pieces: pie_slices(&rings, &axis, SLICES), centre_xy: true }
    }
}
