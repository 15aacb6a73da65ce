//! The visual-language encoder: six transformer encoder layers over the visual and text tokens
//! together, normalised as the preset says (the paper's Figure 3).

use candle_core::{Result, Tensor};
use candle_nn::{Module, VarBuilder};

use super::attention::{FeedForward, MultiHeadAttention};
use super::config::{GroundingConfig, NormPreset};
use super::norm::{DynamicTanh, Norm};

/// One encoder layer.
///
/// - post-norm: `Y = N(X + MHA(X))`, `X' = N(Y + FFN(Y))`
/// - pre-norm: `Y = X + MHA(N(X))`, `X' = Y + FFN(N(Y))` (a final norm follows the stack)
/// - hybrid DyT: `Y = X + MHA(DyT(Q), DyT(K), DyT(V))` with Q, K, V the projections of X, and
///   `X' = DyT(Y + FFN(Y))` (HybridNorm's QKV-norm in attention, post-norm around the FFN)
#[derive(Clone, Debug)]
pub struct EncoderLayer {
    attention: MultiHeadAttention,
    ffn: FeedForward,
    attention_norm: Option<Norm>,
    ffn_norm: Norm,
    preset: NormPreset,
}

impl EncoderLayer {
    /// Loads `attention`, `ffn`, `attention_norm` (not in the hybrid preset) and `ffn_norm`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let d = cfg.d_model;
        let (attention, attention_norm, ffn_norm) = match cfg.norm {
            NormPreset::Dyt => (
                MultiHeadAttention::load(vb.pp("attention"), d, cfg.heads, Some(Some(cfg.dyt_alpha_init)))?,
                None,
                Norm::Dyt(DynamicTanh::load_with_gamma(vb.pp("ffn_norm"), d, cfg.dyt_alpha_init, cfg.dyt_gamma_init)?),
            ),
            NormPreset::Prenorm | NormPreset::Postnorm => (
                MultiHeadAttention::load(vb.pp("attention"), d, cfg.heads, None)?,
                Some(Norm::load(vb.pp("attention_norm"), d, None)?),
                Norm::load(vb.pp("ffn_norm"), d, None)?,
            ),
        };
        Ok(Self {
            attention,
            ffn: FeedForward::load(vb.pp("ffn"), d, cfg.ffn_dim)?,
            attention_norm,
            ffn_norm,
            preset: cfg.norm,
        })
    }

    /// One layer over `x` (batch, tokens, d) with an additive key mask.
    pub fn forward(&self, x: &Tensor, bias: &Tensor) -> Result<Tensor> {
        match (self.preset, &self.attention_norm) {
            (NormPreset::Dyt, _) => {
                let y = (x + self.attention.forward(x, x, Some(bias))?)?;
                self.ffn_norm.forward(&(&y + self.ffn.forward(&y)?)?)
            }
            (NormPreset::Prenorm, Some(n)) => {
                let h = n.forward(x)?;
                let y = (x + self.attention.forward(&h, &h, Some(bias))?)?;
                &y + self.ffn.forward(&self.ffn_norm.forward(&y)?)?
            }
            (_, Some(n)) => {
                let y = n.forward(&(x + self.attention.forward(x, x, Some(bias))?)?)?;
                self.ffn_norm.forward(&(&y + self.ffn.forward(&y)?)?)
            }
            (_, None) => unreachable!("layer-norm presets load an attention norm"),
        }
    }
}

/// The stack of encoder layers (and the final norm of the pre-norm preset).
#[derive(Clone, Debug)]
pub struct VlEncoder {
    layers: Vec<EncoderLayer>,
    final_norm: Option<Norm>,
}

impl VlEncoder {
    /// Loads `layers.{i}` and, for pre-norm, `final_norm`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        let layers =
            (0..cfg.vl_layers).map(|i| EncoderLayer::load(vb.pp(format!("layers.{i}")), cfg)).collect::<Result<_>>()?;
        let final_norm = if cfg.norm == NormPreset::Prenorm {
            Some(Norm::load(vb.pp("final_norm"), cfg.d_model, None)?)
        } else {
            None
        };
        Ok(Self { layers, final_norm })
    }

    /// Encodes the joint token sequence.
    pub fn forward(&self, x: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let mut x = x.clone();
        for l in &self.layers {
            x = l.forward(&x, bias)?;
        }
        match &self.final_norm {
            Some(n) => n.forward(&x),
            None => Ok(x),
        }
    }
}
