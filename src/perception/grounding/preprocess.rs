//! The image the grounding model sees: the camera's RGB frame box-filtered down to the model's
//! input size (160x120 from 640x480), the same function for the data set and for a trial.

/// The model's input width in pixels.
pub const INPUT_WIDTH: usize = 160;
/// The model's input height in pixels.
pub const INPUT_HEIGHT: usize = 120;

/// Box-filters an interleaved RGB image of `width` x `height` down by the integer factor that
/// takes its width to [`INPUT_WIDTH`] (4 for 640x480). The height must scale by the same factor.
///
/// ```
/// use graspbench::perception::grounding::preprocess::{downscale_rgb, INPUT_WIDTH, INPUT_HEIGHT};
/// let rgb = vec![200u8; 640 * 480 * 3];
/// let small = downscale_rgb(&rgb, 640, 480).unwrap();
/// assert_eq!(small.len(), INPUT_WIDTH * INPUT_HEIGHT * 3);
/// assert!(small.iter().all(|&v| v == 200));
/// ```
pub fn downscale_rgb(rgb: &[u8], width: usize, height: usize) -> Result<Vec<u8>, String> {
    let f = factor(width, height)?;
    if rgb.len() != width * height * 3 {
        return Err(format!("expected {} RGB bytes for {width}x{height}, got {}", width * height * 3, rgb.len()));
    }
    let mut out = vec![0u8; INPUT_WIDTH * INPUT_HEIGHT * 3];
    let area = (f * f) as u32;
    for y in 0..INPUT_HEIGHT {
        for x in 0..INPUT_WIDTH {
            let mut sum = [0u32; 3];
            for dy in 0..f {
                let row = (y * f + dy) * width;
                for dx in 0..f {
                    let i = (row + x * f + dx) * 3;
                    sum[0] += rgb[i] as u32;
                    sum[1] += rgb[i + 1] as u32;
                    sum[2] += rgb[i + 2] as u32;
                }
            }
            let o = (y * INPUT_WIDTH + x) * 3;
            for c in 0..3 {
                out[o + c] = ((sum[c] + area / 2) / area) as u8;
            }
        }
    }
    Ok(out)
}

/// The downscale factor from `width` x `height` to the model's input.
pub fn factor(width: usize, height: usize) -> Result<usize, String> {
    if width == 0 || !width.is_multiple_of(INPUT_WIDTH) || height != width / INPUT_WIDTH * INPUT_HEIGHT {
        return Err(format!(
            "the grounding model takes images that scale by an integer factor to {INPUT_WIDTH}x{INPUT_HEIGHT}, not {width}x{height}"
        ));
    }
    Ok(width / INPUT_WIDTH)
}

/// Scales the pixel values of an interleaved RGB image (`INPUT_HEIGHT x INPUT_WIDTH x 3`) to
/// the model's input range, channel-first: `(v / 255 - 0.5) / 0.25`.
pub fn normalise_chw(rgb: &[u8]) -> Vec<f32> {
    let n = INPUT_WIDTH * INPUT_HEIGHT;
    let mut out = vec![0f32; 3 * n];
    for (p, px) in rgb.chunks_exact(3).enumerate() {
        for c in 0..3 {
            out[c * n + p] = (px[c] as f32 / 255.0 - 0.5) / 0.25;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_filter_averages_each_block() {
        let (w, h) = (640, 480);
        let mut rgb = vec![0u8; w * h * 3];
        // One block of 4x4 with half its pixels at 255 in red.
        for y in 0..4 {
            for x in 0..2 {
                rgb[(y * w + x) * 3] = 255;
            }
        }
        let small = downscale_rgb(&rgb, w, h).unwrap();
        assert_eq!(small[0], 128);
        assert_eq!(small[1], 0);
        assert_eq!(small[3], 0);
    }

    #[test]
    fn refuses_other_shapes() {
        assert!(factor(640, 400).is_err());
        assert!(factor(100, 75).is_err());
        assert_eq!(factor(160, 120).unwrap(), 1);
    }
}
