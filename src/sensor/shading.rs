//! Deferred shading of one band of pixels: the visible triangle at each pixel to colour, depth and id.
//!
//! The rasterizer leaves `1/z` and a triangle id per pixel; shading runs once per pixel, so its
//! cost does not grow with overdraw. The surface point is the pixel's ray at depth `z`, taken
//! into the mesh frame, where the triangle's barycentric coordinates, the smooth normal and the
//! procedural texture are evaluated: everything is perspective-correct by construction.
//!
//! Pixels are shaded in runs that see the same triangle (a table row is a few runs, an object
//! tens of pixels), as loops over arrays with the triangle's data held fixed, which the compiler
//! turns into SIMD code. On x86-64 CPUs with AVX2 the same code, compiled for AVX2, is chosen at
//! run time; it does the same IEEE operations in the same order (Rust never fuses a multiply
//! and an add on its own), so both give the same bits.

use crate::geometry::Material;
use crate::math::Vec3;

use super::RenderMesh;
use super::raster::{Affine, NO_ID, TRI_BITS};
use super::shadow::ShadowMap;
use super::texture;

/// The longest run shaded at once (runs of one triangle are cut into pieces of this size).
pub(crate) const CHUNK: usize = 64;

/// One item's per-frame shading data, all in the item's mesh frame.
pub(crate) struct ShadeItem<'a> {
    pub(crate) mesh: &'a RenderMesh,
    pub(crate) mesh_from_camera: Affine,
    /// Mesh point to shadow-map coordinates.
    pub(crate) map_from_mesh: Affine,
    /// Unit direction toward the key light.
    pub(crate) light_dir: Vec3,
    /// World +z.
    pub(crate) up: Vec3,
    /// The camera centre.
    pub(crate) eye: Vec3,
    pub(crate) material: Material,
    pub(crate) shininess: Exponent,
    pub(crate) instance_id: u16,
}

/// `x^n` for a fixed exponent: repeated multiplication for whole exponents (the usual case,
/// and several times cheaper than `powf`), `powf` otherwise.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Exponent {
    Whole(i32),
    Real(f32),
}

impl Exponent {
    pub(crate) fn new(n: f32) -> Self {
        if n.fract() == 0.0 && (0.0..=1024.0).contains(&n) { Exponent::Whole(n as i32) } else { Exponent::Real(n) }
    }

    /// Raises each value of `v` to the power, in place; `result` is scratch of the same length.
    #[inline(always)]
    fn pow_in_place(self, v: &mut [f32], result: &mut [f32]) {
        match self {
            Exponent::Whole(e) => {
                // Square-and-multiply with the bits of the exponent outside the pixel loops.
                result.fill(1.0);
                let mut e = e as u32;
                while e > 0 {
                    if e & 1 == 1 {
                        for (r, b) in result.iter_mut().zip(v.iter()) {
                            *r *= *b;
                        }
                    }
                    e >>= 1;
                    if e > 0 {
                        for b in v.iter_mut() {
                            *b *= *b;
                        }
                    }
                }
                v.copy_from_slice(result);
            }
            Exponent::Real(e) => {
                for b in v.iter_mut() {
                    *b = b.powf(e);
                }
            }
        }
    }
}

/// What is the same for every pixel of a frame.
pub(crate) struct ShadeFrame<'a> {
    pub(crate) items: &'a [ShadeItem<'a>],
    /// `(u - cx) / fx` per column and `(v - cy) / fy` per row.
    pub(crate) x_factor: &'a [f32],
    pub(crate) y_factor: &'a [f32],
    pub(crate) shadow: Option<&'a ShadowMap>,
    pub(crate) key: f32,
    pub(crate) ambient: f32,
    pub(crate) hemisphere: f32,
    pub(crate) background: [u8; 3],
    pub(crate) srgb: &'a [u8; SRGB_LUT],
}

/// Entries of the linear -> sRGB table.
pub(crate) const SRGB_LUT: usize = 4096;

/// The linear -> 8-bit sRGB table (IEC 61966-2-1 transfer function).
pub(crate) fn srgb_table() -> Box<[u8; SRGB_LUT]> {
    let mut t = Box::new([0u8; SRGB_LUT]);
    for (i, e) in t.iter_mut().enumerate() {
        *e = (255.0 * linear_to_srgb(i as f32 / (SRGB_LUT - 1) as f32) + 0.5) as u8;
    }
    t
}

/// The sRGB transfer function, 0..1 -> 0..1.
pub(crate) fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// The sRGB table index of a linear value: `c` clamped to 0..1 (NaN to 0), times 4095, rounded
/// to nearest. Adding 2^23 leaves the integer in the low mantissa bits: no float-to-int cast,
/// so the loop vectorises.
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` keeps NaN; max/min turn it into 0.
fn encode_index(c: f32) -> u32 {
    let scaled = c.max(0.0).min(1.0) * (SRGB_LUT - 1) as f32;
    (scaled + 8_388_608.0).to_bits() & (SRGB_LUT as u32 - 1)
}

/// Shades the rows of a band in place: `depth` holds `1/z` on entry and z-depth (or 0) on exit.
/// `simd` allows the AVX2 build where the CPU has it.
pub(crate) fn shade_band(
    f: &ShadeFrame<'_>,
    row_lo: usize,
    depth: &mut [f32],
    ids: &[u32],
    rgb: &mut [u8],
    seg: &mut [u16],
    simd: bool,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if simd && std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, the only feature `shade_band_avx2` is compiled for.
            unsafe { shade_band_avx2(f, row_lo, depth, ids, rgb, seg) };
            return;
        }
    }
    shade_band_generic(f, row_lo, depth, ids, rgb, seg);
}

/// [`shade_band_generic`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn shade_band_avx2(f: &ShadeFrame<'_>, row_lo: usize, depth: &mut [f32], ids: &[u32], rgb: &mut [u8], seg: &mut [u16]) {
    shade_band_generic(f, row_lo, depth, ids, rgb, seg);
}

/// The shading of a band for any CPU.
#[inline(always)]
fn shade_band_generic(
    f: &ShadeFrame<'_>,
    row_lo: usize,
    depth: &mut [f32],
    ids: &[u32],
    rgb: &mut [u8],
    seg: &mut [u16],
) {
    let width = f.x_factor.len();
    let mut scratch = RunScratch::new();
    for (r, ((drow, irow), (crow, srow))) in depth
        .chunks_mut(width)
        .zip(ids.chunks(width))
        .zip(rgb.chunks_mut(3 * width).zip(seg.chunks_mut(width)))
        .enumerate()
    {
        let yf = f.y_factor[row_lo + r];
        let mut x = 0;
        while x < width {
            let id = irow[x];
            let mut end = x + 1;
            while end < width && end - x < CHUNK && irow[end] == id {
                end += 1;
            }
            if id == NO_ID {
                drow[x..end].fill(0.0);
                srow[x..end].fill(0);
                for px in crow[3 * x..3 * end].chunks_exact_mut(3) {
                    px.copy_from_slice(&f.background);
                }
            } else {
                let item = &f.items[(id >> TRI_BITS) as usize];
                let tri = (id & ((1 << TRI_BITS) - 1)) as usize;
                srow[x..end].fill(item.instance_id);
                let (xf, d, c) = (&f.x_factor[x..end], &mut drow[x..end], &mut crow[3 * x..3 * end]);
                shade_run(f, item, tri, yf, xf, d, c, &mut scratch);
            }
            x = end;
        }
    }
}

/// Per-pixel values of one run, structure of arrays, reused across the runs of a band (a run
/// writes `[..n]` of every array before reading it).
struct RunScratch {
    px: [f32; CHUNK],
    py: [f32; CHUNK],
    pz: [f32; CHUNK],
    nx: [f32; CHUNK],
    ny: [f32; CHUNK],
    nz: [f32; CHUNK],
    ar: [f32; CHUNK],
    ag: [f32; CHUNK],
    ab: [f32; CHUNK],
    ndl: [f32; CHUNK],
    amb: [f32; CHUNK],
    lit: [f32; CHUNK],
    sx: [f32; CHUNK],
    sy: [f32; CHUNK],
    sz: [f32; CHUNK],
    spec: [f32; CHUNK],
    pow: [f32; CHUNK],
    tile_index: [u32; CHUNK],
    tile_value: [f32; CHUNK],
    idx: [u32; 3 * CHUNK],
}

impl RunScratch {
    fn new() -> Self {
        let z = [0f32; CHUNK];
        Self {
            px: z,
            py: z,
            pz: z,
            nx: z,
            ny: z,
            nz: z,
            ar: z,
            ag: z,
            ab: z,
            ndl: z,
            amb: z,
            lit: z,
            sx: z,
            sy: z,
            sz: z,
            spec: z,
            pow: z,
            tile_index: [0; CHUNK],
            tile_value: z,
            idx: [0; 3 * CHUNK],
        }
    }
}

/// Shades a run of at most [`CHUNK`] pixels of one row that all see triangle `tri` of `item`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn shade_run(
    f: &ShadeFrame<'_>,
    item: &ShadeItem<'_>,
    tri: usize,
    yf: f32,
    xf: &[f32],
    depth: &mut [f32],
    rgb: &mut [u8],
    s: &mut RunScratch,
) {
    let n = xf.len();
    let mesh = item.mesh;
    let (px, py, pz) = (&mut s.px[..n], &mut s.py[..n], &mut s.pz[..n]);

    // The surface point in the mesh frame, from the pixel's ray and depth.
    let m = &item.mesh_from_camera;
    let (mx, my, mz, mt) = (m.m.x_axis, m.m.y_axis, m.m.z_axis, m.t);
    for i in 0..n {
        let z = 1.0 / depth[i];
        depth[i] = z;
        let (cx, cy) = (xf[i] * z, yf * z);
        px[i] = mx.x * cx + my.x * cy + mz.x * z + mt.x;
        py[i] = mx.y * cx + my.y * cy + mz.y * z + mt.y;
        pz[i] = mx.z * cx + my.z * cy + mz.z * z + mt.z;
    }

    // The normal: the face's, or the corner normals interpolated and renormalised.
    let face = mesh.face_normals[tri];
    let (nx, ny, nz) = (&mut s.nx[..n], &mut s.ny[..n], &mut s.nz[..n]);
    if mesh.flat[tri] {
        nx.fill(face.x);
        ny.fill(face.y);
        nz.fill(face.z);
    } else {
        let b = &mesh.bary[tri];
        let [n0, n1, n2] = mesh.corner_normals[tri];
        for i in 0..n {
            let (dx, dy, dz) = (px[i] - b.a.x, py[i] - b.a.y, pz[i] - b.a.z);
            let wb = b.ub.x * dx + b.ub.y * dy + b.ub.z * dz;
            let wc = b.uc.x * dx + b.uc.y * dy + b.uc.z * dz;
            let wa = 1.0 - wb - wc;
            let x = n0.x * wa + n1.x * wb + n2.x * wc;
            let y = n0.y * wa + n1.y * wb + n2.y * wc;
            let z = n0.z * wa + n1.z * wb + n2.z * wc;
            let k = inv_sqrt(x * x + y * y + z * z);
            nx[i] = x * k;
            ny[i] = y * k;
            nz[i] = z * k;
        }
    }
    let eye = item.eye;
    if mesh.double_sided {
        // Seen from behind: light the side that faces the camera.
        for i in 0..n {
            let d = face.x * (eye.x - px[i]) + face.y * (eye.y - py[i]) + face.z * (eye.z - pz[i]);
            let s = if d < 0.0 { -1.0 } else { 1.0 };
            nx[i] *= s;
            ny[i] *= s;
            nz[i] *= s;
        }
    }

    let (ar, ag, ab) = (&mut s.ar[..n], &mut s.ag[..n], &mut s.ab[..n]);
    texture::albedo_run(&item.material, px, py, pz, ar, ag, ab);

    // Diffuse and ambient terms; `lit` is the key light's visibility (0 on faces turned away).
    let (l, up) = (item.light_dir, item.up);
    let (ndl, amb, lit) = (&mut s.ndl[..n], &mut s.amb[..n], &mut s.lit[..n]);
    for i in 0..n {
        ndl[i] = nx[i] * l.x + ny[i] * l.y + nz[i] * l.z;
        amb[i] = f.ambient * (1.0 + f.hemisphere * (nx[i] * up.x + ny[i] * up.y + nz[i] * up.z));
        lit[i] = if ndl[i] > 0.0 { 1.0 } else { 0.0 };
    }
    if let Some(map) = f.shadow {
        let (sx, sy, sz) = (&mut s.sx[..n], &mut s.sy[..n], &mut s.sz[..n]);
        let m = &item.map_from_mesh;
        let (ax, ay, az, at) = (m.m.x_axis, m.m.y_axis, m.m.z_axis, m.t);
        let off = map.normal_offset_m;
        for i in 0..n {
            let (qx, qy, qz) = (px[i] + nx[i] * off, py[i] + ny[i] * off, pz[i] + nz[i] * off);
            sx[i] = ax.x * qx + ay.x * qy + az.x * qz + at.x;
            sy[i] = ax.y * qx + ay.y * qy + az.y * qz + at.y;
            sz[i] = ax.z * qx + ay.z * qy + az.z * qz + at.z;
        }
        map.lit_run((sx, sy, sz), lit, &mut s.tile_index[..n], &mut s.tile_value[..n]);
    }

    // Blinn-Phong highlight.
    let spec = &mut s.spec[..n];
    let material = &item.material;
    if material.specular <= 0.0 {
        spec.fill(0.0);
    } else {
        for i in 0..n {
            let (vx, vy, vz) = (eye.x - px[i], eye.y - py[i], eye.z - pz[i]);
            let k = inv_sqrt(vx * vx + vy * vy + vz * vz);
            let (hx, hy, hz) = (l.x + vx * k, l.y + vy * k, l.z + vz * k);
            let kh = inv_sqrt(hx * hx + hy * hy + hz * hz);
            spec[i] = ((nx[i] * hx + ny[i] * hy + nz[i] * hz) * kh).max(0.0);
        }
        item.shininess.pow_in_place(spec, &mut s.pow[..n]);
        let ks = f.key * material.specular;
        for i in 0..n {
            spec[i] *= ks * lit[i];
        }
    }

    // Compose, encode to sRGB.
    let idx = &mut s.idx[..3 * n];
    for i in 0..n {
        let d = amb[i] + f.key * ndl[i].max(0.0) * lit[i];
        idx[3 * i] = encode_index(ar[i] * d + spec[i]);
        idx[3 * i + 1] = encode_index(ag[i] * d + spec[i]);
        idx[3 * i + 2] = encode_index(ab[i] * d + spec[i]);
    }
    for (out, &k) in rgb.iter_mut().zip(idx.iter()) {
        *out = f.srgb[k as usize & (SRGB_LUT - 1)];
    }
}

/// `1 / sqrt(x)` through a bit-level estimate and two Newton steps (relative error about 5e-6):
/// several times cheaper than a square root and a division, and it vectorises. `x` > 0.
#[inline(always)]
pub(crate) fn inv_sqrt(x: f32) -> f32 {
    let mut y = f32::from_bits(0x5f37_5a86 - (x.to_bits() >> 1));
    y *= 1.5 - 0.5 * x * y * y;
    y *= 1.5 - 0.5 * x * y * y;
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inv_sqrt_is_accurate() {
        for x in [1e-6f32, 2.5e-3, 0.7, 1.0, 3.0, 169.0, 1e8] {
            let want = 1.0 / x.sqrt();
            assert!(((inv_sqrt(x) - want) / want).abs() < 1e-5, "{x}");
        }
    }

    #[test]
    fn whole_exponents_match_powi() {
        let mut v: Vec<f32> = (0..20).map(|i| i as f32 / 19.0).collect();
        let want: Vec<f32> = v.iter().map(|x| x.powi(37)).collect();
        let mut scratch = vec![0.0; v.len()];
        Exponent::new(37.0).pow_in_place(&mut v, &mut scratch);
        for (a, b) in v.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-6 * b.max(1e-30), "{a} {b}");
        }
    }
}
