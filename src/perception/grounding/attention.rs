//! Multi-head attention from plain ops (`ops::softmax`, which has a backward pass in candle
//! 0.11, unlike the fused `softmax_last_dim` and `sdpa`), with optional norms on Q, K and V
//! (hybrid normalisation) and a key-padding mask.

use candle_core::{D, Result, Tensor};
use candle_nn::{Linear, Module, VarBuilder, linear};

use super::norm::Norm;

/// Multi-head attention: `softmax(Q K^T / sqrt(d_head) + mask) V`, then an output projection.
#[derive(Clone, Debug)]
pub struct MultiHeadAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    qkv_norms: Option<[Norm; 3]>,
    heads: usize,
}

/// A key-padding mask as an additive bias: 0 where a key is valid, a large negative number
/// where it is padding, shaped `(batch, 1, 1, keys)`.
pub fn padding_bias(valid: &Tensor) -> Result<Tensor> {
    let (b, n) = valid.dims2()?;
    ((valid - 1.0)? * 1e9)?.reshape((b, 1, 1, n))
}

impl MultiHeadAttention {
    /// Loads `q`, `k`, `v`, `out` (and `q_norm`, `k_norm`, `v_norm` when `qkv_norm` gives the
    /// DyT alpha or `Some(None)` for LayerNorms).
    pub fn load(vb: VarBuilder, dim: usize, heads: usize, qkv_norm: Option<Option<f64>>) -> Result<Self> {
        let qkv_norms = match qkv_norm {
            Some(alpha) => Some([
                Norm::load(vb.pp("q_norm"), dim, alpha)?,
                Norm::load(vb.pp("k_norm"), dim, alpha)?,
                Norm::load(vb.pp("v_norm"), dim, alpha)?,
            ]),
            None => None,
        };
        Ok(Self {
            q: linear(dim, dim, vb.pp("q"))?,
            k: linear(dim, dim, vb.pp("k"))?,
            v: linear(dim, dim, vb.pp("v"))?,
            out: linear(dim, dim, vb.pp("out"))?,
            qkv_norms,
            heads,
        })
    }

    fn split(&self, x: &Tensor) -> Result<Tensor> {
        let (b, n, d) = x.dims3()?;
        x.reshape((b, n, self.heads, d / self.heads))?.transpose(1, 2)?.contiguous()
    }

    /// Attends from `query` (batch, n, d) to `memory` (batch, m, d); `bias` is an additive
    /// mask broadcastable to (batch, heads, n, m).
    pub fn forward(&self, query: &Tensor, memory: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let (b, n, d) = query.dims3()?;
        let mut q = self.q.forward(query)?;
        let mut k = self.k.forward(memory)?;
        let mut v = self.v.forward(memory)?;
        if let Some([nq, nk, nv]) = &self.qkv_norms {
            q = nq.forward(&q)?;
            k = nk.forward(&k)?;
            v = nv.forward(&v)?;
        }
        let scale = 1.0 / ((d / self.heads) as f64).sqrt();
        let (q, k, v) = (self.split(&q)?, self.split(&k)?, self.split(&v)?);
        let mut att = (q.matmul(&k.t()?)? * scale)?;
        if let Some(bias) = bias {
            att = att.broadcast_add(bias)?;
        }
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        let y = att.matmul(&v)?.transpose(1, 2)?.reshape((b, n, d))?;
        self.out.forward(&y)
    }
}

/// The feed-forward block: `Linear -> ReLU -> Linear` (ReLU: candle's CPU GELU costs about
/// ten times as much per element, and the whole model trains on two cores).
#[derive(Clone, Debug)]
pub struct FeedForward {
    up: Linear,
    down: Linear,
}

impl FeedForward {
    /// Loads `up` and `down`.
    pub fn load(vb: VarBuilder, dim: usize, hidden: usize) -> Result<Self> {
        Ok(Self { up: linear(dim, hidden, vb.pp("up"))?, down: linear(hidden, dim, vb.pp("down"))? })
    }
}

impl Module for FeedForward {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.down.forward(&self.up.forward(x)?.relu()?)
    }
}
