//! The text encoder: a small BERT (token and position embeddings, LayerNorm, post-norm
//! transformer layers) trained from scratch on the expressions (the paper fine-tunes a
//! pre-trained BERT; no weights can be downloaded here).

use candle_core::{Result, Tensor};
use candle_nn::{Embedding, Module, VarBuilder, embedding};

use super::attention::{FeedForward, MultiHeadAttention};
use super::config::GroundingConfig;
use super::norm::PlainLayerNorm;

/// One BERT layer: `Y = LN(X + MHA(X))`, `X' = LN(Y + FFN(Y))`.
#[derive(Clone, Debug)]
struct BertLayer {
    attention: MultiHeadAttention,
    attention_norm: PlainLayerNorm,
    ffn: FeedForward,
    ffn_norm: PlainLayerNorm,
}

/// The text encoder.
#[derive(Clone, Debug)]
pub struct TextEncoder {
    tokens: Embedding,
    positions: Embedding,
    norm: PlainLayerNorm,
    layers: Vec<BertLayer>,
}

impl TextEncoder {
    /// Loads `tokens`, `positions`, `norm` and `layers.{i}`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let d = cfg.d_model;
        let layers = (0..cfg.text_layers)
            .map(|i| {
                let vb = vb.pp(format!("layers.{i}"));
                Ok(BertLayer {
                    attention: MultiHeadAttention::load(vb.pp("attention"), d, cfg.heads, None)?,
                    attention_norm: PlainLayerNorm::load(vb.pp("attention_norm"), d)?,
                    ffn: FeedForward::load(vb.pp("ffn"), d, cfg.ffn_dim)?,
                    ffn_norm: PlainLayerNorm::load(vb.pp("ffn_norm"), d)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            tokens: embedding(cfg.vocab_size, d, vb.pp("tokens"))?,
            positions: embedding(cfg.max_tokens, d, vb.pp("positions"))?,
            norm: PlainLayerNorm::load(vb.pp("norm"), d)?,
            layers,
        })
    }

    /// Encodes token ids (batch, tokens) with the key bias of their padding.
    pub fn forward(&self, ids: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let (_, t) = ids.dims2()?;
        let pos = self.positions.forward(&Tensor::arange(0u32, t as u32, ids.device())?)?;
        let mut x = self.norm.forward(&self.tokens.forward(ids)?.broadcast_add(&pos)?)?;
        for l in &self.layers {
            let y = l.attention_norm.forward(&(&x + l.attention.forward(&x, &x, Some(bias))?)?)?;
            x = l.ffn_norm.forward(&(&y + l.ffn.forward(&y)?)?)?;
        }
        Ok(x)
    }
}
