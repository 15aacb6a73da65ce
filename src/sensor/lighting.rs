//! Scene lighting: one directional key light with a shadow map, plus hemispheric ambient.

use serde::{Deserialize, Serialize};

use crate::math::Vec3;

use super::FieldError;

/// The lights of a render.
///
/// The key light is directional (a distant lamp: parallel rays, an orthographic shadow map
/// fitted each frame to the part of the scene the camera sees). Ambient light is hemispheric:
/// surfaces facing world +z get `ambient * (1 + hemisphere)`, surfaces facing down
/// `ambient * (1 - hemisphere)`, so that shadowed sides still show their shape.
///
/// Shading of a surface with albedo `a`, unit normal `n`, direction to the light `l`, view
/// direction `v` and half vector `h`, in linear RGB before the sRGB encoding of the PNG:
/// `a * (ambient_term + key_intensity * max(n.l, 0) * lit) + key_intensity * specular * max(n.h, 0)^shininess * lit`,
/// where `lit` in 0..1 comes from the shadow map (2x2 percentage-closer filtering).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Direction from the scene toward the key light, world frame; normalised when used
    /// (default: `[-0.35, 0.25, 1.0]`, a lamp above and slightly to one side).
    #[serde(default = "default_key_direction")]
    pub key_direction: [f32; 3],
    /// Key light intensity (default: 0.75).
    #[serde(default = "default_key_intensity")]
    pub key_intensity: f32,
    /// Ambient intensity (default: 0.3).
    #[serde(default = "default_ambient")]
    pub ambient: f32,
    /// Hemispheric variation of the ambient light, 0..1 (default: 0.3).
    #[serde(default = "default_hemisphere")]
    pub hemisphere: f32,
    /// Whether the key light casts shadows (default: true).
    #[serde(default = "default_true")]
    pub shadows: bool,
    /// Shadow map resolution, texels per side; 0 picks it from the image (default: 0, which is
    /// 1.25 times the image's longer side rounded up to a multiple of 64: 832 at 640x480, about
    /// 1.1 mm a texel over the peer camera's view of the table where a pixel covers 1.4 mm, and
    /// 448 at 320x240).
    #[serde(default = "default_shadow_map_size")]
    pub shadow_map_size: u32,
    /// Colour where no surface is seen, linear RGB (default: `[0.02, 0.02, 0.025]`, a dark room).
    #[serde(default = "default_background")]
    pub background_rgb: [f32; 3],
}

fn default_key_direction() -> [f32; 3] {
    [-0.35, 0.25, 1.0]
}
fn default_key_intensity() -> f32 {
    0.75
}
fn default_ambient() -> f32 {
    0.3
}
fn default_hemisphere() -> f32 {
    0.3
}
fn default_true() -> bool {
    true
}
fn default_shadow_map_size() -> u32 {
    0
}
fn default_background() -> [f32; 3] {
    [0.02, 0.02, 0.025]
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            key_direction: default_key_direction(),
            key_intensity: default_key_intensity(),
            ambient: default_ambient(),
            hemisphere: default_hemisphere(),
            shadows: default_true(),
            shadow_map_size: default_shadow_map_size(),
            background_rgb: default_background(),
        }
    }
}

impl Lighting {
    /// The unit direction toward the key light (world +z if the configured one is zero).
    pub fn key_direction_unit(&self) -> Vec3 {
        Vec3::from_array(self.key_direction).try_normalize().unwrap_or(Vec3::Z)
    }

    /// The shadow map size used for an image of `width` x `height` pixels.
    pub fn shadow_map_texels(&self, width: u32, height: u32) -> u32 {
        if self.shadow_map_size != 0 {
            return self.shadow_map_size;
        }
        let want = (1.25 * width.max(height) as f32).ceil() as u32;
        want.div_ceil(64).clamp(1, 128) * 64
    }

    /// Checks the numbers; the error names the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        let dir = Vec3::from_array(self.key_direction);
        if !dir.is_finite() || dir.length() < 1e-6 {
            return Err(FieldError::new("key_direction", "must be a non-zero finite vector"));
        }
        for (name, v) in [("key_intensity", self.key_intensity), ("ambient", self.ambient)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FieldError::new(name, format!("{v} must be finite and >= 0")));
            }
        }
        if !(0.0..=1.0).contains(&self.hemisphere) {
            return Err(FieldError::new("hemisphere", format!("{} must be within 0..1", self.hemisphere)));
        }
        if self.shadow_map_size != 0 && !(16..=8192).contains(&self.shadow_map_size) {
            return Err(FieldError::new(
                "shadow_map_size",
                format!("{} must be 0 (from the image) or within 16..=8192", self.shadow_map_size),
            ));
        }
        if self.background_rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(FieldError::new("background_rgb", "components must be within 0..1"));
        }
        Ok(())
    }
}
