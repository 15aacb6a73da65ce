//! The D435i sensor model: stereo depth noise, lost edges, working range, RGB noise and exposure.
//!
//! Depth noise follows Intel's stereo error model `RMS_z = z^2 * s / (f * B)` (subpixel error
//! `s`, focal length `f` of the depth imagers in pixels, baseline `B`), drawn independently per
//! pixel. The depth imagers' own focal length counts, not the colour camera's that the depth is
//! aligned to: at 640x480 it is 382.6 px, giving 1.05 mm at 0.5 m and 4.2 mm at 1 m (FACTS 3).
//!
//! All randomness comes from the generator passed in: one seed is drawn from it and every band
//! of rows gets its own ChaCha8 stream of that seed, so the result does not depend on the number
//! of threads, and two frames of a trial differ only as far as the generator has moved on.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::simd::with_avx2;
use super::{FieldError, Frame};

/// Rows per band of noise generation (one random stream each).
const NOISE_ROWS: usize = 16;

/// The sensor noise model; every part can be turned off on its own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Master switch (default: true). Rule 4 of the design: perception sees noisy depth.
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Stereo subpixel matching error `s` in pixels (default: 0.08, unverified in FACTS; 0 turns depth
    /// noise off).
    #[serde(default = "default_subpixel")]
    pub subpixel: f32,
    /// Stereo baseline `B` in metres (default: 0.05, the D435i).
    #[serde(default = "default_baseline")]
    pub baseline_m: f32,
    /// Focal length `f` of the depth imagers in pixels (default: 382.6, the D435i depth stream
    /// at 640x480).
    #[serde(default = "default_stereo_focal")]
    pub stereo_focal_px: f32,
    /// Nearer than this the sensor reports no depth (default: 0.28; 0 turns it off).
    #[serde(default = "default_min_range")]
    pub min_range_m: f32,
    /// Farther than this the sensor reports no depth (default: 3.0; 0 turns it off).
    #[serde(default = "default_max_range")]
    pub max_range_m: f32,
    /// Width in pixels of the band around depth discontinuities where depth may be lost
    /// (default: 2, the pixels either side of the edge and one more; 0 turns it off).
    #[serde(default = "default_edge_band")]
    pub edge_band_px: u32,
    /// A jump in depth between neighbouring pixels larger than this is a discontinuity
    /// (default: 0.01 m).
    #[serde(default = "default_edge_jump")]
    pub edge_jump_m: f32,
    /// Probability that a pixel in the edge band loses its depth (default: 0.5).
    #[serde(default = "default_edge_dropout")]
    pub edge_dropout: f32,
    /// Depth is reported in steps of this size (default: 0.001 m, the D435i's depth unit;
    /// 0 keeps full precision).
    #[serde(default = "default_depth_unit")]
    pub depth_unit_m: f32,
    /// Standard deviation of per-pixel, per-channel RGB noise in 8-bit levels (default: 2.0; 0 off).
    #[serde(default = "default_rgb_sigma")]
    pub rgb_sigma: f32,
    /// Standard deviation of the frame's exposure gain around 1 (default: 0.05; 0 off).
    #[serde(default = "default_exposure_sigma")]
    pub exposure_sigma: f32,
}

fn default_true() -> bool {
    true
}
fn default_subpixel() -> f32 {
    0.08
}
fn default_baseline() -> f32 {
    0.05
}
fn default_stereo_focal() -> f32 {
    382.6
}
fn default_min_range() -> f32 {
    0.28
}
fn default_max_range() -> f32 {
    3.0
}
fn default_edge_band() -> u32 {
    2
}
fn default_edge_jump() -> f32 {
    0.01
}
fn default_edge_dropout() -> f32 {
    0.5
}
fn default_depth_unit() -> f32 {
    0.001
}
fn default_rgb_sigma() -> f32 {
    2.0
}
fn default_exposure_sigma() -> f32 {
    0.05
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            subpixel: default_subpixel(),
            baseline_m: default_baseline(),
            stereo_focal_px: default_stereo_focal(),
            min_range_m: default_min_range(),
            max_range_m: default_max_range(),
            edge_band_px: default_edge_band(),
            edge_jump_m: default_edge_jump(),
            edge_dropout: default_edge_dropout(),
            depth_unit_m: default_depth_unit(),
            rgb_sigma: default_rgb_sigma(),
            exposure_sigma: default_exposure_sigma(),
        }
    }
}

impl NoiseConfig {
    /// No noise at all: the clean render.
    pub fn off() -> Self {
        Self { enabled: false, ..Self::default() }
    }

    /// The model's depth standard deviation at z-depth `z_m`, metres.
    ///
    /// ```
    /// use graspbench::sensor::NoiseConfig;
    /// let n = NoiseConfig::default();
    /// assert!((n.depth_sigma_m(0.5) - 1.045e-3).abs() < 1e-5);
    /// assert!((n.depth_sigma_m(1.0) - 4.18e-3).abs() < 1e-4);
    /// ```
    pub fn depth_sigma_m(&self, z_m: f32) -> f32 {
        z_m * z_m * self.subpixel / (self.stereo_focal_px * self.baseline_m)
    }

    /// Checks the numbers; the error names the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        let non_negative = [
            ("subpixel", self.subpixel),
            ("min_range_m", self.min_range_m),
            ("max_range_m", self.max_range_m),
            ("edge_jump_m", self.edge_jump_m),
            ("depth_unit_m", self.depth_unit_m),
            ("rgb_sigma", self.rgb_sigma),
            ("exposure_sigma", self.exposure_sigma),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FieldError::new(name, format!("{v} must be finite and >= 0")));
            }
        }
        for (name, v) in [("baseline_m", self.baseline_m), ("stereo_focal_px", self.stereo_focal_px)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FieldError::new(name, format!("{v} must be > 0")));
            }
        }
        if !(0.0..=1.0).contains(&self.edge_dropout) {
            return Err(FieldError::new(
                "edge_dropout",
                format!("{} must be a probability within 0..1", self.edge_dropout),
            ));
        }
        if self.max_range_m > 0.0 && self.max_range_m <= self.min_range_m {
            return Err(FieldError::new(
                "max_range_m",
                format!("{} must exceed min_range_m = {} (or be 0: no limit)", self.max_range_m, self.min_range_m),
            ));
        }
        if self.edge_band_px > 64 {
            return Err(FieldError::new("edge_band_px", format!("{} must be at most 64", self.edge_band_px)));
        }
        Ok(())
    }
}

/// Applies the sensor model to a clean frame in place (depth and RGB; the segmentation stays
/// ground truth). Draws exactly two `u64` from `rng` (a seed and the exposure), whatever the
/// image size.
pub fn apply_noise(frame: &mut Frame, config: &NoiseConfig, rng: &mut impl Rng) {
    if !config.enabled {
        return;
    }
    let seed = rng.next_u64();
    let exposure = normal_from_bytes(rng.next_u64());
    let gain = (1.0 + config.exposure_sigma * exposure).clamp(0.5, 1.5);
    // The 8-bit values are sRGB-encoded: a linear gain g scales them by about g^(1/2.2).
    let gain_srgb = gain.powf(1.0 / 2.2);
    let w = frame.width as usize;
    let edges = edge_band_mask(&frame.depth_m, w, config);

    let c = *config;
    let dropout_level = (c.edge_dropout * 256.0).round() as u32;
    frame
        .depth_m
        .par_chunks_mut(NOISE_ROWS * w)
        .zip(frame.rgb.par_chunks_mut(3 * NOISE_ROWS * w))
        .enumerate()
        .for_each(|(band, (depth, rgb))| {
            // Every pixel takes the same bytes whether or not it uses them, so the draws of a
            // pixel do not depend on its neighbours: 8 for depth, 1 for the edge dropout,
            // 2 per colour channel.
            let n = depth.len();
            let mut bytes = vec![0u8; BYTES_PER_PIXEL * n];
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(band as u64);
            r.fill_bytes(&mut bytes);
            let offset = band * NOISE_ROWS * w;
            let no_edges = vec![0u8; if edges.is_some() { 0 } else { n }];
            let on_edge = edges.as_ref().map_or(&no_edges[..], |e| &e[offset..offset + n]);
            let pass = NoisePass { model: DepthModel::new(&c), dropout_level, rgb_sigma: c.rgb_sigma, gain_srgb };
            pass.apply(depth, rgb, &bytes, on_edge);
        });
}

/// The per-pixel work of a band, with everything fixed for the frame.
struct NoisePass {
    model: DepthModel,
    dropout_level: u32,
    rgb_sigma: f32,
    gain_srgb: f32,
}

impl NoisePass {
    fn apply(&self, depth: &mut [f32], rgb: &mut [u8], bytes: &[u8], on_edge: &[u8]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, the only feature the function is compiled for.
                unsafe { self.apply_avx2(depth, rgb, bytes, on_edge) };
                return;
            }
        }
        self.apply_generic(depth, rgb, bytes, on_edge);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn apply_avx2(&self, depth: &mut [f32], rgb: &mut [u8], bytes: &[u8], on_edge: &[u8]) {
        self.apply_generic(depth, rgb, bytes, on_edge);
    }

    /// Branch-free per pixel, so that the loops vectorise.
    #[inline(always)]
    fn apply_generic(&self, depth: &mut [f32], rgb: &mut [u8], bytes: &[u8], on_edge: &[u8]) {
        let n = depth.len();
        let (depth_bytes, rest) = bytes.split_at(8 * n);
        let (edge_bytes, rgb_bytes) = rest.split_at(n);
        for (((z, b), &edge), &dropout) in
            depth.iter_mut().zip(depth_bytes.chunks_exact(8)).zip(on_edge).zip(edge_bytes)
        {
            let noise = normal_from_bytes(u64::from_le_bytes(b.try_into().expect("8 bytes")));
            let dropped = (edge != 0) & ((dropout as u32) < self.dropout_level);
            let d = self.model.measure(*z, noise);
            *z = if dropped { 0.0 } else { d };
        }
        if self.rgb_sigma > 0.0 || self.gain_srgb != 1.0 {
            for (v, b) in rgb.iter_mut().zip(rgb_bytes.chunks_exact(2)) {
                let noise = normal_from_nibbles(u16::from_le_bytes([b[0], b[1]]));
                let noisy = *v as f32 * self.gain_srgb + self.rgb_sigma * noise;
                *v = round_to_u8(noisy);
            }
        }
    }
}

/// The depth part of the model with its constants worked out once.
struct DepthModel {
    /// `s / (f * B)`: the noise standard deviation is this times `z^2`.
    k: f32,
    quantise: bool,
    unit: f32,
    inv_unit: f32,
    min: f32,
    max: f32,
}

impl DepthModel {
    fn new(c: &NoiseConfig) -> Self {
        let quantise = c.depth_unit_m > 0.0;
        Self {
            k: c.subpixel / (c.stereo_focal_px * c.baseline_m),
            quantise,
            unit: c.depth_unit_m,
            inv_unit: if quantise { 1.0 / c.depth_unit_m } else { 1.0 },
            min: c.min_range_m,
            max: if c.max_range_m > 0.0 { c.max_range_m } else { f32::INFINITY },
        }
    }

    /// The measured depth of a true z-depth `z` (0: none) with a standard normal `noise`.
    #[inline(always)]
    fn measure(&self, z: f32, noise: f32) -> f32 {
        let d = z + self.k * z * z * noise;
        let q = round_nearest(d * self.inv_unit) * self.unit;
        let d = if self.quantise { q } else { d };
        let valid = (z > 0.0) & (d > 0.0) & (d >= self.min) & (d <= self.max);
        if valid { d } else { 0.0 }
    }
}

/// Random bytes each pixel takes (see [`apply_noise`]).
const BYTES_PER_PIXEL: usize = 8 + 1 + 3 * 2;

/// 2^23: adding it to a float of magnitude below 2^22 leaves the nearest integer in the low
/// mantissa bits (IEEE round to nearest, ties to even). Pure float operations vectorise, where
/// Rust's saturating float-to-int casts do not.
const ROUNDER: f32 = 8_388_608.0;

/// `x` rounded to the nearest integer (ties to even), for |x| < 2^22 (1.5 * 2^23 keeps the
/// sum within one binade for either sign).
#[inline(always)]
fn round_nearest(x: f32) -> f32 {
    (x + 1.5 * ROUNDER) - 1.5 * ROUNDER
}

/// `x` rounded to the nearest integer and clamped to 0..=255 (NaN gives 0).
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` keeps NaN; max/min turn it into 0.
fn round_to_u8(x: f32) -> u8 {
    ((x.max(0.0).min(255.0) + ROUNDER).to_bits() & 0xFF) as u8
}

/// Pixels within the edge band of a depth discontinuity (including edges against no depth),
/// or `None` when the band is off. Rows are computed in parallel.
fn edge_band_mask(depth: &[f32], w: usize, c: &NoiseConfig) -> Option<Vec<u8>> {
    if c.edge_band_px == 0 || c.edge_dropout == 0.0 || w == 0 {
        return None;
    }
    let h = depth.len() / w;
    let t = c.edge_jump_m;
    // No short-circuits: the loops below vectorise.
    let jump = |a: f32, b: f32| (((a > 0.0) ^ (b > 0.0)) | ((a - b).abs() > t)) as u8;
    // A pixel is on an edge when it jumps against any of its four neighbours.
    let mut mask = vec![0u8; depth.len()];
    mask.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        with_avx2(true, || {
            let here = &depth[y * w..(y + 1) * w];
            for ((m, &a), &b) in row[1..].iter_mut().zip(&here[1..]).zip(&here[..w - 1]) {
                *m |= jump(a, b);
            }
            for ((m, &a), &b) in row[..w - 1].iter_mut().zip(&here[..w - 1]).zip(&here[1..]) {
                *m |= jump(a, b);
            }
            if y > 0 {
                for ((m, &a), &b) in row.iter_mut().zip(here).zip(&depth[(y - 1) * w..y * w]) {
                    *m |= jump(a, b);
                }
            }
            if y + 1 < h {
                for ((m, &a), &b) in row.iter_mut().zip(here).zip(&depth[(y + 1) * w..(y + 2) * w]) {
                    *m |= jump(a, b);
                }
            }
        })
    });
    // The two pixels either side of an edge are band 1; widen by (band - 1) in x, then in y.
    let r = c.edge_band_px as usize - 1;
    if r > 0 {
        let mut wide = mask.clone();
        wide.par_chunks_mut(w).zip(mask.par_chunks(w)).for_each(|(out, row)| {
            with_avx2(true, || {
                for s in 1..=r.min(w - 1) {
                    for (o, &m) in out[s..].iter_mut().zip(&row[..w - s]) {
                        *o |= m;
                    }
                    for (o, &m) in out[..w - s].iter_mut().zip(&row[s..]) {
                        *o |= m;
                    }
                }
            })
        });
        mask.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            with_avx2(true, || {
                out.fill(0);
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for (o, &m) in out.iter_mut().zip(&wide[yy * w..(yy + 1) * w]) {
                        *o |= m;
                    }
                }
            })
        });
    }
    Some(mask)
}

/// An approximately standard normal sample from 64 random bits: the sum of their eight bytes,
/// centred and scaled to unit variance (Irwin-Hall of 8: excess kurtosis -0.15, tails end at
/// +-4.9). Exact in mean and variance, and a few integer operations.
#[inline(always)]
fn normal_from_bytes(bits: u64) -> f32 {
    // Byte sums by halves: pairs, then quads, then all eight.
    let pairs = (bits & 0x00FF_00FF_00FF_00FF) + ((bits >> 8) & 0x00FF_00FF_00FF_00FF);
    let quads = (pairs & 0x0000_FFFF_0000_FFFF) + ((pairs >> 16) & 0x0000_FFFF_0000_FFFF);
    let sum = (quads & 0xFFFF_FFFF) + (quads >> 32);
    // Mean 8 * 127.5, variance 8 * (256^2 - 1) / 12.
    (sum as f32 - 1020.0) * (1.0 / 208.995_22)
}

/// An approximately standard normal sample from 16 random bits: the sum of their four 4-bit
/// values, centred and scaled (Irwin-Hall of 4, in steps of 0.11; tails end at +-3.3). Good
/// enough for RGB noise of a couple of levels.
#[inline(always)]
fn normal_from_nibbles(bits: u16) -> f32 {
    let b = bits as u32;
    let sum = (b & 15) + ((b >> 4) & 15) + ((b >> 8) & 15) + (b >> 12);
    // Mean 4 * 7.5, variance 4 * (16^2 - 1) / 12.
    (sum as f32 - 30.0) * (1.0 / 9.219_544)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samplers_have_zero_mean_and_unit_variance() {
        let mut r = ChaCha8Rng::seed_from_u64(1);
        let n = 400_000;
        let (mut s1, mut s2, mut a1, mut a2, mut s4) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let x = normal_from_bytes(r.next_u64()) as f64;
            s1 += x;
            s2 += x * x;
            s4 += x.powi(4);
            let y = normal_from_nibbles(r.next_u32() as u16) as f64;
            a1 += y;
            a2 += y * y;
        }
        let n = n as f64;
        assert!((s1 / n).abs() < 0.01 && (s2 / n - 1.0).abs() < 0.01, "{} {}", s1 / n, s2 / n);
        assert!((s4 / n - 3.0 + 0.15).abs() < 0.05, "fourth moment {}", s4 / n);
        assert!((a1 / n).abs() < 0.01 && (a2 / n - 1.0).abs() < 0.01);
    }

    #[test]
    fn rounding_without_casts_rounds_to_nearest() {
        for (x, want) in
            [(-3.0f32, 0u8), (0.49, 0), (0.51, 1), (1.5, 2), (2.5, 2), (254.6, 255), (300.0, 255), (f32::NAN, 0)]
        {
            assert_eq!(round_to_u8(x), want, "{x}");
        }
        for (x, want) in [(0.4f32, 0.0f32), (123.6, 124.0), (-2.4, -2.0), (4000.5, 4000.0)] {
            assert_eq!(round_nearest(x), want, "{x}");
        }
    }

    #[test]
    fn edge_band_marks_both_sides_and_widens() {
        let (w, h) = (10usize, 3usize);
        let mut depth = vec![1.0f32; w * h];
        for y in 0..h {
            for x in 5..w {
                depth[y * w + x] = 0.5;
            }
        }
        let one = NoiseConfig { edge_band_px: 1, ..NoiseConfig::default() };
        let m = edge_band_mask(&depth, w, &one).unwrap();
        assert_eq!(&m[0..w], &[0, 0, 0, 0, 1, 1, 0, 0, 0, 0]);
        let two = NoiseConfig { edge_band_px: 2, ..NoiseConfig::default() };
        let m = edge_band_mask(&depth, w, &two).unwrap();
        assert_eq!(&m[w..2 * w], &[0, 0, 0, 1, 1, 1, 1, 0, 0, 0]);
    }
}
