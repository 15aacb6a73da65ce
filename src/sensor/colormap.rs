//! Colour maps for looking at depth and segmentation images (Turbo, and a palette of ids).

/// The Turbo colour map (Mikhailov 2019) at `t` in 0..1 (clamped), as 8-bit sRGB.
///
/// The polynomial approximation published with it (Google, Apache-2.0; coefficients by
/// Ruofei Du): within about 1 % of the original table.
pub fn turbo(t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) as f64;
    let (x2, x3) = (x * x, x * x * x);
    let (x4, x5) = (x2 * x2, x3 * x2);
    let poly = |k: [f64; 6]| k[0] + k[1] * x + k[2] * x2 + k[3] * x3 + k[4] * x4 + k[5] * x5;
    let r = poly([0.135_721_38, 4.615_392_60, -42.660_322_58, 132.131_082_34, -152.942_393_96, 59.286_379_43]);
    let g = poly([0.091_402_61, 2.194_188_39, 4.842_966_58, -14.185_033_33, 4.277_298_57, 2.829_566_04]);
    let b = poly([0.106_673_30, 12.641_946_08, -60.582_048_36, 110.362_767_71, -89.903_109_12, 27.348_249_73]);
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
}

/// A depth image as Turbo colours: near (`min_m`) blue, far (`max_m`) red, no depth black.
/// With `None` for the range, the nearest and farthest valid depths are used. The map's dark
/// ends are left out (it runs over Turbo's 0.1..0.95), so that no depth stays distinct.
pub fn depth_to_turbo(depth_m: &[f32], range_m: Option<(f32, f32)>) -> Vec<u8> {
    let (lo, hi) = range_m.unwrap_or_else(|| valid_range(depth_m));
    let span = (hi - lo).max(1e-6);
    let mut out = Vec::with_capacity(3 * depth_m.len());
    for &z in depth_m {
        if z > 0.0 {
            out.extend_from_slice(&turbo(0.1 + 0.85 * ((z - lo) / span).clamp(0.0, 1.0)));
        } else {
            out.extend_from_slice(&[0, 0, 0]);
        }
    }
    out
}

fn valid_range(depth_m: &[f32]) -> (f32, f32) {
    let (lo, hi) = depth_m
        .iter()
        .filter(|&&z| z > 0.0)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &z| (lo.min(z), hi.max(z)));
    if lo <= hi { (lo, hi) } else { (0.0, 1.0) }
}

/// A distinct colour for an instance id: black for 0 (background), then well-separated hues
/// (golden-ratio steps around the colour wheel).
pub fn id_colour(id: u16) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let hue = (id as f32 * 0.618_034).fract();
    let value = if id.is_multiple_of(2) { 0.95 } else { 0.75 };
    hsv_to_rgb(hue, 0.75, value)
}

fn hsv_to_rgb(h: f32, s: f32, v: f32) -> [u8; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as i32 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [r, g, b].map(|c| (c * 255.0 + 0.5) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turbo_runs_from_dark_blue_to_dark_red() {
        let dark = turbo(0.0);
        let lo = turbo(0.15);
        let mid = turbo(0.5);
        let hi = turbo(1.0);
        assert!(dark.iter().all(|&c| c < 60), "{dark:?}");
        assert!(lo[2] > lo[0] && lo[2] > lo[1], "{lo:?}");
        assert!(mid[1] > 200, "{mid:?}");
        assert!(hi[0] > hi[1] && hi[0] > hi[2], "{hi:?}");
    }

    #[test]
    fn ids_get_distinct_colours() {
        let colours: std::collections::HashSet<[u8; 3]> = (0..64).map(id_colour).collect();
        assert_eq!(colours.len(), 64);
    }
}
