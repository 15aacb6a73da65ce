//! The detection (box) and segmentation (mask) heads on the decoded query.
//!
//! Both start from the coarse target map: the query's similarity to every encoded visual
//! token. The box head anchors the box centre at the map's soft-argmax and regresses an offset
//! and the size from the query; the mask head scores per-pixel features at half resolution (a
//! 2x2 colour block, the image encoder's first stage and the encoded tokens, both upsampled
//! bilinearly) against the query, adds the upsampled coarse map and upsamples the logits.

use candle_core::{D, Result, Tensor};
use candle_nn::{Init, Linear, Module, VarBuilder, linear};

use super::config::GroundingConfig;
use super::upsample::Upsampler;

/// A linear map over the channels of a channel-first (batch, in, pixels) tensor.
#[derive(Clone, Debug)]
pub struct PixelLinear {
    weight: Tensor,
    bias: Tensor,
}

impl PixelLinear {
    /// Loads `weight` (out, in) and `bias` (out, 1).
    pub fn load(vb: VarBuilder, input: usize, output: usize) -> Result<Self> {
        let bound = 1.0 / (input as f64).sqrt();
        let weight = vb.get_with_hints((output, input), "weight", Init::Uniform { lo: -bound, up: bound })?;
        let bias = vb.get_with_hints((output, 1), "bias", Init::Uniform { lo: -bound, up: bound })?;
        Ok(Self { weight, bias })
    }
}

impl Module for PixelLinear {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.weight.broadcast_matmul(x)?.broadcast_add(&self.bias)
    }
}

/// The coarse target map: the scaled similarity of the query to each visual token.
#[derive(Clone, Debug)]
pub struct CoarseMap {
    query: Linear,
    key: Linear,
    scale: f64,
}

impl CoarseMap {
    /// Loads `query` and `key`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let d = cfg.d_model;
        Ok(Self {
            query: linear(d, d, vb.pp("query"))?,
            key: linear(d, d, vb.pp("key"))?,
            scale: 1.0 / (d as f64).sqrt(),
        })
    }

    /// Logits (batch, visual tokens) from the query (batch, 1, d) and tokens (batch, n, d).
    pub fn forward(&self, query: &Tensor, visual: &Tensor) -> Result<Tensor> {
        let q = self.query.forward(query)?;
        let k = self.key.forward(visual)?;
        (q.matmul(&k.t()?)? * self.scale)?.squeeze(1)
    }
}

/// The box head: `(cx, cy) = soft-argmax(coarse) + 0.25 tanh(d)`, `(w, h) = sigmoid(.)`.
#[derive(Clone, Debug)]
pub struct BoxHead {
    hidden: Linear,
    out: Linear,
    centres: Tensor,
}

impl BoxHead {
    /// Loads `hidden` and `out`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let (tr, tc) = cfg.token_grid();
        let mut centres = Vec::with_capacity(tr * tc * 2);
        for r in 0..tr {
            for c in 0..tc {
                centres.push((c as f32 + 0.5) / tc as f32);
                centres.push((r as f32 + 0.5) / tr as f32);
            }
        }
        Ok(Self {
            hidden: linear(cfg.d_model, cfg.d_model, vb.pp("hidden"))?,
            out: linear(cfg.d_model, 4, vb.pp("out"))?,
            centres: Tensor::from_vec(centres, (tr * tc, 2), vb.device())?,
        })
    }

    /// The box `[x0, y0, x1, y1]` in image fractions, (batch, 4).
    pub fn forward(&self, query: &Tensor, coarse: &Tensor) -> Result<Tensor> {
        let (b, n) = coarse.dims2()?;
        let p = candle_nn::ops::softmax(coarse, D::Minus1)?;
        let anchor = p.reshape((b, 1, n))?.broadcast_matmul(&self.centres)?.reshape((b, 2))?;
        let raw = self.out.forward(&self.hidden.forward(query)?.relu()?)?.reshape((b, 4))?;
        let centre = (anchor + (raw.narrow(1, 0, 2)?.tanh()? * 0.25)?)?;
        let half = (candle_nn::ops::sigmoid(&raw.narrow(1, 2, 2)?)? * 0.5)?;
        Tensor::cat(&[(&centre - &half)?, (&centre + &half)?], 1)
    }
}

/// The mask head, at half the input resolution; its logits are upsampled bilinearly.
#[derive(Clone, Debug)]
pub struct MaskHead {
    local: PixelLinear,
    stem: Linear,
    visual: Linear,
    mix: PixelLinear,
    query: Linear,
    stem_up: Upsampler,
    token_up: Upsampler,
    out_up: Upsampler,
    cfg: GroundingConfig,
}

impl MaskHead {
    /// Loads `local`, `stem`, `visual`, `mix` and `query`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let m = cfg.pixel_dim;
        let half = cfg.mask_grid();
        let full = (cfg.image_height, cfg.image_width);
        Ok(Self {
            local: PixelLinear::load(vb.pp("local"), 12, m)?,
            stem: linear(cfg.stem_dim, m, vb.pp("stem"))?,
            visual: linear(cfg.d_model, m, vb.pp("visual"))?,
            mix: PixelLinear::load(vb.pp("mix"), m, m)?,
            query: linear(cfg.d_model, m, vb.pp("query"))?,
            stem_up: Upsampler::new(cfg.stem_grid(), half, vb.device())?,
            token_up: Upsampler::new(cfg.token_grid(), half, vb.device())?,
            out_up: Upsampler::new(half, full, vb.device())?,
            cfg: cfg.clone(),
        })
    }

    fn grid(&self, x: &Tensor, grid: (usize, usize)) -> Result<Tensor> {
        let (b, _, c) = x.dims3()?;
        x.transpose(1, 2)?.contiguous()?.reshape((b, c, grid.0, grid.1))
    }

    /// Mask logits (batch, H, W) from the images, the stage-1 features, the encoded visual
    /// tokens, the query and the coarse map.
    pub fn forward(
        &self,
        images: &Tensor,
        stem: &Tensor,
        visual: &Tensor,
        query: &Tensor,
        coarse: &Tensor,
    ) -> Result<Tensor> {
        let (b, _, h, w) = images.dims4()?;
        let m = self.cfg.pixel_dim;
        let (mh, mw) = self.cfg.mask_grid();
        let n = mh * mw;
        // Each half-resolution pixel's 2x2 colour block.
        let local = self.local.forward(&super::image_encoder::patchify(images, 2)?.transpose(1, 2)?.contiguous()?)?;
        let stem = self.stem_up.forward(&self.grid(&self.stem.forward(stem)?, self.cfg.stem_grid())?)?;
        let vis = self.token_up.forward(&self.grid(&self.visual.forward(visual)?, self.cfg.token_grid())?)?;
        let features = ((local + stem.reshape((b, m, n))?)? + vis.reshape((b, m, n))?)?.relu()?;
        let features = self.mix.forward(&features)?.relu()?;
        let q = (self.query.forward(query)? * (1.0 / (m as f64).sqrt()))?; // (b, 1, m)
        let fine = q.matmul(&features)?; // (b, 1, n)
        let (tr, tc) = self.cfg.token_grid();
        let coarse = self.token_up.forward(&coarse.reshape((b, 1, tr, tc))?)?.reshape((b, 1, n))?;
        let half = (fine + coarse)?.reshape((b, 1, mh, mw))?;
        self.out_up.forward(&half)?.reshape((b, h, w))
    }
}
