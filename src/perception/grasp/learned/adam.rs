//! Adam (the paper's optimiser) with its moments kept by variable name, so that a checkpoint
//! holds them and a resumed run continues exactly (candle's own `AdamW` keeps its moments
//! private).

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::{DType, Device, Result, Tensor, Var, backprop::GradStore};
use candle_nn::VarMap;

/// Adam's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamSettings {
    /// Learning rate (default: 0.001, the paper's).
    pub lr: f64,
    /// First-moment decay (default: 0.9).
    pub beta1: f64,
    /// Second-moment decay (default: 0.999).
    pub beta2: f64,
    /// Denominator floor (default: 1e-8).
    pub eps: f64,
}

impl Default for AdamSettings {
    fn default() -> Self {
        Self { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// The optimiser: the variables by name, their moments and the step count.
pub struct Adam {
    vars: BTreeMap<String, Var>,
    m: BTreeMap<String, Tensor>,
    v: BTreeMap<String, Tensor>,
    /// Steps taken.
    pub step: usize,
    /// Settings (the learning rate may change between steps).
    pub settings: AdamSettings,
}

impl Adam {
    /// An optimiser over every variable of `varmap`, moments at zero.
    pub fn new(varmap: &VarMap, settings: AdamSettings) -> Result<Self> {
        let data = varmap.data().lock().expect("the var map's lock");
        let vars: BTreeMap<String, Var> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        let zeros = |v: &Var| Tensor::zeros(v.shape(), DType::F32, v.device());
        let m = vars.iter().map(|(k, v)| Ok((k.clone(), zeros(v)?))).collect::<Result<_>>()?;
        let v = vars.iter().map(|(k, v)| Ok((k.clone(), zeros(v)?))).collect::<Result<_>>()?;
        Ok(Self { vars, m, v, step: 0, settings })
    }

    /// One update from the gradients.
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step += 1;
        let s = self.settings;
        let t = self.step as i32;
        let (c1, c2) = (1.0 - s.beta1.powi(t), 1.0 - s.beta2.powi(t));
        for (name, var) in &self.vars {
            let Some(g) = grads.get(var.as_tensor()) else { continue };
            let m = ((&self.m[name] * s.beta1)? + (g * (1.0 - s.beta1))?)?;
            let v = ((&self.v[name] * s.beta2)? + (g.sqr()? * (1.0 - s.beta2))?)?;
            let update = ((&m / c1)? / ((&v / c2)?.sqrt()? + s.eps)?)?;
            var.set(&(var.as_tensor() - (update * s.lr)?)?)?;
            self.m.insert(name.clone(), m);
            self.v.insert(name.clone(), v);
        }
        Ok(())
    }

    /// Saves the moments (`m.NAME`, `v.NAME`) to a safetensors file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut all: Vec<(String, Tensor)> = Vec::new();
        for (k, t) in &self.m {
            all.push((format!("m.{k}"), t.clone()));
        }
        for (k, t) in &self.v {
            all.push((format!("v.{k}"), t.clone()));
        }
        candle_core::safetensors::save(&all.into_iter().collect(), path)
    }

    /// Loads the moments saved by [`Adam::save`] and sets the step count.
    pub fn load(&mut self, path: &Path, step: usize) -> Result<()> {
        let loaded = candle_core::safetensors::load(path, &Device::Cpu)?;
        for (k, m) in self.m.iter_mut() {
            *m = loaded
                .get(&format!("m.{k}"))
                .cloned()
                .ok_or_else(|| candle_core::Error::Msg(format!("{}: no m.{k}", path.display())))?;
        }
        for (k, v) in self.v.iter_mut() {
            *v = loaded
                .get(&format!("v.{k}"))
                .cloned()
                .ok_or_else(|| candle_core::Error::Msg(format!("{}: no v.{k}", path.display())))?;
        }
        self.step = step;
        Ok(())
    }
}
