//! Seeded initialisation of a model's variables. candle 0.11 draws `Init` values from an
//! unseeded thread-local generator on the CPU (`Device::set_seed` refuses the CPU), so two
//! training runs of the same command started from different weights. This backend draws every
//! new variable from the crate's seeded generator instead, in the order the model asks for
//! them, with candle's own distributions (constants, uniform, normal, Kaiming), and keeps them
//! in a [`VarMap`] that the optimiser and `save` use as usual.

use std::sync::Mutex;

use candle_core::{DType, Device, Result, Shape, Tensor, Var};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap};
use rand::RngExt;

use crate::rng::{Stream, TrialRng, trial_rng};

/// A [`VarMap`] whose new variables come from a seeded generator.
pub struct SeededVarMap {
    vars: VarMap,
    rng: Mutex<TrialRng>,
}

impl SeededVarMap {
    /// A builder over `vars` drawing from `seed` (the stream [`Stream::Initialisation`]).
    pub fn builder(vars: &VarMap, seed: u64, device: &Device) -> VarBuilder<'static> {
        let backend = Self { vars: vars.clone(), rng: Mutex::new(trial_rng(seed, 0, Stream::Initialisation)) };
        VarBuilder::from_backend(Box::new(backend), DType::F32, device.clone())
    }
}

/// One standard normal draw (Box-Muller).
fn normal(rng: &mut TrialRng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `n` values of `init` for a variable of `shape`, as candle's `Init::var` defines them.
fn draw(init: &Init, shape: &Shape, rng: &mut TrialRng) -> Vec<f32> {
    let n = shape.elem_count();
    let uniform = |rng: &mut TrialRng, lo: f64, up: f64| -> Vec<f32> {
        (0..n).map(|_| rng.random_range(lo..=up) as f32).collect()
    };
    match init {
        Init::Const(c) => vec![*c as f32; n],
        Init::Uniform { lo, up } => uniform(rng, *lo, *up),
        Init::Randn { mean, stdev } => (0..n).map(|_| (mean + stdev * normal(rng)) as f32).collect(),
        Init::Kaiming { dist, fan, non_linearity } => {
            let std = non_linearity.gain() / (fan.for_shape(shape) as f64).sqrt();
            match dist {
                candle_nn::init::NormalOrUniform::Uniform => {
                    let bound = 3f64.sqrt() * std;
                    uniform(rng, -bound, bound)
                }
                candle_nn::init::NormalOrUniform::Normal => (0..n).map(|_| (std * normal(rng)) as f32).collect(),
            }
        }
    }
}

impl SimpleBackend for SeededVarMap {
    fn get(&self, shape: Shape, name: &str, init: Init, dtype: DType, device: &Device) -> Result<Tensor> {
        let mut data = self.vars.data().lock().expect("var map lock");
        if let Some(v) = data.get(name) {
            if v.shape() != &shape {
                candle_core::bail!("variable {name}: shape {:?}, asked for {shape:?}", v.shape());
            }
            return Ok(v.as_tensor().clone());
        }
        let values = draw(&init, &shape, &mut self.rng.lock().expect("rng lock"));
        let var = Var::from_tensor(&Tensor::from_vec(values, shape, device)?.to_dtype(dtype)?)?;
        data.insert(name.to_string(), var.clone());
        Ok(var.as_tensor().clone())
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _device: &Device) -> Result<Tensor> {
        let data = self.vars.data().lock().expect("var map lock");
        data.get(name)
            .map(|v| v.as_tensor().clone())
            .ok_or_else(|| candle_core::Error::CannotFindTensor { path: name.to_string() }.bt())
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.vars.data().lock().expect("var map lock").contains_key(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_weights_and_another_seed_others() {
        let make = |seed| {
            let vars = VarMap::new();
            let vb = SeededVarMap::builder(&vars, seed, &Device::Cpu);
            let l = candle_nn::linear(8, 4, vb.pp("l")).unwrap();
            let w: Vec<f32> = l.weight().flatten_all().unwrap().to_vec1().unwrap();
            let ones: Vec<f32> = vb.get_with_hints(3, "g", Init::Const(1.0)).unwrap().to_vec1().unwrap();
            assert_eq!(ones, vec![1.0; 3]);
            w
        };
        let (a, b, c) = (make(3), make(3), make(4));
        assert_eq!(a, b);
        assert_ne!(a, c);
        // Kaiming normal, fan-in 8: standard deviation sqrt(2 / 8) = 0.5 (within sampling error).
        let var = a.iter().map(|v| v * v).sum::<f32>() / a.len() as f32;
        assert!(var > 0.05 && var < 0.6, "{var}");
    }
}
