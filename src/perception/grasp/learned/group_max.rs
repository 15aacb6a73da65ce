//! Max pooling over groups of rows, PointNet's symmetric function: `[G, k, C] -> [G, C]`, the
//! same numbers and gradient as candle's `max(1)`, in one contiguous pass.
//!
//! candle's reduction over a middle dimension walks the source with a stride per output
//! element; the groups here are `k` consecutive rows of `C` values, so each output row is an
//! element-wise maximum of `k` contiguous rows (measured on the cylinder MLP's `[1024, 16, 128]`
//! on the 2-core machine: 1.7-1.9 ms with `max(1)`, 0.22-0.24 here; the update is written as a
//! select so that it vectorises, as a conditional store it did not: 4.0 ms).

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// The op (see [`group_max`]).
struct GroupMax;

impl CustomOp1 for GroupMax {
    fn name(&self) -> &'static str {
        "group-max"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (g, k, c) = layout.shape().dims3()?;
        let CpuStorage::F32(all) = storage else {
            candle_core::bail!("group-max: f32 only, got {:?}", storage.dtype());
        };
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("group-max: the input must be contiguous");
        };
        let src = &all[start..end];
        let mut dst = Vec::with_capacity(g * c);
        for group in src.chunks_exact(k * c) {
            let (first, rest) = group.split_at(c);
            let at = dst.len();
            dst.extend_from_slice(first);
            let out = &mut dst[at..];
            for row in rest.chunks_exact(c) {
                // candle's rule: a value replaces the running one when it is larger (a NaN
                // never does, and a running NaN stays).
                for (o, &v) in out.iter_mut().zip(row) {
                    *o = if *o < v { v } else { *o };
                }
            }
        }
        Ok((CpuStorage::F32(dst), Shape::from((g, c))))
    }

    /// Every element equal to its group's maximum takes the whole gradient of it (candle's
    /// rule for `max`, ties included).
    fn bwd(&self, arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let node = res.unsqueeze(1)?.broadcast_as(arg.shape())?;
        let grad = grad_res.unsqueeze(1)?.broadcast_as(arg.shape())?;
        Ok(Some(node.eq(arg)?.to_dtype(grad.dtype())?.mul(&grad)?))
    }
}

/// The maximum over the middle dimension of `x` `[G, k, C]` (f32): `[G, C]`, as `x.max(1)`.
pub fn group_max(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(GroupMax)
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
    fn a_strided_input_is_pooled_as_its_values() {
        let x = Tensor::arange(0f32, 24.0, &Device::Cpu).unwrap().reshape((2, 3, 4)).unwrap();
        let t = x.transpose(1, 2).unwrap().transpose(1, 2).unwrap().narrow(1, 1, 2).unwrap();
        assert_eq!(group_max(&t).unwrap().to_vec2::<f32>().unwrap(), t.max(1).unwrap().to_vec2::<f32>().unwrap());
    }
}
