//! The image encoder: a two-stage ResNet-style backbone written as matmul-shaped work (CPU
//! conv2d backward is slow in candle 0.11). Stage 1 embeds `stem_patch` patches (10x10 pixels:
//! a 16x12 grid at 160x120), then a residual 3x3 convolution over that grid written as im2col
//! plus a matmul (each cell sees its neighbours) and a residual MLP; stage 2 merges 2x2 cells
//! into visual tokens (20x20 pixels, an 8x6 grid) with residual MLP blocks (a ResNet's stages
//! with 1x1 bottlenecks, strided by patch merging), then adds learned row and column position
//! embeddings. The stage-1 features also feed the mask head. (Finer tokens, 10x10 pixels, cost
//! five times as much a step in the six-layer encoder's attention, measured: 2 s against 0.4 s
//! on one core, too slow for the 60-minute budget.)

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

/// A 3x3 convolution (stride 1, zero padding 1) over a (batch, rows * cols, c) grid, as
/// im2col (nine shifted views side by side) and one matmul: `(batch, rows * cols, out)`.
#[derive(Clone, Debug)]
pub struct GridConv3x3 {
    weight: Linear,
}

impl GridConv3x3 {
    /// Loads `weight` (9 `input` channels in, `output` out; row-major taps, then channels).
    pub fn load(vb: VarBuilder, input: usize, output: usize) -> Result<Self> {
        Ok(Self { weight: linear(9 * input, output, vb.pp("weight"))? })
    }

    /// Convolves the grid of `rows` x `cols` cells.
    pub fn forward(&self, x: &Tensor, rows: usize, cols: usize) -> Result<Tensor> {
        let (b, _, c) = x.dims3()?;
        let padded = x.reshape((b, rows, cols, c))?.pad_with_zeros(1, 1, 1)?.pad_with_zeros(2, 1, 1)?;
        let mut taps = Vec::with_capacity(9);
        for dy in 0..3 {
            for dx in 0..3 {
                taps.push(padded.narrow(1, dy, rows)?.narrow(2, dx, cols)?);
            }
        }
        let cols_t = Tensor::cat(&taps, 3)?.reshape((b, rows * cols, 9 * c))?;
        self.weight.forward(&cols_t)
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
    stem_conv: GridConv3x3,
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
    /// Loads `stem`, `stem_conv`, `stem_block`, `merge`, `blocks.{i}`, `out_norm`, `rows`, `cols`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let p = cfg.stem_patch;
        let (tr, tc) = cfg.token_grid();
        Ok(Self {
            stem: linear(3 * p * p, cfg.stem_dim, vb.pp("stem"))?,
            stem_conv: GridConv3x3::load(vb.pp("stem_conv"), cfg.stem_dim, cfg.stem_dim)?,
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
        let stem = (&stem + self.stem_conv.forward(&stem, sr, sc)?.relu()?)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use candle_nn::VarMap;

    #[test]
    fn grid_conv_of_one_lit_cell_spreads_its_taps_to_the_neighbours() {
        let map = VarMap::new();
        let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
        let conv = GridConv3x3::load(vb, 1, 1).unwrap();
        // Weights 1..9 over the taps (dy, dx row-major), bias 0.
        let data = map.data().lock().unwrap();
        data["weight.weight"].set(&Tensor::arange(1f32, 10.0, &Device::Cpu).unwrap().reshape((1, 9)).unwrap()).unwrap();
        data["weight.bias"].set(&Tensor::zeros(1, DType::F32, &Device::Cpu).unwrap()).unwrap();
        drop(data);
        // A 3x4 grid, one cell lit at (row 1, col 1).
        let mut x = vec![0f32; 12];
        x[4 + 1] = 1.0;
        let x = Tensor::from_vec(x, (1, 12, 1), &Device::Cpu).unwrap();
        let y: Vec<f32> = conv.forward(&x, 3, 4).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        // Output (r, c) reads input (r + dy - 1, c + dx - 1) with weight 3 dy + dx + 1: the lit
        // cell is seen by (0, 0) through tap (2, 2) = 9, by (1, 1) through the centre = 5, by
        // (2, 2) through (0, 0) = 1, and by (1, 3) not at all.
        assert_eq!(y[0], 9.0);
        assert_eq!(y[4 + 1], 5.0);
        assert_eq!(y[2 * 4 + 2], 1.0);
        assert_eq!(y[4 + 3], 0.0);
        assert_eq!(y[2], 7.0);
    }
}
