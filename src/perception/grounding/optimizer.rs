//! AdamW with decoupled weight decay and global gradient-norm clipping, whose moments can be
//! saved and loaded (candle's own AdamW keeps them private, so a resumed run would restart
//! them).

use std::collections::HashMap;
use std::path::Path;

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use candle_nn::VarMap;

/// AdamW's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamWSettings {
    /// beta1 (default 0.9).
    pub beta1: f64,
    /// beta2 (default 0.999).
    pub beta2: f64,
    /// epsilon (default 1e-8).
    pub eps: f64,
    /// Decoupled weight decay on matrices (not on vectors: biases, norms, DyT's alpha) (default 0.01).
    pub weight_decay: f64,
    /// Largest global gradient norm; larger gradients are scaled down (default 1.0).
    pub max_grad_norm: f64,
}

impl Default for AdamWSettings {
    fn default() -> Self {
        Self { beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.01, max_grad_norm: 1.0 }
    }
}

struct Slot {
    name: String,
    var: Var,
    m: Tensor,
    v: Tensor,
    decay: bool,
}

/// The optimiser over every variable of a [`VarMap`], in name order.
pub struct AdamW {
    slots: Vec<Slot>,
    /// Steps taken.
    pub step: usize,
    settings: AdamWSettings,
}

impl AdamW {
    /// An optimiser with zero moments.
    pub fn new(vars: &VarMap, settings: AdamWSettings) -> Result<Self> {
        let data = vars.data().lock().expect("var map lock");
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        let slots = names
            .into_iter()
            .map(|name| {
                let var = data[name].clone();
                let decay = var.rank() >= 2 && !name.contains("norm");
                Ok(Slot { name: name.clone(), m: var.zeros_like()?, v: var.zeros_like()?, var, decay })
            })
            .collect::<Result<_>>()?;
        Ok(Self { slots, step: 0, settings })
    }

    /// One update with learning rate `lr`; returns the gradient norm before clipping.
    pub fn step(&mut self, grads: &GradStore, lr: f64) -> Result<f64> {
        let s = self.settings;
        let mut sq = 0f64;
        for slot in &self.slots {
            if let Some(g) = grads.get(&slot.var) {
                sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
            }
        }
        let norm = sq.sqrt();
        let clip = if norm > s.max_grad_norm { s.max_grad_norm / (norm + 1e-12) } else { 1.0 };
        self.step += 1;
        let t = self.step as i32;
        let bias1 = 1.0 - s.beta1.powi(t);
        let bias2 = 1.0 - s.beta2.powi(t);
        for slot in &mut self.slots {
            let Some(g) = grads.get(&slot.var) else { continue };
            let g = (g * clip)?;
            slot.m = ((&slot.m * s.beta1)? + (&g * (1.0 - s.beta1))?)?;
            slot.v = ((&slot.v * s.beta2)? + (g.sqr()? * (1.0 - s.beta2))?)?;
            let m_hat = (&slot.m / bias1)?;
            let v_hat = (&slot.v / bias2)?;
            let update = (m_hat / (v_hat.sqrt()? + s.eps)?)?;
            let decayed = if slot.decay {
                (slot.var.as_tensor() * (1.0 - lr * s.weight_decay))?
            } else {
                slot.var.as_tensor().clone()
            };
            slot.var.set(&(decayed - (update * lr)?)?)?;
        }
        Ok(norm)
    }

    /// Writes the moments (safetensors, `m.NAME` and `v.NAME`).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut map: HashMap<String, Tensor> = HashMap::new();
        for s in &self.slots {
            map.insert(format!("m.{}", s.name), s.m.clone());
            map.insert(format!("v.{}", s.name), s.v.clone());
        }
        candle_core::safetensors::save(&map, path)
    }

    /// Reads the moments written by [`save`](Self::save) and sets the step count.
    pub fn load(&mut self, path: &Path, step: usize) -> Result<()> {
        let map = candle_core::safetensors::load(path, &candle_core::Device::Cpu)?;
        for s in &mut self.slots {
            if let (Some(m), Some(v)) = (map.get(&format!("m.{}", s.name)), map.get(&format!("v.{}", s.name))) {
                s.m = m.clone();
                s.v = v.clone();
            }
        }
        self.step = step;
        Ok(())
    }
}
