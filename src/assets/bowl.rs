//! An open bowl on a flat base: quarter-ellipse outer and inner walls revolved about +z, with
//! a rounded lip; collision as wall pieces (sectors times bands) over a base slab.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::builder::{MeshBuilder, pie_slices, unit_angle};
use super::shape::{Dims, Generated, lerp_steps};
use crate::error::InputError;
use crate::math::DVec3;

/// Points around the visual mesh.
const SEGMENTS: usize = 48;
/// Steps of each wall curve of the visual mesh.
const WALL_STEPS: usize = 12;
/// Steps of the rounded lip.
const LIP_STEPS: usize = 6;
/// Sectors of the collision wall.
const SECTORS: usize = 12;
/// Bands of the collision wall from the base up to the lip.
const BANDS: usize = 4;

/// An open bowl of revolution about +z.
///
/// The bounding box is exactly `diameter_m` x `diameter_m` x `height_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BowlShape {
    /// Outer diameter at the rim, metres (required).
    pub diameter_m: f64,
    /// Height, metres (required).
    pub height_m: f64,
    /// Wall thickness, metres (required).
    pub wall_m: f64,
    /// Diameter of the flat base it stands on, metres (required).
    pub base_diameter_m: f64,
}

impl BowlShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("diameter_m", self.diameter_m)?;
        c.positive("height_m", self.height_m)?;
        c.positive("wall_m", self.wall_m)?;
        c.positive("base_diameter_m", self.base_diameter_m)?;
        c.below(
            "base_diameter_m",
            self.base_diameter_m,
            self.diameter_m - 4.0 * self.wall_m,
            "diameter_m - 4 x wall_m",
        )?;
        c.below("wall_m", self.wall_m, 0.25 * self.height_m, "a quarter of height_m")
    }

    /// The outer and inner wall curves at ellipse parameter `t` (0 at the base, pi/2 at the
    /// lip), the inner one pushed out by `inflate` about the ellipses' centre.
    fn walls(&self, t: f64, inflate: f64) -> ([f64; 2], [f64; 2]) {
        let (r, w, rf) = (0.5 * self.diameter_m, self.wall_m, 0.5 * self.base_diameter_m);
        let hc = self.height_m - 0.5 * w;
        let (s, c) = if t == FRAC_PI_2 { (1.0, 0.0) } else { t.sin_cos() };
        let outer = [rf + (r - rf) * s, hc - hc * c];
        let inner = [rf + inflate * (r - rf - w) * s, hc - inflate * (hc - w) * c];
        (outer, inner)
    }

    fn profile(&self) -> Vec<[f64; 2]> {
        let (r, w) = (0.5 * self.diameter_m, self.wall_m);
        let hc = self.height_m - 0.5 * w;
        let mut p = vec![[0.0, 0.0]];
        for k in 0..=WALL_STEPS {
            p.push(self.walls(lerp_steps(0.0, FRAC_PI_2, k, WALL_STEPS), 1.0).0);
        }
        for k in 1..LIP_STEPS {
            let (s, c) = lerp_steps(0.0, PI, k, LIP_STEPS).sin_cos();
            p.push([r - 0.5 * w + 0.5 * w * c, hc + 0.5 * w * s]);
        }
        for k in (0..=WALL_STEPS).rev() {
            p.push(self.walls(lerp_steps(0.0, FRAC_PI_2, k, WALL_STEPS), 1.0).1);
        }
        p.push([0.0, w]);
        p
    }

    pub(crate) fn generate(&self) -> Generated {
        let visual = MeshBuilder::revolve(&self.profile(), SEGMENTS);
        let mut pieces = Vec::new();
        // Chords of the inner wall would cut into the bowl's hollow; corners pushed out by
        // 1/cos(half the step), around and along the profile, keep each chord outside it.
        let around = 1.0 / (PI / SECTORS as f64).cos();
        let along = 1.0 / (FRAC_PI_2 / BANDS as f64 / 2.0).cos();
        for band in 0..BANDS {
            let t0 = lerp_steps(0.0, FRAC_PI_2, band, BANDS);
            let t1 = lerp_steps(0.0, FRAC_PI_2, band + 1, BANDS);
            let (o0, i0) = self.walls(t0, along);
            let (o1, i1) = self.walls(t1, along);
            for j in 0..SECTORS {
                let mut points = Vec::new();
                for [r, z] in [o0, o1] {
                    for k in [2 * j, 2 * j + 1, 2 * j + 2] {
                        let (s, c) = unit_angle(k, 2 * SECTORS);
                        points.push(DVec3::new(r * c, r * s, z));
                    }
                }
                for [r, z] in [i0, i1] {
                    for k in [j, j + 1] {
                        let (s, c) = unit_angle(k, SECTORS);
                        points.push(DVec3::new(around * r * c, around * r * s, z));
                    }
                }
                pieces.push((format!("wall_{band}_{j:02}"), points));
            }
        }
        // The base as pie slices (see `pie_slices` for why not one disc).
        let rf = 0.5 * self.base_diameter_m;
        let rim = |z: f64| -> Vec<DVec3> {
            (0..2 * SECTORS)
                .map(|k| {
                    let (s, c) = unit_angle(k, 2 * SECTORS);
                    DVec3::new(rf * c, rf * s, z)
                })
                .collect()
        };
        let axis = [DVec3::ZERO, DVec3::new(0.0, 0.0, self.wall_m)];
        for (name, points) in pie_slices(&[rim(0.0), rim(self.wall_m)], &axis, SECTORS) {
            pieces.push((name.replace("slice", "base"), points));
        }
        Generated { visual, pieces, centre_xy: true }
    }
}
