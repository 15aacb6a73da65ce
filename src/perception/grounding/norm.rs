//! Normalisation layers written with plain tensor operations (candle 0.11's fused LayerNorm
//! passes no gradient back): LayerNorm and Dynamic Tanh (Zhu et al. 2025), and the
//! [`Norm`] that a preset picks.

use candle_core::{D, Result, Tensor};
use candle_nn::{Init, Module, VarBuilder};

/// LayerNorm over the last dimension, from plain ops: `(x - mean) / sqrt(var + eps) * w + b`.
#[derive(Clone, Debug)]
pub struct PlainLayerNorm {
    weight: Tensor,
    bias: Tensor,
    eps: f64,
}

impl PlainLayerNorm {
    /// Loads `weight` (init 1) and `bias` (init 0) of width `dim`.
    pub fn load(vb: VarBuilder, dim: usize) -> Result<Self> {
        let weight = vb.get_with_hints(dim, "weight", Init::Const(1.0))?;
        let bias = vb.get_with_hints(dim, "bias", Init::Const(0.0))?;
        Ok(Self { weight, bias, eps: 1e-5 })
    }
}

impl Module for PlainLayerNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mean = x.mean_keepdim(D::Minus1)?;
        let centred = x.broadcast_sub(&mean)?;
        let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
        let normed = centred.broadcast_div(&(var + self.eps)?.sqrt()?)?;
        normed.broadcast_mul(&self.weight)?.broadcast_add(&self.bias)
    }
}

/// Dynamic Tanh: `DyT(x) = gamma * tanh(alpha * x) + beta`, alpha one learnable scalar (init
/// 0.5), gamma (init 1) and beta (init 0) one per channel; it replaces a LayerNorm.
#[derive(Clone, Debug)]
pub struct DynamicTanh {
    alpha: Tensor,
    gamma: Tensor,
    beta: Tensor,
}

impl DynamicTanh {
    /// Loads `alpha`, `gamma` and `beta` of width `dim` (gamma initialised to 1).
    pub fn load(vb: VarBuilder, dim: usize, alpha_init: f64) -> Result<Self> {
        Self::load_with_gamma(vb, dim, alpha_init, 1.0)
    }

    /// Loads `alpha`, `gamma` (initialised to `gamma_init`) and `beta` of width `dim`.
    pub fn load_with_gamma(vb: VarBuilder, dim: usize, alpha_init: f64, gamma_init: f64) -> Result<Self> {
        let alpha = vb.get_with_hints(1, "alpha", Init::Const(alpha_init))?;
        let gamma = vb.get_with_hints(dim, "gamma", Init::Const(gamma_init))?;
        let beta = vb.get_with_hints(dim, "beta", Init::Const(0.0))?;
        Ok(Self { alpha, gamma, beta })
    }
}

impl Module for DynamicTanh {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.broadcast_mul(&self.alpha)?.tanh()?.broadcast_mul(&self.gamma)?.broadcast_add(&self.beta)
    }
}

/// A normalisation layer of either kind.
#[derive(Clone, Debug)]
pub enum Norm {
    /// LayerNorm.
    Layer(PlainLayerNorm),
    /// Dynamic Tanh.
    Dyt(DynamicTanh),
}

impl Norm {
    /// A LayerNorm (`dyt_alpha` None) or a DyT with that initial alpha.
    pub fn load(vb: VarBuilder, dim: usize, dyt_alpha: Option<f64>) -> Result<Self> {
        Ok(match dyt_alpha {
            Some(a) => Norm::Dyt(DynamicTanh::load(vb, dim, a)?),
            None => Norm::Layer(PlainLayerNorm::load(vb, dim)?),
        })
    }
}

impl Module for Norm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        match self {
            Norm::Layer(n) => n.forward(x),
            Norm::Dyt(n) => n.forward(x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use candle_nn::VarMap;

    #[test]
    fn dyt_equals_its_formula() {
        let map = VarMap::new();
        let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
        let dyt = DynamicTanh::load(vb, 2, 0.5).unwrap();
        let x = Tensor::new(&[[2.0f32, -4.0]], &Device::Cpu).unwrap();
        let y: Vec<Vec<f32>> = dyt.forward(&x).unwrap().to_vec2().unwrap();
        assert!((y[0][0] - 1.0f32.tanh()).abs() < 1e-6);
        assert!((y[0][1] - (-2.0f32).tanh()).abs() < 1e-6);
    }

    #[test]
    fn layer_norm_matches_candle_fused() {
        let map = VarMap::new();
        let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
        let ln = PlainLayerNorm::load(vb, 4).unwrap();
        let x = Tensor::new(&[[1.0f32, 2.0, 3.0, 6.0], [0.5, -0.5, 0.0, 2.0]], &Device::Cpu).unwrap();
        let ours: Vec<Vec<f32>> = ln.forward(&x).unwrap().to_vec2().unwrap();
        let ones = Tensor::ones(4, DType::F32, &Device::Cpu).unwrap();
        let zeros = Tensor::zeros(4, DType::F32, &Device::Cpu).unwrap();
        let fused: Vec<Vec<f32>> = candle_nn::ops::layer_norm(&x, &ones, &zeros, 1e-5).unwrap().to_vec2().unwrap();
        for (a, b) in ours.iter().flatten().zip(fused.iter().flatten()) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}
