//! Reductions over groups of rows, `[G, k, C] -> [G, C]`: the maximum (PointNet's max pooling)
//! and the sum (the weighted sums of the interpolation and the local attention), the same
//! numbers and gradients as candle's `max(1)` and `sum(1)`, in one contiguous pass.
//!
//! candle's reductions over a middle dimension walk the source with a divide per element; the
//! groups here are `k` consecutive rows of `C` values, so each output row is an element-wise
//! reduction of `k` contiguous rows (measured on the 2-core machine: the cylinder MLP's
//! `[1024, 16, 128]` 1.7-1.9 ms with `max(1)`, 0.22-0.24 here, the update written as a select so
//! that it vectorises (as a conditional store it did not: 4.0 ms); the interpolation's
//! `[1024, 3, 128]` 1.5 ms with `sum(1)`, the local attention's `[256, 8, 128]` 1.0).

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// Which reduction.
#[derive(Clone, Copy)]
enum Reduce {
    Max,
    Sum,
}

/// The op (see [`group_max`] and [`group_sum`]).
struct GroupReduce(Reduce);

impl CustomOp1 for GroupReduce {
    fn name(&self) -> &'static str {
        match self.0 {
            Reduce::Max => "group-max",
            Reduce::Sum => "group-sum",
        }
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (g, k, c) = layout.shape().dims3()?;
        let CpuStorage::F32(all) = storage else {
            candle_core::bail!("{}: f32 only, got {:?}", self.name(), storage.dtype());
        };
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("{}: the input must be contiguous", self.name());
        };
        let src = &all[start..end];
        let mut dst = Vec::with_capacity(g * c);
        for group in src.chunks_exact(k * c) {
            let at = dst.len();
            match self.0 {
                Reduce::Max => {
                    let (first, rest) = group.split_at(c);
                    dst.extend_from_slice(first);
                    for row in rest.chunks_exact(c) {
                        // candle's rule: a value replaces the running one when it is larger (a
                        // NaN never does, and a running NaN stays).
                        for (o, &v) in dst[at..].iter_mut().zip(row) {
                            *o = if *o < v { v } else { *o };
                        }
                    }
                }
                Reduce::Sum => {
                    // From zero, the rows in order: candle's order, so the same bits.
                    dst.resize(at + c, 0.0);
                    for row in group.chunks_exact(c) {
                        for (o, &v) in dst[at..].iter_mut().zip(row) {
                            *o += v;
                        }
                    }
                }
            }
        }
        Ok((CpuStorage::F32(dst), Shape::from((g, c))))
    }

    /// The maximum: every element equal to its group's takes the whole gradient of it
    /// (candle's rule for `max`, ties included). The sum: every element takes its group's.
    fn bwd(&self, arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let grad = grad_res.unsqueeze(1)?.broadcast_as(arg.shape())?;
        match self.0 {
            Reduce::Max => {
                let node = res.unsqueeze(1)?.broadcast_as(arg.shape())?;
                Ok(Some(node.eq(arg)?.to_dtype(grad.dtype())?.mul(&grad)?))
            }
            Reduce::Sum => Ok(Some(grad.contiguous()?)),
        }
    }
}

/// The maximum over the middle dimension of `x` `[G, k, C]` (f32): `[G, C]`, as `x.max(1)`.
pub fn group_max(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(GroupReduce(Reduce::Max))
}

/// The sum over the middle dimension of `x` `[G, k, C]` (f32): `[G, C]`, as `x.sum(1)`.
pub fn group_sum(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(GroupReduce(Reduce::Sum))
}

#[cfg(test)]
mod tests {
    use candle_core::{Device, Var};

    use super::*;

    #[test]
    fn group_max_equals_candles_max_and_passes_the_same_gradient() {
        // Ties (the repeated rows of a padded group) and negative values.
        let values: Vec<f32> = vec![
            1.0, -2.0, 3.0, 1.0, -1.0, 0.5, 1.0, -2.0, 3.0, /* group 2 */ -4.0, -5.0, 0.0, 2.0, 2.0, -1.0, 0.0,
            7.0, -1.0,
        ];
        let x = Var::from_vec(values, (2, 3, 3), &Device::Cpu).unwrap();
        let ours = group_max(x.as_tensor()).unwrap();
        let theirs = x.as_tensor().max(1).unwrap();
        assert_eq!(ours.to_vec2::<f32>().unwrap(), theirs.to_vec2::<f32>().unwrap());
        assert_eq!(ours.to_vec2::<f32>().unwrap(), vec![vec![1.0, -1.0, 3.0], vec![2.0, 7.0, 0.0]]);
        let weights = Tensor::new(&[[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0]], &Device::Cpu).unwrap();
        let grad = |t: &Tensor| {
            let loss = t.mul(&weights).unwrap().sum_all().unwrap();
            loss.backward().unwrap().get(&x).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap()
        };
        assert_eq!(grad(&ours), grad(&theirs));
        // The tied 1.0s and 3.0s of group 1 each take the whole gradient.
        assert_eq!(grad(&ours)[..9], [1.0, 0.0, 3.0, 1.0, 2.0, 0.0, 1.0, 0.0, 3.0]);
    }

    #[test]
    fn group_sum_equals_candles_sum_bit_for_bit_and_passes_the_same_gradient() {
        let x = Var::from_tensor(&Tensor::randn(0f32, 1.0, (5, 3, 7), &Device::Cpu).unwrap()).unwrap();
        let ours = group_sum(x.as_tensor()).unwrap();
        let theirs = x.as_tensor().sum(1).unwrap();
        let bits = |t: &Tensor| {
            t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(&ours), bits(&theirs));
        let weights = Tensor::randn(0f32, 1.0, (5, 7), &Device::Cpu).unwrap();
        let grad = |t: &Tensor| {
            bits(&t.mul(&weights).unwrap().sum_all().unwrap().backward().unwrap().get(&x).unwrap().clone())
        };
        assert_eq!(grad(&ours), grad(&theirs));
    }

    #[test]
    fn a_strided_input_is_pooled_as_its_values() {
        let x = Tensor::arange(0f32, 24.0, &Device::Cpu).unwrap().reshape((2, 3, 4)).unwrap();
        let t = x.transpose(1, 2).unwrap().transpose(1, 2).unwrap().narrow(1, 1, 2).unwrap();
        assert_eq!(group_max(&t).unwrap().to_vec2::<f32>().unwrap(), t.max(1).unwrap().to_vec2::<f32>().unwrap());
        assert_eq!(group_sum(&t).unwrap().to_vec2::<f32>().unwrap(), t.sum(1).unwrap().to_vec2::<f32>().unwrap());
    }
}
