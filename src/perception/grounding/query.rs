//! The query encoder and decoder (after RefTR, the paper's base): the encoder pools the text
//! part of the visual-language encoding into a phrase embedding and turns it into the target
//! query; the decoder's layers attend from the query to every encoded token and refine it.

use candle_core::{D, Result, Tensor};
use candle_nn::{Linear, Module, VarBuilder, linear};

use super::attention::{FeedForward, MultiHeadAttention};
use super::config::GroundingConfig;
use super::norm::PlainLayerNorm;

/// The query encoder: `query = W [sum_t softmax_t(w . h_t) h_t] + q0`.
#[derive(Clone, Debug)]
pub struct QueryEncoder {
    score: Linear,
    project: Linear,
    base: Tensor,
    norm: PlainLayerNorm,
}

impl QueryEncoder {
    /// Loads `score`, `project`, `base` and `norm`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let d = cfg.d_model;
        Ok(Self {
            score: linear(d, 1, vb.pp("score"))?,
            project: linear(d, d, vb.pp("project"))?,
            base: vb.get_with_hints((1, 1, d), "base", candle_nn::init::DEFAULT_KAIMING_NORMAL)?,
            norm: PlainLayerNorm::load(vb.pp("norm"), d)?,
        })
    }

    /// The query (batch, 1, d) from the encoded text tokens (batch, t, d) and their padding
    /// bias (batch, t).
    pub fn forward(&self, text: &Tensor, text_bias: &Tensor) -> Result<Tensor> {
        let (b, t, _) = text.dims3()?;
        let scores = self.score.forward(text)?.reshape((b, t))?.broadcast_add(text_bias)?;
        let w = candle_nn::ops::softmax(&scores, D::Minus1)?.reshape((b, 1, t))?;
        let phrase = w.matmul(text)?;
        self.norm.forward(&self.project.forward(&phrase)?.broadcast_add(&self.base)?)
    }
}

/// One decoder layer: `q = LN(q + CrossAttn(q, memory))`, `q = LN(q + FFN(q))`.
#[derive(Clone, Debug)]
struct DecoderLayer {
    cross: MultiHeadAttention,
    cross_norm: PlainLayerNorm,
    ffn: FeedForward,
    ffn_norm: PlainLayerNorm,
}

/// The query decoder.
#[derive(Clone, Debug)]
pub struct QueryDecoder {
    layers: Vec<DecoderLayer>,
}

impl QueryDecoder {
    /// Loads `layers.{i}`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let d = cfg.d_model;
        let layers = (0..cfg.decoder_layers)
            .map(|i| {
                let vb = vb.pp(format!("layers.{i}"));
                Ok(DecoderLayer {
                    cross: MultiHeadAttention::load(vb.pp("cross"), d, cfg.heads, None)?,
                    cross_norm: PlainLayerNorm::load(vb.pp("cross_norm"), d)?,
                    ffn: FeedForward::load(vb.pp("ffn"), d, cfg.ffn_dim)?,
                    ffn_norm: PlainLayerNorm::load(vb.pp("ffn_norm"), d)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self { layers })
    }

    /// Refines the query against the encoded tokens (batch, n, d) with their key bias.
    pub fn forward(&self, query: &Tensor, memory: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let mut q = query.clone();
        for l in &self.layers {
            q = l.cross_norm.forward(&(&q + l.cross.forward(&q, memory, Some(bias))?)?)?;
            q = l.ffn_norm.forward(&(&q + l.ffn.forward(&q)?)?)?;
        }
        Ok(q)
    }
}
