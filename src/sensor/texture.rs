//! Procedural textures evaluated at mesh-frame points, so that they move with the object.

use crate::geometry::{Material, Texture};
#[cfg(test)]
use crate::math::Vec3;

use super::raster::fast_floor;

/// The albedo (linear RGB) of `material` at the mesh-frame point `p`: the one-point reference
/// of [`albedo_run`].
#[cfg(test)]
pub(crate) fn albedo(material: &Material, p: Vec3) -> Vec3 {
    let base = Vec3::from_array(material.rgb);
    match material.texture {
        Texture::Plain => base,
        Texture::Speckle { amount, cell_m } => {
            let q = p * (1.0 / cell_m.max(1e-5));
            let h = hash3(fast_floor(q.x), fast_floor(q.y), fast_floor(q.z));
            base * (1.0 + amount * (2.0 * h - 1.0))
        }
        Texture::Band { colour, z_min_m, z_max_m } => {
            if p.z >= z_min_m && p.z <= z_max_m {
                Vec3::from_array(colour)
            } else {
                base
            }
        }
        Texture::Grain { amount, period_m } => {
            let g = grain(p.x, p.y, 1.0 / period_m.max(1e-5));
            base * (1.0 + amount * g)
        }
    }
}

/// The albedo of `material` at each mesh-frame point `(px[i], py[i], pz[i])`, into `ar`, `ag`,
/// `ab`: one loop per texture kind, so that each vectorises.
#[inline(always)]
pub(crate) fn albedo_run(
    material: &Material,
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    ar: &mut [f32],
    ag: &mut [f32],
    ab: &mut [f32],
) {
    let n = px.len();
    let [r, g, b] = material.rgb;
    match material.texture {
        Texture::Plain => {
            ar.fill(r);
            ag.fill(g);
            ab.fill(b);
        }
        Texture::Speckle { amount, cell_m } => {
            let inv = 1.0 / cell_m.max(1e-5);
            for i in 0..n {
                let h = hash3(fast_floor(px[i] * inv), fast_floor(py[i] * inv), fast_floor(pz[i] * inv));
                let k = 1.0 + amount * (2.0 * h - 1.0);
                ar[i] = r * k;
                ag[i] = g * k;
                ab[i] = b * k;
            }
        }
        Texture::Band { colour, z_min_m, z_max_m } => {
            for i in 0..n {
                let inside = pz[i] >= z_min_m && pz[i] <= z_max_m;
                ar[i] = if inside { colour[0] } else { r };
                ag[i] = if inside { colour[1] } else { g };
                ab[i] = if inside { colour[2] } else { b };
            }
        }
        Texture::Grain { amount, period_m } => {
            let inv = 1.0 / period_m.max(1e-5);
            for i in 0..n {
                let k = 1.0 + amount * grain(px[i], py[i], inv);
                ar[i] = r * k;
                ag[i] = g * k;
                ab[i] = b * k;
            }
        }
    }
}

/// The grain pattern in -1..1 at `(x, y)`, `inv_period` lines a metre.
#[inline(always)]
fn grain(x: f32, y: f32, inv_period: f32) -> f32 {
    // Lines along x that wander slowly, each line a little lighter or darker.
    let t = y * inv_period + 0.3 * wave(x * inv_period * (1.0 / 7.3));
    let line = hash3(fast_floor(t), 17, 5);
    0.6 * wave(t) + 0.4 * (2.0 * line - 1.0)
}

/// A smooth periodic wave in -1..1 with period 1 (a smoothed triangle wave; cheaper than `sin`).
#[inline(always)]
fn wave(t: f32) -> f32 {
    let f = t - fast_floor(t) as f32;
    let x = 4.0 * (f - 0.5).abs() - 1.0;
    x * (1.5 - 0.5 * x * x)
}

/// A hash of three integers to 0..1.
#[inline(always)]
fn hash3(i: i32, j: i32, k: i32) -> f32 {
    let mut h = (i as u32).wrapping_mul(0x8DA6_B343)
        ^ (j as u32).wrapping_mul(0xD816_3841)
        ^ (k as u32).wrapping_mul(0xCB1A_B31F);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^= h >> 16;
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textures_vary_but_stay_near_the_base_colour() {
        let speckle =
            Material { texture: Texture::Speckle { amount: 0.2, cell_m: 0.002 }, ..Material::plain([0.5, 0.4, 0.3]) };
        let grain =
            Material { texture: Texture::Grain { amount: 0.15, period_m: 0.01 }, ..Material::plain([0.5, 0.4, 0.3]) };
        for m in [speckle, grain] {
            let mut lo = f32::INFINITY;
            let mut hi = f32::NEG_INFINITY;
            for i in 0..500 {
                let p = Vec3::new(i as f32 * 0.0013, i as f32 * 0.0007, 0.01);
                let a = albedo(&m, p).x;
                lo = lo.min(a);
                hi = hi.max(a);
            }
            assert!(hi - lo > 0.05 && lo > 0.5 * 0.79 && hi < 0.5 * 1.21, "{lo} {hi}");
        }
        let band = Material {
            texture: Texture::Band { colour: [1.0, 1.0, 1.0], z_min_m: 0.02, z_max_m: 0.08 },
            ..Material::plain([0.8, 0.05, 0.05])
        };
        assert_eq!(albedo(&band, Vec3::new(0.0, 0.03, 0.05)), Vec3::ONE);
        assert_eq!(albedo(&band, Vec3::new(0.0, 0.03, 0.1)).x, 0.8);
    }

    #[test]
    fn runs_match_the_one_point_reference() {
        let materials = [
            Material::plain([0.2, 0.3, 0.4]),
            Material { texture: Texture::Speckle { amount: 0.2, cell_m: 0.002 }, ..Material::plain([0.5, 0.4, 0.3]) },
            Material { texture: Texture::Grain { amount: 0.15, period_m: 0.01 }, ..Material::plain([0.5, 0.4, 0.3]) },
            Material {
                texture: Texture::Band { colour: [1.0, 1.0, 1.0], z_min_m: 0.02, z_max_m: 0.08 },
                ..Material::plain([0.8, 0.05, 0.05])
            },
        ];
        let pts: Vec<Vec3> =
            (0..37).map(|i| Vec3::new(i as f32 * 0.0031 - 0.05, i as f32 * -0.0017, i as f32 * 0.003)).collect();
        let (px, py, pz): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
        for m in materials {
            let (mut r, mut g, mut b) = (vec![0.0; 37], vec![0.0; 37], vec![0.0; 37]);
            albedo_run(&m, &px, &py, &pz, &mut r, &mut g, &mut b);
            for (i, p) in pts.iter().enumerate() {
                let want = albedo(&m, *p);
                assert!((Vec3::new(r[i], g[i], b[i]) - want).length() < 1e-6, "{m:?} at {p}");
            }
        }
    }
}
