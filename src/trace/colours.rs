//! Colours of a trace: grasp scores, the executed grasp, and surfaces (linear RGB to sRGB).

/// The colour of a grasp score in 0..1 (clamped): red (poor) through yellow to green (good),
/// 8-bit sRGB.
pub fn score_colour(score: f32) -> [u8; 3] {
    let s = if score.is_finite() { score.clamp(0.0, 1.0) } else { 0.0 };
    let r = (2.0 * (1.0 - s)).min(1.0);
    let g = (2.0 * s).min(1.0);
    [(r * 230.0 + 0.5) as u8, (g * 200.0 + 0.5) as u8, 40]
}

/// The colour the executed grasp is drawn in (8-bit sRGB): a bright cyan that no score colour
/// takes.
pub const CHOSEN_COLOUR: [u8; 3] = [0, 220, 255];

/// A linear RGB value (a [`crate::geometry::Material`]'s colour) as 8-bit sRGB.
pub fn linear_to_srgb8(rgb: [f32; 3]) -> [u8; 3] {
    rgb.map(|c| {
        let c = c.clamp(0.0, 1.0);
        let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0 + 0.5) as u8
    })
}
