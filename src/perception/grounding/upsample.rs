//! Bilinear upsampling as two matmuls with fixed interpolation matrices (differentiable with
//! candle's matmul backward, and cheap: separable).

use candle_core::{Device, Result, Tensor};

/// The (out, in) matrix that resamples `n_in` cells to `n_out` by linear interpolation with
/// cell centres aligned (as `align_corners = false`, edges clamped).
pub fn interpolation_matrix(n_out: usize, n_in: usize) -> Vec<f32> {
    let mut m = vec![0f32; n_out * n_in];
    let scale = n_in as f32 / n_out as f32;
    for o in 0..n_out {
        let x = ((o as f32 + 0.5) * scale - 0.5).clamp(0.0, (n_in - 1) as f32);
        let i0 = x.floor() as usize;
        let i1 = (i0 + 1).min(n_in - 1);
        let f = x - i0 as f32;
        m[o * n_in + i0] += 1.0 - f;
        m[o * n_in + i1] += f;
    }
    m
}

/// A bilinear upsampler from an (h, w) grid to (H, W).
#[derive(Clone, Debug)]
pub struct Upsampler {
    rows: Tensor,
    cols_t: Tensor,
    out: (usize, usize),
}

impl Upsampler {
    /// The upsampler from `from` (rows, cols) to `to` (rows, cols).
    pub fn new(from: (usize, usize), to: (usize, usize), device: &Device) -> Result<Self> {
        let rows = Tensor::from_vec(interpolation_matrix(to.0, from.0), (to.0, from.0), device)?;
        let cols = Tensor::from_vec(interpolation_matrix(to.1, from.1), (to.1, from.1), device)?;
        Ok(Self { rows, cols_t: cols.t()?.contiguous()?, out: to })
    }

    /// Upsamples (batch, channels, h, w) to (batch, channels, H, W).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (b, c, h, w) = x.dims4()?;
        let x = x.reshape((b * c, h, w))?.broadcast_matmul(&self.cols_t)?; // (bc, h, W)
        let x = self.rows.broadcast_matmul(&x)?; // (bc, H, W)
        x.reshape((b, c, self.out.0, self.out.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_sum_to_one_and_constants_stay() {
        let m = interpolation_matrix(10, 2);
        for r in m.chunks(2) {
            assert!((r.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        let up = Upsampler::new((2, 3), (10, 15), &Device::Cpu).unwrap();
        let x = Tensor::full(2.5f32, (1, 1, 2, 3), &Device::Cpu).unwrap();
        let y: Vec<f32> = up.forward(&x).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        assert_eq!(y.len(), 150);
        assert!(y.iter().all(|v| (v - 2.5).abs() < 1e-5));
    }
}
