//! The image encoder: a two-stage patch backbone written as matmul-shaped work (CPU conv2d
//! backward is slow in candle 0.11). Stage 1 embeds 10x10 patches and refines them with a
//! residual MLP; stage 2 merges 2x2 of them into 20x20-pixel tokens with residual MLP blocks
//! (a ResNet's stages with 1x1 bottlenecks, strided by patch merging), then adds learned row and
//! column position embeddings. The stage-1 features also feed the mask head.

use candle_core::{Result, Tensor};
use candle_nn::{Embedding, Linear, Module, VarBuilder, embedding, linear};

use super::config::GroundingConfig;
use super::norm::PlainLayerNorm;

/// A pre-norm residual MLP block: `x + W2 relu(W1 LN(x))`.
#[derive(Clone, Debug)]
pub struct ResidualMlp {
    norm: PlainLayerNorm,
    up: Linear,
    down: Linear,
}

impl ResidualMlp {
    /// Loads `norm`, `up` and `down` (hidden width twice `dim`).
    pub fn load(vb: VarBuilder, dim: usize) -> Result<Self> {
        Ok(Self {
            norm: PlainLayerNorm::load(vb.pp("norm"), dim)?,
            up: linear(dim, 2 * dim, vb.pp("up"))?,
            down: linear(2 * dim, dim, vb.pp("down"))?,
        })
    }
}

impl Module for ResidualMlp {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x + self.down.forward(&self.up.forward(&self.norm.forward(x)?)?.relu()?)?
    }
}

/// What the image encoder gives.
pub struct ImageFeatures {
    /// Stage-1 features, (batch, stem rows * stem columns, stem_dim).
    pub stem: Tensor,
    /// Visual tokens with position embeddings, (batch, token rows * token columns, d_model).
    pub tokens: Tensor,
}

/// The image encoder.
#[derive(Clone, Debug)]
pub struct ImageEncoder {
    stem: Linear,
    stem_block: ResidualMlp,
    merge: Linear,
    blocks: Vec<ResidualMlp>,
    out_norm: PlainLayerNorm,
    rows: Embedding,
    cols: Embedding,
    cfg: GroundingConfig,
}

/// Cuts (batch, channels, H, W) into non-overlapping p x p patches: (batch, H/p * W/p, c*p*p).
pub fn patchify(x: &Tensor, p: usize) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    let (gh, gw) = (h / p, w / p);
    x.reshape((b, c, gh, p, gw, p))?.permute((0, 2, 4, 1, 3, 5))?.contiguous()?.reshape((b, gh * gw, c * p * p))
}

/// Merges 2x2 neighbouring tokens of a (batch, rows * cols, c) grid: (batch, rows/2 * cols/2, 4c).
pub fn merge_2x2(x: &Tensor, rows: usize, cols: usize) -> Result<Tensor> {
    let (b, _, c) = x.dims3()?;
    x.reshape((b, rows / 2, 2, cols / 2, 2, c))?.permute((0, 1, 3, 2, 4, 5))?.contiguous()?.reshape((
        b,
        rows / 2 * cols / 2,
        4 * c,
    ))
}

impl ImageEncoder {
    /// Loads `stem`, `stem_block`, `merge`, `blocks.{i}`, `out_norm`, `rows`, `cols`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let p = cfg.stem_patch;
        let (tr, tc) = cfg.token_grid();
        Ok(Self {
            stem: linear(3 * p * p, cfg.stem_dim, vb.pp("stem"))?,
            stem_block: ResidualMlp::load(vb.pp("stem_block"), cfg.stem_dim)?,
            merge: linear(4 * cfg.stem_dim, cfg.d_model, vb.pp("merge"))?,
            blocks: (0..cfg.image_blocks)
                .map(|i| ResidualMlp::load(vb.pp(format!("blocks.{i}")), cfg.d_model))
                .collect::<Result<_>>()?,
            out_norm: PlainLayerNorm::load(vb.pp("out_norm"), cfg.d_model)?,
            rows: embedding(tr, cfg.d_model, vb.pp("rows"))?,
            cols: embedding(tc, cfg.d_model, vb.pp("cols"))?,
            cfg: cfg.clone(),
        })
    }

    /// Encodes images (batch, 3, H, W), normalised as [`super::preprocess::normalise_chw`].
    pub fn forward(&self, images: &Tensor) -> Result<ImageFeatures> {
        let (sr, sc) = self.cfg.stem_grid();
        let (tr, tc) = self.cfg.token_grid();
        let stem = self.stem.forward(&patchify(images, self.cfg.stem_patch)?)?.relu()?;
        let stem = self.stem_block.forward(&stem)?;
        let mut x = self.merge.forward(&merge_2x2(&stem, sr, sc)?)?;
        for b in &self.blocks {
            x = b.forward(&x)?;
        }
        let x = self.out_norm.forward(&x)?;
        let dev = images.device();
        let r = self.rows.forward(&Tensor::arange(0u32, tr as u32, dev)?)?; // (tr, d)
        let c = self.cols.forward(&Tensor::arange(0u32, tc as u32, dev)?)?; // (tc, d)
        let d = self.cfg.d_model;
        let pos = r.reshape((tr, 1, d))?.broadcast_add(&c.reshape((1, tc, d))?)?.reshape((tr * tc, d))?;
        Ok(ImageFeatures { stem, tokens: x.broadcast_add(&pos)? })
    }
}
