//! The key light's orthographic shadow map: fitting it to what the camera sees, and lookups.

use rayon::prelude::*;

use crate::math::{Mat3, Vec3};

/// Texels per side of a tile of the coarse map.
const TILE: usize = 8;

use super::raster::{Affine, fast_floor};
use super::{Camera, Lighting, RenderScene};

/// A depth map seen from the directional key light.
///
/// Texels hold the largest `-depth` (the nearest caster to the light) or `-inf` where nothing
/// casts. Casters draw their back faces (those facing away from the light), so a lit surface
/// is never compared against itself and a small bias suffices.
#[derive(Clone, Debug)]
pub(crate) struct ShadowMap {
    pub(crate) size: u32,
    pub(crate) texels: Vec<f32>,
    /// The largest texel of each TILE x TILE tile and its one-texel border to the right and
    /// below: where a receiver is farther from the light than nothing in its tile, it is lit
    /// without reading the four texels (most of the map is empty or far below the casters).
    tiles: Vec<f32>,
    tiles_per_row: usize,
    /// World point to (texel x, texel y, -depth along the light).
    pub(crate) map_from_world: Affine,
    /// Depth tolerance in metres.
    pub(crate) bias_m: f32,
    /// How far a receiver point is pushed along its normal before the lookup, metres.
    pub(crate) normal_offset_m: f32,
}

impl ShadowMap {
    pub(crate) fn new() -> Self {
        Self {
            size: 0,
            texels: Vec::new(),
            tiles: Vec::new(),
            tiles_per_row: 0,
            map_from_world: Affine { m: Mat3::IDENTITY, t: Vec3::ZERO },
            bias_m: 0.0,
            normal_offset_m: 0.0,
        }
    }

    /// Fits the map to the receivers the camera can see (the view frustum within the scene's
    /// bounds, seen along the light). Returns false when nothing needs shadows.
    pub(crate) fn fit(&mut self, scene: &RenderScene, camera: &Camera, lighting: &Lighting) -> bool {
        let Some(bounds) = scene.world_aabb() else { return false };
        let z_l = -lighting.key_direction_unit();
        // Align the map's x with the image's x: neighbouring pixels of an image row then read
        // neighbouring texels of a map row (a map row is a page of memory; a map turned against
        // the image costs a TLB miss per pixel).
        let camera_x = camera.world_from_camera.rotation * Vec3::X;
        let x_l = (camera_x - z_l * camera_x.dot(z_l)).try_normalize().unwrap_or_else(|| z_l.any_orthonormal_vector());
        let y_l = z_l.cross(x_l);
        let to_light = |p: Vec3| Vec3::new(p.dot(x_l), p.dot(y_l), p.dot(z_l));

        let corners: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { bounds.min.x } else { bounds.max.x },
                    if i & 2 == 0 { bounds.min.y } else { bounds.max.y },
                    if i & 4 == 0 { bounds.min.z } else { bounds.max.z },
                )
            })
            .collect();
        // How deep the camera can see anything.
        let camera_from_world = camera.camera_from_world();
        let z_far = corners
            .iter()
            .map(|c| camera_from_world.transform_point(*c).z)
            .fold(f32::NEG_INFINITY, f32::max)
            .min(camera.far_m);
        if z_far <= camera.near_m {
            return false;
        }
        let k = &camera.intrinsics;
        let (u_max, v_max) = (k.width as f32 - 0.5, k.height as f32 - 0.5);
        let mut view_lo = Vec3::splat(f32::INFINITY);
        let mut view_hi = Vec3::splat(f32::NEG_INFINITY);
        for (u, v) in [(-0.5, -0.5), (u_max, -0.5), (-0.5, v_max), (u_max, v_max)] {
            for z in [camera.near_m, z_far] {
                let p = to_light(camera.pixel_to_world(u, v, z));
                view_lo = view_lo.min(p);
                view_hi = view_hi.max(p);
            }
        }
        let mut scene_lo = Vec3::splat(f32::INFINITY);
        let mut scene_hi = Vec3::splat(f32::NEG_INFINITY);
        for c in &corners {
            let p = to_light(*c);
            scene_lo = scene_lo.min(p);
            scene_hi = scene_hi.max(p);
        }
        let lo = view_lo.max(scene_lo);
        let hi = view_hi.min(scene_hi);
        if lo.x >= hi.x || lo.y >= hi.y {
            return false;
        }
        // A margin of 1 % keeps filtering taps at the border inside the map.
        let pad = 0.01 * (hi - lo);
        let (lo, hi) = (lo - pad, hi + pad);

        let n = lighting.shadow_map_texels(camera.intrinsics.width, camera.intrinsics.height);
        if n != self.size {
            // A new size: every texel must be cleared (the renderer's band flags assume the
            // old contents).
            self.texels.clear();
        }
        let su = n as f32 / (hi.x - lo.x);
        let sv = n as f32 / (hi.y - lo.y);
        let rows = Mat3::from_cols(x_l * su, y_l * sv, -z_l).transpose();
        self.map_from_world = Affine { m: rows, t: Vec3::new(-lo.x * su - 0.5, -lo.y * sv - 0.5, 0.0) };
        let texel_m = (1.0 / su).max(1.0 / sv);
        self.bias_m = 1.5 * texel_m + 2e-4;
        self.normal_offset_m = texel_m;
        self.size = n;
        self.texels.resize(n as usize * n as usize, f32::NEG_INFINITY);
        true
    }

    /// Computes the coarse tile maxima after the texels are drawn. `band_dirty[b]` tells whether
    /// rows `b * band_rows ..` may hold casters; tiles over clean rows are set empty unread.
    pub(crate) fn build_tiles(&mut self, band_dirty: &[bool], band_rows: usize) {
        let n = self.size as usize;
        let per_row = n.div_ceil(TILE);
        self.tiles_per_row = per_row;
        self.tiles.resize(per_row * per_row, f32::NEG_INFINITY);
        let texels = &self.texels;
        self.tiles.par_chunks_mut(per_row).enumerate().for_each(|(ty, row)| {
            row.fill(f32::NEG_INFINITY);
            let rows = ty * TILE..(ty * TILE + TILE + 1).min(n);
            let any = (rows.start / band_rows..=(rows.end - 1) / band_rows)
                .any(|b| band_dirty.get(b).copied().unwrap_or(true));
            if !any {
                return;
            }
            for y in rows {
                let line = &texels[y * n..(y + 1) * n];
                for (tx, t) in row.iter_mut().enumerate() {
                    let span = &line[tx * TILE..(tx * TILE + TILE + 1).min(n)];
                    *t = span.iter().copied().fold(*t, f32::max);
                }
            }
        });
    }

    /// The lit fraction 0..1 at a map point `(texel x, texel y, -depth)`, filtered over the four
    /// nearest texels (bilinear percentage-closer filtering).
    #[cfg(test)]
    pub(crate) fn lit(&self, s: Vec3) -> f32 {
        let (x, y) = (fast_floor(s.x), fast_floor(s.y));
        let n = self.size as i32;
        if x >= 0 && y >= 0 && x < n && y < n {
            let tile = self.tiles[(y as usize / TILE) * self.tiles_per_row + x as usize / TILE];
            if tile <= s.z + self.bias_m {
                return 1.0;
            }
        }
        self.filtered(s)
    }

    /// [`ShadowMap::lit`] for a run of points, updating `lit` where it is above zero (faces
    /// turned to the light). The tile test runs as vector loops; only points near casters read
    /// the four texels. `tile_index` and `tile_value` are scratch as long as the run.
    #[inline(always)]
    pub(crate) fn lit_run(
        &self,
        (sx, sy, sz): (&[f32], &[f32], &[f32]),
        lit: &mut [f32],
        tile_index: &mut [u32],
        tile_value: &mut [f32],
    ) {
        let n = self.size as i32;
        let per_row = self.tiles_per_row as i32;
        const OFF: u32 = u32::MAX;
        for i in 0..sx.len() {
            let (x, y) = (fast_floor(sx[i]), fast_floor(sy[i]));
            let on_map = (x >= 0) & (y >= 0) & (x < n) & (y < n);
            let t = (y / TILE as i32) * per_row + x / TILE as i32;
            tile_index[i] = if on_map { t as u32 } else { OFF };
        }
        for (v, &t) in tile_value.iter_mut().zip(tile_index.iter()) {
            *v = if t == OFF { f32::INFINITY } else { self.tiles[t as usize] };
        }
        for i in 0..sx.len() {
            // Off the map (infinite) or near a caster: the filtered lookup decides.
            if lit[i] > 0.0 && tile_value[i] > sz[i] + self.bias_m {
                lit[i] = self.filtered(Vec3::new(sx[i], sy[i], sz[i]));
            }
        }
    }

    /// Bilinear percentage-closer filtering of the four texels around `s`.
    #[inline(always)]
    fn filtered(&self, s: Vec3) -> f32 {
        let n = self.size as i32;
        let (x, y) = (fast_floor(s.x), fast_floor(s.y));
        let (tx, ty) = (s.x - x as f32, s.y - y as f32);
        let limit = s.z + self.bias_m;
        let (t00, t10, t01, t11) = if x >= 0 && y >= 0 && x < n - 1 && y < n - 1 {
            let i = (y * n + x) as usize;
            let row = &self.texels[i..i + n as usize + 2];
            let k = n as usize;
            (row[0] <= limit, row[1] <= limit, row[k] <= limit, row[k + 1] <= limit)
        } else {
            let texel = |xx: i32, yy: i32| -> bool {
                xx < 0 || yy < 0 || xx >= n || yy >= n || self.texels[(yy * n + xx) as usize] <= limit
            };
            (texel(x, y), texel(x + 1, y), texel(x, y + 1), texel(x + 1, y + 1))
        };
        let f = |b: bool| b as u32 as f32;
        let top = f(t00) + (f(t10) - f(t00)) * tx;
        let bottom = f(t01) + (f(t11) - f(t01)) * tx;
        top + (bottom - top) * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_match_single_lookups() {
        let mut map = ShadowMap::new();
        map.size = 64;
        map.bias_m = 0.001;
        map.texels =
            (0..64 * 64).map(|i| if (i / 64) % 16 < 5 && i % 64 > 20 { -0.5 } else { f32::NEG_INFINITY }).collect();
        map.build_tiles(&[true; 4], 16);
        let pts: Vec<Vec3> = (0..60)
            .map(|i| Vec3::new(i as f32 * 1.13 - 3.0, (i * 7 % 70) as f32 - 2.5, -0.6 + 0.003 * i as f32))
            .collect();
        let (sx, sy, sz): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
        let mut lit = vec![1.0; 60];
        lit[3] = 0.0;
        map.lit_run((&sx, &sy, &sz), &mut lit, &mut [0; 60], &mut [0.0; 60]);
        for (i, p) in pts.iter().enumerate() {
            let want = if i == 3 { 0.0 } else { map.lit(*p) };
            assert_eq!(lit[i], want, "point {i} at {p}");
        }
        assert!(lit.contains(&0.0) && lit.iter().filter(|&&l| l == 1.0).count() > 10);
    }
}
