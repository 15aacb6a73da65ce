//! The grounding model's sizes and its normalisation preset, with the presets of the paper's
//! ablation (post-norm LayerNorm, pre-norm LayerNorm, hybrid normalisation with Dynamic Tanh).

use serde::{Deserialize, Serialize};

use super::preprocess::{INPUT_HEIGHT, INPUT_WIDTH};

/// How the visual-language encoder's layers normalise (the paper's Figure 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum NormPreset {
    /// Hybrid normalisation with Dynamic Tanh in place of every norm (Figure 3c/d): DyT on Q,
    /// K and V inside attention, post-norm (DyT) around the feed-forward block. The paper's model.
    Dyt,
    /// Pre-norm LayerNorm (Figure 3b): norm before attention and before the feed-forward block.
    Prenorm,
    /// Post-norm LayerNorm (Figure 3a, the original Transformer): norm after each residual sum.
    Postnorm,
}

impl NormPreset {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            NormPreset::Dyt => "dyt",
            NormPreset::Prenorm => "prenorm",
            NormPreset::Postnorm => "postnorm",
        }
    }
}

/// Sizes of every part of the model (saved next to its weights as JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundingConfig {
    /// Normalisation of the visual-language encoder.
    pub norm: NormPreset,
    /// Input image width, pixels (default: 160).
    pub image_width: usize,
    /// Input image height, pixels (default: 120).
    pub image_height: usize,
    /// Side of the first stage's patches, pixels (default: 10; visual tokens are twice that).
    pub stem_patch: usize,
    /// Channels of the first stage (default: 64).
    pub stem_dim: usize,
    /// Width of every transformer (default: 64).
    pub d_model: usize,
    /// Attention heads (default: 4).
    pub heads: usize,
    /// Hidden width of the feed-forward blocks (default: 128).
    pub ffn_dim: usize,
    /// Residual MLP blocks of the image encoder's second stage (default: 2).
    pub image_blocks: usize,
    /// Layers of the text encoder (default: 2).
    pub text_layers: usize,
    /// Layers of the visual-language encoder (default: 6, as the paper).
    pub vl_layers: usize,
    /// Layers of the query decoder (default: 2).
    pub decoder_layers: usize,
    /// Token vocabulary (the tokenizer's).
    pub vocab_size: usize,
    /// Longest instruction in tokens, `[CLS]` and `[SEP]` included (default: 24).
    pub max_tokens: usize,
    /// Channels of the mask head's per-pixel features, at half the input resolution (default: 16).
    pub pixel_dim: usize,
    /// Object classes of the auxiliary token-classification loss, background included.
    pub aux_classes: usize,
    /// Initial value of DyT's scalar alpha (default: 0.5).
    pub dyt_alpha_init: f64,
    /// Initial value of DyT's per-channel gamma (default: 1, as the DyT paper). In the hybrid
    /// block DyT sits on the residual stream after the FFN sum, where `gamma * alpha = 0.5`
    /// halves the stream at every layer; `1 / alpha` (2) keeps it at unit gain.
    #[serde(default = "one")]
    pub dyt_gamma_init: f64,
    /// Whether the query encoder pools the text encoder's output as well as the text positions
    /// of the visual-language encoding (a short path from the words to the query, which made
    /// the binding of words to objects much faster to learn here) (default: false in files
    /// written before it existed; true in the presets).
    #[serde(default)]
    pub query_from_text_encoder: bool,
    /// Whether the coarse map adds a category-match term: `log sum_c P(token i is c)
    /// P(the query means c)`, from the class heads on the encoded visual tokens and on the
    /// decoded query (trained by their own cross-entropies). Without it the query-token
    /// similarity sat on a plateau (the model found objects but not which one); with it the
    /// binding of words to objects is a product of two easy classifiers, and the similarity is
    /// left to sort out what categories cannot (left / right, next to, the second) (default:
    /// false in files written before it existed; true in the presets).
    #[serde(default)]
    pub class_match: bool,
}

fn one() -> f64 {
    1.0
}

impl GroundingConfig {
    /// The paper's model (hybrid normalisation with DyT) at graspbench's CPU size.
    pub fn dyt(vocab_size: usize, aux_classes: usize) -> Self {
        Self {
            norm: NormPreset::Dyt,
            image_width: INPUT_WIDTH,
            image_height: INPUT_HEIGHT,
            stem_patch: 10,
            stem_dim: 64,
            d_model: 64,
            heads: 4,
            ffn_dim: 128,
            image_blocks: 2,
            text_layers: 2,
            vl_layers: 6,
            decoder_layers: 2,
            vocab_size,
            max_tokens: 24,
            pixel_dim: 16,
            aux_classes,
            dyt_alpha_init: 0.5,
            dyt_gamma_init: 1.0,
            query_from_text_encoder: true,
            class_match: true,
        }
    }

    /// The same sizes with a given normalisation.
    pub fn preset(norm: NormPreset, vocab_size: usize, aux_classes: usize) -> Self {
        Self { norm, ..Self::dyt(vocab_size, aux_classes) }
    }

    /// A tiny model for tests: 40x30 images, width 16.
    pub fn tiny(norm: NormPreset, vocab_size: usize) -> Self {
        Self {
            norm,
            image_width: 40,
            image_height: 30,
            stem_patch: 5,
            stem_dim: 8,
            d_model: 16,
            heads: 2,
            ffn_dim: 32,
            image_blocks: 1,
            text_layers: 1,
            vl_layers: 2,
            decoder_layers: 1,
            vocab_size,
            max_tokens: 12,
            pixel_dim: 8,
            aux_classes: 4,
            dyt_alpha_init: 0.5,
            dyt_gamma_init: 1.0,
            query_from_text_encoder: true,
            class_match: true,
        }
    }

    /// Side of the visual tokens, pixels (two first-stage patches).
    pub fn token_patch(&self) -> usize {
        2 * self.stem_patch
    }

    /// The first stage's grid, (rows, columns).
    pub fn stem_grid(&self) -> (usize, usize) {
        (self.image_height / self.stem_patch, self.image_width / self.stem_patch)
    }

    /// The mask head's grid (half the input resolution), (rows, columns).
    pub fn mask_grid(&self) -> (usize, usize) {
        (self.image_height / 2, self.image_width / 2)
    }

    /// The visual tokens' grid, (rows, columns).
    pub fn token_grid(&self) -> (usize, usize) {
        (self.image_height / self.token_patch(), self.image_width / self.token_patch())
    }

    /// Checks that the sizes fit together.
    pub fn validate(&self) -> Result<(), String> {
        let p = self.token_patch();
        if !self.image_width.is_multiple_of(p)
            || !self.image_height.is_multiple_of(p)
            || !self.image_width.is_multiple_of(2)
            || !self.image_height.is_multiple_of(2)
        {
            return Err(format!(
                "the image {}x{} is not a whole number of {p}-pixel tokens",
                self.image_width, self.image_height
            ));
        }
        if self.heads == 0 || !self.d_model.is_multiple_of(self.heads) {
            return Err(format!("d_model {} is not a multiple of heads {}", self.d_model, self.heads));
        }
        if self.vocab_size == 0 || self.max_tokens < 3 {
            return Err("the vocabulary is empty or max_tokens < 3".into());
        }
        Ok(())
    }
}
