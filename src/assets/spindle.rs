//! Elongated round bodies lying on their side along x (lemon, strawberry, marker): two
//! superellipse halves revolved about the long axis.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use super::builder::MeshBuilder;
use super::shape::{Dims, Generated, lerp_steps};
use crate::error::InputError;
use crate::math::{DQuat, DVec3};

/// Points around the visual mesh (the collision hull takes every other one).
const SEGMENTS: usize = 40;
/// Profile steps along each half of the visual mesh (the hull takes every other one).
const HALF_STEPS: usize = 16;

/// A body of revolution about its long axis, lying on its side with that axis along x.
///
/// The bounding box is exactly `length_m` x `diameter_m` x `diameter_m` when the body is
/// symmetric; an unsymmetric one is tilted about y to the pose it rests in. Each half (from the
/// widest circle to one end) is a superellipse: exponent 2 gives an ellipsoid's end, below 2 a
/// pointed end, high values a flat, rounded end (a marker's cap).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpindleShape {
    /// Length along the axis (x), metres (required).
    pub length_m: f64,
    /// Widest diameter, metres (required).
    pub diameter_m: f64,
    /// Where the widest circle lies, as a fraction of the length from the -x end, 0.2..=0.8
    /// (default: 0.5).
    #[serde(default = "default_widest_at")]
    pub widest_at: f64,
    /// Superellipse exponents of the -x and +x halves, each 1.2..=12 (default: [2, 2]).
    #[serde(default = "default_exponents")]
    pub end_exponents: [f64; 2],
}

fn default_widest_at() -> f64 {
    0.5
}

fn default_exponents() -> [f64; 2] {
    [2.0, 2.0]
}

impl SpindleShape {
    pub(crate) fn validate(&self, c: &Dims) -> Result<(), InputError> {
        c.positive("length_m", self.length_m)?;
        c.positive("diameter_m", self.diameter_m)?;
        c.within("widest_at", self.widest_at, 0.2, 0.8)?;
        c.within("end_exponents", self.end_exponents[0], 1.2, 12.0)?;
        c.within("end_exponents", self.end_exponents[1], 1.2, 12.0)
    }

    /// The profile as `[radius, position along the axis]` from the -x pole to the +x pole.
    fn profile(&self) -> Vec<[f64; 2]> {
        let (l, r, w) = (self.length_m, 0.5 * self.diameter_m, self.widest_at);
        let mut profile = Vec::with_capacity(2 * HALF_STEPS + 1);
        for (half, e) in self.end_exponents.iter().enumerate() {
            for i in 0..=HALF_STEPS {
                if half == 1 && i == 0 {
                    continue; // the widest circle, already there
                }
                // alpha runs from the pole (0) to the widest circle (pi/2) on the -x half, and
                // back on the +x half.
                let step = if half == 0 { i } else { HALF_STEPS - i };
                let alpha = lerp_steps(0.0, FRAC_PI_2, step, HALF_STEPS);
                let (s, c) = alpha.sin_cos();
                let (radius, u) = match step {
                    0 => (0.0, 1.0),
                    n if n == HALF_STEPS => (1.0, 0.0),
                    _ => (s.powf(2.0 / e), c.powf(2.0 / e)),
                };
                let t = if half == 0 { w * (1.0 - u) } else { w + (1.0 - w) * u };
                profile.push([r * radius, l * t]);
            }
        }
        profile
    }

    pub(crate) fn generate(&self) -> Generated {
        let profile = self.profile();
        let coarse: Vec<[f64; 2]> = profile.iter().step_by(2).copied().collect();
        // Revolved about z, then laid down: the axis turns to +x (x' = z, z' = -x).
        let lay = |p: DVec3| DVec3::new(p.z, p.y, -p.x);
        let mut visual = MeshBuilder::revolve(&profile, SEGMENTS);
        visual.map(lay);
        let mut hull = MeshBuilder::revolve(&coarse, SEGMENTS / 2);
        hull.map(lay);
        let symmetric = self.widest_at == 0.5 && self.end_exponents[0] == self.end_exponents[1];
        if !symmetric {
            // Lying with its axis level, an unsymmetric body would touch the plane at its widest
            // circle with its centre of mass off to one side, and tip: turn it to where it rests.
            let tilt = rest_tilt(&visual);
            let turn = DQuat::from_rotation_y(tilt);
            visual.map(|p| turn * p);
            hull.map(|p| turn * p);
        }
        Generated { visual, pieces: vec![("hull".into(), hull.positions)], centre_xy: true }
    }
}

/// The tilt about y (radians, within +-0.6) at which the lowest point of `mesh` lies straight
/// below its centre of mass (found by bisection), or 0 when there is none in that range.
fn rest_tilt(mesh: &MeshBuilder) -> f64 {
    let com = mesh.centroid();
    let offset = |tilt: f64| {
        let turn = DQuat::from_rotation_y(tilt);
        let lowest = mesh
            .positions
            .iter()
            .map(|p| turn * *p)
            .fold(DVec3::splat(f64::INFINITY), |low, p| if p.z < low.z { p } else { low });
        lowest.x - (turn * com).x
    };
    let (mut lo, mut hi) = (-0.6, 0.6);
    let (f_lo, f_hi) = (offset(lo), offset(hi));
    if f_lo.signum() == f_hi.signum() {
        return 0.0;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if offset(mid).signum() == f_lo.signum() { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}
