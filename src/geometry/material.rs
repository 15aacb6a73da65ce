//! Surface appearance for rendering: base colour, procedural texture and shininess.

use serde::{Deserialize, Serialize};

/// A procedural surface texture, evaluated in the object's own frame so it moves with it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Texture {
    /// Uniform colour (default).
    #[default]
    Plain,
    /// Fine random speckles (citrus peel, apple skin): `amount` is the brightness change.
    Speckle {
        /// Relative brightness change of a speckle, 0..1.
        amount: f32,
        /// Speckle cell size in metres.
        cell_m: f32,
    },
    /// Bands along z (a can's label): `colour` between `z_min_m` and `z_max_m`.
    Band {
        /// Colour of the band, linear RGB 0..1.
        colour: [f32; 3],
        /// Lower edge of the band in metres.
        z_min_m: f32,
        /// Upper edge of the band in metres.
        z_max_m: f32,
    },
    /// Wood-like grain along x (the table top): `amount` is the brightness change.
    Grain {
        /// Relative brightness change, 0..1.
        amount: f32,
        /// Distance between grain lines in metres.
        period_m: f32,
    },
}

/// How a surface looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Base colour, linear RGB 0..1.
    pub rgb: [f32; 3],
    /// Procedural texture (default: plain).
    #[serde(default)]
    pub texture: Texture,
    /// Specular strength 0..1 (default: 0.1; metal cans and plastic are shinier).
    #[serde(default = "default_specular")]
    pub specular: f32,
    /// Phong exponent (default: 16).
    #[serde(default = "default_shininess")]
    pub shininess: f32,
}

fn default_specular() -> f32 {
    0.1
}

fn default_shininess() -> f32 {
    16.0
}

impl Material {
    /// A plain matte material of one colour.
    pub fn plain(rgb: [f32; 3]) -> Self {
        Self { rgb, texture: Texture::Plain, specular: default_specular(), shininess: default_shininess() }
    }
}
